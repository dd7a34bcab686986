"""Vibration indicators of gear health, windowing, and the relative change of eq. (30).

All indicators reduce over the last axis (time, or angle for an order-resampled signal) and
broadcast over the leading axes (cases, channels, windows): a signal of shape
(cases, n_windows, window_len) gives indicators of shape (cases, n_windows). They are pure
jnp functions, jit/vmap/grad-safe, with finite gradients with respect to the signal.

Statistics (population moments over the n samples of a record, x̄ its mean,
m_p = mean((x - x̄)^p)):

- RMS            sqrt(mean(x^2))                 (not mean-removed: the vibration's level)
- variance       m_2 (ddof = 0, population)
- peak-to-peak   max(x) - min(x)
- skewness       m_3 / m_2^(3/2)
- kurtosis       m_4 / m_2^2, non-excess: 3 for a Gaussian, 1.5 for a sine
- crest factor   max|x| / RMS: sqrt(2) for a sine

The paper (sec. 4.2) uses RMS, kurtosis, crest factor and variance "from Ref. [45]"
(Chen et al.), in these standard forms. The gear-diagnosis parameters FM0, FM4 and NA4
follow Zakrajsek, Townsend & Decker, "An analysis of gear fault detection methods as
applied to pitting fatigue failure data", NASA TM-105950 (1993), and Zakrajsek, Handschuh
& Decker, "Application of fault detection techniques to spiral bevel gear fatigue data",
NASA TM-106467 (1994); see `fm0`, `fm4`, `na4`.

Ratios of moments (kurtosis, skewness, crest factor, FM4, NA4) are undefined for a
constant record (m_2 = 0) and come out nan/inf there; RMS has value and gradient 0 at
x = 0 (a "double where" square root).
"""

from __future__ import annotations

import math

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, ArrayLike, Float

from ._spectra import MeshComponents, _frame_starts, _frames, power_spectrum


def _signal(x) -> Array:
    """x as an array; a string or another non-numeric input is a TypeError naming x."""
    if isinstance(x, (str, bytes)) or (isinstance(x, np.ndarray) and x.dtype.kind not in "biufc"):
        raise TypeError(f"x (the signal) must be an array of numbers, got {type(x).__name__} {x!r:.60}")
    return jnp.asarray(x)


def _safe_sqrt(a: Array) -> Array:
    """sqrt with value and gradient 0 at a = 0 (instead of an infinite gradient)."""
    positive = a > 0
    return jnp.where(positive, jnp.sqrt(jnp.where(positive, a, 1.0)), 0.0)


def _central_moments(x: Array) -> tuple[Array, Array]:
    """(x - mean) over the last axis, and the mean itself (keepdims)."""
    mean = jnp.mean(x, axis=-1, keepdims=True)
    return x - mean, mean


# ---- the time-domain statistics -----------------------------------------------------------


def rms(x: Float[ArrayLike, "... n"]) -> Float[Array, "..."]:
    """Root mean square sqrt(mean(x^2)) over the last axis, in the units of x (e.g. m/s^2).

    Not mean-removed: for a zero-mean vibration it equals the standard deviation.
    """
    x = _signal(x)
    return _safe_sqrt(jnp.mean(x * x, axis=-1))


def variance(x: Float[ArrayLike, "... n"]) -> Float[Array, "..."]:
    """Population variance m_2 = mean((x - x̄)^2) (ddof = 0) over the last axis, units of x^2."""
    d, _ = _central_moments(jnp.asarray(x))
    return jnp.mean(d * d, axis=-1)


def peak_to_peak(x: Float[ArrayLike, "... n"]) -> Float[Array, "..."]:
    """max(x) - min(x) over the last axis, units of x.

    The gradient is a subgradient: +1 at the maximum, -1 at the minimum (split equally
    between tied samples, jnp.max's convention).
    """
    x = _signal(x)
    return jnp.max(x, axis=-1) - jnp.min(x, axis=-1)


def skewness(x: Float[ArrayLike, "... n"]) -> Float[Array, "..."]:
    """m_3 / m_2^(3/2) over the last axis (population moments), dimensionless; 0 if symmetric."""
    d, _ = _central_moments(jnp.asarray(x))
    m2 = jnp.mean(d * d, axis=-1)
    m3 = jnp.mean(d * d * d, axis=-1)
    return m3 / (m2 * jnp.sqrt(m2))


