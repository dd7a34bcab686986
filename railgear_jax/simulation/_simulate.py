"""`simulate`: the vehicle ODE solved at a constant step, with decimated, named output.

Pipeline (each step a pure function of arrays; the Python layer only validates, batches
and labels):

    Vehicle, Spall(s) ──► stiffness tables (4, n) ──► Case ──► equilibrium y0
                                                        │
                 chunks of simulated time: RK4 (lax.scan or diffrax), output every n_sub steps
                                                        │
                         named signals ──► xarray.Dataset (time, wheelset[, case])

Solver: classical RK4 at a constant step (default `DEFAULT_STEP`; the step is
refused above RK4's stability limit for the model, `max_stable_step`, 8.9e-5 s for
`Vehicle()`), through diffrax by default (`Integrator.DIFFRAX`: one diffrax step of
`RK4Substeps` per output sample), or the hand-written lax.scan (`Integrator.SCAN`, the same
arithmetic to round-off; `_solvers`). Statuses are `railgear_jax.Status` codes
(docs/design.md sec. 7).

Precision: `dtype=jnp.float64` (default) or `jnp.float32`; the state is a perturbation about
the rolling motion, so float32 keeps the spall's signature (tests/simulation/test_simulation_float32.py).
In float32 the case and its steady state are built in float64 when the process has it
enabled, then rounded.

Batches: any leaf of the vehicle, the scenario or the spall(s) given with a leading axis of
length B (instead of a scalar), or a batch of track profiles, makes a batch of B cases that
is vmapped (one compiled program for the batch; cases advance in lockstep).
"""

from __future__ import annotations

import math
import sys
import time as _time

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .._precision import require_x64
from .._status import STATUS_MEANING, Status
from ..gear._table import MeshStiffnessTable
from ..vehicle._dynamics import Case, make_case
from ..vehicle._scenario import AbstractScenario, ConstantSpeed, TractionRun
from ..vehicle._bodies import N_WHEELSETS
from ..vehicle._vehicle import Vehicle
from ._batching import Axes, as_array, axes, batch_info, case_axes
from .._defaults import DEFAULT_POINTS_PER_MESH, DEFAULT_SAMPLE_RATE, DEFAULT_STEP, EQUILIBRIUM_TOLERANCE
from .._units import KMH
from ._signals import SIGNALS
from ._sharding import available_devices, check_devices
from ._solvers import DEFAULT_INTEGRATOR, cast_floats, chunk_runner, equilibrium_fn, initial_signals_fn
from ._validate import check_dtype, check_seed, check_solver, effective_step, make_track, track_extent, validate_inputs


# ---- tables and cases ----------------------------------------------------------------------
def case_tables(pair, spalls=None, spall_wheelset: int = 1, points_per_mesh: int = DEFAULT_POINTS_PER_MESH,
                on_invalid: str = "raise") -> MeshStiffnessTable:
    """The four mesh stiffness tables, values (4, n): `spalls` on wheelset `spall_wheelset` (1..4;
    an int, or a traced integer array: the drive is then data, and cases of different drives
    vmap into one program); `on_invalid`: what a traced invalid spall does (`gear.checked_spalls`).

    The healthy table is mesh-periodic, so it is tiled onto the spalled table's period.
    """
    from ..gear._tvms import stiffness_table

    healthy = stiffness_table(pair, None, points_per_mesh=points_per_mesh)
    if spalls is None:
        return MeshStiffnessTable(values=jnp.broadcast_to(healthy.values, (N_WHEELSETS,) + healthy.values.shape), period=healthy.period)
    bad = stiffness_table(pair, spalls, points_per_mesh=points_per_mesh, on_invalid=on_invalid)
    cycles = bad.values.shape[-1] // points_per_mesh
    h = jnp.tile(healthy.values[:points_per_mesh], cycles)
    spalled = jnp.arange(N_WHEELSETS) == jnp.asarray(spall_wheelset) - 1
    vals = jnp.where(spalled[:, None], bad.values[None, :], h[None, :])
    return MeshStiffnessTable(values=vals, period=bad.period)


def build_case(
    vehicle: Vehicle,
    scenario: AbstractScenario,
    spalls=None,
    profile=None,
    *,
    spall_wheelset: int = 1,
    points_per_mesh: int = DEFAULT_POINTS_PER_MESH,
    dtype=None,
    on_invalid: str = "raise",
) -> Case:
    """One Case from its inputs: pure and traceable (no validation; jit, vmap, grad apply).

    `profile` is a TrackProfile or None (smooth); `spall_wheelset` is 1..4 (an int or a traced integer);
    `dtype` (jnp.float32 or jnp.float64; None: as computed) rounds the case's arrays;
    `on_invalid`: what a traced spall outside its bounds does (`gear.checked_spalls`).
    """
    tables = case_tables(vehicle.gear, spalls, spall_wheelset, points_per_mesh, on_invalid)
    return cast_floats(make_case(vehicle, tables, scenario, profile), dtype)


