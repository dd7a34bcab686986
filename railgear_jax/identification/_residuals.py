"""The fit's residuals through the model window, with the model state continued from window to window.

    theta --Problem.physical--> p --ForwardModel--> model TSA amplitudes A_k(p)
    r = ((a_k - E[a | A_k]) / sd_k, (p_j - mean_j) / sd_j)    (`_features.residuals`, priors)

Each window starts from the previous window's end state moved along its own tangent,
y_start(theta) = y_a + T_a (theta - theta_a) (`Anchor`): the model's periodic steady state and
its sensitivities are continued across iterations instead of being re-settled from rest
(docs/identification.md, "Optimiser"). Pure and traceable.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from . import _features as F
from ._forward import ForwardModel, in_precision
from ._problem import DRIFT_WINDOWS, MODEL_REVS, Problem


class Anchor(eqx.Module):
    """The continued start state: y_start(theta') = y + tangent (theta' - theta).

    theta (n,), y (165,) the state at theta, tangent (165, n) its derivative dy/dtheta.
    """

    theta: jax.Array
    y: jax.Array
    tangent: jax.Array

    @classmethod
    def still(cls, theta, y):
        """The anchor at y with no tangent: every window starts at y."""
        return cls(theta, y, jnp.zeros((y.shape[0], theta.shape[0]), y.dtype))


def forward_model(problem: Problem, vehicle, n_settle=None) -> ForwardModel:
    """The ForwardModel of `problem`'s settings, settling `n_settle` samples (default its n_settle)."""
    s = problem.settings
    return ForwardModel(
        vehicle, s.channels, problem.housings, problem.drive, n_settle=s.n_settle if n_settle is None else n_settle,
        n_window=s.n_window, n_sub=s.n_sub, dt=s.dt, points_per_mesh=s.points_per_mesh, vehicle_nuisance=s.vehicle_nuisance,
    )


def in_model_dtype(problem: Problem, tree):
    """`tree`'s float arrays in the model's precision."""
    return in_precision(tree, np.dtype(problem.settings.dtype))


def residual_fn(problem: Problem, vehicle, speed, drift=0.0, n_settle=None):
    """(theta, anchor) -> ((residuals, end state), (residuals, end state, model amplitudes)).

    speed: vehicle speed, m/s; drift (F,): the model's drift (`model_drift`), m/s^2; the
    record's cross-talk phases and the model's are independent, so the amplitudes' difference
    has twice its variance.
    """
    fm = forward_model(problem, vehicle, n_settle)
    orders = np.asarray(problem.settings.orders)
    idx = np.asarray(problem.settings.index)

    def f(theta, anchor: Anchor):
        p = problem.physical(theta)
        y0 = anchor.y + anchor.tangent @ (theta - anchor.theta)
        out, angle, y_end = fm(p, speed, y0)
        A, s_model = F.tsa_statistics(out.T, angle, MODEL_REVS, orders)
        A = A.reshape(-1)
        extra = jnp.sqrt(s_model.reshape(-1) ** 2 + 2.0 * drift**2)
        r = F.residuals(A, problem.measured, problem.sigma, extra)
        prior = (p[idx] - problem.prior_mean[idx]) / problem.prior_sd[idx]
        res = jnp.concatenate([r, prior])
        return (res, y_end), (res, y_end, A)

    return f


def speed_and_cold_state(problem: Problem, vehicle, p0):
    """(vehicle speed m/s, model state after the cold run of n_cold samples from the quiet
    start), in the model's dtype, for physical parameters p0 (7,) at the record's shaft rate."""
    s = problem.settings
    fm = forward_model(problem, vehicle)
    # the record gives the shaft speed; the vehicle runs slower by the wheels' creep
    v_shaft = problem.shaft_rate * vehicle.wheel_radius / vehicle.ratio
    # two quiet starts, at the shaft's speed (for the creep) and at the vehicle speed it
    # gives, as a two-step scan: one compiled copy of the equilibrium solve

    def settle(carry, _):
        v, _, _ = carry
        y, creep = fm.quiet_start(p0, v)
        return (v_shaft - jnp.take(creep, problem.drive), y, v), None

    y_shape = jax.eval_shape(fm.quiet_start, p0, v_shaft)[0]
    carry = (v_shaft, jnp.zeros(y_shape.shape, y_shape.dtype), v_shaft)
    (_, y0, v), _ = jax.lax.scan(settle, carry, None, length=2)
    # the equilibrium in the inputs' float64, the run from it in the model's precision
    vehicle, p0, v, y0 = in_model_dtype(problem, (vehicle, p0, v, y0))
    y = forward_model(problem, vehicle).run(p0, v, y0, s.n_cold)
    return v, jnp.asarray(y)


def model_drift(problem: Problem, vehicle, speed, theta, y):
    """sd (F,) of the model's TSA amplitudes over DRIFT_WINDOWS successive windows from y at
    coordinates theta (m/s^2): the model's state drift that a window's own scatter misses.

    The four wheelsets creep at slightly different speeds, so the other drives' contributions
    to the spalled housing (cross-talk at the pinion's orders) beat against it with periods of
    seconds. A record holds them at phases nobody knows; the residuals carry this spread as a
    model-error variance (`residual_fn`) so that features the beat moves weigh less.
    """
    f = residual_fn(problem, vehicle, speed)

    def window(y, _):
        _, (_, y_end, A) = f(theta, Anchor.still(theta, y))  # each window from the last one's end
        return y_end, A

    _, A = jax.lax.scan(window, y, None, length=DRIFT_WINDOWS)
    return jnp.std(A, axis=0, ddof=1)