def kurtosis(x: Float[ArrayLike, "... n"]) -> Float[Array, "..."]:
    """Non-excess kurtosis m_4 / m_2^2 over the last axis (population moments).

    3 for Gaussian noise (in the large-sample limit), 1.5 for a sine, 1 for a square wave;
    impulses raise it. This is the moment ratio of the paper's Ref. [45] and of Zakrajsek's
    FM4 (not the excess kurtosis, which subtracts 3).
    """
    d, _ = _central_moments(jnp.asarray(x))
    d2 = d * d
    m2 = jnp.mean(d2, axis=-1)
    m4 = jnp.mean(d2 * d2, axis=-1)
    return m4 / (m2 * m2)


def crest_factor(x: Float[ArrayLike, "... n"]) -> Float[Array, "..."]:
    """max|x| / RMS over the last axis, dimensionless: sqrt(2) for a sine, 1 for a square wave.

    max|x| is not differentiable where the peak is tied between samples; jnp.max's
    subgradient (split equally over tied samples) keeps the gradient finite everywhere
    the RMS is non-zero, and it is the true gradient wherever the peak is unique.
    """
    x = _signal(x)
    return jnp.max(jnp.abs(x), axis=-1) / rms(x)


def paper_indicators(x: Float[ArrayLike, "... n"]) -> dict[str, Float[Array, "..."]]:
    """The paper's four indicators (sec. 4.2, `PAPER_INDICATORS`) of x over its last axis,
    by the registry's functions: {name: value}.

    Each value has shape x.shape[:-1].
    """
    from ._registry import INDICATORS, PAPER_INDICATORS

    x = _signal(x)
    return {k: INDICATORS[k].fn(x) for k in PAPER_INDICATORS}


def relative_change(
    y: Float[ArrayLike, "..."],
    reference: Float[ArrayLike, "..."] | None = None,
    axis: int = 0,
) -> Float[Array, "..."]:
    """The paper's eq. (30): P = (Y_i - Y_1) / Y_1 * 100, in percent.

    Args:
        y: indicator values, e.g. shape (cases, ...) with the healthy case first.
        reference: Y_1, broadcastable to y at the same rank (e.g. y[:1]); by default the
            entry 0 of y along `axis` (the healthy case, as in the paper).
        axis: the case axis, used only when `reference` is None.

    Returns:
        P, the shape of y; 0 for the reference itself.
    """
    y = jnp.asarray(y)
    if reference is None:
        reference = jnp.take(y, jnp.array([0]), axis=axis)
    reference = jnp.asarray(reference)
    return (y - reference) / reference * 100.0


# ---- windows ------------------------------------------------------------------------------


class Windows(eqx.Module):
    """Fixed or sliding windows over the last axis: (..., n) -> (..., n_windows, length).

    Window j covers samples start_j .. start_j + length - 1 with start_j = j * hop (the
    trailing remainder shorter than a hop is dropped), or, with `from_end`, the windows are
    shifted so that the last one ends on the last sample (the leading remainder is dropped:
    "the last 2 s" is then always the last window). hop == length gives fixed, contiguous
    windows (the paper: "every 2 s"); hop < length gives overlapping sliding windows. The
    sizes are static, so the windowed signal has a static shape and indicators applied to
    it vectorise over windows with no Python loop.

    Attributes:
        length: window length, samples (static).
        hop: hop between window starts, samples (static).
        from_end: align the windows to the end of the record rather than its start (static).
    """

    length: int = eqx.field(static=True)
    hop: int = eqx.field(static=True)
    from_end: bool = eqx.field(static=True, default=False)

    def __check_init__(self):
        if self.length < 1 or self.hop < 1:
            raise ValueError(f"window length ({self.length}) and hop ({self.hop}) must be >= 1")

    @classmethod
    def from_seconds(
        cls, sample_rate_hz: float, window_s: float, hop_s: float | None = None, from_end: bool = False
    ) -> "Windows":
        """Windows of `window_s` seconds every `hop_s` seconds (default: contiguous).

        Both are rounded to whole samples at `sample_rate_hz` (Hz; a Python number, since
        it fixes shapes).
        """
        for name, v in (("sample_rate_hz", sample_rate_hz), ("window_s", window_s), ("hop_s", hop_s)):
            if v is None and name == "hop_s":
                continue
            if isinstance(v, (bool, str, bytes)) or not hasattr(v, "__float__"):
                raise TypeError(f"Windows.from_seconds: {name} must be a number, got {v!r}")
            if not (math.isfinite(float(v)) and float(v) > 0):
                raise ValueError(f"Windows.from_seconds: {name} must be finite and > 0, got {v!r}")
        length = int(round(window_s * sample_rate_hz))
        hop = length if hop_s is None else int(round(hop_s * sample_rate_hz))
        return cls(length=length, hop=hop, from_end=from_end)

    def starts(self, n: int) -> np.ndarray:
        """Start indices of the windows in a record of n samples, numpy (n_windows,)."""
        return _frame_starts(n, self.length, self.hop, self.from_end)

    def count(self, n: int) -> int:
        """Number of windows in a record of n samples: 1 + (n - length) // hop."""
        return int(self.starts(n).size)

    def centre_times(self, n: int, sample_rate_hz: float, t0: float = 0.0) -> np.ndarray:
        """Times of the window centres, s, numpy (n_windows,), the first sample being at t0."""
        return t0 + (self.starts(n) + (self.length - 1) / 2.0) / sample_rate_hz

    def __call__(self, x: Float[ArrayLike, "... n"]) -> Float[Array, "... w length"]:
        """The windows of x: shape (..., n_windows, length)."""
        return _frames(jnp.asarray(x), self.length, self.hop, self.from_end)


