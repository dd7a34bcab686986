"""The paper's findings (Section 4, docs/paper_comparison.md) as numbers that say by how much
each holds, with the paper's claim as a predicate of stated tolerance.

Each `Finding` reads a study's summary (the dict `reproduce` returns and writes as
summary.json; its numbers come from `railgear_jax.study.reproduce`'s analysis), returns a
scalar or a small vector, and tests it. "About x" in the paper is read as within `ABOUT`
(25 %) of x. A finding whose quantity the study cannot measure (too few spall lengths for a
line, a speed range too narrow for a speed trend) gives nan and the verdict None.

Units: as the keys of the summary say (_percent, _kmh, _db); ratios and R^2 are pure numbers.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from typing import NamedTuple

import jax.numpy as jnp
import numpy as np

from ...signal._registry import PAPER_INDICATORS

#: "About x" in the paper: within this fraction of x.
ABOUT = 0.25
#: A speed trend (#8, #10, #14) is measured only over windows whose mean speeds span at
#: least this factor (the full run: 10-73 km/h; the quick form's 69-74 km/h does not).
MIN_SPEED_SPAN = 2.0
#: #11: the spall raises the sidebands' share of the mesh energy by less than this, dB.
SIDEBAND_SIGNIFICANT_DB = 3.0
#: #12: the high-passed irregular-track RMS within this fraction of the raw smooth-track one.
MATCH_FRACTION = 0.10
#: #5: a line "fits" when its R^2 reaches this.
LINEAR_R2 = 0.98
#: The paper's sizes at the largest spall: the vertical CF change (#3, "about +8 %"), the
#: longitudinal CF change below the vertical one (#6, "about 3 points"), and the bound on the
#: other three indicators' changes (#4, "less than 1 %"), % and points.
PAPER_CF_CHANGE = 8.0
PAPER_LONGITUDINAL_GAP = 3.0
PAPER_OTHERS_BOUND = 1.0
#: The largest spall of the paper's study, mm: the sizes it states (#3, #4, #6) are at this length.
PAPER_LARGEST_MM = 20.0
#: #1: the loss extent "does not widen" when it moves by less than this fraction over the lengths.
NOT_WIDER = 0.10

_NAN = float("nan")
_OTHERS = tuple(k for k in PAPER_INDICATORS if k != "crest_factor")


@dataclasses.dataclass(frozen=True)
class Finding:
    """One finding of the paper, measured.

    Attributes:
        key: registry name. row: its row in docs/paper_comparison.md. figure: the paper's figure.
        claim: the paper's statement. quantity: what `measure` returns (unit, components).
        criterion: the predicate in words, with its tolerance.
        measure: summary dict -> float or (k,) array (nan where not measurable).
        predicate: the value -> whether the claim holds.
    """

    key: str
    row: int
    figure: str
    claim: str
    quantity: str
    criterion: str
    measure: Callable[[dict], float | np.ndarray]
    predicate: Callable[[np.ndarray], bool]

    def holds(self, value) -> bool | None:
        """The predicate of `value`; None where the value is not measurable (nan)."""
        v = np.asarray(value, dtype=float)
        return None if np.any(np.isnan(v)) else bool(self.predicate(v))

    def verdict(self, summary: dict) -> Verdict:
        value = self.measure(summary)
        return Verdict(self.key, value, self.holds(value))


class Verdict(NamedTuple):
    key: str
    value: float | np.ndarray
    holds: bool | None

    @property
    def word(self) -> str:
        return {True: "reproduced", False: "NOT reproduced", None: "not measurable here"}[self.holds]


# ---- readers of the summary ------------------------------------------------------------------


def _last(summary: dict, direction: str = "vertical", track: str = "smooth") -> dict:
    return summary["last_record"][direction][track]


def _change(summary: dict, name: str, direction: str = "vertical", track: str = "smooth") -> np.ndarray:
    """Eq. (30) per spall length (healthy first), %."""
    return np.asarray(_last(summary, direction, track)["relative_change_percent"][name], dtype=float)


def _window(summary: dict, kind: str, direction: str, track: str, name: str) -> dict:
    return summary["per_window"][kind][direction][track][name]


def _speed_span(summary: dict) -> float:
    v = np.asarray(summary["windows"]["mean_speed_kmh"], dtype=float)
    return float(v.max() / v.min()) if v.size else _NAN


def _needs_speed_span(value: float, summary: dict) -> float:
    return value if _speed_span(summary) >= MIN_SPEED_SPAN else _NAN


def _about(target: float) -> Callable[[np.ndarray], bool]:
    return lambda v: bool(abs(float(v) - target) <= ABOUT * abs(target))


def smallest_rise(changes) -> jnp.ndarray:
    """The smallest rise of eq. (30) between neighbouring spall lengths over the paper's four
    indicators, points: `changes` {indicator: (lengths,) eq. (30), healthy first}. Traceable."""
    return jnp.min(jnp.stack([jnp.min(jnp.diff(jnp.asarray(changes[k]))) for k in PAPER_INDICATORS]))


def _smallest_step(summary: dict, direction: str) -> float:
    return float(smallest_rise({k: _change(summary, k, direction) for k in PAPER_INDICATORS}))


def _tvms(summary: dict, study: str, column: str) -> np.ndarray:
    return np.asarray([r[column] for r in summary["tvms"] if r["study"] == study], dtype=float)


# ---- the measures -----------------------------------------------------------------------------


def tvms_shape(summary: dict) -> np.ndarray:
    """#1: [loss at the longest / the shortest spall, extent's spread over the lengths,
    extent at the widest / the narrowest spall, loss growth per mm of depth / per mm of length]."""
    loss_l, ext_l = _tvms(summary, "fig4_length", "max_loss_percent"), _tvms(summary, "fig4_length", "loss_extent_deg")
    ext_w = _tvms(summary, "fig5_width", "loss_extent_deg")
    loss_d, d = _tvms(summary, "fig6_depth", "max_loss_percent"), _tvms(summary, "fig6_depth", "depth_mm")
    length = _tvms(summary, "fig4_length", "length_mm")
    per_mm_length = (loss_l[-1] - loss_l[0]) / (length[-1] - length[0])
    per_mm_depth = (loss_d[-1] - loss_d[0]) / (d[-1] - d[0])
    return np.array([loss_l[-1] / loss_l[0], (ext_l.max() - ext_l.min()) / ext_l.mean(), ext_w[-1] / ext_w[0], per_mm_depth / per_mm_length])


def _at_paper_size(value: float, summary: dict) -> float:
    return value if summary["spall_length_mm"][-1] == PAPER_LARGEST_MM else _NAN


def cf_change_largest(summary: dict) -> float:
    """#3: eq. (30) of the crest factor at 20 mm (last record, smooth, vertical), %; nan when
    the study's largest spall is not the paper's 20 mm."""
    return _at_paper_size(float(_change(summary, "crest_factor")[-1]), summary)


def others_largest(summary: dict) -> float:
    """#4: the largest |eq. (30)| of RMS, kurtosis and variance at 20 mm, %."""
    return _at_paper_size(float(max(abs(_change(summary, k)[-1]) for k in _OTHERS)), summary)


