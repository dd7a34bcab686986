"""notebooks/paper_study.ipynb runs top to bottom in its quick form, and what it computes is physical.

The notebook is executed with nbclient in a fresh kernel (RAILGEAR_QUICK=1); its last cell
prints its numbers as JSON after the marker "NOTEBOOK_RESULTS ".
"""

import math

import pytest
from _shared import notebook_results

pytest.importorskip("nbformat")
pytest.importorskip("nbclient")


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    return notebook_results("paper_study.ipynb", {"RAILGEAR_QUICK": "1"}, tmp_path_factory.mktemp("nb"), timeout=300)


def test_notebook_ran_in_quick_form(results):
    assert results["quick"] is True
    assert all(s == 0 for s in results["status"])


def test_the_mesh_line_sits_at_the_mesh_frequency(results):
    """During the stable period the housing vibrates at f_m = z_g v / (2 pi r_w) (and at natural frequencies)."""
    assert results["stable_speed_kmh"] == pytest.approx(10.0, abs=0.05)
    # 133 teeth, 10 km/h, r_w = 0.42 m: 140 Hz, derived here independently of the notebook
    assert results["mesh_frequency_hz"] == pytest.approx(133 * (10 / 3.6) / (2 * math.pi * 0.42), rel=5e-3)
    # a clear line (well above the spectrum's median level) within one 1.25 Hz bin of f_m
    assert results["mesh_line_hz"] == pytest.approx(results["mesh_frequency_hz"], abs=1.25)
    assert results["mesh_line_prominence"] > 30


def test_numbers_are_physically_sensible(results):
    # the spall lowers the stiffness locally by a few percent, more for longer spalls
    loss = results["tvms_max_loss_percent_of_mean"]
    assert all(0 < a < b < 10 for a, b in zip(loss, loss[1:]))
    # full traction accelerates the vehicle, but not beyond what the motors can do in 1 s
    # (900 N m x 4 motors x 6.05 / 0.42 m over ~40 t: < 1.5 m/s^2 -> < 5.4 km/h per s)
    assert 10.5 < results["final_speed_kmh"] < 10.0 + 5.4
    # a vibration has peaks above its RMS (CF of a sine: sqrt 2) but no wild outliers
    assert math.sqrt(2) < results["crest_factor_healthy_smooth"] < 10
    # the high-pass removes energy: filtered RMS below the raw one, in every case
    assert all(0 < f < r for f, r in zip(results["highpass_rms_irregular_last_window"], results["raw_rms_irregular_last_window"]))
    # eq. (30) is zero for the reference (healthy) case
    assert all(v[0] == 0 for v in results["relative_change_percent_vertical_smooth"].values())
