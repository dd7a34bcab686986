"""A cheap stand-in for the compiled fit of `identify_many`'s tests, importable by Dask worker
processes (which load a task's function by its module name)."""

import functools
import os

import numpy as np

from railgear_jax.identification import Identification


def stand_in_fit(problems, vehicle, *, starts, profile_points, dtype="float64", model_drift=False, windows=None, t0=None):
    """An Identification per problem: length from the record's features (mm-scale), shifted by
    the window length it is run with."""
    out = []
    for p in problems:
        m = np.asarray(p.measured)
        L = 1e-3 * (2.0 + 10.0 * float(m[0] / m.sum())) + 1e-9 * windows["n_window"]
        out.append(Identification(
            unknowns=("length",), nuisance=(), estimate={"length": L}, interval_95={"length": (0.9 * L, 1.1 * L)},
            covariance=np.eye(1), fisher=np.eye(1), fisher_names=("length",), condition_number=1.0, weakest={"length": 1.0},
            weakest_spread=0.0, status="converged", detected=L > 4e-3, detection_statistic=1e3 * L,
            profile_length=np.zeros(5), profile_deviance=np.zeros(5), loss_history=np.zeros(2), starts=(),
            feature_names=p.feature_names, measured=m, fitted=m, sigma=np.asarray(p.sigma), model_drift=np.zeros_like(m),
            loss=1.0, shaft_speed=float(p.shaft), model_speed=1.0, wall_s=0.01))
    return out


def _dying(shaft, marker, sets, vehicle, run_kw, windows, given):
    from railgear_jax.identification import _drives

    if any(float(p.shaft) == shaft for s in sets for p in s.values()) and not os.path.exists(marker):
        open(marker, "w").close()
        os._exit(1)  # the worker process dies mid-task
    fits = iter(stand_in_fit([p for s in sets for p in s.values()], vehicle, **run_kw, windows=windows))
    return [_drives.combine({k: next(fits) for k in s}, given) for s in sets], f"pid {os.getpid()}"


def dying_task(shaft: float, marker: str):
    """A Dask task like `_many_dask.batch_task` whose worker dies the first time it gets the record
    of pinion speed `shaft` (a file `marker` says it happened)."""
    return functools.partial(_dying, shaft, marker)
