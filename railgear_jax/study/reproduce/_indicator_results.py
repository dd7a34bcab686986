"""Figs. 8-11, 13 and 14 of the study: the indicators of the last record and of every window.

Arrays are those of `signals.nc` (dims track, spall_length_mm, time). SI units; `_kmh`,
`_mm`, `_percent` in a key say otherwise.
"""

from __future__ import annotations

import dataclasses
from typing import NamedTuple

import numpy as np

from ..._units import KMH
from ...signal._registry import INDICATORS, PAPER_INDICATORS
from ...vehicle import mesh_frequency
from ._config import DIRECTIONS, TRACKS, StudyConfig
from ._statistics import (
    change_percent,
    indicators,
    linearity_r2,
    loglog_slope,
    monotonic,
    ordering_fraction,
    spread,
)

#: Windows count as "mesh above the cut-off" when their mean mesh frequency is at least this
#: multiple of the high-pass cut-off (`ASSUMPTIONS['highpass_cutoff']`): there the filter keeps the
#: gear's own vibration and removes only what lies below; below it, it removes the mesh
#: fundamental itself.
CUTOFF_MARGIN = 1.25


# ---- Figs. 8 and 10: the last record -----------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class RecordIndicators:
    """The paper's indicators of one record per spall length, and eq. (30).

    values, change_percent: {indicator: (lengths,)}; lengths_mm: (lengths,).
    """

    lengths_mm: np.ndarray
    values: dict[str, np.ndarray]
    change_percent: dict[str, np.ndarray]

    @classmethod
    def of(cls, x: np.ndarray, lengths_mm: np.ndarray) -> RecordIndicators:
        """x: (lengths, n) records."""
        v = indicators(x)
        return cls(np.asarray(lengths_mm), v, {k: change_percent(a) for k, a in v.items()})

    def largest_change(self, name: str) -> float:
        """Eq. (30) of the largest spall, %."""
        return float(self.change_percent[name][-1])

    def to_json(self) -> dict:
        return {
            "values": {k: v.tolist() for k, v in self.values.items()},
            "relative_change_percent": {k: v.tolist() for k, v in self.change_percent.items()},
            "monotonic": {k: monotonic(v) for k, v in self.values.items()},
            "linearity_r2": {k: float(linearity_r2(self.lengths_mm, v)) for k, v in self.change_percent.items()},
            "max_length_change_percent": {k: self.largest_change(k) for k in self.values},
        }


@dataclasses.dataclass(frozen=True)
class LastRecord:
    """Figs. 8 and 10: the last `seconds` of the run; by[direction][track] -> RecordIndicators."""

    seconds: float
    speed_kmh: tuple[float, float]
    by: dict[str, dict[str, RecordIndicators]]

    def to_json(self) -> dict:
        return {"seconds": self.seconds, "speed_kmh": list(self.speed_kmh), **{d: {t: r.to_json() for t, r in v.items()} for d, v in self.by.items()}}


def last_record(raw: dict[str, np.ndarray], speed: np.ndarray, lengths_mm: np.ndarray, fs: float, seconds: float) -> LastRecord:
    """Indicators of the last `seconds` (rounded to samples) of every direction and track.

    raw: {direction: (tracks, lengths, n)} m/s^2; speed (tracks, lengths, n) m/s.
    """
    m = int(round(seconds * fs))
    by = {d: {tr: RecordIndicators.of(x[ti, :, -m:], lengths_mm) for ti, tr in enumerate(TRACKS)} for d, x in raw.items()}
    return LastRecord(float(seconds), (float(speed[0, 0, -m] / KMH), float(speed[0, 0, -1] / KMH)), by)


# ---- Figs. 9, 11, 14: indicators per window ----------------------------------------------------


@dataclasses.dataclass(frozen=True)
class WindowIndicators:
    """The indicators every `window_s` through the run (windows aligned to its end).

    centres_s (W,); mean_speed (tracks, lengths, W) m/s; mesh_frequency_hz (tracks, W) of the
    healthy case; above_cutoff (tracks, W): the mesh frequency clears CUTOFF_MARGIN x the
    high-pass cut-off; values[kind][direction][indicator] (tracks, lengths, W), kind "raw"
    or "highpass".
    """

    window_s: float
    centres_s: np.ndarray
    mean_speed: np.ndarray
    mesh_frequency_hz: np.ndarray
    above_cutoff: np.ndarray
    values: dict[str, dict[str, dict[str, np.ndarray]]]

    def stats(self, kind: str, direction: str, track: str, name: str) -> WindowStats:
        ti = TRACKS.index(track)
        return WindowStats.of(self.values[kind][direction][name][ti], self.mean_speed[ti, 0], self.above_cutoff[ti])

    def to_json(self) -> dict:
        return {
            "window_s": self.window_s,
            "centre_time_s": self.centres_s.tolist(),
            "mean_speed_kmh": (self.mean_speed[0, 0] / KMH).tolist(),
            "mesh_frequency_hz": self.mesh_frequency_hz[0].tolist(),
            "mesh_above_cutoff": self.above_cutoff[0].tolist(),
        }

    def stats_json(self) -> dict:
        return {
            kind: {d: {tr: {k: self.stats(kind, d, tr, k).to_json() for k in v} for tr in TRACKS} for d, v in by_d.items()}
            for kind, by_d in self.values.items()
        }


