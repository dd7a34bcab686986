"""The identification problem of one record: its features, the model settings, the unknowns and
priors, validated and built once before anything is compiled (`build_problem`)."""

from __future__ import annotations

import dataclasses
import math

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from .._defaults import DEFAULT_POINTS_PER_MESH, DEFAULT_SPALL_SIZE, DEFAULT_STEP
from . import _features as F
from ._forward import PARAMETERS
from ._priors import (
    PHASE_STARTS,
    PRIORS,
    UNKNOWNS,
    check_nuisance,
    is_vehicle_nuisance,
    parameter_bounds,
    to_coordinate,
    to_physical,
    vehicle_nuisance_prior,
)
from ._record import MIN_REVOLUTIONS, RecordError, acceleration, check_record, select_housings
from ._spectral_line import follow_mesh_phase, mesh_line

MODEL_REVS = 8  # revolutions in each model window's TSA (docs/identification.md, "Optimiser")
SETTLE_REVS = 1  # revolutions run before each window (the state is continued)
PROFILE_SETTLE_REVS = 8  # a profile point moves far from the anchor: settle longer
COLD_START_S = 0.5  # s from the quiet start before the first window (slowest mode ~0.1 s)
DRIFT_WINDOWS = 8
"""Successive model windows (after the cold start, at the start parameters) over which the
model's own feature drift is measured when `identify(model_drift=True)`: 8 windows of 1 + 8
revolutions span 1.6-2.8 s of model time at 70-40 km/h, the order of the beat periods of the
four drives' mesh phases (2-5 s)."""


@dataclasses.dataclass(frozen=True)
class Settings:
    """The static part of a Problem (hashable: the compiled programs are cached on it).

    free: names estimated, unknowns first; channels: the signal of each model output column
    (its housing is `Problem.housings`, data); n_sub, dt: RK4 steps per sample and step (s);
    points_per_mesh: stiffness table; orders: pinion orders of the features; n_settle,
    n_window, n_profile_settle, n_cold: output samples settled before a window, in a window,
    before a profile point's window, from the quiet start; iterations: Levenberg-Marquardt
    iterations; dtype: the model's precision (the fit's algebra is float64); model_drift:
    the model's drift as a variance term (`_residuals.model_drift`); vehicle_nuisance: the
    ASSUMPTIONS entries of the Vehicle estimated as nuisance, after PARAMETERS in `names`.
    """

    free: tuple
    channels: tuple
    n_sub: int
    dt: float
    points_per_mesh: int
    orders: tuple
    n_settle: int
    n_window: int
    n_profile_settle: int
    n_cold: int
    iterations: int
    dtype: str = "float64"
    model_drift: bool = False
    vehicle_nuisance: tuple = ()

    @property
    def names(self) -> tuple:
        """The physical parameter vector's names: PARAMETERS, then `vehicle_nuisance`."""
        return PARAMETERS + self.vehicle_nuisance

    @property
    def index(self) -> tuple:
        """Positions of `free` in `names`."""
        return tuple(self.names.index(n) for n in self.free)

    @property
    def n_unknowns(self) -> int:
        return sum(1 for n in self.free if n in UNKNOWNS)

    @property
    def sample_rate(self) -> float:
        return 1.0 / (self.n_sub * self.dt)


