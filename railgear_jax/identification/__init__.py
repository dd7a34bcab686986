"""Spall identification from gearbox-housing vibration (docs/design.md sec. 8).

`identify(record, ...)` fits the simulator's phase-free order-domain features to a record
by Levenberg-Marquardt with forward-mode Jacobians, with the spall on each drive in turn, and
returns an `Identification` (the spalled drive, estimates, covariance, 95 % intervals, profile
likelihood, status, detection);
`identify_many(paths, out=DIR)` does so for many record files into a directory of results and
a summary table, resumable, here or on Dask workers.
"""

from ._bands import BAND_REVOLUTIONS as BAND_REVOLUTIONS
from ._bands import BAND_WIDTH as BAND_WIDTH
from ._bands import cut_bands as cut_bands
from ._bands import MAX_BANDS as MAX_BANDS
from ._bands import track_angle as track_angle
from ._baseline import indicator_information as indicator_information
from ._baseline import tsa_information as tsa_information
from ._csv import CSV_COLUMNS as CSV_COLUMNS
from ._csv import read_record_csv as read_record_csv
from ._drives import check_wheelset as check_wheelset
from ._drives import detection_threshold as detection_threshold
from ._drives import DriveTest as DriveTest
from ._drives import FAMILY_LEVEL as FAMILY_LEVEL
from ._features import LINE_NOISE_BINS as LINE_NOISE_BINS
from ._features import tsa_line_statistics as tsa_line_statistics
from ._features import tsa_statistics as tsa_statistics
from ._identify import identify as identify
from ._joint import BandedIdentification as BandedIdentification
from ._many import identify_many as identify_many
from ._many import ManyReport as ManyReport
from ._landscape import loss_landscape as loss_landscape
from ._laplace import CONDITION_LIMIT as CONDITION_LIMIT
from ._laplace import SPREAD_LIMIT as SPREAD_LIMIT
from ._laplace import STATUSES as STATUSES
from ._laplace import VEHICLE_CONFOUNDING_LIMIT as VEHICLE_CONFOUNDING_LIMIT
from ._laplace import vehicle_widening as vehicle_widening
from ._lm import LevenbergMarquardt as LevenbergMarquardt
from ._lm import LMState as LMState
from ._priors import check_nuisance as check_nuisance
from ._priors import DEFAULT_NUISANCE as DEFAULT_NUISANCE
from ._priors import LEADING_VEHICLE_NUISANCE as LEADING_VEHICLE_NUISANCE
from ._priors import NUISANCE as NUISANCE
from ._priors import parameter_bounds as parameter_bounds
from ._priors import parse_vehicle_nuisance as parse_vehicle_nuisance
from ._priors import PRIORS as PRIORS
from ._priors import to_coordinate as to_coordinate
from ._priors import to_physical as to_physical
from ._priors import UNKNOWNS as UNKNOWNS
from ._problem import build_problem as build_problem
from ._problem import Problem as Problem
from ._problem import record_pinion_angle as record_pinion_angle
from ._record import check_record as check_record
from ._record import MAX_ACC_RMS as MAX_ACC_RMS
from ._record import MAX_SPEED as MAX_SPEED
from ._spectral_line import FOLLOW_PASSES as FOLLOW_PASSES
from ._spectral_line import follow_mesh_phase as follow_mesh_phase
from ._spectral_line import mesh_line as mesh_line
from ._spectral_line import WANDER_FLOOR as WANDER_FLOOR
from ._record import MIN_REVOLUTIONS as MIN_REVOLUTIONS
from ._record import record_from_arrays as record_from_arrays
from ._record import RecordError as RecordError
from ._record import SPEED_TOLERANCE as SPEED_TOLERANCE
from ._record import STANDARD_GRAVITY as STANDARD_GRAVITY
from ._record import UNITS as UNITS
from ._residuals import forward_model as forward_model
from ._result import Identification as Identification
from ._sensitivity import VehicleSensitivity as VehicleSensitivity
from ._sensitivity import vehicle_sensitivity as vehicle_sensitivity
from ._summary import SUMMARY_COLUMNS as SUMMARY_COLUMNS
