"""Objects the test modules share, built once per session (tests/ is on the path through
the root conftest): the default vehicle, a cheap record, and the runner of the notebooks."""

import json
import math
import os
import pathlib

import numpy as np

import railgear_jax as rg

VEHICLE = rg.Vehicle()
"""`Vehicle()`: immutable, so every test may use the same one."""


def record(duration=0.5, fs=10_000.0, n_h=1, v=60.0 * rg.KMH):
    """A record of `n_h` housings: the default vehicle's mesh tone at speed `v` (m/s) in 10 %
    noise, sampled at `fs` Hz for `duration` s (vertical and longitudinal alike)."""
    t = np.arange(int(duration * fs)) / fs
    f_m = VEHICLE.gear.gear_teeth * v / (2 * math.pi * float(VEHICLE.wheel_radius))
    rng = np.random.default_rng(0)
    z = np.sin(2 * math.pi * f_m * t)[:, None] + 0.1 * rng.standard_normal((t.size, n_h))
    return rg.record_from_arrays(t, z, np.full(t.size, v), acc_x=z.copy())


NOTEBOOKS = pathlib.Path(__file__).resolve().parents[1] / "notebooks"
NOTEBOOK_MARKER = "NOTEBOOK_RESULTS "
"""A notebook's last cell prints its numbers as JSON after this marker, once."""


def notebook_results(name: str, env: dict, workdir, timeout: float) -> dict:
    """Execute notebooks/`name` top to bottom with nbclient in a fresh kernel, which inherits
    the environment with `env` applied (a value None removes the variable) and the Agg
    backend, in `workdir`; restore the environment; return the JSON its last cell printed.
    Raises nbclient's CellExecutionError on any failing cell."""
    import nbclient
    import nbformat

    nb = nbformat.read(NOTEBOOKS / name, as_version=4)
    before = {k: os.environ.get(k) for k in (*env, "MPLBACKEND")}
    for k, v in env.items():
        if v is None:
            os.environ.pop(k, None)
        else:
            os.environ[k] = v
    os.environ.setdefault("MPLBACKEND", "Agg")
    try:
        client = nbclient.NotebookClient(nb, timeout=timeout, kernel_name="python3", resources={"metadata": {"path": str(workdir)}})
        client.execute()
    finally:
        for k, v in before.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    texts = [o.get("text", "") for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", []) if o.get("output_type") == "stream"]
    lines = [ln for t in texts for ln in t.splitlines() if ln.startswith(NOTEBOOK_MARKER)]
    assert len(lines) == 1, "the last cell must print the results once"
    return json.loads(lines[0][len(NOTEBOOK_MARKER) :])
