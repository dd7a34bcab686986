"""The public API of railgear_jax: every name, and the module that defines it.

This stub is the one list of the package's re-exports: type checkers read it, and
`railgear_jax/__init__.py` reads it at run time to import each name on first use.
"""

from ._assumptions import ASSUMPTIONS as ASSUMPTIONS
from ._assumptions import Assumption as Assumption
from ._assumptions import assumptions_table as assumptions_table
from ._precision import require_x64 as require_x64
from ._status import Status as Status
from ._status import STATUS_MEANING as STATUS_MEANING
from ._status import status_message as status_message
from .gear._table import MeshStiffnessTable as MeshStiffnessTable

# ---- gear geometry and mesh stiffness ------------------------------------------------------
from .gear._geometry import GearPair as GearPair
from .gear._geometry import ToothGeometry as ToothGeometry
from .gear._geometry import contact_ratio as contact_ratio
from .gear._spall import Spall as Spall
from .gear._spall import spall_bounds as spall_bounds
from ._defaults import DEFAULT_SPALL_SIZE as DEFAULT_SPALL_SIZE
from ._defaults import MIN_POINTS_PER_MESH as MIN_POINTS_PER_MESH
from .gear._pem import PEMQuadrature as PEMQuadrature
from .gear._tvms import mesh_stiffness as mesh_stiffness
from .gear._tvms import stiffness_table as stiffness_table

# ---- track irregularity ------------------------------------------------------------------
from .track._spectra import DEFAULT_TRACK as DEFAULT_TRACK
from .track._spectra import TRACK_SPECTRA as TRACK_SPECTRA
from .track._spectra import TrackSpectrum as TrackSpectrum
from .track._spectra import NoIrregularity as NoIrregularity
from .track._spectra import FRASpectrum as FRASpectrum
from .track._spectra import GermanSpectrum as GermanSpectrum
from .track._spectra import RationalFitSpectrum as RationalFitSpectrum
from .track._spectra import FrequencyPowerLawSpectrum as FrequencyPowerLawSpectrum
from .track._spectra import TabulatedSpectrum as TabulatedSpectrum
from .track._spectra import CallableSpectrum as CallableSpectrum
from .track._spectra import BandJoinedSpectrum as BandJoinedSpectrum
from .track._profile import TrackProfile as TrackProfile
from .track._spectra import as_spectrum as as_spectrum
from .track._spectra import band_variance as band_variance
from .track._sampling import sample_track as sample_track
from .track._spectra import track_spectrum as track_spectrum
from .track._profile import wheelset_offsets as wheelset_offsets

# ---- signal processing and indicators --------------------------------------------------
from .signal._filters import ButterworthFilter as ButterworthFilter
from .signal._filters import sosfilt as sosfilt
from .signal._filters import sosfiltfilt as sosfiltfilt
from .signal._spectra import amplitude_spectrum as amplitude_spectrum
from .signal._spectra import power_spectrum as power_spectrum
from .signal._spectra import hann_window as hann_window
from .signal._spectra import stft as stft
from .signal._spectra import spectrogram as spectrogram
from .signal._spectra import MeshComponents as MeshComponents
from .signal._spectra import sideband_energy as sideband_energy
from .signal._spectra import mesh_harmonic_energy as mesh_harmonic_energy
from .signal._order_tracking import resample_to_angle as resample_to_angle
from .signal._order_tracking import order_spectrum as order_spectrum
from .signal._order_tracking import revolutions_available as revolutions_available
from .signal._indicators import rms as rms
from .signal._indicators import variance as variance
from .signal._indicators import peak_to_peak as peak_to_peak
from .signal._indicators import skewness as skewness
from .signal._indicators import kurtosis as kurtosis
from .signal._indicators import crest_factor as crest_factor
from .signal._indicators import paper_indicators as paper_indicators
from .signal._indicators import relative_change as relative_change
from .signal._indicators import Windows as Windows
from .signal._indicators import sliding_windows as sliding_windows
from .signal._indicators import last_seconds as last_seconds
from .signal._indicators import difference_signal as difference_signal
from .signal._indicators import residual_signal as residual_signal
from .signal._indicators import fm0 as fm0
from .signal._indicators import fm4 as fm4
from .signal._indicators import na4 as na4
from .signal._registry import Indicator as Indicator
from .signal._registry import INDICATORS as INDICATORS
from .signal._registry import PAPER_INDICATORS as PAPER_INDICATORS
from .signal._registry import register_indicator as register_indicator