def sliding_windows(
    x: Float[ArrayLike, "... n"],
    sample_rate_hz: float,
    window_s: float,
    hop_s: float | None = None,
    from_end: bool = False,
) -> Float[Array, "... w length"]:
    """(..., n) -> (..., n_windows, length) windows of `window_s` s every `hop_s` s.

    Shorthand for `Windows.from_seconds(sample_rate_hz, window_s, hop_s, from_end)(x)`;
    hop_s=None gives contiguous fixed windows.
    """
    return Windows.from_seconds(sample_rate_hz, window_s, hop_s, from_end)(x)


def last_seconds(x: Float[ArrayLike, "... n"], sample_rate_hz: float, seconds: float) -> Float[Array, "... m"]:
    """The last `seconds` of x (rounded to whole samples): shape (..., m), m = round(seconds * fs)."""
    x = _signal(x)
    m = int(round(seconds * sample_rate_hz))
    if not 1 <= m <= x.shape[-1]:
        raise ValueError(f"cannot take the last {m} samples of a record of {x.shape[-1]}")
    return x[..., x.shape[-1] - m :]


# ---- gear-diagnosis parameters (Zakrajsek 1993, 1994) -------------------------------------


def _remove_bins(x: Array, mask: Array) -> Array:
    """x with the DFT bins where mask = 1 set to zero (a linear, exact projection)."""
    n = x.shape[-1]
    spec = jnp.fft.rfft(x, axis=-1)
    keep = 1.0 - mask
    keep = keep.reshape((1,) * (spec.ndim - keep.ndim) + keep.shape)
    return jnp.fft.irfft(spec * keep, n=n, axis=-1)


def _without_regular_components(x, sample_rate, components: MeshComponents, sidebands: bool) -> Array:
    """x with the DFT bins of the shaft and mesh harmonics (and, with `sidebands`, their
    sidebands) set to zero: the difference (sidebands) and residual signals."""
    x = _signal(x)
    return _remove_bins(x, components.removal_mask(x.shape[-1], sample_rate, sidebands=sidebands))


def difference_signal(
    x: Float[ArrayLike, "... n"], sample_rate: float | ArrayLike, components: MeshComponents
) -> Float[Array, "... n"]:
    """The difference signal of FM4: x minus its regular meshing components.

    d = x with the DFT bins of the shaft harmonics (1..J), the mesh harmonics (1..K) and
    their sidebands (+-1..+-N, N = components.n_sidebands; Zakrajsek's definition has
    N = 1, "first order sidebands") set to zero (Zakrajsek et al. 1993, sec. "FM4").

    Args:
        x: (..., n) signal; ideally a time-synchronous average or an order-resampled record
            of a whole number of revolutions, where the components fall on bins.
        sample_rate: Hz, or samples per revolution for an order-domain signal.
        components: mesh and shaft frequencies (Hz or orders) and band half-width.
    """
    return _without_regular_components(x, sample_rate, components, sidebands=True)


