"""The drive test: which of the four drives carries the spall (`identify(wheelset="auto")`).

Every drive k whose housing is in the record is fitted as the spalled one (its own Problem:
the spall's tables on drive k, its pinion angle and its housing's mesh line), all of them one
vmapped batch. Drive k's healthy gear is rejected when its likelihood-ratio statistic D_k(0)
exceeds `detection_threshold(m)`, the level that keeps the chance of any false alarm on a
healthy record, over the m drives tested, at FAMILY_LEVEL (Sidak: per-drive level
1 - (1 - FAMILY_LEVEL)^(1/m), each D_k(0) distributed as 0.5 chi2_0 + 0.5 chi2_1 under a healthy
gear). The drive reported is the detected drive of largest D(0) (docs/identification.md,
"Which drive").
"""

from __future__ import annotations

import dataclasses
import math
import statistics

import numpy as np

from ..vehicle._bodies import N_WHEELSETS

AUTO = "auto"
"""`identify(wheelset=AUTO)`: test every drive whose housing is in the record."""

FAMILY_LEVEL = 0.05
"""The chance of any false alarm on a healthy record, over all the drives tested."""


def per_drive_level(m: int) -> float:
    """Sidak's level of each of m independent tests whose family-wise level is FAMILY_LEVEL."""
    return 1.0 - (1.0 - FAMILY_LEVEL) ** (1.0 / m)


def detection_threshold(m: int = 1) -> float:
    """D(0) above which a drive's healthy gear is rejected with m drives tested: the (1 - alpha)
    quantile of 0.5 chi2_0 + 0.5 chi2_1, alpha = `per_drive_level(m)`. P(D > c) = 0.5 P(chi2_1 > c)
    = alpha gives c = the chi2_1 quantile at 1 - 2 alpha = z^2, z the normal (1 - alpha) quantile
    (m = 1: 2.71; m = 4: 4.99)."""
    return statistics.NormalDist().inv_cdf(1.0 - per_drive_level(m)) ** 2


def check_wheelset(wheelset):
    """`wheelset`: AUTO, or a drive number 1..N_WHEELSETS (an integral float is taken)."""
    if isinstance(wheelset, str):
        if wheelset.strip().lower() == AUTO:
            return AUTO
        if wheelset.strip().isdigit():
            wheelset = int(wheelset)
    ok = isinstance(wheelset, (int, np.integer, float, np.floating)) and not isinstance(wheelset, (bool, np.bool_))
    if not ok or not math.isfinite(float(wheelset)) or not float(wheelset).is_integer() or not 1 <= int(wheelset) <= N_WHEELSETS:
        raise ValueError(f"wheelset must be {AUTO!r} or a drive number 1..{N_WHEELSETS}, got {wheelset!r}")
    return int(wheelset)


def drives_to_test(record, wheelset) -> tuple[int, ...]:
    """The drives (1-based) to fit: `wheelset` itself, or for AUTO every drive whose housing the
    record holds (its `wheelset` coordinate)."""
    if wheelset != AUTO:
        return (wheelset,)
    from ._record import RecordError, check_labels

    acc = record.get("gearbox_acc_z") if hasattr(record, "get") else None
    if acc is None:
        return (1,)  # not a record with that channel: the first drive's `check_record` says what is wrong
    if "wheelset" not in acc.dims:
        raise RecordError(f"wheelset={AUTO!r} needs the record's 'wheelset' coordinate (the housing of each "
                          "gearbox_acc_z column); give the suspected drive, wheelset=1..4")
    return tuple(sorted(check_labels(record["wheelset"].values, "coordinate 'wheelset'")))


@dataclasses.dataclass(frozen=True)
class DriveTest:
    """One drive's test: detected (D(0) above `detection_threshold` of the drives tested), its
    statistic D(0), the estimates {name: value} (SI) and 95 % intervals {name: (low, high)} with
    the spall on this drive."""

    detected: bool
    detection_statistic: float
    estimate: dict
    interval_95: dict


def combine(results: dict, given: bool = False):
    """One record's `Identification` from {drive: Identification} of each drive tested: the
    detected drive of largest D(0) (or, none detected, the drive of largest D(0)), with
    `wheelset` (that drive; None when none is detected, unless the drive was `given`) and
    `drives` ({drive: DriveTest})."""
    c = detection_threshold(len(results))
    d0 = {k: float(r.detection_statistic) for k, r in results.items()}
    tests = {k: DriveTest(bool(math.isfinite(d0[k]) and d0[k] > c), d0[k], dict(r.estimate), dict(r.interval_95))
             for k, r in sorted(results.items())}
    rank = sorted(tests, key=lambda k: (tests[k].detected, d0[k] if math.isfinite(d0[k]) else -math.inf), reverse=True)
    top = rank[0]
    found = top if tests[top].detected or given else None
    wall = sum(float(r.wall_s) for r in results.values())  # the record's share of its batch
    return dataclasses.replace(results[top], detected=tests[top].detected, wheelset=found, drives=tests, wall_s=wall)
