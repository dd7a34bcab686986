"""What `robustness` runs: `RobustnessConfig`, its `QUICK` and `FULL` forms."""

from __future__ import annotations

import dataclasses
import hashlib
import json

from ..findings._calibration import CALIBRATED_NAMES, ITERATIONS
from ..findings._global_forms import CONSTANT_FORM, SPAN_FORM, GlobalForm
from ..reproduce._config import FULL as FULL_STUDY
from ..reproduce._config import QUICK as QUICK_STUDY
from ..reproduce._config import StudyConfig

#: The leading assumptions of #3's short form by the local sensitivities (docs/robustness.md):
#: the calibrated ones and the primary vertical stiffness.
LEADING_NAMES = ("primary_vertical_stiffness", *CALIBRATED_NAMES)
#: Physical Vehicle assumptions left out of the full sensitivity pass: no finite derivative at
#: the default (the rack's tip radius at its geometric limit, `local_sensitivities`).
NOT_DIFFERENTIABLE = ("dedendum_coefficient",)

#: Files each stage writes (the tornado plots come with the sensitivities, one per finding).
SENSITIVITY_FILES = ("sensitivities.csv",)
CALIBRATION_FILES = ("calibration.json", "calibration.csv")
GLOBAL_FILES = ("global.csv", "global_indices.png")
COMPARISON_FILES = ("comparison.csv",)


def vehicle_assumptions() -> tuple[str, ...]:
    """Every physical assumption that sets a `Vehicle` field and has a finite derivative."""
    from ..._assumption_model import assumption_fields
    from ..._assumptions import ASSUMPTIONS
    from ...vehicle import Vehicle

    v = Vehicle()
    return tuple(n for n, a in ASSUMPTIONS.items()
                 if a.is_physical and assumption_fields(n, v) and n not in NOT_DIFFERENTIABLE)


@dataclasses.dataclass(frozen=True)
class RobustnessConfig:
    """What the robustness study runs.

    Attributes:
        names: the assumptions of the local sensitivities; None: every physical Vehicle
            assumption (`vehicle_assumptions`).
        form: keyword arguments of `paper_form` (the window: stable, traction, record, s).
        recalibrate: run the calibration again (`calibrate`, `iterations` steps) instead of
            reporting the stored table (`CALIBRATED`).
        iterations: the calibration's iteration count.
        study: the `reproduce` configuration the findings registry is evaluated on, at the
            defaults and at the calibrated values.
        global_points: design points of the global study (a Latin hypercube over the leading
            six, `LEADING`), run at each of `global_forms` through the sweep engine.
        global_seed: the hypercube's seed.
        global_forms: the global study's forms (`CONSTANT_FORM`, `SPAN_FORM`).
    """

    names: tuple[str, ...] | None = LEADING_NAMES
    form: tuple[tuple[str, float], ...] = ()
    recalibrate: bool = False
    iterations: int = ITERATIONS
    study: StudyConfig = QUICK_STUDY
    global_points: int = 8
    global_seed: int = 0
    global_forms: tuple[GlobalForm, ...] = (CONSTANT_FORM, SPAN_FORM)

    def __post_init__(self):
        if not (isinstance(self.global_points, int) and self.global_points >= 2):
            raise ValueError(f"global_points must be an int >= 2 (a Latin hypercube), got {self.global_points!r}")
        if not self.global_forms or not all(isinstance(f, GlobalForm) for f in self.global_forms):
            raise TypeError(f"global_forms must be a non-empty tuple of GlobalForm (CONSTANT_FORM, SPAN_FORM), got {self.global_forms!r}")

    @property
    def assumption_names(self) -> tuple[str, ...]:
        return vehicle_assumptions() if self.names is None else tuple(self.names)

    def fingerprint(self, *fields: str) -> str:
        d = dataclasses.asdict(self)
        # a form's measure is a function: named by its qualified name, not by its address
        text = json.dumps({f: d[f] for f in fields}, sort_keys=True, default=lambda o: getattr(o, "__qualname__", str(o)))
        return hashlib.sha256(text.encode()).hexdigest()[:16]


QUICK = RobustnessConfig()
"""The quick form: the sensitivities of the leading six assumptions, the stored calibration,
a global study of 8 points, and the registry on `reproduce`'s quick form at the defaults and
at the calibrated values."""

FULL = RobustnessConfig(names=None, recalibrate=True, study=FULL_STUDY, global_points=64)
"""The full form: every physical Vehicle assumption, the calibration run again, a global
study of 64 points, and the registry on the paper's full run (`reproduce` with `FULL`) at both."""