class Problem(eqx.Module):
    """One record's problem: settings (static) and arrays over `Settings.names` (7 + V,) and features (F,).

    drive: the spalled drive, 0-based (() int); housings: the housing of each model output
    column, 0-based ((C,) int): data, so that problems of different drives form one batch.
    measured, sigma: the record's TSA amplitudes and their noise (m/s^2); shaft: the pinion's
    speed from the mesh line (rev/s); fixed: every parameter's value when not estimated (SI);
    lo, hi: bounds; prior_mean, prior_sd: Gaussian priors (sd inf: none). A batch of records is
    a Problem whose arrays have a leading record axis (`stack`).
    """

    settings: Settings = eqx.field(static=True)
    feature_names: tuple = eqx.field(static=True)
    drive: np.ndarray
    housings: np.ndarray
    measured: np.ndarray
    sigma: np.ndarray
    shaft: np.ndarray
    fixed: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    prior_mean: np.ndarray
    prior_sd: np.ndarray

    @property
    def shaft_rate(self):
        """The pinion's angular speed, rad/s."""
        return 2 * math.pi * self.shaft

    def replace(self, **settings):
        """This problem with `settings` fields replaced (e.g. n_cold)."""
        return dataclasses.replace(self, settings=dataclasses.replace(self.settings, **settings))

    def physical(self, theta):
        """p (7 + V,) from the free coordinates theta (n,) and the fixed values (traced)."""
        idx = jnp.asarray(self.settings.index)
        return jnp.asarray(self.fixed).at[idx].set(to_physical(theta, jnp.asarray(self.lo)[idx], jnp.asarray(self.hi)[idx]))

    def start_coordinates(self, starts) -> np.ndarray:
        """(S, n) start coordinates: lengths `starts` (m) x PHASE_STARTS (when the phase is
        estimated), the others at their prior means (or fixed values)."""
        free = self.settings.free
        phases = PHASE_STARTS if "eccentricity_phase" in free else (None,)
        rows = []
        for L, ph in ((L, ph) for L in starts for ph in phases):
            th = []
            for n in free:
                i = self.settings.names.index(n)
                val = L if n == "length" else ph if n == "eccentricity_phase" else (PRIORS[n][0] if n in PRIORS else self.fixed[i])
                th.append(float(to_coordinate(np.float64(val), self.lo[i], self.hi[i])))
            rows.append(th)
        return np.array(rows)


def batch_key(settings: Settings) -> tuple:
    """What records of one batch must share (sample rate, signals, orders, the estimated names,
    precision of the fit): the rest of their settings are windows; the drive and the housings
    are data (`Problem.drive`, `Problem.housings`), which may differ within a batch."""
    return dataclasses.replace(settings, n_settle=0, n_window=0, n_profile_settle=0, n_cold=0)


def model_windows(sample_rate: float, shaft: float) -> dict:
    """The window lengths (output samples) of a record sampled at `sample_rate` (Hz) whose pinion
    turns at `shaft` (rev/s): SETTLE_REVS, MODEL_REVS (+ 4 samples of interpolation margin),
    PROFILE_SETTLE_REVS revolutions, and COLD_START_S."""
    per_rev = sample_rate / shaft
    return {"n_settle": math.ceil(SETTLE_REVS * per_rev), "n_window": math.ceil(MODEL_REVS * per_rev) + 4,
            "n_profile_settle": math.ceil(PROFILE_SETTLE_REVS * per_rev), "n_cold": math.ceil(COLD_START_S * sample_rate)}


SPEED_BANDS_PER_OCTAVE = 4
"""Speed bands of `speed_band`: 4 per doubling of the pinion speed (each 19 % wide), so that
40-70 km/h spans 4 bands; a record's windows are its band's, at most 19 % longer than its own."""


def speed_band(problem) -> tuple[int, dict]:
    """(band, windows): the speed band of a record's pinion speed (`SPEED_BANDS_PER_OCTAVE`) and the
    windows (`model_windows`) of the band's slowest speed, which serve every record of the band.
    Fixed by the record alone: records of one band share one compiled program, in any batch and
    any run (through the persistent compilation cache)."""
    band = math.floor(math.log2(float(problem.shaft)) * SPEED_BANDS_PER_OCTAVE)
    return band, model_windows(problem.settings.sample_rate, 2.0 ** (band / SPEED_BANDS_PER_OCTAVE))


def windows_of(settings) -> dict:
    """The window lengths (output samples) that serve every one of `settings`: the longest."""
    keys = ("n_settle", "n_window", "n_profile_settle", "n_cold")
    return {k: max(getattr(c, k) for c in settings) for k in keys}


