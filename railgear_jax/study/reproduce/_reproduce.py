"""The paper's Section 4 study in one call: Figs. 4-6 and 8-14, their data and `summary.json`.

`reproduce(out, config)` runs three stages, each writing its files into `out`:

1. **tvms** — Figs. 4-6 (TVMS against spall length, width, depth) by `_tvms_study.run_study`.
2. **simulation** — the paper's traction run (10 km/h, stable period, full traction) for
   every spall length of `config.lengths_mm` (width = depth = 4 mm, pinion tooth 0 of the
   first drive, wheelset 1) on a smooth track and on the irregular one, as **one** batched
   `simulate` call (2 x len(lengths) cases, vmapped: the cases advance in lockstep and share
   one compiled program; on the 2-core CPU 12 cases in lockstep took about 1.1x the wall time
   of 6, since the per-step overhead is shared). The solver and step are `simulate`'s
   defaults (recorded in summary.json). Written to `signals.nc`: the first gearbox
   housing's vertical and longitudinal accelerations, the speed, the distance and
   wheelset 1's creep velocity (for its rolling angle); dims track, spall_length_mm, time.
3. **analysis** — indicators, filter, spectrogram, order spectrum; the figures:

   ====================  ==========================================================  ==========
   file                  content (paper)                                             data
   ====================  ==========================================================  ==========
   fig8_vertical_...     RMS, kurtosis, CF, VAR, eq. (30) change vs length, last      .csv
                         `last_s` s, smooth track, vertical (Fig. 8)
   fig9_cf_vertical      CF every `window_s` s through the run, smooth / irregular    .csv
                         (Fig. 9 a/b)
   fig10_longitudinal..  as Fig. 8, longitudinal (Fig. 10)                            .csv
   fig11_cf_longit...    as Fig. 9, longitudinal (Fig. 11)                            .csv
   fig12_spectrograms    healthy vs the largest spall, smooth track (Fig. 12)         .nc
   fig13_time_histories  raw smooth, raw irregular, 350 Hz high-passed irregular       .nc
                         (Fig. 13)
   fig14_filtered_...    the four indicators of the high-passed irregular-track        .csv
                         signal every `window_s` s (Fig. 14)
   ====================  ==========================================================  ==========

   and `summary.json`: every number behind the figures, plus the derived findings the
   paper states (monotonicity, linearity, speed dependence, sideband energies).

A finished stage is not redone: `stages.json` records each stage with a fingerprint of the
configuration it ran with, and a stage whose files are present with the same fingerprint is
loaded instead of recomputed (`force=True` redoes everything). An interrupted run therefore
resumes after the last finished stage (the simulation is one stage: it is the long one).

Irregular track. One sample of `config.track` (seed `config.seed`) under every irregular
case, from t = 0 under every wheel, as in the paper; the level-rail cases use a profile of
zeros on the same grid, so all cases are one batch. `fade_in_m` > 0 optionally fades the
irregularity in (raised cosine, starting `fade_margin_m` ahead of the leading wheelset):
it was needed while `simulate`'s start-up equilibrium diverged with the rail displaced under
a wheel (fixed in the simulator in commit 1e757a8); it is off by default.

Units: SI everywhere in the computation; mm (spall sizes) and km/h (speeds) only in
coordinates, file columns and labels, where the name says so (`..._mm`, `..._kmh`).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import pathlib
import sys
import time

import jax
import jax.numpy as jnp
import numpy as np

from ...signal._filters import ButterworthFilter
from ...signal._indicators import Windows, last_seconds, paper_indicators, relative_change
from ...signal._order_tracking import resample_to_angle, revolutions_available
from ...signal._spectra import MeshComponents, sideband_energy, spectrogram
from ...track._track import DEFAULT_TRACK, TrackProfile, sample_track

INDICATORS = ("rms", "kurtosis", "crest_factor", "variance")
INDICATOR_LABELS = {"rms": "RMS", "kurtosis": "kurtosis", "crest_factor": "crest factor", "variance": "variance"}
TRACKS = ("smooth", "irregular")
DIRECTIONS = {"vertical": "acc_z", "longitudinal": "acc_x"}

# Files each stage writes (relative to `out`); a stage is reused only if all are present.
TVMS_FILES = ("fig4_length.png", "fig5_width.png", "fig6_depth.png", "tvms_study.nc", "tvms_loss_table.csv", "tvms_loss_table.json")
SIMULATION_FILES = ("signals.nc",)


@dataclasses.dataclass(frozen=True)
class StudyConfig:
    """What the study simulates and how it reads the signals (SI, except names ending _mm/_kmh).

    Attributes:
        lengths_mm: spall lengths along the face width, mm; 0 (healthy, the reference of
            eq. 30) must come first.
        width_mm, depth_mm: spall width (along the profile) and depth, mm.
        start_speed_kmh: traction run start speed, km/h.
        stable_time, traction_time: the run's stable period and full-traction period, s.
        track: irregular-track spectrum name (`TRACK_SPECTRA`); seed: its random seed.
        fade_margin_m, fade_in_m: optional fade-in of the irregularity: where it starts
            (ahead of the leading wheelset) and over what distance, m; fade_in_m = 0: none.
        sample_rate: output rate, Hz; dt: integration step, s (None: simulate's default).
        last_s: length of the final record of Figs. 8 and 10, s.
        window_s: window of Figs. 9, 11, 14 ("every 2 s"), s.
        skip_s: start of the first window, s (the windows are aligned to the end of the run).
        stft_window_s, stft_hop_s: spectrogram frame and hop, s.
        samples_per_rev: angular samples per pinion revolution of the order spectrum.
        fig13_length_mm: the case shown in Fig. 13, mm.
        dpi: figure resolution.
    """

    lengths_mm: tuple[float, ...] = (0.0, 4.0, 8.0, 12.0, 16.0, 20.0)
    width_mm: float = 4.0
    depth_mm: float = 4.0
    start_speed_kmh: float = 10.0
    stable_time: float = 5.0
    traction_time: float = 20.0
    track: str = DEFAULT_TRACK
    seed: int = 0
    fade_margin_m: float = 0.5
    fade_in_m: float = 0.0
    sample_rate: float = 10_000.0
    dt: float | None = None
    last_s: float = 2.0
    window_s: float = 2.0
    skip_s: float = 1.0
    stft_window_s: float = 0.1
    stft_hop_s: float = 0.05
    samples_per_rev: int = 160
    fig13_length_mm: float = 20.0
    dpi: int = 100

    def __post_init__(self):
        if not self.lengths_mm or self.lengths_mm[0] != 0.0:
            raise ValueError(f"lengths_mm must start with 0 (the healthy reference), got {self.lengths_mm}")
        if any(b <= a for a, b in zip(self.lengths_mm, self.lengths_mm[1:])):
            raise ValueError(f"lengths_mm must increase, got {self.lengths_mm}")
        if self.fig13_length_mm not in self.lengths_mm:
            raise ValueError(f"fig13_length_mm {self.fig13_length_mm} is not one of {self.lengths_mm}")
        duration = self.stable_time + self.traction_time
        if not (0 <= self.skip_s and self.skip_s + self.window_s <= duration and self.last_s <= duration):
            raise ValueError("the windows (skip_s + window_s, last_s) must fit into the run")

    @property
    def duration(self) -> float:
        return float(self.stable_time + self.traction_time)

    def fingerprint(self, *fields: str) -> str:
        """A short hash of the named fields (all when none are named), to recognise a stage's inputs."""
        d = dataclasses.asdict(self)
        if fields:
            d = {k: d[k] for k in fields}
        return hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()[:16]


FULL = StudyConfig()
"""The paper's study: spall lengths 0, 4, ..., 20 mm, 5 s stable + 20 s traction, 10 kHz."""

QUICK = StudyConfig(
    lengths_mm=(0.0, 10.0, 20.0),
    stable_time=1.0,
    traction_time=3.0,
    sample_rate=5_000.0,
    last_s=1.0,
    window_s=0.5,
    skip_s=1.0,
    stft_window_s=0.1,
    stft_hop_s=0.05,
    fig13_length_mm=20.0,
)
"""A smoke-test form (`--quick`): 3 lengths, 1 s stable + 3 s traction (10 -> ~24 km/h), 5 kHz.

At these speeds the mesh frequency (140-340 Hz) is below the 350 Hz high-pass, so the
filtered signal holds only mesh harmonics: its numbers are not the paper's Fig. 14."""

# Fields that change what is simulated (a change invalidates signals.nc); the others only
# change how the signals are read and plotted.
SIMULATION_FIELDS = (
    "lengths_mm", "width_mm", "depth_mm", "start_speed_kmh", "stable_time", "traction_time",
    "track", "seed", "fade_margin_m", "fade_in_m", "sample_rate", "dt",
)


# Bumped when run_simulations stores different signals (an old signals.nc is then recomputed).
SIGNALS_VERSION = 2


def _simulation_fingerprint(config: StudyConfig) -> str:
    return f"v{SIGNALS_VERSION}-{config.fingerprint(*SIMULATION_FIELDS)}"


def _log(msg: str, progress: bool) -> None:
    if progress:
        print(f"railgear reproduce: {msg}", file=sys.stderr, flush=True)


# ---- stage 2: the simulations ------------------------------------------------------------------


def faded_profile(profile: TrackProfile, s_start: float, fade_length: float) -> TrackProfile:
    """The profile times a raised-cosine fade-in w(s): 0 for s <= s_start, 1 for s >= s_start + fade_length.

    z(s) = z0(s) w(s), so the node slopes become z0' w + z0 w' (exact, so the Hermite
    interpolant stays C1). Distances in m.
    """
    n = profile.values.shape[-1]
    s = profile.start + profile.dx * np.arange(n)
    u = np.clip((s - s_start) / fade_length, 0.0, 1.0)
    w = 0.5 - 0.5 * np.cos(np.pi * u)
    dw = np.where((u > 0) & (u < 1), 0.5 * np.pi * np.sin(np.pi * u) / fade_length, 0.0)
    return TrackProfile(
        values=profile.values * w,
        slopes=profile.slopes * w + profile.values * dw,
        start=profile.start,
        dx=profile.dx,
        periodic=profile.periodic,
    )


def study_tracks(vehicle, scenario, config: StudyConfig) -> TrackProfile:
    """The batched track of the study: (2 n, nodes) profiles, n = len(lengths_mm).

    Rows 0..n-1 are level (zero elevation and slope: the smooth track, exactly), rows
    n..2n-1 the same irregular profile (one track sample for every spall length, as in the
    paper; faded in if `config.fade_in_m` > 0). The grid covers the run like `simulate`'s
    own track would.
    """
    from ...simulation._simulate import max_speed_bound

    reach = 8.0 + float(jnp.max(jnp.abs(vehicle.wheelset_positions)))
    length = max_speed_bound(vehicle, scenario) * scenario.duration + 2 * reach + 200.0
    start = -reach - 100.0
    rough = sample_track(config.track, jax.random.PRNGKey(config.seed), length, start=start)
    if config.fade_in_m > 0:
        lead = float(jnp.max(vehicle.wheelset_positions))
        rough = faded_profile(rough, lead + config.fade_margin_m, config.fade_in_m)
    n = len(config.lengths_mm)
    level = jnp.zeros_like(rough.values)
    return TrackProfile(
        values=jnp.concatenate([jnp.broadcast_to(level, (n,) + level.shape), jnp.broadcast_to(rough.values, (n,) + level.shape)]),
        slopes=jnp.concatenate([jnp.broadcast_to(level, (n,) + level.shape), jnp.broadcast_to(rough.slopes, (n,) + level.shape)]),
        start=rough.start,
        dx=rough.dx,
        periodic=rough.periodic,
    )


def run_simulations(config: StudyConfig, progress: bool = True):
    """Stage 2: all spall lengths on both tracks in one batched `simulate` call.

    Returns an xarray.Dataset with dims (track: smooth/irregular, spall_length_mm, time):
    `acc_z`, `acc_x` (first gearbox housing, wheelset 1, vertical z downward and
    longitudinal, m/s^2), `speed` (m/s), `distance` (m), `creep` (wheelset 1's creep
    velocity r_w beta_w' - x_w', m/s), and `status` (track,
    spall_length_mm; 0 = success). Attributes carry the sample rate and the configuration.
    """
    import xarray as xr

    from ...vehicle._scenario import TractionRun
    from ...simulation._simulate import simulate
    from ...gear._spall import Spall
    from ...vehicle._vehicle import Vehicle

    vehicle = Vehicle()
    scenario = TractionRun(start_speed=config.start_speed_kmh / 3.6, stable_time=config.stable_time, traction_time=config.traction_time)
    n = len(config.lengths_mm)
    lengths = np.tile(np.asarray(config.lengths_mm) * 1e-3, 2)
    spalls = Spall(
        length=jnp.asarray(lengths),
        width=jnp.full(2 * n, config.width_mm * 1e-3),
        depth=jnp.full(2 * n, config.depth_mm * 1e-3),
    )
    track = study_tracks(vehicle, scenario, config)
    kwargs = {} if config.dt is None else {"dt": config.dt}
    t0 = time.perf_counter()
    ds = simulate(vehicle, scenario, spalls, track=track, sample_rate=config.sample_rate, progress=progress, **kwargs)
    wall = time.perf_counter() - t0
    shape = (2, n, ds.sizes["time"])

    def first_gearbox(name):
        return np.asarray(ds[name].isel(wheelset=0).values).reshape(shape)

    coords = {
        "track": ("track", list(TRACKS)),
        "spall_length_mm": ("spall_length_mm", np.asarray(config.lengths_mm), {"units": "mm", "long_name": "spall length (along the face width)"}),
        "time": ("time", ds.time.values, {"units": "s"}),
    }
    out = xr.Dataset(
        {
            "acc_z": (("track", "spall_length_mm", "time"), first_gearbox("gearbox_acc_z"), {"units": "m/s^2", "long_name": "first gearbox housing vertical acceleration (z downward)"}),
            "acc_x": (("track", "spall_length_mm", "time"), first_gearbox("gearbox_acc_x"), {"units": "m/s^2", "long_name": "first gearbox housing longitudinal acceleration (absolute, includes the vehicle's)"}),
            "speed": (("track", "spall_length_mm", "time"), np.asarray(ds.speed.values).reshape(shape), {"units": "m/s"}),
            "distance": (("track", "spall_length_mm", "time"), np.asarray(ds.distance.values).reshape(shape), {"units": "m"}),
            "creep": (("track", "spall_length_mm", "time"), first_gearbox("creep_velocity"), {"units": "m/s", "long_name": "wheelset 1 creep velocity r_w beta_w' - x_w'"}),
            "status": (("track", "spall_length_mm"), np.asarray(ds.status.values).reshape(2, n), {"meaning": "0 = success (simulate's status)"}),
        },
        coords=coords,
    )
    out.attrs.update(
        title="railgear reproduce: paper Section 4.2 traction runs, first gearbox housing",
        sample_rate_hz=float(ds.attrs["sample_rate_hz"]),
        dt_s=float(ds.attrs["dt_s"]),
        solver=str(ds.attrs["solver"]),
        spall="pinion tooth 0 of drive 1 (wheelset 1), centred on the pitch circle",
        track_irregular=f"{config.track} seed {config.seed}"
        + (f", faded in over {config.fade_in_m} m from {config.fade_margin_m} m ahead of the leading wheelset" if config.fade_in_m > 0 else ", from t = 0 under every wheel"),
        simulation_wall_s=wall,
        config=json.dumps(dataclasses.asdict(config)),
        fingerprint=_simulation_fingerprint(config),
    )
    return out


# ---- stage 3: analysis -----------------------------------------------------------------------


def _np(tree):
    return jax.tree.map(lambda a: np.asarray(a), tree)


def _window_speeds(speed: np.ndarray, windows: Windows, skip: int) -> np.ndarray:
    return np.asarray(windows(speed[..., skip:])).mean(axis=-1)


def _loglog_slope(values: np.ndarray, speeds: np.ndarray) -> float:
    """Least-squares slope of ln(values) against ln(speeds) (the exponent of a power law); nan for < 3 points."""
    if values.size < 3:
        return float("nan")
    return float(np.polyfit(np.log(speeds), np.log(values), 1)[0])


def _spread(values: np.ndarray) -> float:
    """How much a quantity moves over the windows: (max - min) / mean."""
    return float((values.max() - values.min()) / values.mean()) if values.size else float("nan")


def _monotonic(values: np.ndarray) -> bool:
    return bool(np.all(np.diff(values) > 0))


def _linearity_r2(lengths: np.ndarray, values: np.ndarray) -> float:
    """R^2 of a straight line fitted to values(lengths) over the spalled cases (length > 0)."""
    m = lengths > 0
    if m.sum() < 3:
        return float("nan")
    p = np.polyfit(lengths[m], values[m], 1)
    res = values[m] - np.polyval(p, lengths[m])
    tot = values[m] - values[m].mean()
    return float(1.0 - (res @ res) / (tot @ tot)) if tot @ tot > 0 else float("nan")


def _ordering_fraction(ind: np.ndarray) -> float:
    """Fraction of windows in which the indicator rises strictly with spall length: ind (lengths, windows)."""
    if ind.shape[-1] == 0:
        return float("nan")
    return float(np.mean(np.all(np.diff(ind, axis=0) > 0, axis=0)))


def pinion_angle(distance: np.ndarray, creep: np.ndarray, fs: float, vehicle=None) -> np.ndarray:
    """Rolling angle of the first drive's pinion, rad, (..., n), from distance s (m) and creep (m/s).

    The wheel turns by (x_w + integral of v_slip dt) / r_w, v_slip = r_w beta_w' - x_w', and
    the pinion by z_g / z_p times that (the drive train's torsional deflections are
    micro-radians). x_w = s to within the suspension's micrometres. The creep matters: under
    full traction it is about 0.4 % of the speed, which over 90 revolutions moves mesh
    order 22 by 8 bins of the order spectrum.
    """
    from ...vehicle._vehicle import Vehicle

    vehicle = Vehicle() if vehicle is None else vehicle
    slip = np.concatenate([np.zeros(creep.shape[:-1] + (1,)), np.cumsum(0.5 * (creep[..., 1:] + creep[..., :-1]), axis=-1) / fs], axis=-1)
    return (distance + slip) * float(vehicle.ratio) / float(vehicle.wheel_radius)


def sideband_summary(acc: np.ndarray, theta: np.ndarray, fs: float, seconds: float, config: StudyConfig, vehicle=None) -> dict:
    """Mesh and sideband energies in the pinion-order spectrum of the last `seconds`.

    The record is resampled at `samples_per_rev` samples per pinion revolution over the whole
    revolutions it holds (`pinion_angle`), so the mesh orders 22 k and their sidebands
    22 k +- j (j = 1..3: once per pinion revolution, where the spalled tooth meshes) fall
    exactly on bins, whatever the speed does.

    Args:
        acc: (cases, n) accelerations, m/s^2; theta: (cases, n) pinion angle, rad.

    Returns:
        mesh_energy (cases, 3) and sideband_energy (cases, 3) in (m/s^2)^2 (the first three
        mesh harmonics; sidebands summed over +-1..+-3), the ratio of their sums, and the
        revolutions used.
    """
    from ...vehicle._vehicle import Vehicle

    vehicle = Vehicle() if vehicle is None else vehicle
    m = int(round(seconds * fs))
    theta = np.asarray(theta[..., -m:])
    n_revs = revolutions_available(theta)
    _, resampled = resample_to_angle(acc[..., -m:], theta, config.samples_per_rev, n_revs)
    comps = MeshComponents.from_teeth(vehicle.gear.pinion_teeth, shaft=1.0, n_harmonics=3, n_sidebands=3)
    e = np.asarray(sideband_energy(resampled, float(config.samples_per_rev), comps))  # (cases, 3, 7)
    mesh = e[..., 3]
    side = e.sum(axis=-1) - mesh
    resampled = np.asarray(resampled)
    # what the spall itself adds (case minus the first case, same track and speed history),
    # as a fraction of the first case's energy: the size of the signature one would look for
    diff = resampled - resampled[:1]
    return {
        "revolutions": int(n_revs),
        "difference_energy_fraction": (np.mean(diff**2, axis=-1) / np.mean(resampled[:1] ** 2, axis=-1)).tolist(),
        "total_energy": np.mean(resampled**2, axis=-1).tolist(),
        "mesh_energy": mesh.tolist(),
        "sideband_energy": side.tolist(),
        "sideband_to_mesh": (side.sum(-1) / mesh.sum(-1)).tolist(),
    }


def off_mesh_energy(times, freqs, amp, speed, fs: float, config: StudyConfig, vehicle=None) -> dict:
    """Spectrogram energy away from the mesh lines, per frequency band and stage of the run.

    Bins within 30 Hz of the mesh harmonics 1..5 (f_m from the speed of each frame) are left
    out, so what remains is what a spall would add besides sidebands: the natural
    frequencies it excites (the paper's explanation of Fig. 12).

    Args:
        times (frames,), freqs (m,): the spectrogram's axes (s, Hz); amp (cases, frames, m)
        in m/s^2; speed (n,) the run's speed in m/s at fs.

    Returns:
        {"bands_hz", "stages_s", "energy": (cases, stages, bands) sums of amp^2 in
        (m/s^2)^2, "ratio_db": 10 log10 of each case's energy over the first case's}.
    """
    from ...vehicle._vehicle import Vehicle

    vehicle = Vehicle() if vehicle is None else vehicle
    v = np.interp(times, np.arange(speed.size) / fs, speed)
    f_mesh = vehicle.gear.gear_teeth * v / (2 * np.pi * float(vehicle.wheel_radius))
    off = np.ones((times.size, freqs.size), bool)
    for k in range(1, 6):
        off &= np.abs(freqs[None, :] - k * f_mesh[:, None]) > 30.0
    bands = [(100.0, 400.0), (400.0, 1000.0), (1000.0, 2000.0), (2000.0, fs / 2)]
    mid = config.stable_time + config.traction_time / 2
    stages = [(0.0, config.stable_time), (config.stable_time, mid), (mid, config.duration)]
    energy = np.zeros((amp.shape[0], len(stages), len(bands)))
    for si, (t0, t1) in enumerate(stages):
        rows = (times >= t0) & (times < t1)
        for bi, (f0, f1) in enumerate(bands):
            cols = (freqs >= f0) & (freqs < f1)
            m = off[np.ix_(rows, cols)]
            energy[:, si, bi] = np.sum(amp[:, rows][:, :, cols] ** 2 * m, axis=(1, 2))
    return {
        "bands_hz": bands,
        "stages_s": stages,
        "energy": energy.tolist(),
        "ratio_db": (10 * np.log10(energy / energy[:1])).tolist(),
    }


def analyse(sig, config: StudyConfig) -> tuple[dict, dict]:
    """Stage 3 numbers: (summary dict of plain Python numbers, arrays for the figures).

    `sig` is the Dataset of `run_simulations`. All indicators are the paper's (population
    moments, non-excess kurtosis, CF = max|x| / RMS); relative changes are eq. (30) against
    spall length 0 on the same track.
    """
    fs = float(sig.attrs["sample_rate_hz"])
    lengths = np.asarray(sig.spall_length_mm.values)
    hp = ButterworthFilter.paper_highpass(fs)
    raw = {d: np.asarray(sig[v].values) for d, v in DIRECTIONS.items()}  # (2, n, T)
    filt = {d: np.asarray(jax.jit(hp.__call__)(raw[d])) for d in DIRECTIONS}
    speed = np.asarray(sig.speed.values)
    n_t = speed.shape[-1]
    skip = int(round(config.skip_s * fs))
    win = Windows.from_seconds(fs, config.window_s, from_end=True)
    centres = win.centre_times(n_t - skip, fs, t0=skip / fs)
    wspeed = _window_speeds(speed, win, skip)  # (2, n, W)

    summary: dict = {
        "sample_rate_hz": fs,
        "spall_length_mm": lengths.tolist(),
        "status": np.asarray(sig.status.values).tolist(),
        "final_speed_kmh": (speed[..., -1] * 3.6).tolist(),
        "windows": {
            "window_s": config.window_s,
            "centre_time_s": centres.tolist(),
            "mean_speed_kmh": (wspeed[0, 0] * 3.6).tolist(),
        },
    }
    arrays: dict = {"fs": fs, "lengths": lengths, "centres": centres, "wspeed": wspeed, "filtered": filt, "raw": raw}

    # Figs. 8 and 10: last `last_s` seconds, both tracks (the paper's figures: smooth).
    last = {}
    for d in DIRECTIONS:
        last[d] = {}
        for ti, tr in enumerate(TRACKS):
            ind = _np(paper_indicators(last_seconds(raw[d][ti], fs, config.last_s)))
            rel = {k: np.asarray(relative_change(v)) for k, v in ind.items()}
            last[d][tr] = {
                "values": {k: v.tolist() for k, v in ind.items()},
                "relative_change_percent": {k: v.tolist() for k, v in rel.items()},
                "monotonic": {k: _monotonic(v) for k, v in ind.items()},
                "linearity_r2": {k: _linearity_r2(lengths, rel[k]) for k in INDICATORS},
                "max_length_change_percent": {k: float(rel[k][-1]) for k in INDICATORS},
            }
    summary["last_record"] = {"seconds": config.last_s, "speed_kmh": [float(speed[0, 0, -int(config.last_s * fs)] * 3.6), float(speed[0, 0, -1] * 3.6)], **last}
    arrays["last"] = last

    # Figs. 9, 11, 14: indicators per window.
    per_window = {}
    for kind, source in (("raw", raw), ("highpass", filt)):
        per_window[kind] = {}
        for d in DIRECTIONS:
            ind = _np(paper_indicators(win(source[d][..., skip:])))  # (2, n, W)
            per_window[kind][d] = ind
    arrays["per_window"] = per_window
    # Windows whose mean mesh frequency lies well above the high-pass cut-off (1.25 x 350 Hz,
    # about 31 km/h): there the filter keeps the gear's own vibration and removes only what
    # lies below; below it, it removes the mesh fundamental itself.
    from ...vehicle._vehicle import Vehicle

    veh = Vehicle()
    f_mesh = veh.gear.gear_teeth * wspeed / (2 * np.pi * float(veh.wheel_radius))  # (2, n, W), Hz
    above = f_mesh[:, 0] >= 1.25 * hp.cutoff_hz  # (2, W)
    summary["windows"]["mesh_frequency_hz"] = f_mesh[0, 0].tolist()
    summary["windows"]["mesh_above_cutoff"] = above[0].tolist()
    win_summary = {}
    for kind in per_window:
        win_summary[kind] = {}
        for d in DIRECTIONS:
            win_summary[kind][d] = {}
            for ti, tr in enumerate(TRACKS):
                entry = {}
                for k in INDICATORS:
                    v = per_window[kind][d][k][ti]  # (n, W)
                    rel = 100.0 * (v - v[:1]) / v[:1]
                    entry[k] = {
                        "values": v.tolist(),
                        "relative_change_percent": rel.tolist(),
                        "ordered_fraction": _ordering_fraction(v),
                        "healthy_loglog_speed_slope": _loglog_slope(v[0], wspeed[ti, 0]),
                        "healthy_max_over_min": float(v[0].max() / v[0].min()),
                        "healthy_spread": _spread(v[0]),
                        "healthy_loglog_speed_slope_mesh_above_cutoff": _loglog_slope(v[0][above[ti]], wspeed[ti, 0][above[ti]]),
                        "healthy_spread_mesh_above_cutoff": _spread(v[0][above[ti]]),
                        "ordered_fraction_mesh_above_cutoff": _ordering_fraction(v[:, above[ti]]),
                        "max_length_change_percent_mean": float(rel[-1].mean()),
                        "max_length_change_percent_min": float(rel[-1].min()),
                        "max_length_change_percent_max": float(rel[-1].max()),
                    }
                win_summary[kind][d][tr] = entry
    summary["per_window"] = win_summary

    # Fig. 12: spectrograms, smooth track, healthy vs the largest spall; sidebands.
    pair = np.array([0, len(lengths) - 1])
    z_pair = raw["vertical"][0][pair]
    times, freqs, amp = spectrogram(z_pair, fs, config.stft_window_s, config.stft_hop_s)
    amp = np.asarray(amp)
    arrays["spectrogram"] = (np.asarray(times), np.asarray(freqs), amp)
    # level difference where there is something to see: bins within 40 dB of the frame's peak
    ratio_db = 20 * np.log10(amp[1] / amp[0])
    visible = amp[0] >= 1e-2 * amp[0].max(axis=-1, keepdims=True)
    theta = pinion_angle(np.asarray(sig.distance.values), np.asarray(sig.creep.values), fs)
    summary["spectrogram"] = {
        "frame_s": config.stft_window_s,
        "hop_s": config.stft_hop_s,
        "compared_mm": [float(lengths[0]), float(lengths[-1])],
        "level_difference_db": {
            "median_abs": float(np.median(np.abs(ratio_db[visible]))),
            "p95_abs": float(np.percentile(np.abs(ratio_db[visible]), 95)),
            "note": "20 log10(|Z_spalled| / |Z_healthy|) over the bins within 40 dB of each healthy frame's peak",
        },
        "order_spectrum_last_record": {
            tr: sideband_summary(raw["vertical"][ti][pair], theta[ti][pair], fs, config.last_s, config) for ti, tr in enumerate(TRACKS)
        },
        "off_mesh_energy": off_mesh_energy(np.asarray(times), np.asarray(freqs), amp, speed[0, 0], fs, config),
    }

    # Fig. 13: one case's time histories; how well the filtered irregular signal matches the raw smooth one.
    i13 = int(np.flatnonzero(lengths == config.fig13_length_mm)[0])
    h = {"raw_smooth": raw["vertical"][0, i13], "raw_irregular": raw["vertical"][1, i13], "highpass_irregular": filt["vertical"][1, i13]}
    arrays["fig13"] = h
    wins13 = {k: np.asarray(win(v[skip:])) for k, v in h.items()}
    rms13 = {k: np.sqrt(np.mean(v**2, axis=-1)) for k, v in wins13.items()}
    summary["time_histories"] = {
        "spall_length_mm": float(config.fig13_length_mm),
        "window_rms": {k: v.tolist() for k, v in rms13.items()},
        # the paper: the filtered signal "is consistent with the raw signal without a track
        # spectrum in the later stage"; the phase of the mesh vibration drifts between the two
        # runs (the track changes the wheel's creep), so levels, not samples, are compared
        "rms_ratio_highpass_irregular_to_raw_smooth": (rms13["highpass_irregular"] / rms13["raw_smooth"]).tolist(),
        "peak_abs": {k: float(np.max(np.abs(v))) for k, v in h.items()},
    }

    # Fig. 14 findings, stated as numbers: speed dependence raw vs filtered (healthy), separation.
    f14 = {}
    for k in INDICATORS:
        raw_e = win_summary["raw"]["vertical"]["irregular"][k]
        hp_e = win_summary["highpass"]["vertical"]["irregular"][k]
        f14[k] = {
            "raw_loglog_speed_slope": raw_e["healthy_loglog_speed_slope"],
            "highpass_loglog_speed_slope": hp_e["healthy_loglog_speed_slope"],
            "raw_max_over_min": raw_e["healthy_max_over_min"],
            "highpass_max_over_min": hp_e["healthy_max_over_min"],
            "raw_spread_mesh_above_cutoff": raw_e["healthy_spread_mesh_above_cutoff"],
            "highpass_spread_mesh_above_cutoff": hp_e["healthy_spread_mesh_above_cutoff"],
            "raw_loglog_speed_slope_mesh_above_cutoff": raw_e["healthy_loglog_speed_slope_mesh_above_cutoff"],
            "highpass_loglog_speed_slope_mesh_above_cutoff": hp_e["healthy_loglog_speed_slope_mesh_above_cutoff"],
            "raw_ordered_fraction": raw_e["ordered_fraction"],
            "highpass_ordered_fraction": hp_e["ordered_fraction"],
            "highpass_max_length_change_percent_mean": hp_e["max_length_change_percent_mean"],
        }
    summary["filtered_indicators"] = f14
    return summary, arrays


# ---- figures -----------------------------------------------------------------------------------


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _write_csv(path: pathlib.Path, header: list[str], rows) -> None:
    with open(path, "w") as f:
        f.write(",".join(header) + "\n")
        for r in rows:
            f.write(",".join(f"{v:.9g}" if isinstance(v, float) else str(v) for v in r) + "\n")


def fig_indicators_vs_length(arrays, direction: str, path: pathlib.Path, title: str, dpi: int) -> None:
    """Figs. 8/10: eq. (30) change of the four indicators vs spall length (smooth track); CSV beside."""
    plt = _plt()
    lengths = arrays["lengths"]
    last = arrays["last"][direction]
    fig, axes = plt.subplots(1, 4, figsize=(13, 3.3))
    for ax, k in zip(axes, INDICATORS):
        ax.plot(lengths, last["smooth"]["relative_change_percent"][k], "o-", label="smooth track")
        ax.plot(lengths, last["irregular"]["relative_change_percent"][k], "s--", ms=4, alpha=0.6, label="irregular track")
        ax.set(xlabel="spall length (mm)", title=INDICATOR_LABELS[k])
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("change vs healthy, eq. (30) (%)")
    axes[0].legend(fontsize=8)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    rows = []
    for tr in TRACKS:
        for i, L in enumerate(lengths):
            rows.append([tr, float(L)] + [float(last[tr]["values"][k][i]) for k in INDICATORS] + [float(last[tr]["relative_change_percent"][k][i]) for k in INDICATORS])
    _write_csv(path.with_suffix(".csv"), ["track", "spall_length_mm"] + list(INDICATORS) + [f"{k}_change_percent" for k in INDICATORS], rows)


def fig_cf_over_run(arrays, direction: str, path: pathlib.Path, title: str, dpi: int) -> None:
    """Figs. 9/11: crest factor per window through the run, (a) smooth, (b) irregular track; CSV beside."""
    plt = _plt()
    lengths = arrays["lengths"]
    cf = arrays["per_window"]["raw"][direction]["crest_factor"]  # (2, n, W)
    t = arrays["centres"]
    v = arrays["wspeed"][0, 0] * 3.6
    fig, axes = plt.subplots(1, 2, figsize=(12, 3.8), sharey=False)
    for ti, (ax, tr) in enumerate(zip(axes, TRACKS)):
        for i, L in enumerate(lengths):
            ax.plot(t, cf[ti, i], "o-", ms=3, lw=1, label=f"{L:g} mm")
        ax.set(xlabel="time (s)", ylabel="crest factor", title=f"({'ab'[ti]}) {tr} track")
        ax.grid(alpha=0.3)
        top = ax.twiny()
        top.set_xlim(ax.get_xlim())
        step = max(1, len(t) // 6)
        top.set_xticks(t[::step], [f"{s:.0f}" for s in v[::step]], fontsize=8)
        top.set_xlabel("mean speed in window (km/h)", fontsize=8)
    axes[0].legend(fontsize=7, ncol=2)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    rows = []
    for ti, tr in enumerate(TRACKS):
        for i, L in enumerate(lengths):
            for j in range(len(t)):
                rows.append([tr, float(L), float(t[j]), float(v[j]), float(cf[ti, i, j])])
    _write_csv(path.with_suffix(".csv"), ["track", "spall_length_mm", "window_centre_s", "mean_speed_kmh", "crest_factor"], rows)


def fig_spectrograms(arrays, speed: np.ndarray, path: pathlib.Path, dpi: int, n_teeth_gear: int, wheel_radius: float) -> None:
    """Fig. 12: dB spectrograms of the vertical acceleration, healthy vs the largest spall (smooth); netCDF beside."""
    import xarray as xr

    plt = _plt()
    times, freqs, amp = arrays["spectrogram"]
    lengths = arrays["lengths"]
    fs = arrays["fs"]
    db = 20 * np.log10(np.maximum(amp, 1e-12))
    vmax = float(np.percentile(db, 99.9))
    f_mesh = n_teeth_gear * np.interp(times, np.arange(speed.size) / fs, speed) / (2 * np.pi * wheel_radius)
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.2), sharey=True)
    for i, ax in enumerate(axes):
        im = ax.pcolormesh(times, freqs, db[i].T, shading="nearest", vmin=vmax - 80, vmax=vmax, cmap="viridis", rasterized=True)
        ax.plot(times, f_mesh, "w--", lw=0.6, alpha=0.7, label="mesh frequency (from speed)")
        ax.set(xlabel="time (s)", title=f"spall length {lengths[[0, -1]][i]:g} mm, smooth track")
    axes[0].set_ylabel("frequency (Hz)")
    axes[0].legend(fontsize=7, loc="upper left")
    fig.colorbar(im, ax=axes, label="amplitude (dB re 1 m/s²)")
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    ds = xr.Dataset(
        {"amplitude": (("spall_length_mm", "frame_time", "frequency"), amp, {"units": "m/s^2", "long_name": "STFT amplitude (Hann, amplitude-normalised)"})},
        coords={
            "spall_length_mm": ("spall_length_mm", lengths[[0, -1]], {"units": "mm"}),
            "frame_time": ("frame_time", times, {"units": "s"}),
            "frequency": ("frequency", freqs, {"units": "Hz"}),
        },
    )
    ds.to_netcdf(path.with_suffix(".nc"), engine="h5netcdf")