def max_speed_bound(vehicle: Vehicle, scenario: AbstractScenario) -> float:
    """An upper bound of the speed the scenario reaches, m/s (`AbstractScenario.max_speed_bound`)."""
    return scenario.max_speed_bound(vehicle)


# ---- prepare and run -------------------------------------------------------------------------
class Prepared(eqx.Module):
    """A prepared simulation: the case(s), their steady state, and the static layout."""

    case: Case
    y0: jax.Array
    creep: jax.Array
    residual: jax.Array
    batch: int | None = eqx.field(static=True)
    axes: object = eqx.field(static=True)
    n_sub: int = eqx.field(static=True)
    dt: float = eqx.field(static=True)
    n_samples: int = eqx.field(static=True)


def prepare(
    vehicle: Vehicle,
    scenario: AbstractScenario,
    spalls=None,
    *,
    track=None,
    sample_rate: float = DEFAULT_SAMPLE_RATE,
    dt: float = DEFAULT_STEP,
    spall_wheelset: int = 1,
    points_per_mesh: int = DEFAULT_POINTS_PER_MESH,
    seed: int = 0,
    dtype=jnp.float64,
) -> Prepared:
    """Validate, build the case(s) (batched if any input is) and solve their steady state.

    `dtype`: jnp.float64 (default; requires float64 enabled) or jnp.float32: the case's arrays
    and the state are rounded to it after the steady state is solved (in float64 when the
    process has it enabled).
    """
    dtype = check_dtype(dtype)
    if dtype == np.float64:
        require_x64("railgear_jax.prepare")
    seed = check_seed(seed)
    validate_inputs(
        vehicle, scenario, spalls, sample_rate=sample_rate, dt=dt, track=track,
        spall_wheelset=spall_wheelset, points_per_mesh=points_per_mesh,
    )
    n_sub, dt = effective_step(sample_rate, dt)
    n_samples = int(round(scenario.duration * sample_rate))
    if n_samples < 1:
        raise ValueError(f"the duration {scenario.duration:g} s is shorter than one output sample (1/{sample_rate:g} s)")
    length, start = track_extent(vehicle, scenario)
    profile = make_track(track, seed, length=length, start=start)
    # Python numbers would be baked into the compiled program (a recompile per value) and
    # cannot be vmapped: make every leaf an array.
    vehicle, scenario, spalls = jax.tree.map(as_array, (vehicle, scenario, spalls))
    flags, B = batch_info(vehicle, scenario, spalls, profile)

    def build(veh, sc, sp, tr):
        return build_case(veh, sc, sp, tr, spall_wheelset=spall_wheelset, points_per_mesh=points_per_mesh)

    if B is None:
        case = build(vehicle, scenario, spalls, profile)
        layout = False
    else:
        in_axes = tuple(axes(flags[k]) for k in ("vehicle", "scenario", "spalls", "track"))
        c_axes = case_axes(flags)
        case = eqx.filter_vmap(build, in_axes=in_axes, out_axes=c_axes)(vehicle, scenario, spalls, profile)
        layout = Axes(c_axes)
    eq = equilibrium_fn(layout)(case)
    case, y0 = cast_floats((case, eq.y0), dtype)
    return Prepared(case=case, y0=y0, creep=eq.creep, residual=eq.residual, batch=B, axes=layout, n_sub=n_sub, dt=dt, n_samples=n_samples)


def _progress(c, n_chunks, chunk, n_total, fs, start):
    el = _time.perf_counter() - start
    done = (c + 1) / n_chunks
    print(
        f"\rrailgear simulate: {min((c + 1) * chunk, n_total) / fs:7.2f} / {n_total / fs:.2f} s simulated "
        f"({100 * done:5.1f}%), {el:6.1f} s wall, ETA {el / done - el:6.1f} s",
        end="",
        file=sys.stderr,
        flush=True,
    )


