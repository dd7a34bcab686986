"""Stage 2 of the study: every spall length on a smooth and an irregular track, one batched `simulate` call.

Irregular track. One sample of `config.track` (seed `config.seed`) under every irregular
case, from t = 0 under every wheel, as in the paper; the level-rail cases use a profile of
zeros on the same grid, so all cases are one batch (the cases advance in lockstep and share
one compiled program). `fade_in_m` > 0 optionally fades the irregularity in (raised cosine,
starting `fade_margin_m` ahead of the leading wheelset); it is off by default.
"""

from __future__ import annotations

import dataclasses
import json
import time

import numpy as np

from ...track import TrackProfile
from ...simulation import track_extent
from ._config import KMH, MM, TRACKS, StudyConfig, simulation_fingerprint

#: What the study reads of the simulation: name in signals.nc -> (simulate's signal, attrs).
STUDY_SIGNALS: dict[str, tuple[str, dict[str, str]]] = {
    "acc_z": ("gearbox_acc_z", {"units": "m/s^2", "long_name": "first gearbox housing vertical acceleration (z downward)"}),
    "acc_x": ("gearbox_acc_x", {"units": "m/s^2", "long_name": "first gearbox housing longitudinal acceleration (absolute, includes the vehicle's)"}),
    "speed": ("speed", {"units": "m/s"}),
    "distance": ("distance", {"units": "m"}),
    "creep": ("creep_velocity", {"units": "m/s", "long_name": "wheelset 1 creep velocity r_w beta_w' - x_w'"}),
}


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


def study_scenario(config: StudyConfig):
    """The study's traction run (start speed, stable and traction periods of `config`)."""
    from ...vehicle._scenario import TractionRun

    return TractionRun(start_speed=config.start_speed_kmh * KMH, stable_time=config.stable_time, traction_time=config.traction_time)


def study_tracks(vehicle, scenario, config: StudyConfig) -> TrackProfile:
    """The batched track of the study: (2 n, nodes) profiles, n = len(lengths_mm).

    Rows 0..n-1 are level (zero elevation and slope: the smooth track, exactly), rows
    n..2n-1 the same irregular profile (one track sample for every spall length, as in the
    paper; faded in if `config.fade_in_m` > 0), on the grid `track_extent` gives.
    """
    import jax
    import jax.numpy as jnp

    from ...track import sample_track

    length, start = track_extent(vehicle, scenario)
    rough = sample_track(config.track, jax.random.PRNGKey(config.seed), length, start=start)
    if config.fade_in_m > 0:
        lead = float(jnp.max(vehicle.wheelset_positions))
        rough = faded_profile(rough, lead + config.fade_margin_m, config.fade_in_m)
    n = len(config.lengths_mm)
    shape = (n,) + rough.values.shape
    level = jnp.zeros(shape)
    return TrackProfile(
        values=jnp.concatenate([level, jnp.broadcast_to(rough.values, shape)]),
        slopes=jnp.concatenate([level, jnp.broadcast_to(rough.slopes, shape)]),
        start=rough.start,
        dx=rough.dx,
        periodic=rough.periodic,
    )


def study_spalls(config: StudyConfig):
    """The batch's spalls: every length of `config.lengths_mm` twice (smooth, then irregular track)."""
    import jax.numpy as jnp

    from ...gear._spall import Spall

    n = len(config.lengths_mm)
    return Spall(
        length=jnp.asarray(np.tile(np.asarray(config.lengths_mm) * MM, 2)),
        width=jnp.full(2 * n, config.width_mm * MM),
        depth=jnp.full(2 * n, config.depth_mm * MM),
    )


def run_simulations(config: StudyConfig, vehicle=None, progress: bool = True):
    """Stage 2: all spall lengths on both tracks in one batched `simulate` call.

    Args:
        config: the study; vehicle: a `Vehicle` (default `Vehicle()`).

    Returns an xarray.Dataset with dims (track: smooth/irregular, spall_length_mm, time):
    `acc_z`, `acc_x` (first gearbox housing, wheelset 1, vertical z downward and
    longitudinal, m/s^2), `speed` (m/s), `distance` (m), `creep` (wheelset 1's creep
    velocity r_w beta_w' - x_w', m/s), and `status` (track, spall_length_mm;
    `railgear_jax.Status` codes). Attributes carry the sample rate and the configuration.
    """
    import xarray as xr

    from ..._status import STATUS_MEANING
    from ...simulation._simulate import simulate
    from ...vehicle._vehicle import Vehicle

    vehicle = Vehicle() if vehicle is None else vehicle
    scenario = study_scenario(config)
    n = len(config.lengths_mm)
    track = study_tracks(vehicle, scenario, config)
    kwargs = {} if config.dt is None else {"dt": config.dt}
    t0 = time.perf_counter()
    ds = simulate(vehicle, scenario, study_spalls(config), track=track, sample_rate=config.sample_rate, progress=progress, **kwargs)
    wall = time.perf_counter() - t0
    shape = (2, n, ds.sizes["time"])
    dims = ("track", "spall_length_mm", "time")

    def first(name):
        v = ds[name]
        return np.asarray((v.isel(wheelset=0) if "wheelset" in v.dims else v).values).reshape(shape)

    data = {k: (dims, first(name), attrs) for k, (name, attrs) in STUDY_SIGNALS.items()}
    meaning = "; ".join(f"{int(c)} = {m}" for c, m in STATUS_MEANING.items())
    data["status"] = (("track", "spall_length_mm"), np.asarray(ds.status.values).reshape(2, n), {"meaning": meaning})
    out = xr.Dataset(
        data,
        coords={
            "track": ("track", list(TRACKS)),
            "spall_length_mm": ("spall_length_mm", np.asarray(config.lengths_mm), {"units": "mm", "long_name": "spall length (along the face width)"}),
            "time": ("time", ds.time.values, {"units": "s"}),
        },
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
        fingerprint=simulation_fingerprint(config, vehicle),
    )
    return out