def fig_time_histories(arrays, path: pathlib.Path, length_mm: float, dpi: int) -> None:
    """Fig. 13: raw smooth, raw irregular and high-passed irregular vertical acceleration; netCDF beside."""
    import xarray as xr

    plt = _plt()
    h = arrays["fig13"]
    fs = arrays["fs"]
    t = np.arange(h["raw_smooth"].size) / fs
    labels = {"raw_smooth": "raw, smooth track", "raw_irregular": "raw, irregular track", "highpass_irregular": "350 Hz high-pass, irregular track"}
    fig, axes = plt.subplots(3, 1, figsize=(11, 7), sharex=True)
    lim = max(float(np.max(np.abs(v))) for v in h.values())
    for ax, (k, v) in zip(axes, h.items()):
        ax.plot(t, v, lw=0.25, rasterized=True)
        ax.set(ylabel="acc z (m/s²)", title=labels[k], ylim=(-lim, lim))
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time (s)")
    fig.suptitle(f"first gearbox housing, vertical, spall length {length_mm:g} mm", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    ds = xr.Dataset({k: (("time",), v, {"units": "m/s^2", "long_name": labels[k]}) for k, v in h.items()}, coords={"time": ("time", t, {"units": "s"})})
    ds.attrs["spall_length_mm"] = length_mm
    ds.to_netcdf(path.with_suffix(".nc"), engine="h5netcdf")


def fig_filtered_indicators(arrays, path: pathlib.Path, dpi: int) -> None:
    """Fig. 14: the four indicators of the high-passed irregular-track vertical signal per window; CSV beside.

    The healthy raw (unfiltered) indicator is drawn in grey for the speed dependence it loses.
    """
    plt = _plt()
    lengths = arrays["lengths"]
    t = arrays["centres"]
    v = arrays["wspeed"][1, 0] * 3.6
    hp = arrays["per_window"]["highpass"]["vertical"]
    rw = arrays["per_window"]["raw"]["vertical"]
    fig, axes = plt.subplots(1, 4, figsize=(15, 3.6))
    for ax, k in zip(axes, INDICATORS):
        for i, L in enumerate(lengths):
            ax.plot(t, hp[k][1, i], "o-", ms=3, lw=1, label=f"{L:g} mm")
        ax2 = ax.twinx()
        ax2.plot(t, rw[k][1, 0], ":", color="0.5", lw=1.2, label="raw, healthy")
        ax2.tick_params(axis="y", colors="0.5", labelsize=7)
        ax.set(xlabel="time (s)", title=INDICATOR_LABELS[k])
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    axes[0].set_ylabel("high-passed signal")
    fig.suptitle("first gearbox housing, vertical, irregular track, 350 Hz high-pass (grey dotted: raw, healthy; right axes)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    rows = []
    for i, L in enumerate(lengths):
        for j in range(len(t)):
            rows.append([float(L), float(t[j]), float(v[j])] + [float(hp[k][1, i, j]) for k in INDICATORS] + [float(rw[k][1, i, j]) for k in INDICATORS])
    _write_csv(
        path.with_suffix(".csv"),
        ["spall_length_mm", "window_centre_s", "mean_speed_kmh"] + [f"highpass_{k}" for k in INDICATORS] + [f"raw_{k}" for k in INDICATORS],
        rows,
    )


FIGURES = {
    "fig8": "fig8_vertical_indicators.png",
    "fig9": "fig9_cf_vertical_run.png",
    "fig10": "fig10_longitudinal_indicators.png",
    "fig11": "fig11_cf_longitudinal_run.png",
    "fig12": "fig12_spectrograms.png",
    "fig13": "fig13_time_histories.png",
    "fig14": "fig14_filtered_indicators.png",
}


def write_figures(arrays, sig, out: pathlib.Path, config: StudyConfig) -> dict:
    """Figs. 8-14 (PNG + data beside each) into `out`; returns {fig: file name}."""
    from ...vehicle._vehicle import Vehicle

    veh = Vehicle()
    fig_indicators_vs_length(arrays, "vertical", out / FIGURES["fig8"], f"Fig. 8: vertical, first gearbox housing, last {config.last_s:g} s", config.dpi)
    fig_cf_over_run(arrays, "vertical", out / FIGURES["fig9"], f"Fig. 9: crest factor, vertical, every {config.window_s:g} s", config.dpi)
    fig_indicators_vs_length(arrays, "longitudinal", out / FIGURES["fig10"], f"Fig. 10: longitudinal, first gearbox housing, last {config.last_s:g} s", config.dpi)
    fig_cf_over_run(arrays, "longitudinal", out / FIGURES["fig11"], f"Fig. 11: crest factor, longitudinal, every {config.window_s:g} s", config.dpi)
    fig_spectrograms(arrays, np.asarray(sig.speed.values)[0, 0], out / FIGURES["fig12"], config.dpi, veh.gear.gear_teeth, float(veh.wheel_radius))
    fig_time_histories(arrays, out / FIGURES["fig13"], config.fig13_length_mm, config.dpi)
    fig_filtered_indicators(arrays, out / FIGURES["fig14"], config.dpi)
    return dict(FIGURES)


# ---- the whole study ---------------------------------------------------------------------------


def _read_stages(out: pathlib.Path) -> dict:
    p = out / "stages.json"
    try:
        return json.loads(p.read_text()) if p.exists() else {}
    except (OSError, json.JSONDecodeError):
        return {}


def _write_stages(out: pathlib.Path, stages: dict) -> None:
    (out / "stages.json").write_text(json.dumps(stages, indent=1))


def _stage_done(out: pathlib.Path, stages: dict, name: str, fingerprint: str, files) -> bool:
    s = stages.get(name)
    return bool(s) and s.get("fingerprint") == fingerprint and all((out / f).exists() for f in files)


def reproduce(out, config: StudyConfig = FULL, *, force: bool = False, progress: bool = True) -> dict:
    """Run the paper's Section 4 study into folder `out` (created); returns the summary dict.

    See the module docstring for the files. Stages already finished in `out` with the same
    configuration are loaded, not recomputed, unless `force`.
    """
    import xarray as xr

    from .. import _tvms_study

    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)
    t_start = time.perf_counter()
    stages = {} if force else _read_stages(out)
    timings = {}

    # stage 1: TVMS (Figs. 4-6); its inputs are the package defaults, not the study config
    t0 = time.perf_counter()
    tvms_fp = "defaults-64"
    if _stage_done(out, stages, "tvms", tvms_fp, TVMS_FILES):
        _log("stage 1/3 tvms (Figs. 4-6): already done, loading", progress)
        tvms_rows = json.loads((out / "tvms_loss_table.json").read_text())
    else:
        _log("stage 1/3 tvms (Figs. 4-6) ...", progress)
        tvms_rows = _tvms_study.run_study(out)
        stages["tvms"] = {"fingerprint": tvms_fp, "wall_s": time.perf_counter() - t0}
        _write_stages(out, stages)
    timings["tvms_s"] = time.perf_counter() - t0

    # stage 2: the batched traction runs
    t0 = time.perf_counter()
    sim_fp = _simulation_fingerprint(config)
    if _stage_done(out, stages, "simulation", sim_fp, SIMULATION_FILES):
        _log("stage 2/3 simulation: already done, loading signals.nc", progress)
        sig = xr.load_dataset(out / "signals.nc", engine="h5netcdf")
    else:
        n = len(config.lengths_mm)
        _log(
            f"stage 2/3 simulation: {2 * n} cases (spall lengths {', '.join(f'{x:g}' for x in config.lengths_mm)} mm x smooth/"
            f"{config.track} track), {config.duration:g} s traction run each, one batched call ...",
            progress,
        )
        sig = run_simulations(config, progress=progress)
        sig.to_netcdf(out / "signals.nc", engine="h5netcdf")
        stages["simulation"] = {"fingerprint": sim_fp, "wall_s": time.perf_counter() - t0}
        _write_stages(out, stages)
    timings["simulation_s"] = time.perf_counter() - t0
    if np.any(np.asarray(sig.status.values) != 0):
        _log(f"WARNING: solver status {np.asarray(sig.status.values).tolist()} (non-zero: failed cases)", progress)

    # stage 3: analysis and figures (cheap: always redone)
    t0 = time.perf_counter()
    _log("stage 3/3 analysis and figures (Figs. 8-14) ...", progress)
    summary, arrays = analyse(sig, config)
    files = write_figures(arrays, sig, out, config)
    timings["analysis_s"] = time.perf_counter() - t0
    timings["total_s"] = time.perf_counter() - t_start
    # `timings_s` is this invocation (a resumed run loads its finished stages); `stage_wall_s`
    # is the wall time each stage took when it was computed
    summary = {
        "description": "railgear reproduce: the paper's Section 4 study (Figs. 4-6, 8-14); SI units unless a key says _mm, _kmh, _percent or _db",
        "config": dataclasses.asdict(config),
        "solver": sig.attrs.get("solver"),
        "dt_s": float(sig.attrs.get("dt_s", float("nan"))),
        "simulation_wall_s": float(sig.attrs.get("simulation_wall_s", float("nan"))),
        "track_irregular": sig.attrs.get("track_irregular"),
        "tvms": tvms_rows,
        **summary,
        "figures": {**{"fig4": "fig4_length.png", "fig5": "fig5_width.png", "fig6": "fig6_depth.png"}, **files},
        "timings_s": timings,
        "stage_wall_s": {k: v.get("wall_s") for k, v in stages.items()},
        "jax_version": jax.__version__,
        "git": _git_revision(),
    }
    (out / "summary.json").write_text(json.dumps(_finite(summary), indent=1))
    _log(f"done in {timings['total_s']:.1f} s -> {out}/", progress)
    return summary


def _git_revision() -> str | None:
    """The package's git commit (with "-dirty" for local changes), or None outside a checkout."""
    import subprocess

    root = pathlib.Path(__file__).resolve().parents[1]
    try:
        rev = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True, timeout=10)
        if rev.returncode != 0:
            return None
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--", "railgear_jax"], capture_output=True, text=True, timeout=10)
        return rev.stdout.strip() + ("-dirty" if dirty.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return None


def _finite(obj):
    """JSON-safe: nan/inf as None (strict JSON has no nan)."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite(v) for v in obj]
    return obj


__all__ = ["StudyConfig", "FULL", "QUICK", "reproduce", "run_simulations", "analyse", "write_figures", "faded_profile", "study_tracks", "sideband_summary"]
