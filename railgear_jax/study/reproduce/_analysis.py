"""Stage 3 of the study: the numbers behind Figs. 8-14, as small typed results.

Every function takes the arrays of `signals.nc` (dims track, spall_length_mm, time) and
returns one result; `analyse` composes them into an `Analysis`, whose `summary()` is the
JSON layout of summary.json. The indicators are the paper's four (`PAPER_INDICATORS`,
population moments, non-excess kurtosis, CF = max|x| / RMS), computed by the functions of
the indicator registry; relative changes are eq. (30) against spall length 0 on the same
track. SI units; `_kmh`, `_mm`, `_percent`, `_db` in a key say otherwise.
"""

from __future__ import annotations

import dataclasses
from typing import NamedTuple

import numpy as np

from ..._units import KMH
from ...signal._indicators import paper_indicators, relative_change
from ...signal._registry import INDICATORS, PAPER_INDICATORS
from ...vehicle import mesh_frequency
from ._config import DIRECTIONS, TRACKS, StudyConfig

#: Windows count as "mesh above the cut-off" when their mean mesh frequency is at least this
#: multiple of the high-pass cut-off (`ASSUMPTIONS['highpass_cutoff']`): there the filter keeps the
#: gear's own vibration and removes only what lies below; below it, it removes the mesh
#: fundamental itself.
CUTOFF_MARGIN = 1.25
#: Spectrogram bins within this distance of a mesh harmonic are not "off the mesh lines", Hz
#: (a frame of 0.1 s resolves 10 Hz; the speed changes f_m by < 10 Hz within a frame).
MESH_LINE_HALF_WIDTH_HZ = 30.0
#: Mesh harmonics 1..N left out of the off-mesh energy.
MESH_HARMONICS_EXCLUDED = 5
#: Frequency bands of the off-mesh energy, Hz (the last one ends at Nyquist).
OFF_MESH_BANDS_HZ: tuple[tuple[float, float | None], ...] = ((100.0, 400.0), (400.0, 1000.0), (1000.0, 2000.0), (2000.0, None))
#: Bins compared between two spectrograms: amplitude within this fraction of the frame's peak
#: (1e-2: 40 dB), so that the level difference is not the ratio of two noise floors.
VISIBLE_FRACTION = 1e-2
#: Mesh harmonics and sidebands (+-1..N pinion orders) of the order spectrum.
ORDER_HARMONICS = 3
ORDER_SIDEBANDS = 3


def indicators(x) -> dict[str, np.ndarray]:
    """The paper's indicators of x (..., n) over its last axis (`paper_indicators`): {name: (...)}."""
    return {k: np.asarray(v) for k, v in paper_indicators(x).items()}


def change_percent(values: np.ndarray) -> np.ndarray:
    """Eq. (30) along axis 0 (the spall lengths, healthy first): `relative_change`."""
    return np.asarray(relative_change(values))


# ---- scalar statistics -----------------------------------------------------------------------


def loglog_slope(values: np.ndarray, speeds: np.ndarray) -> float:
    """Least-squares slope of ln(values) against ln(speeds) (the exponent of a power law); nan for < 3 points."""
    if values.size < 3:
        return float("nan")
    return float(np.polyfit(np.log(speeds), np.log(values), 1)[0])


def spread(values: np.ndarray) -> float:
    """How much a quantity moves over the windows: (max - min) / mean; nan for none."""
    return float((values.max() - values.min()) / values.mean()) if values.size else float("nan")


def monotonic(values: np.ndarray) -> bool:
    """Strictly increasing along the spall lengths."""
    return bool(np.all(np.diff(values) > 0))


def linearity_r2(lengths: np.ndarray, values: np.ndarray) -> float:
    """R^2 of a straight line fitted to values(lengths) over the spalled cases (length > 0); nan for < 3."""
    m = lengths > 0
    if m.sum() < 3:
        return float("nan")
    p = np.polyfit(lengths[m], values[m], 1)
    res = values[m] - np.polyval(p, lengths[m])
    tot = values[m] - values[m].mean()
    return float(1.0 - (res @ res) / (tot @ tot)) if tot @ tot > 0 else float("nan")