def cf_linearity(summary: dict) -> float:
    """#5: R^2 of a line through the CF change over the spalled lengths (nan for < 3 lengths)."""
    r2 = _last(summary)["linearity_r2"]["crest_factor"]
    return _NAN if r2 is None else float(r2)


def longitudinal_order(summary: dict) -> np.ndarray:
    """#6: [smallest rise of the four longitudinal changes between neighbouring lengths (points),
    longitudinal CF change minus the largest other longitudinal change (points),
    vertical minus longitudinal CF change (points)], the last two at the largest spall."""
    cf_x = _change(summary, "crest_factor", "longitudinal")[-1]
    others = max(_change(summary, k, "longitudinal")[-1] for k in _OTHERS)
    return np.array([_smallest_step(summary, "longitudinal"), cf_x - others, _change(summary, "crest_factor")[-1] - cf_x])


def longitudinal_gap(summary: dict) -> float:
    """#6 (size): vertical minus longitudinal CF change at 20 mm, points."""
    gap = _change(summary, "crest_factor")[-1] - _change(summary, "crest_factor", "longitudinal")[-1]
    return _at_paper_size(float(gap), summary)


def smooth_cf_ordered(summary: dict) -> float:
    """#7: fraction of windows whose CF rises strictly with spall length (smooth, vertical)."""
    return float(_window(summary, "raw", "vertical", "smooth", "crest_factor")["ordered_fraction"])


def cf_speed_slope(summary: dict) -> float:
    """#8: log-log slope of the healthy CF against the window speed (smooth, vertical)."""
    return _needs_speed_span(float(_window(summary, "raw", "vertical", "smooth", "crest_factor")["healthy_loglog_speed_slope"]), summary)


def irregular_cf_ordered(summary: dict) -> float:
    """#9: fraction of windows whose CF rises strictly with spall length on the irregular track."""
    return float(_window(summary, "raw", "vertical", "irregular", "crest_factor")["ordered_fraction"])


