"""Vertical track irregularity: spectra, profiles, sampling.

The wheel-rail contact (paper eq. 19) needs the rail's vertical irregularity z0 under each
wheel at every stage of every ODE step. Here it is built once, outside the vector field, as a
`TrackProfile`: elevations (and slopes) on a uniform grid in distance s, read back by a cubic
Hermite interpolant at O(1) cost per evaluation (four gathers and a cubic), so the ODE never
sums harmonics.

PSD convention (used everywhere in this package)
------------------------------------------------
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

from ._profile import TrackProfile as TrackProfile
from ._profile import wheelset_offsets as wheelset_offsets
from ._sampling import sample_track as sample_track
from ._band import DEFAULT_WAVELENGTH_BAND as DEFAULT_WAVELENGTH_BAND
from ._band import band_variance as band_variance
from ._generic_spectra import BandJoinedSpectrum as BandJoinedSpectrum
from ._generic_spectra import CallableSpectrum as CallableSpectrum
from ._generic_spectra import NoIrregularity as NoIrregularity
from ._generic_spectra import TabulatedSpectrum as TabulatedSpectrum
from ._generic_spectra import TrackSpectrum as TrackSpectrum
from ._published_spectra import FRASpectrum as FRASpectrum
from ._published_spectra import FrequencyPowerLawSpectrum as FrequencyPowerLawSpectrum
from ._published_spectra import GermanSpectrum as GermanSpectrum
from ._published_spectra import RationalFitSpectrum as RationalFitSpectrum
from ._spectra import DEFAULT_TRACK as DEFAULT_TRACK
from ._spectra import TRACK_SPECTRA as TRACK_SPECTRA
from ._spectra import as_spectrum as as_spectrum
from ._spectra import track_spectrum as track_spectrum