def run(
    prepared: Prepared, *, solver=DEFAULT_INTEGRATOR, chunk_time: float = 1.0, progress: bool | None = None,
    adjoint=None, devices: int | None = None,
):
    """Integrate a prepared case: (times (N+1,), signals dict of arrays, status). Differentiable.

    The run is split into equal chunks of at most `chunk_time` simulated seconds (one
    compiled program per configuration), with progress on stderr when `progress` (default:
    runs longer than 2 s of simulated time). A case's status is the first non-OK status of
    its chunks (`railgear_jax.Status`). `solver`: an `Integrator` or its name; `adjoint`:
    see `integrate` (e.g. `diffrax.ForwardMode()` under jax.jvp / jax.jacfwd). `devices`:
    a batch is split over this many local devices (None: all of them; one CPU device
    unless `jax_num_cpu_devices` says more, see `railgear_jax.simulation._sharding`);
    under a transformation of `run` itself (grad, jvp, vmap, jit) it runs on one device,
    as diffrax's adjoint does not transpose through the split.
    """
    solver = check_solver(solver)
    devices = check_devices(devices)
    n_devices = available_devices() if devices is None else devices
    if isinstance(chunk_time, bool) or not isinstance(chunk_time, (int, float)) or not (chunk_time > 0 and math.isfinite(chunk_time)):
        raise ValueError(f"chunk_time must be a finite number of seconds > 0, got {chunk_time!r}")
    p = prepared
    if any(isinstance(x, jax.core.Tracer) for x in jax.tree.leaves((p.y0, p.case))):
        n_devices = 1
    fs = 1.0 / (p.n_sub * p.dt)
    n_total = p.n_samples
    per_chunk = max(int(round(chunk_time * fs)), 1)
    n_chunks = max(int(math.ceil(n_total / per_chunk)), 1)
    chunk = int(math.ceil(n_total / n_chunks))
    batched = p.batch is not None
    runner = chunk_runner(chunk, p.n_sub, p.dt, solver, p.axes, adjoint, n_devices if batched else 1)
    if progress is None:
        progress = n_total / fs > 2.0
    pieces = [initial_signals_fn(p.axes)(p.y0, p.case)]
    y = p.y0
    status = jnp.zeros((p.batch,) if batched else (), jnp.int32)
    # chunk start times in the state's dtype: a float64 scalar would promote a float32 run
    t_start = lambda c: jnp.asarray(c * chunk * p.n_sub * p.dt, dtype=p.y0.dtype)  # noqa: E731
    start = _time.perf_counter()
    for c in range(n_chunks):
        y, sig, st = runner(y, t_start(c), p.case)
        status = jnp.where(status != 0, status, st)
        pieces.append(sig)
        if progress:
            jax.block_until_ready(y)
            _progress(c, n_chunks, chunk, n_total, fs, start)
    if progress:
        print(file=sys.stderr)
    t_axis = 1 if batched else 0

    def join(first, *rest):
        out = jnp.concatenate([jnp.expand_dims(first, t_axis), *rest], axis=t_axis)
        return jax.lax.slice_in_dim(out, 0, n_total + 1, axis=t_axis)

    sig = jax.tree.map(join, pieces[0], *pieces[1:])
    return jnp.arange(n_total + 1) / fs, sig, status


# ---- the user's way in -------------------------------------------------------------------------
def _dataset(prep: Prepared, times, sig, status, attrs: dict):
    import xarray as xr

    lead = ("case",) if prep.batch is not None else ()
    data = {}
    for name, s in SIGNALS.items():
        dims = lead + (("time", "wheelset") if s.per_wheelset else ("time",))
        data[name] = xr.Variable(dims, np.asarray(sig[name]), attrs={"units": s.unit, "long_name": s.description})
    meaning = "; ".join(f"{int(k)}: {v}" for k, v in STATUS_MEANING.items())
    data["status"] = xr.Variable(lead, np.asarray(status), attrs={"meaning": meaning})
    data["creep_at_start"] = xr.Variable(lead + ("wheelset",), np.asarray(prep.creep), attrs={"units": "m/s"})
    coords = {"time": ("time", np.asarray(times), {"units": "s"}), "wheelset": np.arange(1, 5)}
    if prep.batch is not None:
        coords["case"] = np.arange(prep.batch)
    ds = xr.Dataset(data, coords=coords)
    ds.attrs.update(attrs)
    return ds