def cf_spread_ratio(summary: dict) -> float:
    """#10: the healthy CF's spread (max - min) / mean over the windows, longitudinal / vertical (smooth)."""
    x = _window(summary, "raw", "longitudinal", "smooth", "crest_factor")["healthy_spread"]
    z = _window(summary, "raw", "vertical", "smooth", "crest_factor")["healthy_spread"]
    return _needs_speed_span(float(x / z), summary)


def sideband_change_db(summary: dict) -> float:
    """#11: 10 log10 of the sideband-to-mesh energy ratio, largest spall over healthy
    (pinion-order spectrum of the last record, smooth track), dB."""
    s = summary["spectrogram"]["order_spectrum_last_record"]["smooth"]["sideband_to_mesh"]
    return float(10.0 * math.log10(s[-1] / s[0]))


def highpass_match(summary: dict) -> float:
    """#12: the largest |ratio - 1| of the high-passed irregular to the raw smooth RMS over the
    windows where the mesh clears the cut-off (nan: none does)."""
    r = np.asarray(summary["time_histories"]["rms_ratio_highpass_irregular_to_raw_smooth"], dtype=float)
    above = np.asarray(summary["windows"]["mesh_above_cutoff"], dtype=bool)
    return float(np.max(np.abs(r[above] - 1.0))) if above.any() else _NAN


def highpass_rms_margin(summary: dict) -> float:
    """#13: the ordering margin of the high-passed RMS (irregular track, vertical): the smallest
    rise between neighbouring spall lengths over the windows where the mesh clears the cut-off,
    % of the healthy RMS (negative: some window misorders)."""
    v = np.asarray(_window(summary, "highpass", "vertical", "irregular", "rms")["values"], dtype=float)
    above = np.asarray(summary["windows"]["mesh_above_cutoff"], dtype=bool)
    if not above.any():
        return _NAN
    v = v[:, above]
    return float(np.min(100.0 * np.diff(v, axis=0) / v[0]))


def highpass_speed_ratio(summary: dict) -> float:
    """#14: the healthy RMS's spread over the windows above the cut-off, high-passed / raw
    (irregular track, vertical)."""
    f = summary["filtered_indicators"]["rms"]
    return _needs_speed_span(float(f["highpass_spread_mesh_above_cutoff"] / f["raw_spread_mesh_above_cutoff"]), summary)


# ---- the registry -----------------------------------------------------------------------------