# ---- vehicle model and simulation -------------------------------------------------------
from .vehicle._vehicle import Vehicle as Vehicle
from .vehicle._scenario import TractionRun as TractionRun
from .vehicle._scenario import ConstantSpeed as ConstantSpeed
from .simulation._simulate import simulate as simulate
from .simulation._simulate import prepare as prepare
from .simulation._simulate import run as run
from .simulation._simulate import natural_frequencies as natural_frequencies
from .simulation._solvers import RK4Substeps as RK4Substeps
from .simulation._solvers import Integrator as Integrator
from .simulation._solvers import DEFAULT_INTEGRATOR as DEFAULT_INTEGRATOR
from .simulation._solvers import default_adjoint as default_adjoint
from .simulation._signals import SIGNALS as SIGNALS
from .vehicle._dynamics import vector_field as vector_field
from .vehicle._dynamics import signals as signals
from .vehicle._equilibrium import equilibrium as equilibrium
from .vehicle._scenario import AbstractScenario as AbstractScenario
from .vehicle._scenario import SCENARIOS as SCENARIOS
from .vehicle._scenario import DEFAULT_START_SPEED as DEFAULT_START_SPEED
from .vehicle._vehicle import mesh_frequency as mesh_frequency
from .vehicle._forces import NONLINEAR_FORCES as NONLINEAR_FORCES
from .vehicle._forces import NonlinearForce as NonlinearForce
from .vehicle._vehicle import LINEAR_ELEMENTS as LINEAR_ELEMENTS
from .vehicle._vehicle import BODY_GROUPS as BODY_GROUPS
from .vehicle._vehicle import BodyGroup as BodyGroup
from .simulation._validate import validate_inputs as validate_inputs
from .simulation._validate import track_extent as track_extent
from .simulation._simulate import build_case as build_case
from .simulation._solvers import integrate as integrate
from ._defaults import DEFAULT_STEP as DEFAULT_STEP
from ._defaults import DEFAULT_SAMPLE_RATE as DEFAULT_SAMPLE_RATE
from ._defaults import DEFAULT_POINTS_PER_MESH as DEFAULT_POINTS_PER_MESH
from ._defaults import DEFAULT_SOLVER as DEFAULT_SOLVER
from .vehicle._forces import Signal as Signal
from .simulation._validate import max_stable_step as max_stable_step
from .simulation._validate import highest_natural_frequency as highest_natural_frequency
from .simulation._simulate import Prepared as Prepared

# ---- sweeps ----------------------------------------------------------------------------
from .study.sweep._spec import SweepSpec as SweepSpec
from .study.sweep._specfile import load_sweep_spec as load_sweep_spec
from .study.sweep._specfile import spec_from_flags as spec_from_flags
from .study.sweep._runner import run_sweep as run_sweep
from .study.sweep._open import open_sweep as open_sweep
from .study.sweep._spec import SweepSpecError as SweepSpecError
from .study.sweep._store import SweepStoreError as SweepStoreError
from .study.sweep._runner import SweepInterrupted as SweepInterrupted
from .study.sweep._runner import SweepReport as SweepReport
from .study.sweep._open import SweepStoreWarning as SweepStoreWarning
from .study.sweep._store import SweepClusterError as SweepClusterError

# ---- identification ------------------------------------------------------------------------
from .identification._identify import identify as identify
from .identification._result import Identification as Identification
from .identification._landscape import loss_landscape as loss_landscape
from .identification._priors import parameter_bounds as parameter_bounds
from .identification._record import record_from_arrays as record_from_arrays
from .identification._csv import read_record_csv as read_record_csv
from .identification._record import check_record as check_record
from .identification._record import RecordError as RecordError
