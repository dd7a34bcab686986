"""A speed band's model features: the band's speed sweep averaged as the record averages it.

A band's record TSA is the mean of its revolutions' spectra, X_k = mean_r X_k^(r), taken while
the speed sweeps the band; near a lightly damped housing mode the response at order k changes
by a factor 2 within 2.5 % of speed (order 9 of the vertical channel near 53 km/h, 300 Hz), so
the band's mean is not the response at its mean speed. The model does the same average:
SWEEP_POINTS windows at speeds spread evenly over the band's sweep (the midpoint rule), each
from its own continued state, their revolution spectra referred to the pinion's absolute angle
(the spall's, so that the windows add coherently: X_k exp(-i k theta_0)), averaged, then
|mean| as the band's model amplitudes. The response is quasi-static: a mode of damping ratio
zeta at f_n settles in 1 / (zeta 2 pi f_n), 26 ms for 2 % at 300 Hz, while full traction takes
the mesh's order through its half-power band in ~0.3 s.

    theta -> p -> SWEEP_POINTS windows (vmapped) -> mean aligned spectra -> residuals (`_features`)
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from . import _features as F
from ._problem import MODEL_REVS, Problem
from ._residuals import forward_model

SWEEP_POINTS = 3
"""Model windows per band, at speeds spread evenly over the band's sweep (4 % wide: 1.3 % apart)."""


def sweep_factors(sweeps, points: int = SWEEP_POINTS) -> np.ndarray:
    """(K, points) the windows' pinion speeds over the band's mean from its sweep (K, 2): the
    midpoints of `points` equal parts of [start, end]."""
    sweeps = np.asarray(sweeps, dtype=float)
    u = (np.arange(points) + 0.5) / points
    return sweeps[:, :1] + (sweeps[:, 1:] - sweeps[:, :1]) * u[None, :]


def band_residual_fn(problem: Problem, vehicle, speeds, drift=0.0, n_settle=None):
    """(theta, anchors) -> ((residuals, end states (S, 165)), (residuals, end states, amplitudes)),
    as `_residuals.residual_fn` for a band whose windows run at `speeds` (S,) m/s; anchors: an
    `Anchor` with a leading axis S. The model's own scatter: the windows' mean revolution-to-
    revolution variance over S (S independent windows of MODEL_REVS revolutions each)."""
    fm = forward_model(problem, vehicle, n_settle)
    orders = np.asarray(problem.settings.orders)
    idx = np.asarray(problem.settings.index)
    k = jnp.asarray(orders, dtype=float)

    def f(theta, anchors):
        p = problem.physical(theta)

        def window(v, anchor):
            y0 = anchor.y + anchor.tangent @ (theta - anchor.theta)
            out, angle, y_end = fm(p, v, y0)
            X = F.revolution_spectra(out.T, angle, MODEL_REVS)[..., orders]  # (C, R, K)
            return X * jnp.exp(-1j * k * angle[0])[None, None, :], y_end

        X, y_end = jax.vmap(window)(speeds, anchors)  # (S, C, R, K)
        n_win = X.shape[0]
        A = jnp.abs(jnp.mean(X, axis=(0, 2))).reshape(-1)
        dev = X - jnp.mean(X, axis=2, keepdims=True)
        var = jnp.sum(jnp.real(dev * jnp.conj(dev)), axis=(0, 2)) / (n_win * n_win * MODEL_REVS * (MODEL_REVS - 1))
        extra = jnp.sqrt(var.reshape(-1) + 2.0 * drift**2)
        r = F.residuals(A, problem.measured, problem.sigma, extra)
        prior = (p[idx] - problem.prior_mean[idx]) / problem.prior_sd[idx]
        res = jnp.concatenate([r, prior])
        return (res, y_end), (res, y_end, A)

    return f
