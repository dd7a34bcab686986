"""The global study's forms: what each design point runs (`GlobalForm`: its (speed, spall
length) cases, the sweep settings, the assumptions it varies by default) and how its
indicators become findings; `CONSTANT_FORM` (#3, #4, #6's size at 70 km/h) and `SPAN_FORM`
(#2, #5, #8, #10 on the span form's traction windows)."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping

import numpy as np

from ..._units import KMH
from ..reproduce._config import DIRECTIONS
from ._registry import FINDINGS, PAPER_LARGEST_MM
from ._sensitivity import SHORT_SPEED
from ._span_form import (
    SPAN_CASES,
    SPAN_FINDINGS,
    SPAN_STABLE_S,
    SPAN_TRACTION_S,
    SPAN_WINDOW_S,
    span_measures,
)

#: The leading six physical assumptions of the local ranking of #3's short form
#: (docs/robustness.md), each a single float leaf of the Vehicle.
LEADING = (
    "primary_vertical_stiffness",
    "gearbox_suspender_lever",
    "primary_bottom_height",
    "primary_longitudinal_stiffness",
    "coupling_torsional_stiffness",
    "wheel_radius",
)
#: The leading six of the span form's findings (#2, #5, #8, #10) by the local study's one at a
#: time ends over all 39 Vehicle assumptions (docs/robustness.md), each a float leaf of the
#: Vehicle or of its gear.
SPAN_LEADING = (
    "coupling_torsional_stiffness",
    "coupling_radial_stiffness",
    "hertz_constant",
    "face_width",
    "manufacturing_error",
    "wheel_radius",
)
#: The global study's short form: constant speed (km/h), simulated time from the steady state
#: and the window at its end over which the indicators are taken (s), and the spall lengths (mm).
GLOBAL_SPEED_KMH = SHORT_SPEED / KMH
GLOBAL_DURATION_S = 0.25
GLOBAL_WINDOW_S = 0.2
GLOBAL_LENGTHS_MM = (0.0, PAPER_LARGEST_MM)
#: The findings that the healthy and the 20 mm indicators of one design point carry.
GLOBAL_FINDINGS = ("cf_change_20mm", "others_below_1pct", "longitudinal_gap")
#: The sweep channel of each direction of the study ("vertical" -> "gearbox_acc_z").
CHANNELS = {d: "gearbox_" + v for d, v in DIRECTIONS.items()}


def _point_summary(changes: Mapping[str, Mapping[str, np.ndarray]], lengths_mm) -> dict:
    """The part of a study's summary the registry's measures of one design point read:
    eq. (30) per indicator and direction over the spall lengths (healthy first)."""
    return {
        "spall_length_mm": [float(a) for a in lengths_mm],
        "last_record": {d: {"smooth": {"relative_change_percent": {k: np.asarray(v) for k, v in c.items()}}} for d, c in changes.items()},
    }


def _constant_measures(table: Mapping[str, Mapping[str, np.ndarray]]) -> dict:
    """`CONSTANT_FORM`'s findings from one point's indicators (healthy, 20 mm): the registry's measures."""
    from ...signal import relative_change

    changes = {d: {k: np.asarray(relative_change(np.asarray(v))) for k, v in t.items()} for d, t in table.items()}
    summary = _point_summary(changes, GLOBAL_LENGTHS_MM)
    return {k: FINDINGS[k].measure(summary) for k in GLOBAL_FINDINGS}


def _span_measures(table) -> dict:
    return {k: float(v) for k, v in span_measures(table).items()}


@dataclasses.dataclass(frozen=True)
class GlobalForm:
    """What each design point of a global study runs, and the findings its indicators carry.

    Attributes:
        name: the form's name (the spec's description names it).
        cases: (speed km/h, spall length mm) of each case of a point.
        findings: the registry keys `measure` returns.
        leading: the assumptions a design over this form varies by default (`design_spec`).
        measure: {"vertical" | "longitudinal": {indicator: (len(cases),)}} -> {key: value}.
        fixed: the spec's [fixed] parameters besides speed and spall (e.g. the scenario).
        settings: the spec's [sweep] settings (duration_s, window_s, the traction periods).
    """

    name: str
    cases: tuple[tuple[float, float], ...]
    findings: tuple[str, ...]
    leading: tuple[str, ...]
    measure: Callable[[Mapping], dict]
    fixed: tuple[tuple[str, object], ...]
    settings: tuple[tuple[str, float], ...]


CONSTANT_FORM = GlobalForm(
    "constant", tuple((GLOBAL_SPEED_KMH, a) for a in GLOBAL_LENGTHS_MM), GLOBAL_FINDINGS, LEADING, _constant_measures, (),
    (("duration_s", GLOBAL_DURATION_S), ("window_s", GLOBAL_WINDOW_S)))
SPAN_FORM = GlobalForm(
    "span", SPAN_CASES, SPAN_FINDINGS, SPAN_LEADING, _span_measures, (("scenario", "traction"),),
    (("duration_s", SPAN_STABLE_S + SPAN_TRACTION_S), ("window_s", SPAN_WINDOW_S),
     ("traction_stable_s", SPAN_STABLE_S), ("traction_time_s", SPAN_TRACTION_S)))
