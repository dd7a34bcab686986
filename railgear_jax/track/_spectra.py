"""The named registry of standard track spectra, the default track, and the look-up of any
accepted way of giving a spectrum."""

from __future__ import annotations

from typing import Any

from .._assumptions import ASSUMPTIONS
from ._generic_spectra import CallableSpectrum, NoIrregularity, TabulatedSpectrum, TrackSpectrum
from ._published_spectra import FRA_VERTICAL_AV_CM2, FrequencyPowerLawSpectrum, FRASpectrum, GermanSpectrum, RationalFitSpectrum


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
"""Named vertical-profile spectra (the table in `railgear_jax.track`). Add entries to extend."""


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