def simulate(
    vehicle: Vehicle | None = None,
    scenario: AbstractScenario | None = None,
    spalls=None,
    *,
    track=None,
    seed: int = 0,
    sample_rate: float = DEFAULT_SAMPLE_RATE,
    dt: float = DEFAULT_STEP,
    spall_wheelset: int = 1,
    points_per_mesh: int = DEFAULT_POINTS_PER_MESH,
    solver=DEFAULT_INTEGRATOR,
    chunk_time: float = 1.0,
    progress: bool | None = None,
    dtype=jnp.float64,
    devices: int | None = None,
):
    """Simulate the vehicle and return an xarray.Dataset of named signals.

    Args:
        vehicle: a `Vehicle` (default `Vehicle()`: Table 1 plus the documented assumptions).
        scenario: `TractionRun()` (default, the paper's run), `ConstantSpeed(speed, duration=...)`
            or any `AbstractScenario`.
        spalls: a `Spall`, a sequence of them, or None (healthy); on gearbox `spall_wheelset`.
        track: a name in `railgear_jax.TRACK_SPECTRA`, "none"/None (smooth), or a TrackProfile
            (a measured, non-periodic one must cover the wheels' path).
        seed: the track sample's random seed (0 .. 2**32 - 1).
        sample_rate: output rate, Hz (at least twice the highest mesh frequency).
        dt: integration step, s (rounded so that the output falls on steps; at most RK4's
            stability limit for the vehicle, `max_stable_step`).
        spall_wheelset: the spalled gearbox, 1..4 from the front (the paper's numbering).
        points_per_mesh: stiffness table points per mesh period (>= 8).
        solver: `Integrator.DIFFRAX` (default: RK4 through diffrax.diffeqsolve, one
            diffrax step per output sample) or `Integrator.SCAN` (the same RK4 as a
            hand-written lax.scan), or their names "diffrax", "scan".
        chunk_time: simulated seconds per compiled chunk (progress granularity).
        progress: print progress on stderr (default: runs longer than 2 s).
        dtype: jnp.float64 (default) or jnp.float32 (state and case arrays; see the module
            docstring for its accuracy).
        devices: a batch is split over this many local devices (None: all; see `run`).

    Leaves of vehicle/scenario/spalls given with a leading axis of length B make a batch of
    B cases (dimension "case").

    Returns:
        xarray.Dataset with coordinates time (s) and wheelset (1..4) [and case], the
        variables of `SIGNALS` (units in attrs), `status` (per case, `railgear_jax.Status`
        codes, 0 = success) and `creep_at_start`.
    """
    dtype = check_dtype(dtype)
    if dtype == np.float64:
        require_x64("railgear_jax.simulate")
    vehicle = Vehicle() if vehicle is None else vehicle
    scenario = TractionRun() if scenario is None else scenario
    solver = check_solver(solver)
    check_devices(devices)
    prep = prepare(
        vehicle, scenario, spalls, track=track, sample_rate=sample_rate, dt=dt,
        spall_wheelset=spall_wheelset, points_per_mesh=points_per_mesh, seed=seed, dtype=dtype,
    )
    times, sig, status = run(prep, solver=solver, chunk_time=chunk_time, progress=progress, devices=devices)
    no_steady = (status == Status.OK) & ~(prep.residual < EQUILIBRIUM_TOLERANCE)
    status = jnp.where(no_steady, jnp.int32(Status.NO_STEADY_STATE), status)
    attrs = dict(
        scenario=scenario.name,
        duration_s=scenario.duration,
        sample_rate_hz=1.0 / (prep.n_sub * prep.dt),
        dt_s=prep.dt,
        solver=solver.value,
        dtype=dtype.name,
        initial_speed_kmh=float(np.max(np.asarray(scenario.initial_speed))) / KMH,
        spall_wheelset=int(spall_wheelset),
        track=str(track) if (track is None or isinstance(track, str)) else type(track).__name__,
        seed=seed,
        z_axis="downward (paper convention)",
    )
    return _dataset(prep, times, sig, status, attrs)


def natural_frequencies(vehicle: Vehicle | None = None, scenario: AbstractScenario | None = None):
    """Undamped natural frequencies (Hz, ascending) of the model linearised about its steady state.

    Mesh stiffness frozen at the healthy table's mean, adhesion off (its creep terms are
    velocity-dependent). Returns (frequencies (81,), mode shapes (81, 81), the Prepared case).
    """
    import scipy.linalg

    from ..vehicle._dynamics import IQ, stiffness_matrix

    require_x64("railgear_jax.natural_frequencies")
    vehicle = Vehicle() if vehicle is None else vehicle
    scenario = ConstantSpeed(speed=40.0 * KMH) if scenario is None else scenario
    prep = prepare(vehicle, scenario, None)
    K = np.asarray(stiffness_matrix(prep.y0[IQ], prep.case))
    M = np.asarray(prep.case.structure.mass)
    w2, vecs = scipy.linalg.eigh(0.5 * (K + K.T), np.diag(M))
    return np.sqrt(np.clip(w2, 0, None)) / (2 * np.pi), vecs, prep