def stack(problems, **settings) -> Problem:
    """One batch Problem from records of the same sample rate, channels and orders: the longest
    windows (lowest speed) serve every record; `settings` replaces further fields. The batch has
    no feature names (each record's, which name its housings, are its own Problem's), so that
    records of other drives and housings share its program."""
    s = [p.settings for p in problems]
    if len({batch_key(c) for c in s}) > 1:
        raise RecordError("a batch of records must share sample rate, channels and the number of housings")
    problems = [dataclasses.replace(p.replace(**{**windows_of(s), **settings}), feature_names=()) for p in problems]
    import jax

    return jax.tree.map(lambda *x: np.stack(x), *problems)


def _channels(record, rec, wheelset, housings, channels):
    """((signal, ...), housings 1-based, {signal: (n, W) array}) present in the record."""
    hs = select_housings(housings, wheelset, rec.wheelsets)
    if channels is None:
        channels = ("gearbox_acc_z",) + (("gearbox_acc_x",) if "gearbox_acc_x" in record else ())
    sigs = {"gearbox_acc_z": rec.acc}
    if "gearbox_acc_x" in channels:
        if "gearbox_acc_x" not in record:
            raise RecordError("channels: the record has no 'gearbox_acc_x'")
        sigs["gearbox_acc_x"] = acceleration(record, "gearbox_acc_x", rec.wheelsets)
    for c in channels:
        if c not in sigs:
            raise ValueError(f"channels: {c!r} is not one of gearbox_acc_z, gearbox_acc_x")
    return tuple(channels), hs, sigs


def _fixed_values(vehicle, fixed, bounds) -> dict:
    """Every parameter's value when not estimated: the default spall width and depth
    (`DEFAULT_SPALL_SIZE`), the vehicle's nuisance, `fixed`."""
    base = {"length": 0.0, "width": DEFAULT_SPALL_SIZE, "depth": DEFAULT_SPALL_SIZE,
            "damping_ratio": float(np.asarray(vehicle.mesh_damping_ratio)),
            "eccentricity": float(np.asarray(vehicle.eccentricity_error)),
            "manufacturing": float(np.asarray(vehicle.manufacturing_error)),
            "eccentricity_phase": float(np.asarray(vehicle.eccentricity_phase))}
    for k, val in (fixed or {}).items():
        if k not in base:
            raise ValueError(f"fixed: {k!r} is not one of {', '.join(base)}")
        lo_k, hi_k = bounds[k]
        if not (np.isfinite(val) and lo_k <= val <= hi_k):
            raise ValueError(f"fixed: {k} = {val!r} is outside its bounds {lo_k:g}..{hi_k:g} (SI)")
        base[k] = float(val)
    return base


def _pinion_angle(rec, vehicle, wheelset: int):
    """(pinion speed rev/s, pinion angle (n,) rad from 0) of a constant-speed checked record:
    the speed from the spalled housing's mesh line, the angle following its mesh phase."""
    r_w = float(np.asarray(vehicle.wheel_radius))
    zp = vehicle.gear.pinion_teeth
    spalled = rec.acc[:, list(rec.wheelsets).index(wheelset)]
    f_guess = vehicle.gear.gear_teeth * float(np.mean(rec.speed)) / (2 * math.pi * r_w)
    shaft = mesh_line(spalled, rec.sample_rate, f_guess) / zp
    return shaft, follow_mesh_phase(rec.time, spalled, 2 * math.pi * shaft * (rec.time - rec.time[0]), zp)


def record_pinion_angle(record, vehicle, wheelset: int = 1):
    """(pinion speed rev/s, pinion angle (n,) rad from the record's start) of a constant-speed
    record, as `build_problem` reads them from the housing of drive `wheelset` (1-based)."""
    return _pinion_angle(check_record(record, vehicle, wheelset), vehicle, wheelset)


