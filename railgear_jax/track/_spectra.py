"""Vertical track irregularity spectra S(Omega): published fits, user tables and callables.

The wheel-rail contact (paper eq. 19) needs the rail's vertical irregularity z0 under each
wheel at every stage of every ODE step. Here it is built once, outside the vector field, as a
`TrackProfile`: elevations (and slopes) on a uniform grid in distance s, read back by a cubic
Hermite interpolant at O(1) cost per evaluation (four gathers and a cubic), so the ODE never
sums harmonics.

PSD convention (used everywhere in this module)
-----------------------------------------------
S(Omega) is the **one-sided** power spectral density of the elevation z0 (m) in the **spatial
angular frequency** Omega = 2 pi / lambda (rad/m), in m^2/(rad/m), so that the variance of the
profile's components with wavelengths in [lambda_min, lambda_max] is

    sigma^2 = integral of S(Omega) dOmega  over  Omega in [2 pi / lambda_max, 2 pi / lambda_min].

Conversions used for published fits:

- from a one-sided S_f(f) in the spatial frequency f = 1/lambda (cycles/m), unit X^2/(1/m):
  S(Omega) = S_f(Omega / 2 pi) / (2 pi)   (since dOmega = 2 pi df);
- from cm^2 or mm^2 to m^2: factors 1e-4 and 1e-6;
- from a two-sided S2 on (-inf, inf): S = 2 S2 (none of the built-in fits needs this).

Built-in spectra (registry `TRACK_SPECTRA`, look-up `track_spectrum(name)`)
-------------------------------------------------------------------------
======================  =======================================================================
name                    spectrum
======================  =======================================================================
"none"                  smooth track, S = 0 (`sample_track` returns a zero profile)
"fra1" .. "fra6"        US FRA track classes 1 (worst) .. 6 (best), `FRASpectrum`
"german_low"            German (ORE B176 / DB) low-disturbance spectrum, `GermanSpectrum`
"german_high"           German high-disturbance spectrum, `GermanSpectrum`
"china_mainline"        Chinese speed-raised main-line fit (CARS), left-rail vertical profile,
                        `RationalFitSpectrum`
"china_60kg_welded"     Chinese short-wave fit for 60 kg/m continuously welded rail,
                        `FrequencyPowerLawSpectrum` (wavelengths below about 1 m only)
======================  =======================================================================

Adding a spectrum is one line, e.g. ``TRACK_SPECTRA["my_line"] = GermanSpectrum(a_v=...)`` or
any `TrackSpectrum` subclass (an equinox Module with ``__call__(omega) -> S``); a plain callable
Omega -> S or a table (Omega, S) also works wherever a spectrum is accepted (`as_spectrum`).

The paper's "Shanghai metro" spectrum
-------------------------------------
The paper drives the vehicle with a measured Shanghai metro spectrum whose coefficients it does
not give, and we could not find them. It is therefore **not** included. The default stand-in is
`DEFAULT_TRACK` = "fra6" (see its note for the rationale). When the Shanghai coefficients are
known, add them to `TRACK_SPECTRA` (a `RationalFitSpectrum`, `FrequencyPowerLawSpectrum`,
`TabulatedSpectrum` or a new small Module) and point `DEFAULT_TRACK` at them.

Profiles
--------
`sample_track(spectrum, key, length)` synthesises a stationary random profile on a periodic
grid by the spectral-representation (random-phase cosine sum) method, evaluated with one
inverse real FFT; the same key (and the same length, dx and band) gives the same profile.
`TrackProfile.from_file(path)` reads a measured (distance, elevation) profile. Each wheelset
sees the same profile delayed by its position along the car: `TrackProfile.under_wheelsets`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, ArrayLike, Float

from .._assumptions import ASSUMPTIONS

_TWO_PI = 2.0 * math.pi

# ---- defaults -----------------------------------------------------------------------------

DEFAULT_TRACK = f"fra{int(ASSUMPTIONS['track_fra_class'].value)}"
"""Stand-in for the paper's Shanghai metro spectrum (coefficients not available).

