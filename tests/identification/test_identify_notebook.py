"""notebooks/identify.ipynb runs top to bottom in its quick form, and its numbers make sense.

Executed with nbclient in a fresh kernel; its last cell prints its numbers as JSON after
the marker "NOTEBOOK_RESULTS ". Part of the default suite: the quick form simulates a
0.6 s record and identifies it in about a minute. Its traction run on FRA 6 (10 s, the drive
not named) runs with RAILGEAR_TRACTION=1 only: about 20 minutes, a slow test.
"""

import pytest
from _shared import notebook_results

from railgear_jax.identification import detection_threshold

pytest.importorskip("nbformat")
pytest.importorskip("nbclient")


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    return notebook_results("identify.ipynb", {"RAILGEAR_FULL": None, "RAILGEAR_TRACTION": None}, tmp_path_factory.mktemp("nb"),
                            timeout=1800)  # the quick form


def test_notebook_finds_the_hidden_spall(results):
    assert results["full"] is False
    assert results["traction"] is None  # the traction run is the slow test's
    lo, hi = results["interval_mm"]
    assert lo <= results["hidden_length_mm"] <= hi  # the interval covers the hidden length
    assert results["detected"] and results["detection_statistic"] > 2.71
    # the landscape's minimum lies within one grid step of the hidden length
    assert abs(results["landscape_argmin_mm"][0] - results["hidden_length_mm"]) <= results["landscape_length_step_mm"] + 1e-9


def _check_traction(t):
    """The traction run's drive found, detected at the four-drive threshold, its interval holding
    the hidden length."""
    assert t["wheelset"] == t["hidden_drive"] and t["detected"]
    assert t["drives"][str(t["hidden_drive"])] > detection_threshold(len(t["drives"]))
    lo, hi = t["interval_mm"]
    assert lo <= t["hidden_length_mm"] <= hi
    assert len(t["speed_bands_kmh"]) >= 2  # fitted in speed bands


@pytest.mark.slow
def test_notebook_finds_the_drive_and_the_spall_of_a_traction_run(tmp_path):
    results = notebook_results("identify.ipynb", {"RAILGEAR_FULL": None, "RAILGEAR_TRACTION": "1"}, tmp_path, timeout=7200)
    _check_traction(results["traction"])
