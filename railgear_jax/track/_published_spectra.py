"""The published vertical-profile spectra: US FRA classes, German (ORE B176 / DB), and the
Chinese rational and power-law fits (PSD convention: `railgear_jax.track`)."""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
from jaxtyping import Array, ArrayLike, Float

from ._generic_spectra import _TWO_PI, TrackSpectrum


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
