"""The band of wavelengths a sampled profile covers: its defaults, its check, and the variance
of a spectrum over it."""

from __future__ import annotations

import math
from typing import Any

import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from .._assumptions import ASSUMPTIONS
from ._generic_spectra import _TWO_PI
from ._spectra import as_spectrum


DEFAULT_WAVELENGTH_BAND: tuple[float, float] = (
    ASSUMPTIONS["track_min_wavelength"].value,
    ASSUMPTIONS["track_max_wavelength"].value,
)
"""Default band of wavelengths (min, max) in m for `sample_track`.

100 m: at the paper's top speed (80 km/h = 22 m/s) it excites 0.22 Hz, below the car-body
bounce (about 0.8 Hz), so longer waves only move the whole vehicle quasi-statically. 0.1 m:
at 80 km/h it excites 220 Hz, covering the wheelset-on-track (P2) resonance and the
gearbox/axle modes below the mesh frequency (about 1.1 kHz), while staying above the
wheel-rail contact length (about 10-15 mm, which filters shorter waves) and leaving
corrugation (0.03-0.1 m, a roughness topic of its own) out. The FRA fits are published for
1.524-304.8 m; between 0.1 m and 1.524 m their Omega^-4 tail is extrapolated. The paper's own
input covered wavelengths above 1 m: pass ``wavelength_band=(1.0, 100.0)`` to mimic it.
"""

DEFAULT_POINTS_PER_MIN_WAVELENGTH = int(ASSUMPTIONS["track_points_per_min_wavelength"].value)
"""Default grid spacing is lambda_min / 4 (2x oversampled against Nyquist).

With exact (spectral) node slopes the cubic Hermite interpolant's amplitude error for a sine
sampled at 4 points per wavelength is about (pi/2)^4 / 384 = 1.6 %, and it only concerns the
shortest waves, which carry a vanishing part of the variance. The grid costs 16 bytes per
node (elevation and slope): 1 km at dx = 25 mm is 640 kB per profile, which matters when
each of thousands of vmapped cases carries its own profile.
"""


def _as_float_pair(band: Any, what: str) -> tuple[float, float]:
    try:
        lo, hi = (float(b) for b in band)
    except (TypeError, ValueError):
        raise ValueError(f"{what} must be a pair (min, max) of wavelengths in m, got {band!r}") from None
    if not (0.0 < lo < hi) or not math.isfinite(hi):
        raise ValueError(f"{what} must satisfy 0 < min < max < inf (m), got {band!r}")
    return lo, hi


def band_variance(
    spectrum: Any,
    wavelength_band: tuple[float, float] = DEFAULT_WAVELENGTH_BAND,
    panels: int = 128,
    order: int = 8,
) -> Float[Array, ""]:
    """sigma^2 = integral of S(Omega) dOmega over the band, m^2.

    Gauss-Legendre quadrature (`order` nodes) on `panels` panels equally spaced in
    log(Omega), which resolves spectra falling like Omega^-2 .. Omega^-4 over several decades
    to far better than 1e-6. sqrt of it is the rms the sampled profile will have.

    Args:
        spectrum: anything `as_spectrum` accepts.
        wavelength_band: (lambda_min, lambda_max), m.
    """
    spec = as_spectrum(spectrum)
    lam_lo, lam_hi = _as_float_pair(wavelength_band, "wavelength_band")
    edges = np.geomspace(_TWO_PI / lam_hi, _TWO_PI / lam_lo, panels + 1)
    x, w = np.polynomial.legendre.leggauss(order)
    mid, half = (edges[1:] + edges[:-1]) / 2, (edges[1:] - edges[:-1]) / 2
    nodes = mid[:, None] + half[:, None] * x[None, :]
    return jnp.sum(spec(nodes) * (half[:, None] * w[None, :]))