def build_problem(
    record, vehicle, *, wheelset: int = 1, unknowns=("length",), nuisance=(), housings=None, channels=None,
    orders=None, fixed=None, iterations: int = 1, dt: float = DEFAULT_STEP, points_per_mesh: int = DEFAULT_POINTS_PER_MESH,
    tracking=None,
) -> Problem:
    """Validate (before compiling) and extract the record's features (arguments as `identify`'s).

    tracking: (pinion speed rev/s, pinion angle (n,) rad from 0) of the record, in place of the
    constant speed read from its mesh line (a speed band of a varying record, `_bands`)."""
    unknowns, nuisance = tuple(unknowns), tuple(nuisance)
    for u in unknowns:
        if u not in UNKNOWNS:
            raise ValueError(f"unknowns: {u!r} is not one of {', '.join(UNKNOWNS)} (position is not supported)")
    if "length" not in unknowns:
        raise ValueError(f"unknowns must include 'length', got {tuple(unknowns)}")
    if len(set(unknowns)) != len(unknowns):
        raise ValueError(f"unknowns has repeated names: {tuple(unknowns)}")
    nuisance = check_nuisance(nuisance, vehicle)
    vehicle_nuisance = tuple(n for n in nuisance if is_vehicle_nuisance(n))
    if not (isinstance(iterations, int) and iterations >= 1):
        raise ValueError(f"iterations must be an integer >= 1, got {iterations!r}")
    rec = check_record(record, vehicle, wheelset)
    channels, hs, sigs = _channels(record, rec, wheelset, housings, channels)
    ws = list(rec.wheelsets)
    zp = vehicle.gear.pinion_teeth
    shaft, angle = _pinion_angle(rec, vehicle, wheelset) if tracking is None else tracking
    n_revs = int(np.floor(angle[-1] / (2 * math.pi))) - 1
    if n_revs < MIN_REVOLUTIONS:
        raise RecordError(f"the record holds {n_revs} whole pinion revolutions; at least {MIN_REVOLUTIONS} are needed")
    orders = np.asarray(F.default_orders(zp) if orders is None else orders, dtype=int)
    if orders.ndim != 1 or orders.size < 1 or orders.min() < 1 or orders.max() >= F.SAMPLES_PER_REV // 2:
        raise ValueError(f"orders must be integers 1..{F.SAMPLES_PER_REV // 2 - 1}, got {orders}")
    meas, sig, names, chan = [], [], [], []
    for c in channels:
        for h in hs:
            a, s = F.tsa_line_statistics(jnp.asarray(sigs[c][:, ws.index(h)]), jnp.asarray(angle), n_revs, orders)
            meas.append(np.asarray(a))
            sig.append(np.asarray(s))
            names += [f"{c}[{h}] order {k}" for k in orders]
            chan.append((c, h - 1))
    signal_names, housing_index = zip(*chan)
    # numerics of the model window
    fs = rec.sample_rate
    n_sub = max(int(round(1.0 / (fs * dt))), 1)
    b = parameter_bounds(vehicle)
    base = _fixed_values(vehicle, fixed, b)
    settings = Settings(
        free=unknowns + nuisance, channels=signal_names, n_sub=n_sub,
        dt=float(1.0 / (fs * n_sub)), points_per_mesh=points_per_mesh, orders=tuple(int(k) for k in orders),
        **model_windows(fs, shaft), iterations=iterations, vehicle_nuisance=vehicle_nuisance,
    )
    veh = {n: vehicle_nuisance_prior(n, vehicle) for n in vehicle_nuisance}
    return Problem(
        settings=settings, feature_names=tuple(names), drive=np.asarray(int(wheelset) - 1), housings=np.array(housing_index),
        measured=np.concatenate(meas), sigma=np.concatenate(sig),
        shaft=np.asarray(shaft, dtype=np.float64),
        fixed=np.array([base[n] for n in PARAMETERS] + [veh[n][0] for n in vehicle_nuisance]),
        lo=np.array([b[n][0] for n in PARAMETERS] + [veh[n][1] for n in vehicle_nuisance]),
        hi=np.array([b[n][1] for n in PARAMETERS] + [veh[n][2] for n in vehicle_nuisance]),
        prior_mean=np.array([PRIORS.get(n, (0.0, np.inf))[0] for n in PARAMETERS] + [veh[n][0] for n in vehicle_nuisance]),
        prior_sd=np.array([PRIORS.get(n, (0.0, np.inf))[1] for n in PARAMETERS] + [veh[n][3] for n in vehicle_nuisance]),
    )
