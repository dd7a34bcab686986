"""Spall identification from gearbox-housing vibration (docs/design.md sec. 8).

`identify(record, ...)` fits the simulator's phase-free order-domain features to a record
by Levenberg-Marquardt with forward-mode Jacobians and returns an `Identification`
(estimates, covariance, 95 % intervals, profile likelihood, status, detection).
"""

from ._identify import CONDITION_LIMIT, DEFAULT_NUISANCE, NUISANCE, SPREAD_LIMIT, PRIORS, UNKNOWNS, Identification, identify, loss_landscape, parameter_bounds
from ._baseline import indicator_information, tsa_information
from ._record import CSV_COLUMNS, MIN_REVOLUTIONS, RecordError, check_record, read_record_csv, record_from_arrays

__all__ = [
    "identify",
    "loss_landscape",
    "Identification",
    "parameter_bounds",
    "UNKNOWNS",
    "NUISANCE",
    "DEFAULT_NUISANCE",
    "PRIORS",
    "CONDITION_LIMIT",
    "SPREAD_LIMIT",
    "tsa_information",
    "indicator_information",
    "RecordError",
    "record_from_arrays",
    "read_record_csv",
    "check_record",
    "CSV_COLUMNS",
    "MIN_REVOLUTIONS",
]