def ordering_fraction(ind: np.ndarray) -> float:
    """Fraction of windows in which the indicator rises strictly with spall length: ind (lengths, windows)."""
    if ind.shape[-1] == 0:
        return float("nan")
    return float(np.mean(np.all(np.diff(ind, axis=0) > 0, axis=0)))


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
    def of(cls, x: np.ndarray, lengths_mm: np.ndarray) -> "RecordIndicators":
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
            "linearity_r2": {k: linearity_r2(self.lengths_mm, v) for k, v in self.change_percent.items()},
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

    def stats(self, kind: str, direction: str, track: str, name: str) -> "WindowStats":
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
    def of(cls, v: np.ndarray, speed: np.ndarray, above: np.ndarray) -> "WindowStats":
        """v (lengths, W); speed (W,) the healthy case's mean window speed; above (W,) bool."""
        h = v[0]
        return cls(
            v,
            change_percent(v),
            ordering_fraction(v),
            loglog_slope(h, speed),
            float(h.max() / h.min()),
            spread(h),
            loglog_slope(h[above], speed[above]),
            spread(h[above]),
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


# ---- Fig. 12: spectrogram, order spectrum, off-mesh energy -------------------------------------


def pinion_angle(distance: np.ndarray, creep: np.ndarray, fs: float, vehicle) -> np.ndarray:
    """Rolling angle of the first drive's pinion, rad, (..., n), from distance s (m) and creep (m/s).

    The wheel turns by (x_w + integral of v_slip dt) / r_w, v_slip = r_w beta_w' - x_w', and
    the pinion by z_g / z_p times that (the drive train's torsional deflections are
    micro-radians). x_w = s to within the suspension's micrometres. The creep matters: under
    full traction it is about 0.4 % of the speed, which over 90 revolutions moves mesh
    order 22 by 8 bins of the order spectrum.
    """
    slip = np.concatenate([np.zeros(creep.shape[:-1] + (1,)), np.cumsum(0.5 * (creep[..., 1:] + creep[..., :-1]), axis=-1) / fs], axis=-1)
    return (distance + slip) * float(vehicle.ratio) / float(vehicle.wheel_radius)


class SidebandSummary(NamedTuple):
    """Order-spectrum energies of the last record per case, (m/s^2)^2.

    mesh_energy, sideband_energy: (cases, ORDER_HARMONICS) (sidebands summed over
    +-1..ORDER_SIDEBANDS); sideband_to_mesh (cases,); difference_energy_fraction (cases,):
    what the spall adds (case minus the first case) over the first case's energy.
    """

    revolutions: int
    difference_energy_fraction: np.ndarray
    total_energy: np.ndarray
    mesh_energy: np.ndarray
    sideband_energy: np.ndarray
    sideband_to_mesh: np.ndarray

    def to_json(self) -> dict:
        return {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in self._asdict().items()}


def sideband_summary(acc: np.ndarray, theta: np.ndarray, fs: float, seconds: float, config: StudyConfig, vehicle) -> SidebandSummary:
    """Mesh and sideband energies in the pinion-order spectrum of the last `seconds`.

    The record is resampled at `samples_per_rev` samples per pinion revolution over the whole
    revolutions it holds (`pinion_angle`), so the mesh orders z_p k and their sidebands
    z_p k +- j (once per pinion revolution, where the spalled tooth meshes) fall exactly on
    bins, whatever the speed does.

    Args:
        acc: (cases, n) accelerations, m/s^2; theta: (cases, n) pinion angle, rad.
    """
    from ...signal._order_tracking import resample_to_angle, revolutions_available
    from ...signal._spectra import MeshComponents, sideband_energy

    m = int(round(seconds * fs))
    theta = np.asarray(theta[..., -m:])
    n_revs = revolutions_available(theta)
    _, resampled = resample_to_angle(acc[..., -m:], theta, config.samples_per_rev, n_revs)
    comps = MeshComponents.from_teeth(vehicle.gear.pinion_teeth, shaft=1.0, n_harmonics=ORDER_HARMONICS, n_sidebands=ORDER_SIDEBANDS)
    e = np.asarray(sideband_energy(resampled, float(config.samples_per_rev), comps))  # (cases, K, 2N+1)
    mesh = e[..., ORDER_SIDEBANDS]
    side = e.sum(axis=-1) - mesh
    resampled = np.asarray(resampled)
    diff = resampled - resampled[:1]
    return SidebandSummary(
        int(n_revs),
        np.mean(diff**2, axis=-1) / np.mean(resampled[:1] ** 2, axis=-1),
        np.mean(resampled**2, axis=-1),
        mesh,
        side,
        side.sum(-1) / mesh.sum(-1),
    )


class OffMeshEnergy(NamedTuple):
    """Spectrogram energy away from the mesh lines: energy (cases, stages, bands) sums of amp^2, (m/s^2)^2."""

    bands_hz: list[tuple[float, float]]
    stages_s: list[tuple[float, float]]
    energy: np.ndarray

    @property
    def ratio_db(self) -> np.ndarray:
        """10 log10 of each case's energy over the first case's."""
        return 10 * np.log10(self.energy / self.energy[:1])

    def to_json(self) -> dict:
        return {"bands_hz": self.bands_hz, "stages_s": self.stages_s, "energy": self.energy.tolist(), "ratio_db": self.ratio_db.tolist()}


def off_mesh_energy(times, freqs, amp, speed, fs: float, config: StudyConfig, vehicle) -> OffMeshEnergy:
    """Spectrogram energy away from the mesh lines, per frequency band and stage of the run.

    Bins within MESH_LINE_HALF_WIDTH_HZ of the mesh harmonics 1..MESH_HARMONICS_EXCLUDED (f_m
    from the speed of each frame) are left out, so what remains is what a spall would add
    besides sidebands: the natural frequencies it excites (the paper's explanation of Fig. 12).
    Stages: the stable period, the first and the second half of the traction.

    Args:
        times (frames,), freqs (m,): the spectrogram's axes (s, Hz); amp (cases, frames, m)
        in m/s^2; speed (n,) the run's speed in m/s at fs.
    """
    v = np.interp(times, np.arange(speed.size) / fs, speed)
    f_mesh = np.asarray(mesh_frequency(vehicle, v))
    off = np.ones((times.size, freqs.size), bool)
    for k in range(1, MESH_HARMONICS_EXCLUDED + 1):
        off &= np.abs(freqs[None, :] - k * f_mesh[:, None]) > MESH_LINE_HALF_WIDTH_HZ
    bands = [(lo, fs / 2 if hi is None else hi) for lo, hi in OFF_MESH_BANDS_HZ]
    mid = config.stable_time + config.traction_time / 2
    stages = [(0.0, config.stable_time), (config.stable_time, mid), (mid, config.duration)]
    energy = np.zeros((amp.shape[0], len(stages), len(bands)))
    for si, (t0, t1) in enumerate(stages):
        rows = (times >= t0) & (times < t1)
        for bi, (f0, f1) in enumerate(bands):
            cols = (freqs >= f0) & (freqs < f1)
            energy[:, si, bi] = np.sum(amp[:, rows][:, :, cols] ** 2 * off[np.ix_(rows, cols)], axis=(1, 2))
    return OffMeshEnergy(bands, stages, energy)


@dataclasses.dataclass(frozen=True)
class SpectrogramResult:
    """Fig. 12: STFT of the healthy and the largest spall (smooth track, vertical), and what it shows.

    times (frames,) s, freqs (m,) Hz, amp (2, frames, m) m/s^2; level differences in dB over
    the visible bins; order spectra per track; off-mesh energy.
    """

    frame_s: float
    hop_s: float
    compared_mm: tuple[float, float]
    times: np.ndarray
    freqs: np.ndarray
    amp: np.ndarray
    median_abs_db: float
    p95_abs_db: float
    order_spectrum: dict[str, SidebandSummary]
    off_mesh: OffMeshEnergy

    def to_json(self) -> dict:
        return {
            "frame_s": self.frame_s,
            "hop_s": self.hop_s,
            "compared_mm": list(self.compared_mm),
            "level_difference_db": {
                "median_abs": self.median_abs_db,
                "p95_abs": self.p95_abs_db,
                "note": f"20 log10(|Z_spalled| / |Z_healthy|) over the bins within {-20 * np.log10(VISIBLE_FRACTION):g} dB of each healthy frame's peak",
            },
            "order_spectrum_last_record": {k: v.to_json() for k, v in self.order_spectrum.items()},
            "off_mesh_energy": self.off_mesh.to_json(),
        }


def spectrogram_result(raw_z, distance, creep, speed, lengths_mm, fs: float, config: StudyConfig, vehicle) -> SpectrogramResult:
    """raw_z, distance, creep, speed: (tracks, lengths, n)."""
    from ...signal._spectra import spectrogram

    pair = np.array([0, len(lengths_mm) - 1])
    times, freqs, amp = (np.asarray(a) for a in spectrogram(raw_z[0][pair], fs, config.stft_window_s, config.stft_hop_s))
    ratio_db = 20 * np.log10(amp[1] / amp[0])
    visible = amp[0] >= VISIBLE_FRACTION * amp[0].max(axis=-1, keepdims=True)
    theta = pinion_angle(distance, creep, fs, vehicle)
    return SpectrogramResult(
        float(config.stft_window_s),
        float(config.stft_hop_s),
        (float(lengths_mm[0]), float(lengths_mm[-1])),
        times,
        freqs,
        amp,
        float(np.median(np.abs(ratio_db[visible]))),
        float(np.percentile(np.abs(ratio_db[visible]), 95)),
        {tr: sideband_summary(raw_z[ti][pair], theta[ti][pair], fs, config.last_s, config, vehicle) for ti, tr in enumerate(TRACKS)},
        off_mesh_energy(times, freqs, amp, speed[0, 0], fs, config, vehicle),
    )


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


# ---- all of it -------------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class Analysis:
    """Everything stage 3 computes from signals.nc; `summary()` is its JSON form."""

    fs: float
    lengths_mm: np.ndarray
    status: np.ndarray
    speed: np.ndarray
    raw: dict[str, np.ndarray]
    filtered: dict[str, np.ndarray]
    last: LastRecord
    windows: WindowIndicators
    spectrogram: SpectrogramResult
    fig13: TimeHistories

    def summary(self) -> dict:
        return {
            "sample_rate_hz": self.fs,
            "spall_length_mm": self.lengths_mm.tolist(),
            "status": self.status.tolist(),
            "final_speed_kmh": (self.speed[..., -1] / KMH).tolist(),
            "windows": self.windows.to_json(),
            "last_record": self.last.to_json(),
            "per_window": self.windows.stats_json(),
            "spectrogram": self.spectrogram.to_json(),
            "time_histories": self.fig13.to_json(),
            "filtered_indicators": filtered_findings(self.windows),
        }


def analyse(sig, config: StudyConfig, vehicle=None) -> Analysis:
    """Stage 3: the numbers of Figs. 8-14 from `run_simulations`' Dataset `sig`.

    vehicle: the simulated `Vehicle` (default `Vehicle()`), for the mesh frequency and the
    pinion angle.
    """
    import jax

    from ...signal._filters import ButterworthFilter
    from ...vehicle._vehicle import Vehicle

    vehicle = Vehicle() if vehicle is None else vehicle
    fs = float(sig.attrs["sample_rate_hz"])
    lengths = np.asarray(sig.spall_length_mm.values)
    hp = ButterworthFilter.paper_highpass(fs)
    raw = {d: np.asarray(sig[v].values) for d, v in DIRECTIONS.items()}  # (tracks, lengths, n)
    filtered = {d: np.asarray(jax.jit(hp.__call__)(x)) for d, x in raw.items()}
    speed = np.asarray(sig.speed.values)
    return Analysis(
        fs=fs,
        lengths_mm=lengths,
        status=np.asarray(sig.status.values),
        speed=speed,
        raw=raw,
        filtered=filtered,
        last=last_record(raw, speed, lengths, fs, config.last_s),
        windows=window_indicators(raw, filtered, speed, fs, config, vehicle, hp.cutoff_hz),
        spectrogram=spectrogram_result(raw["vertical"], np.asarray(sig.distance.values), np.asarray(sig.creep.values), speed, lengths, fs, config, vehicle),
        fig13=time_histories(raw["vertical"], filtered["vertical"], lengths, fs, config),
    )