class WindowStats(NamedTuple):
    """One indicator per window on one track: values (lengths, W), and what the paper reads of them."""

    values: np.ndarray
    change_percent: np.ndarray
    ordered_fraction: float
    healthy_loglog_speed_slope: float
    healthy_max_over_min: float
    healthy_spread: float
    healthy_loglog_speed_slope_mesh_above_cutoff: float
    healthy_spread_mesh_above_cutoff: float
    ordered_fraction_mesh_above_cutoff: float

    @classmethod
    def of(cls, v: np.ndarray, speed: np.ndarray, above: np.ndarray) -> WindowStats:
        """v (lengths, W); speed (W,) the healthy case's mean window speed; above (W,) bool."""
        h = v[0]
        return cls(
            v,
            change_percent(v),
            ordering_fraction(v),
            float(loglog_slope(h, speed)),
            float(h.max() / h.min()),
            float(spread(h)),
            float(loglog_slope(h[above], speed[above])),
            float(spread(h[above])),
            ordering_fraction(v[:, above]),
        )

    def to_json(self) -> dict:
        d = self._asdict()
        rel = d.pop("change_percent")
        return {
            **{k: (x.tolist() if isinstance(x, np.ndarray) else x) for k, x in d.items()},
            "relative_change_percent": rel.tolist(),
            "max_length_change_percent_mean": float(rel[-1].mean()),
            "max_length_change_percent_min": float(rel[-1].min()),
            "max_length_change_percent_max": float(rel[-1].max()),
        }


def window_indicators(raw, filtered, speed, fs: float, config: StudyConfig, vehicle, cutoff_hz: float) -> WindowIndicators:
    """Indicators of the raw and the high-passed signals every `config.window_s` from `skip_s` on."""
    from ...signal._indicators import Windows

    skip = int(round(config.skip_s * fs))
    win = Windows.from_seconds(fs, config.window_s, from_end=True)
    centres = win.centre_times(speed.shape[-1] - skip, fs, t0=skip / fs)
    wspeed = np.asarray(win(speed[..., skip:])).mean(axis=-1)  # (tracks, lengths, W)
    f_mesh = np.asarray(mesh_frequency(vehicle, wspeed[:, 0]))  # (tracks, W)
    values = {kind: {d: indicators(win(src[d][..., skip:])) for d in DIRECTIONS} for kind, src in (("raw", raw), ("highpass", filtered))}
    return WindowIndicators(float(config.window_s), centres, wspeed, f_mesh, f_mesh >= CUTOFF_MARGIN * cutoff_hz, values)


# ---- Fig. 13: time histories ---------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class TimeHistories:
    """Fig. 13: one spall length's raw smooth, raw irregular and high-passed irregular vertical signal.

    traces {name: (n,)} m/s^2; window_rms {name: (W,)}.
    """

    spall_length_mm: float
    traces: dict[str, np.ndarray]
    window_rms: dict[str, np.ndarray]

    def to_json(self) -> dict:
        return {
            "spall_length_mm": self.spall_length_mm,
            "window_rms": {k: v.tolist() for k, v in self.window_rms.items()},
            # the paper: the filtered signal "is consistent with the raw signal without a track
            # spectrum in the later stage"; the phase of the mesh vibration drifts between the
            # two runs (the track changes the wheel's creep), so levels, not samples, are compared
            "rms_ratio_highpass_irregular_to_raw_smooth": (self.window_rms["highpass_irregular"] / self.window_rms["raw_smooth"]).tolist(),
            "peak_abs": {k: float(np.max(np.abs(v))) for k, v in self.traces.items()},
        }


def time_histories(raw_z, filtered_z, lengths_mm, fs: float, config: StudyConfig) -> TimeHistories:
    from ...signal._indicators import Windows

    i = int(np.flatnonzero(lengths_mm == config.fig13_length_mm)[0])
    traces = {"raw_smooth": raw_z[0, i], "raw_irregular": raw_z[1, i], "highpass_irregular": filtered_z[1, i]}
    skip = int(round(config.skip_s * fs))
    win = Windows.from_seconds(fs, config.window_s, from_end=True)
    rms = INDICATORS["rms"].fn
    return TimeHistories(float(config.fig13_length_mm), traces, {k: np.asarray(rms(win(v[skip:]))) for k, v in traces.items()})


def filtered_findings(windows: WindowIndicators) -> dict[str, dict[str, float]]:
    """Fig. 14's findings as numbers (irregular track, vertical): the healthy case's speed
    dependence raw vs high-passed, and how well each orders the spall lengths."""
    out = {}
    for k in PAPER_INDICATORS:
        r = windows.stats("raw", "vertical", "irregular", k)
        h = windows.stats("highpass", "vertical", "irregular", k)
        out[k] = {
            "raw_loglog_speed_slope": r.healthy_loglog_speed_slope,
            "highpass_loglog_speed_slope": h.healthy_loglog_speed_slope,
            "raw_max_over_min": r.healthy_max_over_min,
            "highpass_max_over_min": h.healthy_max_over_min,
            "raw_spread_mesh_above_cutoff": r.healthy_spread_mesh_above_cutoff,
            "highpass_spread_mesh_above_cutoff": h.healthy_spread_mesh_above_cutoff,
            "raw_loglog_speed_slope_mesh_above_cutoff": r.healthy_loglog_speed_slope_mesh_above_cutoff,
            "highpass_loglog_speed_slope_mesh_above_cutoff": h.healthy_loglog_speed_slope_mesh_above_cutoff,
            "raw_ordered_fraction": r.ordered_fraction,
            "highpass_ordered_fraction": h.ordered_fraction,
            "highpass_max_length_change_percent_mean": float(h.change_percent[-1].mean()),
        }
    return out

