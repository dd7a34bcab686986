"""Field-like benchmark records for the spall identification, made as the README's records are
made and never from the identification's own settings.

Every record: the simulator at step `FIELD_STEP` (1e-5 s) with `FIELD_POINTS_PER_MESH` (128)
stiffness-table points per mesh (the identification runs 2e-5 s and 64); the nuisance drawn off
the defaults (mesh damping ratio 0.05-0.10, eccentricity 5-15 um, manufacturing TE 2-8 um,
uniform, as the README's records; the eccentricity's phase relative to the spalled tooth follows
from the tooth drawn, 0-21); an unknown track seed; the first `SETTLE_S` after the quiet start
dropped; Gaussian white noise of RMS `NOISE_FRACTION` (0.1, 20 dB) of each housing channel's own
RMS on every housing (acc_z and acc_x of housings 1-4); the spall (4 mm wide and deep) on the
drive and tooth drawn. With `vehicle_drawn`, the vehicle's assumed stiffnesses, dampings and
heights (`drawn_assumptions()`: ASSUMPTIONS entries of kind "physical" that set a Vehicle field
in N/m, N s/m, N m/rad, N m s/rad or m, less the nuisance above, the wheel radius and the running
resistance) are drawn across [low, high] with `railgear_jax.with_assumption`: log-uniform where
high/low >= 10 (a decade or more), else uniform.

    from _field_records import FIELD_KINDS, make_records
    records = make_records(FIELD_KINDS["smooth_2s_drive23"], 4)   # [(xarray.Dataset, truth dict)]

A record is drawn from (spec.seed, its index) alone: record k of a kind is the same whatever N.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

FIELD_STEP = 1.0e-5
"""s: the records' integration step (finer than the identification's)."""
FIELD_POINTS_PER_MESH = 128
"""Stiffness-table points per mesh period of the records (finer than the identification's)."""
SAMPLE_RATE = 10_000.0
SETTLE_S = 0.5
"""s dropped after the quiet start: a measured record is in steady state."""
NOISE_FRACTION = 0.10
"""Noise RMS / signal RMS per housing channel: 20 dB SNR."""
SPALL_WIDTH_DEPTH = 4e-3
"""m: the spall's width and depth (the identification's default sizes, known)."""
TEETH = 22
"""Pinion teeth (Table 2): the spall's tooth is drawn in 0..TEETH-1."""

_NUISANCE_RANGES = {"mesh_damping_ratio": (0.05, 0.10), "eccentricity_error": (5e-6, 15e-6),
                    "manufacturing_error": (2e-6, 8e-6)}
_DRAWN_UNITS = ("N/m", "N s/m", "N m/rad", "N m s/rad", "m")
_NOT_DRAWN = ("wheel_radius", "eccentricity_error", "manufacturing_error", "davis_b")
LOG_UNIFORM_RATIO = 10.0
"""Ranges with high/low at or above this are drawn log-uniform, the others uniform."""


@dataclasses.dataclass(frozen=True)
class FieldRecordSpec:
    """One kind of benchmark record.

    kind: its name; track: a TRACK_SPECTRA name or "none" (smooth); duration: s kept after the
    settling; speed_kmh, length_mm: uniform ranges (length (0, 0): healthy); drives: the drives
    the spall may sit on; tooth_zero: whether tooth 0 may be drawn; vehicle_drawn: the assumed
    vehicle parameters drawn across their ranges; seed; scenario: "constant" or "traction" (full
    traction from the drawn speed for `duration` s, `TractionRun`).
    """

    kind: str
    track: str
    duration: float
    speed_kmh: tuple[float, float] = (45.0, 70.0)
    length_mm: tuple[float, float] = (4.0, 20.0)
    drives: tuple[int, ...] = (1, 2, 3, 4)
    tooth_zero: bool = True
    vehicle_drawn: bool = False
    seed: int = 0
    scenario: str = "constant"

    @property
    def healthy(self) -> bool:
        return self.length_mm[1] <= 0.0


FIELD_KINDS = {s.kind: s for s in (
    FieldRecordSpec("fra6_10s", "fra6", 10.0, seed=2001),
    FieldRecordSpec("smooth_2s_drive23", "none", 2.0, drives=(2, 3), tooth_zero=False, seed=2002),
    FieldRecordSpec("smooth_2s_vehicle", "none", 2.0, length_mm=(6.0, 20.0), vehicle_drawn=True, seed=2003),
    FieldRecordSpec("fra6_10s_vehicle", "fra6", 10.0, length_mm=(6.0, 20.0), vehicle_drawn=True, seed=2004),
    FieldRecordSpec("fra5_10s", "fra5", 10.0, seed=2005),
    FieldRecordSpec("healthy_fra6_10s", "fra6", 10.0, length_mm=(0.0, 0.0), seed=2006),
    FieldRecordSpec("smooth_1s_batch", "none", 1.0, speed_kmh=(40.0, 70.0), drives=(1,), seed=2007),
    # the varying-speed fit's kind: made here, identified where `identify` accepts it
    FieldRecordSpec("fra6_traction_10s", "fra6", 10.0, speed_kmh=(40.0, 40.0), seed=2008, scenario="traction"),
)}
"""The benchmark's kinds by name (the accuracy targets' table in docs/identification.md)."""


def drawn_assumptions() -> dict:
    """{name: Assumption} of the vehicle parameters a `vehicle_drawn` record draws."""
    from railgear_jax import ASSUMPTIONS

    return {n: a for n, a in ASSUMPTIONS.items()
            if a.is_physical and a.unit in _DRAWN_UNITS and n not in _NOT_DRAWN
            and a.paths and all(p.startswith("Vehicle.") for p in a.paths)}


def draw_truth(spec: FieldRecordSpec, index: int) -> dict:
    """Record `index` of `spec`: every random choice, from (spec.seed, index) alone (SI)."""
    rng = np.random.default_rng([spec.seed, index])
    truth = {"kind": spec.kind, "index": index, "track": spec.track, "duration": spec.duration, "scenario": spec.scenario}
    truth["speed_kmh"] = float(rng.uniform(*spec.speed_kmh))
    truth["length"] = 0.0 if spec.healthy else 1e-3 * float(rng.uniform(*spec.length_mm))
    truth["drive"] = int(rng.choice(spec.drives))
    truth["tooth"] = int(rng.integers(0 if spec.tooth_zero else 1, TEETH))
    truth["nuisance"] = {k: float(rng.uniform(*r)) for k, r in _NUISANCE_RANGES.items()}
    vehicle = {}
    if spec.vehicle_drawn:
        for name, a in drawn_assumptions().items():
            if a.low > 0 and a.high / a.low >= LOG_UNIFORM_RATIO:
                vehicle[name] = float(math.exp(rng.uniform(math.log(a.low), math.log(a.high))))
            else:
                vehicle[name] = float(rng.uniform(a.low, a.high))
    truth["vehicle"] = vehicle
    truth["track_seed"] = int(rng.integers(1000, 10**6))
    truth["noise_seed"] = int(rng.integers(0, 2**31))
    return truth


def true_vehicle(truth: dict):
    """The `Vehicle` a record was simulated with."""
    import railgear_jax as rg

    v = rg.Vehicle(**truth["nuisance"])
    for name, value in truth["vehicle"].items():
        v = rg.with_assumption(v, name, value)
    return v


def simulate_truth(truth: dict, *, noise: bool = True, dt: float = FIELD_STEP,
                   points_per_mesh: int = FIELD_POINTS_PER_MESH, settle_s: float = SETTLE_S):
    """The record (xarray.Dataset: gearbox_acc_z, gearbox_acc_x (time, wheelset 1-4), speed) of
    `truth`; `noise=False`: the noiseless signal the noise is scaled to. `dt`, `points_per_mesh`,
    `settle_s` are the benchmark's unless a test needs a cheaper record."""
    import railgear_jax as rg
    from railgear_jax import KMH
    from railgear_jax.vehicle import ConstantSpeed, TractionRun

    v0 = truth["speed_kmh"] * KMH
    if truth["scenario"] == "traction":
        scenario = TractionRun(start_speed=v0, stable_time=settle_s, traction_time=truth["duration"])
    else:
        scenario = ConstantSpeed(v0, duration=truth["duration"] + settle_s)
    L = truth["length"]
    spall = rg.Spall(L, SPALL_WIDTH_DEPTH, SPALL_WIDTH_DEPTH, tooth=truth["tooth"]) if L > 0 else None
    ds = rg.simulate(true_vehicle(truth), scenario, spall, dt=dt, points_per_mesh=points_per_mesh,
                     sample_rate=SAMPLE_RATE, spall_wheelset=truth["drive"], track=truth["track"],
                     seed=truth["track_seed"], progress=False)
    ds = ds.sel(time=slice(settle_s - 1e-9, None))
    ds = ds.assign_coords(time=("time", ds.time.values - ds.time.values[0], {"units": "s"}))
    ds = ds[["gearbox_acc_z", "gearbox_acc_x", "speed"]]
    if noise:
        ds = add_noise(ds, truth["noise_seed"])
    ds.attrs.update(field_kind=truth["kind"], field_index=truth["index"])
    return ds


def add_noise(ds, seed: int):
    """`ds` with white Gaussian noise of RMS NOISE_FRACTION x each housing channel's RMS added
    (acc_z and acc_x, each housing on its own)."""
    rng = np.random.default_rng(seed)
    ds = ds.copy(deep=True)
    for c in ("gearbox_acc_z", "gearbox_acc_x"):
        a = ds[c].values
        ds[c].values = a + NOISE_FRACTION * np.sqrt(np.mean(a**2, axis=0)) * rng.standard_normal(a.shape)
    return ds


def make_records(spec: FieldRecordSpec, n: int, *, start: int = 0, **kw) -> list:
    """Records start .. start+n-1 of `spec`: [(xarray.Dataset, truth)]; `kw` as `simulate_truth`."""
    out = []
    for k in range(start, start + n):
        truth = draw_truth(spec, k)
        out.append((simulate_truth(truth, **kw), truth))
    return out
