"""The paper's indicators of the study's records and the scalar statistics read off them.

The indicators are the paper's four (`PAPER_INDICATORS`: population moments, non-excess
kurtosis, CF = max|x| / RMS), computed by the functions of the indicator registry; relative
changes are eq. (30) against spall length 0 on the same track.
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from ...signal._indicators import paper_indicators, relative_change


def indicators(x) -> dict[str, np.ndarray]:
    """The paper's indicators of x (..., n) over its last axis (`paper_indicators`): {name: (...)}."""
    return {k: np.asarray(v) for k, v in paper_indicators(x).items()}


def change_percent(values: np.ndarray) -> np.ndarray:
    """Eq. (30) along axis 0 (the spall lengths, healthy first): `relative_change`."""
    return np.asarray(relative_change(values))


def _line_slope(x, y):
    """Least-squares slope of y against x (1-D): cov(x, y) / var(x), as np.polyfit's degree 1."""
    dx, dy = x - jnp.mean(x), y - jnp.mean(y)
    return jnp.sum(dx * dy) / jnp.sum(dx * dx)


def loglog_slope(values, speeds):
    """Least-squares slope of ln(values) against ln(speeds) (the exponent of a power law); nan
    for < 3 points. Traceable (jnp): a 0-d array."""
    if jnp.size(values) < 3:
        return jnp.asarray(jnp.nan)
    return _line_slope(jnp.log(jnp.asarray(speeds)), jnp.log(jnp.asarray(values)))


def spread(values):
    """How much a quantity moves over the windows: (max - min) / mean; nan for none.
    Traceable (jnp): a 0-d array."""
    v = jnp.asarray(values)
    return (jnp.max(v) - jnp.min(v)) / jnp.mean(v) if v.size else jnp.asarray(jnp.nan)


def monotonic(values: np.ndarray) -> bool:
    """Strictly increasing along the spall lengths."""
    return bool(np.all(np.diff(values) > 0))


def linearity_r2(lengths, values):
    """R^2 of a straight line fitted to values(lengths) over the spalled cases (length > 0),
    1 - SS_res / SS_tot = corr(lengths, values)^2; nan for < 3 spalled cases or constant
    values. Traceable in `values` (jnp; `lengths` concrete): a 0-d array."""
    m = np.asarray(lengths) > 0
    if m.sum() < 3:
        return jnp.asarray(jnp.nan)
    x, y = jnp.asarray(np.asarray(lengths)[m], dtype=float), jnp.asarray(values)[m]
    dx, dy = x - jnp.mean(x), y - jnp.mean(y)
    tot = jnp.sum(dy * dy)
    r2 = jnp.sum(dx * dy) ** 2 / (jnp.sum(dx * dx) * jnp.where(tot > 0, tot, 1.0))
    return jnp.where(tot > 0, r2, jnp.nan)


def ordering_fraction(ind: np.ndarray) -> float:
    """Fraction of windows in which the indicator rises strictly with spall length: ind (lengths, windows)."""
    if ind.shape[-1] == 0:
        return float("nan")
    return float(np.mean(np.all(np.diff(ind, axis=0) > 0, axis=0)))

