"""`loss_landscape`: the fit's loss on a grid of spall sizes, every point a fresh model run."""

from __future__ import annotations

import math

import numpy as np

from ._priors import UNKNOWNS


def loss_landscape(record, grid: dict, vehicle=None, *, wheelset: int = 1, settle_s: float = 0.5, **fixed):
    """The loss (sum of squared standardised residuals) on a grid of spall sizes.

    Args:
        record: a record Dataset (see `identify`).
        grid: {name: 1-D array (m)} for one or two of "length", "width", "depth".
        vehicle: the Vehicle (default `Vehicle()`); its nuisance values are used unless
            given in `fixed` (SI, names of `NUISANCE` or sizes).
        settle_s: model time from the quiet start before the window, s.

    Returns:
        (loss array of the grid's shape (ij indexing), feature names). One vmapped program;
        every point is a fresh model run (no continuation), nuisance held fixed.
    """
    from .._precision import require_x64

    require_x64("loss_landscape")
    import equinox as eqx
    import jax
    import jax.numpy as jnp

    from . import _features as F
    from ..vehicle._vehicle import Vehicle
    from ._forward import PARAMETERS
    from ._problem import MODEL_REVS, build_problem
    from ._residuals import forward_model, speed_and_cold_state

    vehicle = Vehicle() if vehicle is None else vehicle
    names = tuple(grid)
    if not 1 <= len(names) <= 2 or any(n not in UNKNOWNS for n in names):
        raise ValueError(f"grid: give one or two of {', '.join(UNKNOWNS)}, got {names}")
    problem = build_problem(record, vehicle, wheelset=wheelset, fixed=fixed or None)
    axes = [np.asarray(grid[n], dtype=float) for n in names]
    mesh = np.meshgrid(*axes, indexing="ij")
    P = np.repeat(problem.fixed[None, :], mesh[0].size, axis=0)
    for n, m in zip(names, mesh):
        P[:, PARAMETERS.index(n)] = m.ravel()
    cold = problem.replace(n_cold=int(math.ceil(settle_s * problem.settings.sample_rate)))
    fm = forward_model(problem, vehicle)
    orders = np.asarray(problem.settings.orders)

    @eqx.filter_jit
    def run(vehicle, P, problem):
        def one(p):
            v, y = speed_and_cold_state(problem, vehicle, p)
            out, angle, _ = fm(p, v, y)
            A, s = F.tsa_statistics(out.T, angle, MODEL_REVS, orders)
            r = F.residuals(A.reshape(-1), problem.measured, problem.sigma, s.reshape(-1))
            return jnp.sum(r * r)

        return jax.vmap(one)(P)

    loss = np.asarray(run(vehicle, jnp.asarray(P), cold))
    return loss.reshape(mesh[0].shape), problem.feature_names