US FRA class 6, the smoothest FRA class. Rationale: (i) its rms over the EN 13848 D1 band
(wavelengths 3-25 m) is about 1.4 mm (from the closed-form integral of the FRA formula), the
level of well-maintained urban-rail track, whereas class 5 gives about 3.5 mm (the German
spectra, made for high-speed lines, give 1.0 / 1.6 mm for low / high disturbance); (ii) FRA
classes 5-6 are often used for metro vehicles in the vehicle-track literature when no
line-specific fit exists; (iii) like the paper's spectrum ("a random excitation with a
wavelength of more than 1 m") it describes the long-wave geometry. The choice is a
documented assumption, not a reproduction of the paper's input.
"""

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


# ---- spectra ------------------------------------------------------------------------------


class TrackSpectrum(eqx.Module):
    """A one-sided vertical-profile PSD S(Omega), m^2/(rad/m), Omega in rad/m (any shape).

    Subclasses implement ``__call__``. Numeric parameters are pytree leaves (pass jax arrays
    to differentiate or vmap over them); ``valid_wavelengths`` (static, m) records the band
    over which the published fit was made, or None. Evaluating outside it extrapolates the
    formula; nothing stops you, the attribute is there to be checked.
    """

    def __call__(self, omega: ArrayLike) -> Float[Array, "..."]:
        raise NotImplementedError

    @property
    def valid_band(self) -> tuple[float, float] | None:
        """``valid_wavelengths`` (min, max) in m, or None when unknown / unbounded."""
        return getattr(self, "valid_wavelengths", None)


class NoIrregularity(TrackSpectrum):
    """A smooth track: S(Omega) = 0. `sample_track` returns a zero profile for it."""

    def __call__(self, omega: ArrayLike) -> Float[Array, "..."]:
        return jnp.zeros_like(jnp.asarray(omega, dtype=float))


FRA_VERTICAL_AV_CM2: dict[int, float] = {
    1: 1.2107,
    2: 1.0181,
    3: 0.6816,
    4: 0.5376,
    5: 0.2095,
    6: 0.0339,
}
"""Published roughness constants A_v of the FRA vertical-profile spectra, cm^2 rad/m, by class."""


class FRASpectrum(TrackSpectrum):
    """US Federal Railroad Administration vertical-profile spectrum.

        S(Omega) = k A_v Omega_c^2 / (Omega^2 (Omega^2 + Omega_c^2)),   one-sided, m^2/(rad/m)

    Source: the FRA track-class fits of measured US track geometry (usually credited to
    Hamid & Yang, 1981), as given in Garg & Dukkipati, "Dynamics of Railway Vehicle Systems"
    (1984), and in Zhai, "Vehicle-Track Coupled Dynamics" (2020):
    k = 0.25, Omega_c = 0.8245 rad/m, and for classes 1..6
    A_v = 1.2107, 1.0181, 0.6816, 0.5376, 0.2095, 0.0339 cm^2 rad/m (`FRA_VERTICAL_AV_CM2`),
    valid for wavelengths 1.524-304.8 m (5-1000 ft). Class 6 is the best track.

    Units: published with S in cm^2/(rad/m), A_v in cm^2 rad/m and Omega in rad/m; here A_v
    is stored in m^2 rad/m (published value x 1e-4), so S comes out in m^2/(rad/m). The
    formula is read as one-sided in Omega (sigma^2 = integral of S dOmega), the reading of
    Zhai and of the cosine-sum generators that use amplitudes sqrt(2 S dOmega); some texts
    treat it as two-sided, which would halve the variance.

    Verified: the six A_v, k = 0.25 and Omega_c = 0.8245 rad/m agree between two independent
    public implementations (a Python train-bridge code and the TTB-2D Matlab tool, which cites
    Berawi's thesis); the books themselves were not available here.

    Attributes:
        a_v: roughness constant A_v, m^2 rad/m.
        omega_c: cut-off frequency Omega_c, rad/m.
        k: the factor k of the published formula (0.25), -.
    """

    a_v: Float[ArrayLike, ""]
    omega_c: Float[ArrayLike, ""] = 0.8245
    k: Float[ArrayLike, ""] = 0.25
    valid_wavelengths: tuple[float, float] | None = eqx.field(static=True, default=(1.524, 304.8))

    @classmethod
    def from_class(cls, track_class: int) -> "FRASpectrum":
        """The spectrum of FRA track class 1..6 (published A_v in cm^2 rad/m converted to m^2 rad/m)."""
        if track_class not in FRA_VERTICAL_AV_CM2:
            raise ValueError(f"FRA track class must be one of {sorted(FRA_VERTICAL_AV_CM2)}, got {track_class!r}")
        return cls(a_v=FRA_VERTICAL_AV_CM2[track_class] * 1e-4)

    def __call__(self, omega: ArrayLike) -> Float[Array, "..."]:
        w2 = jnp.square(jnp.asarray(omega, dtype=float))
        wc2 = jnp.square(self.omega_c)
        return self.k * self.a_v * wc2 / (w2 * (w2 + wc2))


class GermanSpectrum(TrackSpectrum):
    """German (ORE B176 / Deutsche Bahn) vertical-profile spectrum.

        S(Omega) = A_v Omega_c^2 / ((Omega^2 + Omega_r^2)(Omega^2 + Omega_c^2)),  one-sided, m^2/(rad/m)

    Source: the ORE B176 / DB fits for high-speed lines, as given in Zhai, "Vehicle-Track
    Coupled Dynamics" (2020) and used e.g. by Guo, Xia, De Roeck & Liu (Computers &
    Structures 112-113, 2012): Omega_c = 0.8246 rad/m, Omega_r = 0.0206 rad/m,
    A_v = 4.032e-7 m^2 rad/m (low disturbance) and 1.080e-6 m^2 rad/m (high disturbance).
    Already in SI as published (S in m^2/(rad/m), A_v in m^2 rad/m, Omega in rad/m).
    Usually quoted for wavelengths of about 1-80 m (`valid_wavelengths` is left None: the
    range varies between sources).

    Verified: A_v (both levels), Omega_c and Omega_r agree among several public
    implementations (a Chinese vehicle-track code giving the full low/high-disturbance table
    with the alignment and gauge constants, a Python train-bridge code, the TTB-2D Matlab tool
    citing Guo et al. for the low level, a small PSD library). One further public code swaps
    the levels (1.08e-7 / 4.032e-7); we take it to be in error. The books were not available.

    Attributes:
        a_v: roughness constant A_v, m^2 rad/m.
        omega_c: cut-off frequency Omega_c, rad/m.
        omega_r: cut-off frequency Omega_r, rad/m.
    """

    a_v: Float[ArrayLike, ""]
    omega_c: Float[ArrayLike, ""] = 0.8246
    omega_r: Float[ArrayLike, ""] = 0.0206
    valid_wavelengths: tuple[float, float] | None = eqx.field(static=True, default=None)

    def __call__(self, omega: ArrayLike) -> Float[Array, "..."]:
        w2 = jnp.square(jnp.asarray(omega, dtype=float))
        wc2 = jnp.square(self.omega_c)
        return self.a_v * wc2 / ((w2 + jnp.square(self.omega_r)) * (w2 + wc2))


class RationalFitSpectrum(TrackSpectrum):
    """A rational fit in spatial frequency, the form of the Chinese main-line spectra.

        S_f(f) = A (f^2 + B f + C) / (f^4 + D f^3 + E f^2 + F f + G),   mm^2/(1/m), f in 1/m
        S(Omega) = 1e-6 S_f(Omega / 2 pi) / (2 pi),                     m^2/(rad/m)

    The coefficients are kept exactly as published (original units) and converted on
    evaluation, so they can be checked against the source by eye. The fit is taken as
    one-sided in f.

    Built-in instance "china_mainline": the China Academy of Railway Sciences fit to
    measurements on the speed-raised Chinese main lines (Luo & Wei, CARS report, 1999; cited
    e.g. in Lei, "High Speed Railway Track Dynamics", Springer 2017, ch. 5), as given in
    Zhai (2020), left-rail
    vertical profile: A = 1.1029, B = -1.4709, C = 0.5941, D = 0.8480, E = 3.8016,
    F = -0.2500, G = 0.0112 (right rail: 0.8581, -1.4607, 0.5848, 0.0407, 2.8428, -0.1989,
    0.0094; not registered, the model is planar). Numerator and denominator are positive for
    all f >= 0. Usually quoted for wavelengths of about 1-50 m (not verified here).

    Verified: the coefficients agree with one public implementation (a Python port of a
    vehicle-track coupled model, which also lists the alignment and cross-level sets) and with
    the table as we recall it from Zhai's book; the book was not available here to check.

    Attributes:
        coefficients: (A, B, C, D, E, F, G) in the published units.
    """

    coefficients: tuple[float, float, float, float, float, float, float]
    valid_wavelengths: tuple[float, float] | None = eqx.field(static=True, default=None)

    def __call__(self, omega: ArrayLike) -> Float[Array, "..."]:
        a, b, c, d, e, f_, g = self.coefficients
        f = jnp.asarray(omega, dtype=float) / _TWO_PI
        s_f_mm2 = a * (f * (f + b) + c) / ((((f + d) * f + e) * f + f_) * f + g)
        return s_f_mm2 * (1e-6 / _TWO_PI)


class FrequencyPowerLawSpectrum(TrackSpectrum):
    """A power law in spatial frequency, the form of the Chinese short-wave fit.

        S_f(f) = a f^(-n),               mm^2/(1/m), f in 1/m
        S(Omega) = 1e-6 a (Omega / 2 pi)^(-n) / (2 pi),   m^2/(rad/m)

    Built-in instance "china_60kg_welded": a = 0.036 mm^2/(1/m) (at f = 1/m), n = 3.15, the
    short-wave irregularity fit for 60 kg/m continuously welded rail on Chinese main lines,
    as used in Zhai's vehicle-track coupled model for wavelengths below 1 m (down to about
    0.01 m). It is a short-wave spectrum: extended to long waves it grows without bound, so
    sample it on a short band, or join it below 1 m to a long-wave spectrum with
    `BandJoinedSpectrum`.

    Verified: a = 0.036 and n = 3.15, used for wavelengths below 1 m, agree between two public
    implementations of Zhai-type vehicle-track models (a Matlab generator and its Python
    port). The attribution to 60 kg/m welded rail and the lower wavelength limit are as we
    recall them from Zhai's book and were not checked against it.

    Attributes:
        a: coefficient, mm^2/(1/m) at f = 1 (1/m).
        n: exponent, -.
    """

    a: Float[ArrayLike, ""]
    n: Float[ArrayLike, ""]
    valid_wavelengths: tuple[float, float] | None = eqx.field(static=True, default=None)

    def __call__(self, omega: ArrayLike) -> Float[Array, "..."]:
        f = jnp.asarray(omega, dtype=float) / _TWO_PI
        return self.a * f ** (-self.n) * (1e-6 / _TWO_PI)


class TabulatedSpectrum(TrackSpectrum):
    """A user PSD given as a table, interpolated linearly in log(Omega)-log(S).

    Between table points S follows the local power law through its neighbours; beyond the
    table it continues the power law of the first / last segment (not a constant, which would
    add white noise). ``valid_wavelengths`` is set to the table's range.

    Args:
        omega: (m,) strictly increasing spatial angular frequencies, rad/m, m >= 2, all > 0.
        psd: (m,) one-sided PSD values, m^2/(rad/m), all > 0 (log-log needs them positive).
    """

    log_omega: Float[Array, " m"]
    log_psd: Float[Array, " m"]
    valid_wavelengths: tuple[float, float] | None = eqx.field(static=True, default=None)

    def __init__(self, omega: ArrayLike, psd: ArrayLike):
        omega = np.asarray(omega, dtype=float)
        psd = np.asarray(psd, dtype=float)
        if omega.ndim != 1 or psd.shape != omega.shape or omega.size < 2:
            raise ValueError(
                f"a PSD table needs two 1-D arrays of the same length >= 2, got shapes {omega.shape} and {psd.shape}"
            )
        if not (np.all(np.isfinite(omega)) and np.all(np.isfinite(psd))):
            raise ValueError("a PSD table must be finite (found NaN or inf)")
        if np.any(omega <= 0) or np.any(np.diff(omega) <= 0):
            raise ValueError("PSD table frequencies (rad/m) must be positive and strictly increasing")
        if np.any(psd <= 0):
            raise ValueError("PSD table values must be positive (they are interpolated in log-log)")
        self.log_omega = np.log(omega)
        self.log_psd = np.log(psd)
        self.valid_wavelengths = (_TWO_PI / float(omega[-1]), _TWO_PI / float(omega[0]))

    def __call__(self, omega: ArrayLike) -> Float[Array, "..."]:
        x = jnp.log(jnp.asarray(omega, dtype=float))
        xp, yp = jnp.asarray(self.log_omega), jnp.asarray(self.log_psd)
        y = jnp.interp(x, xp, yp)
        slope_lo = (yp[1] - yp[0]) / (xp[1] - xp[0])
        slope_hi = (yp[-1] - yp[-2]) / (xp[-1] - xp[-2])
        y = jnp.where(x < xp[0], yp[0] + slope_lo * (x - xp[0]), y)
        y = jnp.where(x > xp[-1], yp[-1] + slope_hi * (x - xp[-1]), y)
        return jnp.exp(y)


class CallableSpectrum(TrackSpectrum):
    """A user PSD given as a function Omega (rad/m, any shape) -> S (m^2/(rad/m), same shape).

    The function must be written with jax.numpy (it is traced); it is a static field, so
    equal functions share compilations.
    """

    fn: Callable[[Array], Array] = eqx.field(static=True)
    valid_wavelengths: tuple[float, float] | None = eqx.field(static=True, default=None)

    def __call__(self, omega: ArrayLike) -> Float[Array, "..."]:
        omega = jnp.asarray(omega, dtype=float)
        return jnp.broadcast_to(jnp.asarray(self.fn(omega), dtype=float), omega.shape)


class BandJoinedSpectrum(TrackSpectrum):
    """A long-wave spectrum joined to a short-wave one at a wavelength.

        S(Omega) = long(Omega)   for wavelengths >= join_wavelength  (Omega <= 2 pi / join)
                   short(Omega)  for shorter wavelengths

    E.g. ``BandJoinedSpectrum(track_spectrum("fra5"), track_spectrum("china_60kg_welded"), 1.0)``,
    the usual way of covering 0.01-1 m with measured short-wave data. The join is not
    smoothed: the PSD may jump there, which is what the two fits say.

    Attributes:
        long: spectrum used at long wavelengths.
        short: spectrum used at short wavelengths.
        join_wavelength: the wavelength of the join, m (static).
    """

    long: TrackSpectrum
    short: TrackSpectrum
    join_wavelength: float = eqx.field(static=True, default=1.0)

    @property
    def valid_band(self) -> tuple[float, float] | None:
        lo, hi = self.short.valid_band, self.long.valid_band
        if lo is None or hi is None:
            return None
        return (lo[0], hi[1])

    def __call__(self, omega: ArrayLike) -> Float[Array, "..."]:
        omega = jnp.asarray(omega, dtype=float)
        return jnp.where(omega <= _TWO_PI / self.join_wavelength, self.long(omega), self.short(omega))


TRACK_SPECTRA: dict[str, TrackSpectrum] = {
    "none": NoIrregularity(),
    **{f"fra{c}": FRASpectrum.from_class(c) for c in FRA_VERTICAL_AV_CM2},
    "german_low": GermanSpectrum(a_v=4.032e-7),
    "german_high": GermanSpectrum(a_v=1.080e-6),
    "china_mainline": RationalFitSpectrum(
        coefficients=(1.1029, -1.4709, 0.5941, 0.8480, 3.8016, -0.2500, 0.0112)
    ),
    "china_60kg_welded": FrequencyPowerLawSpectrum(a=0.036, n=3.15, valid_wavelengths=(0.01, 1.0)),
}
"""Named vertical-profile spectra (see the module docstring). Add entries to extend."""


def track_spectrum(name: str) -> TrackSpectrum:
    """The registered spectrum called `name` (case and surrounding blanks ignored).

    Raises:
        ValueError: for an unknown name; the message lists the allowed names.
    """
    if not isinstance(name, str):
        raise TypeError(f"a track spectrum name must be a str, got {type(name).__name__}")
    key = name.strip().lower()
    if key not in TRACK_SPECTRA:
        allowed = ", ".join(repr(k) for k in TRACK_SPECTRA)
        raise ValueError(f"unknown track spectrum {name!r}; allowed names: {allowed}")
    return TRACK_SPECTRA[key]


def as_spectrum(spectrum: Any) -> TrackSpectrum:
    """Any accepted way of giving a PSD, as a `TrackSpectrum`.

    Accepts a registered name (str), a `TrackSpectrum`, a table ``(omega, psd)`` (tuple or
    list of two 1-D arrays, rad/m and m^2/(rad/m); log-log interpolated), or a callable
    Omega -> S (jax-traceable).
    """
    if isinstance(spectrum, str):
        return track_spectrum(spectrum)
    if isinstance(spectrum, TrackSpectrum):
        return spectrum
    if isinstance(spectrum, (tuple, list)) and len(spectrum) == 2:
        return TabulatedSpectrum(*spectrum)
    if callable(spectrum):
        return CallableSpectrum(spectrum)
    raise TypeError(
        "a track spectrum must be a name, a TrackSpectrum, a table (omega, psd) or a callable "
        f"omega -> psd; got {type(spectrum).__name__}"
    )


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


__all__ = ["DEFAULT_TRACK", "DEFAULT_WAVELENGTH_BAND", "DEFAULT_POINTS_PER_MIN_WAVELENGTH", "FRA_VERTICAL_AV_CM2", "TRACK_SPECTRA", "TrackSpectrum", "NoIrregularity", "FRASpectrum", "GermanSpectrum", "RationalFitSpectrum", "FrequencyPowerLawSpectrum", "TabulatedSpectrum", "CallableSpectrum", "BandJoinedSpectrum", "track_spectrum", "as_spectrum", "band_variance"]
