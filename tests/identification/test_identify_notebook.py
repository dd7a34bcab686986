"""notebooks/identify.ipynb runs top to bottom in its quick form, and its numbers make sense.

Executed with nbclient in a fresh kernel; its last cell prints its numbers as JSON after
the marker "NOTEBOOK_RESULTS ". Part of the default suite: the quick form simulates a
0.6 s record and identifies it in about a minute.
"""

import json
import os
import pathlib

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")

NOTEBOOK = pathlib.Path(__file__).resolve().parents[2] / "notebooks" / "identify.ipynb"
MARKER = "NOTEBOOK_RESULTS "


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    nb = nbformat.read(NOTEBOOK, as_version=4)
    before = os.environ.pop("RAILGEAR_FULL", None)  # the quick form
    os.environ.setdefault("MPLBACKEND", "Agg")
    try:
        client = nbclient.NotebookClient(nb, timeout=1800, kernel_name="python3",
                                         resources={"metadata": {"path": str(tmp_path_factory.mktemp("nb"))}})
        client.execute()
    finally:
        if before is not None:
            os.environ["RAILGEAR_FULL"] = before
    texts = [o.get("text", "") for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", []) if o.get("output_type") == "stream"]
    line = [ln for t in texts for ln in t.splitlines() if ln.startswith(MARKER)]
    assert len(line) == 1
    return json.loads(line[0][len(MARKER):])


def test_notebook_finds_the_hidden_spall(results):
    assert results["full"] is False
    lo, hi = results["interval_mm"]
    assert lo <= results["hidden_length_mm"] <= hi  # the interval covers the hidden length
    assert results["detected"] and results["detection_statistic"] > 2.71
    # the landscape's minimum lies within one grid step of the hidden length
    assert abs(results["landscape_argmin_mm"][0] - results["hidden_length_mm"]) <= results["landscape_length_step_mm"] + 1e-9
