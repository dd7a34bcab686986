"""The paper's indicators of the study's records and the scalar statistics read off them.

The indicators are the paper's four (`PAPER_INDICATORS`: population moments, non-excess
kurtosis, CF = max|x| / RMS), computed by the functions of the indicator registry; relative
changes are eq. (30) against spall length 0 on the same track.
"""

from __future__ import annotations

import numpy as np

from ...signal._indicators import paper_indicators, relative_change


def indicators(x) -> dict[str, np.ndarray]:
    """The paper's indicators of x (..., n) over its last axis (`paper_indicators`): {name: (...)}."""
    return {k: np.asarray(v) for k, v in paper_indicators(x).items()}


def change_percent(values: np.ndarray) -> np.ndarray:
    """Eq. (30) along axis 0 (the spall lengths, healthy first): `relative_change`."""
    return np.asarray(relative_change(values))


def loglog_slope(values: np.ndarray, speeds: np.ndarray) -> float:
    """Least-squares slope of ln(values) against ln(speeds) (the exponent of a power law); nan for < 3 points."""
    if values.size < 3:
        return float("nan")
    return float(np.polyfit(np.log(speeds), np.log(values), 1)[0])


def spread(values: np.ndarray) -> float:
    """How much a quantity moves over the windows: (max - min) / mean; nan for none."""
    return float((values.max() - values.min()) / values.mean()) if values.size else float("nan")


def monotonic(values: np.ndarray) -> bool:
    """Strictly increasing along the spall lengths."""
    return bool(np.all(np.diff(values) > 0))


def linearity_r2(lengths: np.ndarray, values: np.ndarray) -> float:
    """R^2 of a straight line fitted to values(lengths) over the spalled cases (length > 0); nan for < 3."""
    m = lengths > 0
    if m.sum() < 3:
        return float("nan")
    p = np.polyfit(lengths[m], values[m], 1)
    res = values[m] - np.polyval(p, lengths[m])
    tot = values[m] - values[m].mean()
    return float(1.0 - (res @ res) / (tot @ tot)) if tot @ tot > 0 else float("nan")


def ordering_fraction(ind: np.ndarray) -> float:
    """Fraction of windows in which the indicator rises strictly with spall length: ind (lengths, windows)."""
    if ind.shape[-1] == 0:
        return float("nan")
    return float(np.mean(np.all(np.diff(ind, axis=0) > 0, axis=0)))

