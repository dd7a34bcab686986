"""notebooks/identify.ipynb runs top to bottom in its quick form, and its numbers make sense.

Executed with nbclient in a fresh kernel; its last cell prints its numbers as JSON after
the marker "NOTEBOOK_RESULTS ". Part of the default suite: the quick form simulates a
0.6 s record and identifies it in about a minute.
"""

import pytest
from _shared import notebook_results

pytest.importorskip("nbformat")
pytest.importorskip("nbclient")


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    return notebook_results("identify.ipynb", {"RAILGEAR_FULL": None}, tmp_path_factory.mktemp("nb"), timeout=1800)  # the quick form


def test_notebook_finds_the_hidden_spall(results):
    assert results["full"] is False
    lo, hi = results["interval_mm"]
    assert lo <= results["hidden_length_mm"] <= hi  # the interval covers the hidden length
    assert results["detected"] and results["detection_statistic"] > 2.71
    # the landscape's minimum lies within one grid step of the hidden length
    assert abs(results["landscape_argmin_mm"][0] - results["hidden_length_mm"]) <= results["landscape_length_step_mm"] + 1e-9
