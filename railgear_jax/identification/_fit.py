"""The compiled fit: from the cold start, Levenberg-Marquardt from every start, for a batch of records."""

from __future__ import annotations

import functools

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ._lm import LevenbergMarquardt, LMState, best_start
from ._problem import Settings
from ._programs import PROGRAMS_KEPT, stored_program
from ._residuals import Anchor, in_model_dtype, model_drift, residual_fn, speed_and_cold_state


class Fit(eqx.Module):
    """One record's fit: every start's final `LMState` (leading axis: starts), their costs
    (sum of squared residuals), the vehicle speed used (m/s) and the model's drift (F,) (zeros
    unless `Settings.model_drift`)."""

    starts: LMState
    costs: jax.Array
    speed: jax.Array
    drift: jax.Array

    def best(self) -> LMState:
        """The state of the start of lowest finite cost (`best_start`)."""
        b = best_start(self.costs)
        return jax.tree.map(lambda x: x[b], self.starts)

    def host(self) -> "Fit":
        """As numpy, floats in float64 (the summary's precision)."""
        return jax.tree.map(lambda x: np.asarray(x, np.float64) if np.issubdtype(np.asarray(x).dtype, np.floating) else np.asarray(x),
                            jax.device_get(self))

    def record(self, i: int) -> "Fit":
        """Record i of a batch's fit."""
        return jax.tree.map(lambda x: x[i], self)


def _fit_one(settings: Settings, vehicle, problem, starts) -> Fit:
    v, y_cold = speed_and_cold_state(problem, vehicle, problem.physical(starts[0]))
    vehicle, problem, starts = in_model_dtype(problem, (vehicle, problem, starts))
    drift = (model_drift(problem, vehicle, v, starts[0], y_cold) if settings.model_drift
             else jnp.zeros(problem.measured.shape[-1], y_cold.dtype))
    f = residual_fn(problem, vehicle, v, drift)

    def evaluate(theta, anchor):
        (jr, jy), (r, y_end, A) = jax.jacfwd(lambda th: f(th, anchor), has_aux=True)(theta)
        return r, jr, Anchor(theta, y_end, jy), A

    solver = LevenbergMarquardt(evaluate, settings.iterations)
    state = jax.vmap(lambda th: solver.run(th, Anchor.still(th, y_cold)))(starts)
    return Fit(state, jnp.sum(state.residuals * state.residuals, axis=-1), v, drift)


@functools.lru_cache(maxsize=PROGRAMS_KEPT)
def fit_program(settings: Settings):
    """A jitted (vehicle, batch Problem, starts (B, S, n)) -> batch Fit, kept on disk beside
    the compilation cache when it is on (`_programs.stored_program`)."""
    return stored_program("fit", jax.vmap(functools.partial(_fit_one, settings), in_axes=(None, 0, 0)), settings)
