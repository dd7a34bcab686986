"""The result of `identify`, `Identification`, and its JSON summary (RESULT.json)."""

from __future__ import annotations

import dataclasses

import numpy as np

from .._assumptions import ASSUMPTIONS
from .._units import MM
from ._priors import UNKNOWNS, is_vehicle_nuisance


def _nuisance_unit(name: str) -> str:
    """The JSON unit of a nuisance estimate: mm for the TE amplitudes, a vehicle parameter's SI unit."""
    if is_vehicle_nuisance(name):
        return ASSUMPTIONS[name].unit
    return "-" if name == "damping_ratio" else "mm"


@dataclasses.dataclass(frozen=True)
class Identification:
    """The result of `identify` (SI units; `repr` in mm).

    Attributes:
        unknowns, nuisance: names of the estimated parameters.
        estimate: {name: value} of every estimated parameter (m, or - for damping).
        interval_95: {name: (low, high)}; the length's is the profile-likelihood interval.
        covariance: (n, n) Laplace covariance of the estimated parameters (SI, order
            unknowns + nuisance), from the Gauss-Newton matrix with the priors.
        fisher: (n, n) Fisher information of the features alone (SI), `fisher_names`.
        condition_number: of the unknowns' marginal Fisher matrix, normalised.
        weakest: {name: coefficient} the least determined combination of the unknowns (unit
            vector in parameters measured in their allowed ranges).
        weakest_spread: that combination's 95 % half-width, in allowed ranges (`SPREAD_LIMIT`).
        vehicle_widening: the length's sd with the vehicle entries estimated over its sd with
            them held at their estimates (1 without vehicle entries; `VEHICLE_CONFOUNDING_LIMIT`).
        status: one of `STATUSES` ("converged", "at_bound", "vehicle_confounded": the spall and
            the vehicle entries estimated with it are not separated, "not_identifiable", "failed").
        detected: the healthy gear is rejected (`detection_statistic` above
            `_drives.detection_threshold` of the drives tested: 5 % false alarms per record).
        wheelset: the drive found spalled, 1..4 (the detected drive of largest D(0)), None when
            no drive is detected; the drive given, with `identify(wheelset=N)`.
        drives: {drive: `DriveTest`} of every drive tested. The other fields are those of the
            drive `wheelset` or, with none detected, of the drive of largest D(0).
        profile_length, profile_deviance: the length's profile D(L) on a grid (m, -).
        loss_history: loss per iteration of the best start.
        starts: per start (estimate dict, final loss).
        feature_names, measured, fitted, sigma: the features, their model values at the
            estimate and their noise (m/s^2).
        model_drift: the model's own drift of each feature (m/s^2, `_model_drift`), which
            enters the residuals' variance twice; zeros unless `identify(model_drift=True)`.
        loss: final loss (sum of squared standardised residuals, priors included).
        shaft_speed: estimated pinion speed, rev/s; model_speed: vehicle speed used, m/s.
        wall_s: wall time of the call, s.
    """

    unknowns: tuple
    nuisance: tuple
    estimate: dict
    interval_95: dict
    covariance: np.ndarray
    fisher: np.ndarray
    fisher_names: tuple
    condition_number: float
    weakest: dict
    weakest_spread: float
    status: str
    detected: bool
    detection_statistic: float
    profile_length: np.ndarray
    profile_deviance: np.ndarray
    loss_history: np.ndarray
    starts: tuple
    feature_names: tuple
    measured: np.ndarray
    fitted: np.ndarray
    sigma: np.ndarray
    model_drift: np.ndarray
    loss: float
    shaft_speed: float
    model_speed: float
    wall_s: float
    wheelset: int | None = None
    drives: dict = dataclasses.field(default_factory=dict)
    vehicle_widening: float = 1.0

    def __repr__(self) -> str:
        parts = []
        for n in self.unknowns:
            lo, hi = self.interval_95[n]
            parts.append(f"{n} {self.estimate[n] / MM:.2f} mm [{lo / MM:.2f}, {hi / MM:.2f}]")
        drive = "no drive" if self.wheelset is None else f"drive {self.wheelset}"
        return (
            f"Identification({drive}: {'; '.join(parts)}; status {self.status}; "
            f"{'detected' if self.detected else 'not detected'} (D(0) = {self.detection_statistic:.1f}); "
            f"{self.wall_s:.1f} s)"
        )

    def to_json(self) -> dict:
        """The JSON summary (mm at this edge): wheelset, drives ({"1": {detected,
        detection_statistic, estimate_mm, interval_95_mm}, ...}), estimate_mm, interval_95_mm,
        status, detected, ..."""
        mm = lambda n, x: x / MM if n in UNKNOWNS or n in ("eccentricity", "manufacturing") else x  # noqa: E731

        def sizes(estimate, interval):
            return {"estimate_mm": {n: mm(n, estimate[n]) for n in self.unknowns},
                    "interval_95_mm": {n: [mm(n, interval[n][0]), mm(n, interval[n][1])] for n in self.unknowns}}

        return {
            "wheelset": self.wheelset,
            "drives": {str(k): {"detected": bool(t.detected), "detection_statistic": float(t.detection_statistic),
                                **sizes(t.estimate, t.interval_95)} for k, t in self.drives.items()},
            **sizes(self.estimate, self.interval_95),
            "nuisance": {
                n: {"estimate": mm(n, self.estimate[n]), "interval_95": [mm(n, v) for v in self.interval_95[n]],
                    "unit": _nuisance_unit(n)}
                for n in self.nuisance
            },
            "status": self.status,
            "detected": bool(self.detected),
            "detection_statistic": float(self.detection_statistic),
            "condition_number": float(self.condition_number),
            "weakest_combination": self.weakest,
            "weakest_spread": float(self.weakest_spread),
            "vehicle_widening": float(self.vehicle_widening),
            "loss": float(self.loss),
            "n_features": len(self.feature_names),
            "shaft_speed_rev_s": float(self.shaft_speed),
            "wall_s": float(self.wall_s),
        }