def residual_signal(
    x: Float[ArrayLike, "... n"], sample_rate: float | ArrayLike, components: MeshComponents
) -> Float[Array, "... n"]:
    """The residual signal of NA4: x minus the shaft harmonics (1..J) and mesh harmonics (1..K).

    As `difference_signal` but the sidebands are kept (Zakrajsek et al. 1993, sec. "NA4"):
    they carry the modulation that grows as damage spreads.
    """
    return _without_regular_components(x, sample_rate, components, sidebands=False)


def fm0(
    x: Float[ArrayLike, "... n"], sample_rate: float | ArrayLike, components: MeshComponents
) -> Float[Array, "..."]:
    """FM0 = PP / sum_{k=1}^{K} P_k (Stewart 1977; Zakrajsek et al. 1993).

    PP is the peak-to-peak of x; P_k the amplitude at the k-th mesh harmonic, taken from the
    energy E_k in its band (`components.half_width`) as P_k = sqrt(2 E_k): a sine of
    amplitude A on a bin gives P = A, and with a band of a few bins the amplitude of a line
    that leaks over neighbouring bins is still recovered. Harmonics above Nyquist add 0.
    Dimensionless. Gradient: PP's subgradient (see `peak_to_peak`).
    """
    x = _signal(x)
    n = x.shape[-1]
    _, power = power_spectrum(x, sample_rate)
    masks = components.band_masks(components.harmonic_frequencies(), n, sample_rate)
    masks = masks.reshape((1,) * (x.ndim + 1 - masks.ndim) + masks.shape)
    energy = jnp.sum(power[..., None, :] * masks, axis=-1)
    amplitudes = _safe_sqrt(2.0 * energy)
    return peak_to_peak(x) / jnp.sum(amplitudes, axis=-1)


def fm4(
    x: Float[ArrayLike, "... n"], sample_rate: float | ArrayLike, components: MeshComponents
) -> Float[Array, "..."]:
    """FM4 = N sum (d - d̄)^4 / [sum (d - d̄)^2]^2 = kurtosis of the difference signal d.

    Zakrajsek et al. (1993), after Stewart (1977). About 3 for a healthy gear (d is then
    Gaussian-like noise); a local defect, an impulse once per revolution, raises it.
    See `difference_signal` for d. Dimensionless.
    """
    return kurtosis(difference_signal(x, sample_rate, components))


def na4(
    records: Float[ArrayLike, "... M n"], sample_rate: float | ArrayLike, components: MeshComponents
) -> Float[Array, "... M"]:
    """NA4 of each record in a run, normalised by the run's average variance so far.

    NA4_M = N sum_i (r_iM - r̄_M)^4 / [ (1/M) sum_{j=1}^{M} sum_i (r_ij - r̄_j)^2 ]^2
          = m4_M / ( mean_{j<=M} m2_j )^2,
    with r_j the residual signal (`residual_signal`) of record j, m_p its central moments,
    and N samples per record (Zakrajsek, Townsend & Decker 1993; Zakrajsek, Handschuh &
    Decker 1994). Unlike FM4, the denominator is the variance averaged over the run up to
    the current record, so NA4 keeps growing as damage spreads instead of re-normalising;
    for a stationary run it tends to the residual's kurtosis (3 for Gaussian noise).

    Args:
        records: (..., M, n): M records of n samples in time order (e.g. `Windows(...)(x)`,
            one record per window).
        sample_rate: Hz, or samples per revolution.
        components: mesh and shaft frequencies and band half-width.

    Returns:
        (..., M): NA4 of each record, from the records up to and including it. The
        running mean is a cumulative sum, so there is no loop over records.
    """
    r = residual_signal(records, sample_rate, components)
    d, _ = _central_moments(r)
    d2 = d * d
    m2 = jnp.mean(d2, axis=-1)
    m4 = jnp.mean(d2 * d2, axis=-1)
    count = jnp.arange(1, m2.shape[-1] + 1, dtype=m2.dtype)
    average_m2 = jnp.cumsum(m2, axis=-1) / count.reshape((1,) * (m2.ndim - 1) + count.shape)
    return m4 / (average_m2 * average_m2)