FINDINGS: dict[str, Finding] = {
    f.key: f
    for f in (
        Finding("tvms_shape", 1, "Figs. 4-6", "spall length deepens the TVMS loss without widening it; width widens it; depth deepens it less than length",
                "[loss ratio longest/shortest length, extent spread over lengths, extent ratio widest/narrowest, depth/length loss growth per mm]",
                f"loss ratio > 1, extent spread < {NOT_WIDER:g}, extent ratio > 1, depth/length growth < 1",
                tvms_shape, lambda v: bool(v[0] > 1 and v[1] < NOT_WIDER and v[2] > 1 and v[3] < 1)),
        Finding("indicators_monotonic", 2, "Fig. 8", "all four indicators rise monotonically with spall length",
                "smallest rise of eq. (30) between neighbouring lengths over the four indicators, percentage points",
                "> 0", lambda s: _smallest_step(s, "vertical"), lambda v: bool(v > 0)),
        Finding("cf_change_20mm", 3, "Fig. 8", "the crest factor is the most sensitive, about +8 % at 20 mm",
                "eq. (30) of the vertical CF at 20 mm, %", f"within {ABOUT:.0%} of +{PAPER_CF_CHANGE:g} % (6 to 10 %)",
                cf_change_largest, _about(PAPER_CF_CHANGE)),
        Finding("others_below_1pct", 4, "Fig. 8", "RMS, kurtosis and variance change by less than 1 % at 20 mm",
                "largest abs. eq. (30) of RMS, kurtosis, variance at 20 mm, %", f"< {PAPER_OTHERS_BOUND:g} %",
                others_largest, lambda v: bool(v < PAPER_OTHERS_BOUND)),
        Finding("cf_linear_in_length", 5, "Fig. 8", "the crest factor grows linearly with spall length once the fault exists",
                "R^2 of a line through the CF change over the spalled lengths", f">= {LINEAR_R2:g}",
                cf_linearity, lambda v: bool(v >= LINEAR_R2)),
        Finding("longitudinal_order", 6, "Fig. 10", "longitudinally the same monotonicity, the crest factor still the most sensitive and below the vertical one",
                "[smallest longitudinal rise, CF minus largest other change, vertical minus longitudinal CF change], points",
                "all three > 0", longitudinal_order, lambda v: bool(np.all(v > 0))),
        Finding("longitudinal_gap", 6, "Fig. 10", "the longitudinal CF change is about 3 points below the vertical one",
                "vertical minus longitudinal CF change at 20 mm, points", f"within {ABOUT:.0%} of {PAPER_LONGITUDINAL_GAP:g} (2.25 to 3.75)",
                longitudinal_gap, _about(PAPER_LONGITUDINAL_GAP)),
        Finding("smooth_cf_orders_windows", 7, "Fig. 9a", "on a smooth track the CF every 2 s orders the severities in every window",
                "fraction of windows with the CF strictly rising with length", "= 1", smooth_cf_ordered, lambda v: bool(v == 1.0)),
        Finding("cf_speed_slope", 8, "Fig. 9a", "the CF is lower at low speeds than at high speeds",
                f"log-log slope of the healthy CF against speed (windows spanning >= {MIN_SPEED_SPAN:g}x in speed)", "> 0",
                cf_speed_slope, lambda v: bool(v > 0)),
        Finding("irregular_cf_disordered", 9, "Figs. 9b/11b", "track irregularity makes the CF disordered",
                "fraction of windows with the CF strictly rising with length, irregular track", "<= 0.5",
                irregular_cf_ordered, lambda v: bool(v <= 0.5)),
        Finding("longitudinal_cf_oscillates_more", 10, "Fig. 11a", "the longitudinal CF oscillates more with speed than the vertical one",
                "healthy CF spread (max-min)/mean over the windows, longitudinal / vertical", "> 1",
                cf_spread_ratio, lambda v: bool(v > 1.0)),
        Finding("no_sidebands", 11, "Fig. 12", "no significant sidebands: the spall does not modulate the mesh",
                "sideband-to-mesh energy of the largest spall over the healthy one, dB", f"< {SIDEBAND_SIGNIFICANT_DB:g} dB",
                sideband_change_db, lambda v: bool(v < SIDEBAND_SIGNIFICANT_DB)),
        Finding("highpass_matches_smooth", 12, "Fig. 13", "late in the run the high-passed irregular-track signal matches the raw smooth-track one",
                "largest abs(RMS ratio - 1) over the windows above the cut-off", f"<= {MATCH_FRACTION:g}",
                highpass_match, lambda v: bool(v <= MATCH_FRACTION)),
        Finding("highpass_rms_orders", 13, "Fig. 14", "after high-pass filtering, RMS (and variance) classify the severities",
                "smallest rise of the high-passed RMS between neighbouring lengths over the windows above the cut-off, % of healthy",
                "> 0", highpass_rms_margin, lambda v: bool(v > 0)),
        Finding("highpass_loses_speed_dependence", 14, "Fig. 14", "the filtered indicators lose their speed dependence",
                "healthy RMS spread over the windows above the cut-off, high-passed / raw", "<= 0.5",
                highpass_speed_ratio, lambda v: bool(v <= 0.5)),
    )
}


def evaluate(summary: dict) -> dict[str, Verdict]:
    """Every finding's verdict on a study's summary: {key: Verdict(key, value, holds)}."""
    return {k: f.verdict(summary) for k, f in FINDINGS.items()}


def _fmt(value) -> str:
    v = np.atleast_1d(np.asarray(value, dtype=float))
    return ", ".join("n/a" if np.isnan(x) else f"{x:+.4g}" for x in v)


def findings_table(summary: dict) -> str:
    """The verdicts as a Markdown table: row, figure, claim, measured value, criterion, verdict."""
    rows = ["| # | figure | paper | measured | criterion | verdict |", "| --- | --- | --- | --- | --- | --- |"]
    for k, v in evaluate(summary).items():
        f = FINDINGS[k]
        rows.append(f"| {f.row} | {f.figure} | {f.claim} | {f.quantity}: {_fmt(v.value)} | {f.criterion} | {v.word} |")
    return "\n".join(rows)


def to_json(summary: dict) -> dict:
    """The verdicts as JSON-ready data (summary.json's "findings")."""
    out = {}
    for k, v in evaluate(summary).items():
        f = FINDINGS[k]
        val = np.asarray(v.value, dtype=float)
        out[k] = {"row": f.row, "claim": f.claim, "quantity": f.quantity, "criterion": f.criterion,
                  "value": val.tolist(), "holds": v.holds}
    return out
