"""The length's profile likelihood: its grid, its compiled residuals, its interval and detection.

D(L) = loss(L, others re-fitted) - loss_min, the others re-fitted to first order about the
optimum from a fresh, longer-settled model run at each grid length. The 95 % interval is
{L : D(L) <= 3.84}; detection is D(0) above `_drives.detection_threshold`, the level of
the likelihood-ratio test against a healthy gear with the length on its boundary (asymptotic
law 0.5 chi2_0 + 0.5 chi2_1) that keeps the false alarms per record at 5 % over the drives tested.
"""

from __future__ import annotations

import functools
import math

import jax
import numpy as np

from ._lm import LMState
from ._priors import slope, to_coordinate, to_physical
from ._problem import Settings
from ._programs import PROGRAMS_KEPT, stored_program
from ._residuals import residual_fn

INTERVAL_THRESHOLD = 3.84
"""chi2_1 95 % quantile: the profile-likelihood interval's threshold."""

GRID_MARGIN = 1.0e-7
"""A grid length's least distance from the length's bounds, as a fraction of its range."""


def profile_grid(problem, best: LMState, n_grid: int) -> np.ndarray:
    """Lengths (m) for the profile: 0 and n_grid - 1 points about the best start's estimate (host)."""
    theta, J = best.theta, best.jacobian
    lo, hi = problem.lo[0], problem.hi[0]
    L = to_physical(theta[0], lo, hi)
    try:
        sd_t = math.sqrt(max(np.linalg.inv(J.T @ J)[0, 0], 0.0))
    except np.linalg.LinAlgError:
        sd_t = 1.0
    sd = max(slope(theta[0], lo, hi) * sd_t, 0.05e-3)
    span = min(max(4.0 * sd, 0.5e-3), 0.5 * (hi - lo))
    pts = np.linspace(max(L - span, 0.0), min(L + span, hi), n_grid - 1)
    return np.concatenate([[0.0], pts[pts > 1e-6] if (pts > 1e-6).all() else np.linspace(max(L - span, 1e-4), min(L + span, hi), n_grid - 1)])


def _profile_one(settings: Settings, vehicle, problem, best: LMState, speed, drift, grid):
    # in float64 whatever the fit's precision: float32 rounding in the model's features
    # moves the profile's minimum far more than the fit's (docs/identification.md, "Precision")
    f = residual_fn(problem, vehicle, speed, drift, n_settle=settings.n_profile_settle)

    def at(L):
        theta = best.theta.at[0].set(to_coordinate(L, problem.lo[0], problem.hi[0], GRID_MARGIN))
        (r, _), _ = f(theta, best.anchor)
        return r

    return jax.vmap(at)(grid)


@functools.lru_cache(maxsize=PROGRAMS_KEPT)
def profile_program(settings: Settings):
    """A jitted (vehicle, batch Problem, best LMStates, speeds, drifts, grids (B, G)) -> residual vectors (B, G, R),
    kept on disk beside the compilation cache when it is on (`_programs.stored_program`)."""
    return stored_program("profile", jax.vmap(functools.partial(_profile_one, settings), in_axes=(None, 0, 0, 0, 0, 0)), settings)


def deviance(best: LMState, residuals, grid):
    """(grid sorted, D(L) on it relative to its own minimum, D(0) or nan), from the profile's
    residual vectors (G, R): the others re-fitted to first order with the best start's Jacobian."""
    r, J = best.residuals, best.jacobian
    cost_min = float(np.sum(r * r))
    Jo = J[:, 1:]
    dev = []
    for rg in np.asarray(residuals):
        rr = rg + Jo @ np.linalg.lstsq(Jo, -rg, rcond=None)[0] if J.shape[1] > 1 else rg
        dev.append(float(np.sum(rr * rr)) - cost_min)
    dev = np.array(dev)
    grid = np.asarray(grid)
    order = np.argsort(grid)
    grid, dev = grid[order], dev[order]
    # D(L) relative to the profile's own minimum: its points run from a longer-settled state
    # than the fit's last window, so their losses are compared with each other only
    dev = dev - float(dev.min())
    d0 = float(dev[0]) if grid[0] == 0.0 else float("nan")
    return grid, dev, d0


def length_interval(grid, dev, estimate, lo, hi, tail):
    """The length's 95 % interval (low, high) m from the profile, or None when no grid point
    is inside; widened in quadrature by 1.96 sd of `tail`, the length's iterates over the second
    half of the iterations (m): they keep moving with the continued model state, a model error
    the profile does not see."""
    inside = dev <= INTERVAL_THRESHOLD
    if not inside.any():
        return None
    i_lo, i_hi = int(np.argmax(inside)), len(inside) - 1 - int(np.argmax(inside[::-1]))
    low = grid[0] if i_lo == 0 else float(np.interp(INTERVAL_THRESHOLD, [dev[i_lo], dev[i_lo - 1]], [grid[i_lo], grid[i_lo - 1]]))
    high = hi if i_hi == len(grid) - 1 else float(
        np.interp(INTERVAL_THRESHOLD, [dev[i_hi], dev[i_hi + 1]], [grid[i_hi], grid[i_hi + 1]]))
    jitter = 1.96 * float(np.std(tail))
    low = estimate - math.hypot(max(estimate - low, 0.0), jitter)
    high = estimate + math.hypot(max(high - estimate, 0.0), jitter)
    return float(max(min(low, estimate), lo)), float(min(max(high, estimate), hi))
