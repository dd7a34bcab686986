"""Random track profiles from a one-sided PSD (spectral representation, one inverse real FFT)."""

from __future__ import annotations

import math
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array

from ._profile import TrackProfile
from ._band import DEFAULT_POINTS_PER_MIN_WAVELENGTH, DEFAULT_WAVELENGTH_BAND, _as_float_pair
from ._generic_spectra import NoIrregularity, TrackSpectrum
from ._spectra import as_spectrum

_TWO_PI = 2.0 * math.pi

# ---- sampling -----------------------------------------------------------------------------


def _metres(name: str, value) -> float:
    """A finite real number of metres (a Python or numpy scalar, or a 0-d array), else an error naming it."""
    if isinstance(value, (bool, str, bytes)) or np.ndim(value) != 0:
        raise TypeError(f"sample_track: {name} must be a number of metres, got {value!r} ({type(value).__name__})")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise TypeError(f"sample_track: {name} must be a number of metres, got {value!r} ({type(value).__name__})") from None
    if not math.isfinite(v):
        raise ValueError(f"sample_track: {name} must be finite, got {value!r}")
    return v


def _grid_size(length: float, dx: float) -> int:
    return int(math.ceil(length / dx - 1e-9))


@eqx.filter_jit
def _synthesise(
    spec: TrackSpectrum,
    key: Array,
    n: int,
    dx: float,
    omega_band: tuple[float, float],
    random_amplitudes: bool,
    order: int,
) -> tuple[Array, Array]:
    """Node elevations and slopes of one periodic sample (see `sample_track`)."""
    period = n * dx
    d_omega = _TWO_PI / period
    k = np.arange(n // 2 + 1)
    omega_k = k * d_omega
    lo = np.clip((k - 0.5) * d_omega, *omega_band)
    hi = np.clip((k + 0.5) * d_omega, *omega_band)
    active = hi > lo
    active[0] = False  # the mean: a profile is a deviation from the design level
    if n % 2 == 0:
        # the Nyquist bin holds a cosine only; band limits keep it out of all but edge cases
        active[-1] = False
    idx = np.flatnonzero(active)
    # cell power P_k = integral of S over the bin's cell [Omega_k -+ dOmega/2] within the band,
    # so that sum_k P_k is the band integral itself, not a rectangle-rule approximation of it
    x, w = np.polynomial.legendre.leggauss(order)
    mid, half = (hi[idx] + lo[idx]) / 2, (hi[idx] - lo[idx]) / 2
    nodes = mid[:, None] + half[:, None] * x[None, :]
    power = jnp.sum(spec(nodes) * (half[:, None] * w[None, :]), axis=1)
    if random_amplitudes:
        g = jax.random.normal(key, (2, idx.size), dtype=float)
        # complex Gaussian coefficient: Rayleigh amplitude with E[a^2 / 2] = P_k
        coef = jnp.sqrt(power) * (g[0] + 1j * g[1])
    else:
        phase = jax.random.uniform(key, (idx.size,), dtype=float, maxval=_TWO_PI)
        coef = jnp.sqrt(2.0 * power) * jnp.exp(1j * phase)
    # irfft(c)_j = (2/n) Re sum_k c_k e^{i Omega_k s_j} for 0 < k < n/2
    spectrum = jnp.zeros((n // 2 + 1,), dtype=coef.dtype).at[idx].set(coef * (n / 2))
    values = jnp.fft.irfft(spectrum, n)
    slopes = jnp.fft.irfft(spectrum * (1j * omega_k), n)
    return values, slopes


def sample_track(
    spectrum: Any,
    key: Array,
    length: float,
    *,
    dx: float | None = None,
    wavelength_band: tuple[float, float] = DEFAULT_WAVELENGTH_BAND,
    start: float = 0.0,
    random_amplitudes: bool = False,
    quadrature_order: int = 8,
) -> TrackProfile:
    """A random vertical profile with the given one-sided PSD over a wavelength band.

    Spectral representation on a periodic grid of n = ceil(length / dx) nodes, period
    L = n dx >= length:

        z0(s) = sum_k a_k cos(Omega_k (s - start) + phi_k),  Omega_k = 2 pi k / L,
        a_k = sqrt(2 P_k),   P_k = integral of S over [Omega_k - pi/L, Omega_k + pi/L] within the band,

    with phases phi_k uniform on [0, 2 pi) drawn from `key` (Shinozuka's random-phase method),
    evaluated at the nodes, with its exact derivative, by one inverse real FFT each. The
    profile has zero mean and, over its period, variance sum_k P_k = the band integral of S
    (`band_variance`) for every key. With ``random_amplitudes=True`` the coefficients are
    complex Gaussian instead (Rayleigh amplitudes, E[a_k^2 / 2] = P_k): the sample is then a
    Gaussian process whose variance matches the band integral on average over keys.

    Pure and jit/vmap-safe in `key` (``jax.vmap(lambda k: sample_track(s, k, L))(keys)`` gives
    a batch); the same key with the same length, dx and band gives the same profile.

    Args:
        spectrum: a name in `TRACK_SPECTRA` ("none" gives a zero profile), a `TrackSpectrum`,
            a table (omega, psd) or a callable omega -> psd (see `as_spectrum`).
        key: a jax.random key.
        length: distance to cover, m; must be at least the longest wavelength of the band.
        dx: node spacing, m; default lambda_min / `DEFAULT_POINTS_PER_MIN_WAVELENGTH`; at most
            lambda_min / 2 (Nyquist).
        wavelength_band: (lambda_min, lambda_max), m; default `DEFAULT_WAVELENGTH_BAND`.
        start: distance of node 0, m.
        random_amplitudes: Rayleigh instead of deterministic amplitudes (see above).
        quadrature_order: Gauss-Legendre nodes per frequency cell.

    Returns:
        A periodic `TrackProfile` (values and slopes of shape (n,)).

    Raises:
        ValueError: for an unknown spectrum name, a bad band, a length shorter than the
            longest wavelength, or dx coarser than lambda_min / 2.
    """
    spec = as_spectrum(spectrum)
    lam_lo, lam_hi = _as_float_pair(wavelength_band, "wavelength_band")
    length = _metres("length", length)
    start = _metres("start", start)
    if length < lam_hi:
        raise ValueError(
            f"length ({length} m) must be at least the longest wavelength of the band ({lam_hi} m); "
            "pass a shorter wavelength_band for a short profile"
        )
    dx = lam_lo / DEFAULT_POINTS_PER_MIN_WAVELENGTH if dx is None else _metres("dx", dx)
    if isinstance(quadrature_order, bool) or not isinstance(quadrature_order, (int, np.integer)) or quadrature_order < 1:
        raise ValueError(f"quadrature_order must be an integer >= 1 (Gauss-Legendre nodes per cell), got {quadrature_order!r}")
    if not (dx > 0 and dx <= lam_lo / 2):
        raise ValueError(f"dx ({dx} m) must be positive and at most lambda_min / 2 = {lam_lo / 2} m")
    n = max(_grid_size(length, dx), 2)
    if isinstance(spec, NoIrregularity):
        zeros = jnp.zeros((n,), dtype=float)
        return TrackProfile(values=zeros, slopes=zeros, start=float(start), dx=dx, periodic=True)
    values, slopes = _synthesise(
        spec, key, n, dx, (_TWO_PI / lam_hi, _TWO_PI / lam_lo), bool(random_amplitudes), int(quadrature_order)
    )
    return TrackProfile(values=values, slopes=slopes, start=float(start), dx=dx, periodic=True)
