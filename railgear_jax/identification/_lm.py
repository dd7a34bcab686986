"""The fit's Levenberg-Marquardt solver: `init` and `step` over a typed state, `LMState`.

The loop is the package's own (docs/identification.md, "Optimiser"): each iteration carries the
continued model state (the `Anchor`) besides the parameters, and every finite step is taken.
"""

from __future__ import annotations

from typing import Callable

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ._residuals import Anchor


class LMState(eqx.Module):
    """The solver's state after `k` steps.

    theta (n,): the coordinates; damping: the Levenberg-Marquardt lambda (float64); residuals
    (R,), jacobian (R, n), anchor, amplitudes (F,): the evaluation at theta (the anchor its
    window's end state and tangent); costs (K,), thetas (K, n): each step's trial cost and the
    coordinates after it, K = iterations + 3 (`LevenbergMarquardt`).
    """

    k: jax.Array
    theta: jax.Array
    damping: jax.Array
    residuals: jax.Array
    jacobian: jax.Array
    anchor: Anchor
    amplitudes: jax.Array
    costs: jax.Array
    thetas: jax.Array


class LevenbergMarquardt(eqx.Module):
    """Damped Gauss-Newton steps in the sigmoid coordinates, one evaluation per step.

    evaluate: (theta, anchor) -> (residuals, jacobian, anchor at theta, amplitudes), the one
    copy of the forward-mode model in the program. Step 0 evaluates the start, steps
    1..iterations move, the last two re-evaluate the estimate (settling the continued state for
    its residual and Jacobian): `run` is a fori_loop of iterations + 3 steps.
    """

    evaluate: Callable
    iterations: int = eqx.field(static=True)

    @property
    def n_steps(self) -> int:
        return self.iterations + 3

    def init(self, theta0, anchor0: Anchor) -> LMState:
        r0, J0, _, A0 = jax.tree.map(lambda x: jnp.zeros(x.shape, x.dtype), jax.eval_shape(self.evaluate, theta0, anchor0))
        return LMState(
            k=jnp.asarray(0, jnp.int32), theta=theta0, damping=jnp.asarray(1e-2, jnp.float64), residuals=r0, jacobian=J0,
            anchor=anchor0, amplitudes=A0, costs=jnp.zeros(self.n_steps, r0.dtype),
            thetas=jnp.zeros((self.n_steps,) + theta0.shape, theta0.dtype),
        )

    def step(self, state: LMState) -> LMState:
        k, theta, r, J = state.k, state.theta, state.residuals, state.jacobian
        n = theta.shape[0]
        # the normal equations in float64 whatever the model's precision
        J64, r64 = J.astype(jnp.float64), r.astype(jnp.float64)
        g = J64.T @ r64
        H = J64.T @ J64
        D = jnp.diag(jnp.diag(H)) + 1e-9 * jnp.eye(n)
        delta = -jnp.linalg.solve(H + state.damping * D, g)
        delta = jnp.clip(delta, -1.0, 1.0)  # sigmoid coordinates: bounded moves
        moves = (k >= 1) & (k <= self.iterations)
        theta_t = theta + jnp.where(moves, delta, 0.0).astype(theta.dtype)
        r_t, J_t, anchor_t, A_t = self.evaluate(theta_t, state.anchor)
        cost_t = jnp.sum(r_t * r_t)
        # The model state is continued from every evaluation: each window settles it further,
        # and the model's own scatter (in the weights) shrinks with it, so costs of successive
        # windows are not comparable: every finite step is taken.
        ok = jnp.isfinite(cost_t) & jnp.all(jnp.isfinite(J_t)) & jnp.all(jnp.isfinite(anchor_t.y))
        ok = ok | (k == 0)
        pick = lambda a, b: jax.tree.map(lambda x, y: jnp.where(ok, x, y), a, b)  # noqa: E731
        theta, r, J, anchor, A = pick((theta_t, r_t, J_t, anchor_t, A_t), (theta, r, J, state.anchor, state.amplitudes))
        return LMState(
            k=k + 1, theta=theta, damping=jnp.clip(jnp.where(ok, state.damping, state.damping * 4.0), 1e-6, 1e6),
            residuals=r, jacobian=J, anchor=anchor, amplitudes=A,
            costs=state.costs.at[k].set(cost_t), thetas=state.thetas.at[k].set(theta),
        )

    def run(self, theta0, anchor0: Anchor) -> LMState:
        return jax.lax.fori_loop(0, self.n_steps, lambda _, s: self.step(s), self.init(theta0, anchor0))


def best_start(costs) -> int:
    """Index of the lowest finite cost (0 when none is finite)."""
    costs = np.asarray(costs)
    ok = np.isfinite(costs)
    return int(np.argmin(np.where(ok, costs, np.inf))) if ok.any() else 0
