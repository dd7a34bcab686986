"""Signal processing of the simulated (or measured) housing vibration: zero-phase IIR
filters, spectra and spectrograms, order tracking, and the condition indicators with their
registry."""

from ._filters import ButterworthFilter as ButterworthFilter
from ._filters import sosfilt as sosfilt
from ._filters import sosfiltfilt as sosfiltfilt
from ._indicators import Windows as Windows
from ._indicators import crest_factor as crest_factor
from ._indicators import difference_signal as difference_signal
from ._indicators import fm0 as fm0
from ._indicators import fm4 as fm4
from ._indicators import kurtosis as kurtosis
from ._indicators import last_seconds as last_seconds
from ._indicators import na4 as na4
from ._indicators import paper_indicators as paper_indicators
from ._indicators import peak_to_peak as peak_to_peak
from ._indicators import relative_change as relative_change
from ._indicators import residual_signal as residual_signal
from ._indicators import rms as rms
from ._indicators import skewness as skewness
from ._indicators import sliding_windows as sliding_windows
from ._indicators import variance as variance
from ._order_tracking import order_spectrum as order_spectrum
from ._order_tracking import resample_to_angle as resample_to_angle
from ._order_tracking import revolutions_available as revolutions_available
from ._registry import INDICATORS as INDICATORS
from ._registry import PAPER_INDICATORS as PAPER_INDICATORS
from ._registry import Indicator as Indicator
from ._registry import indicator_unit as indicator_unit
from ._registry import register_indicator as register_indicator
from ._spectra import MeshComponents as MeshComponents
from ._spectra import amplitude_spectrum as amplitude_spectrum
from ._spectra import hann_window as hann_window
from ._spectra import mesh_harmonic_energy as mesh_harmonic_energy
from ._spectra import power_spectrum as power_spectrum
from ._spectra import sideband_energy as sideband_energy
from ._spectra import spectrogram as spectrogram
from ._spectra import stft as stft
