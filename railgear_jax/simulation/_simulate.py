"""`simulate`: the vehicle ODE solved by diffrax, with decimated, named output.

Pipeline (each step a pure function of arrays; the Python layer only validates, batches
and labels):

    Vehicle, Spall(s) ──► stiffness tables (4, n) ──► Case ──► equilibrium y0
                                                        │
                 chunks of simulated time: diffrax fixed-step RK4, output every n_sub steps
                                                        │
                         named signals ──► xarray.Dataset (time, wheelset[, case])

Solver: classical RK4 (a diffrax `AbstractERK` with the RK4 tableau) at a constant step
(default `DEFAULT_STEP` = 2e-5 s: the highest natural frequency is about 5 kHz, see
`natural_frequencies`, well inside RK4's stability limit of 8.9e-5 s there, and halving
the step changes the indicators by less than 0.1 %: tests/test_vehicle_dynamics.py),
throw=False, each case's `RESULTS` code returned (the worst over the run). The default
`solver="scan"` is a hand-written lax.scan RK4 on the same vector field (same method, no
per-step bookkeeping; diffrax may add a tiny clipped step at a sample, 3e-7 apart): on the 2-core CPU it is 1.6x faster than diffrax for one case and 3-4x
faster per case under vmap, and only it meets the throughput targets (benchmarks/simulate.py).
`solver="diffrax"` is the reference path; tests check the two agree and that diffrax matches
scipy's solve_ivp.

Batches: any leaf of the vehicle, the scenario or the spall(s) given with a leading axis of
length B (instead of a scalar), or a list of track profiles, makes a batch of B cases that
is vmapped (one compiled program for the batch; cases advance in lockstep).
"""

from __future__ import annotations

DEFAULT_STEP = 2.0e-5
"""Default integration step, s: the largest step whose halving changes the gearbox
indicators by less than 1 % (measured: < 0.1 % from 2e-5 to 1e-5 s at 40 and 80 km/h)."""

import functools
import math
import sys
import time as _time

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ..vehicle._dynamics import N_STATE, Case, make_case, signals, vector_field
from ..vehicle._equilibrium import equilibrium
from ..vehicle._motor import motor_curve
from ..vehicle._scenario import ConstantSpeed, Scenario, TractionRun, running_resistance
from ..gear._table import MeshStiffnessTable
from ..vehicle._vehicle import Vehicle


class RK4(diffrax.AbstractERK):
    """The classical 4th-order Runge-Kutta method (fixed step; no error estimate)."""

    tableau = diffrax.ButcherTableau(
        c=np.array([0.5, 0.5, 1.0]),
        b_sol=np.array([1 / 6, 1 / 3, 1 / 3, 1 / 6]),
        b_error=np.zeros(4),
        a_lower=(np.array([0.5]), np.array([0.0, 0.5]), np.array([0.0, 0.0, 1.0])),
    )
    interpolation_cls = diffrax.ThirdOrderHermitePolynomialInterpolation.from_k

    def order(self, terms):
        return 4


SIGNALS = {
    # name: (unit, per wheelset, description)
    "gearbox_acc_x": ("m/s^2", True, "gearbox housing longitudinal acceleration (absolute, includes the vehicle's)"),
    "gearbox_acc_z": ("m/s^2", True, "gearbox housing vertical acceleration, z downward"),
    "wheel_rail_normal_force": ("N", True, "normal force of one wheel (each wheelset has two), eq. (19)"),
    "adhesion_force": ("N", True, "longitudinal adhesion force of one wheel, eq. (20)"),
    "creep_velocity": ("m/s", True, "v_slip = r_w beta_w' - x_w', eq. (22)"),
    "mesh_force": ("N", True, "gear mesh force, eq. (23)"),
    "dte": ("m", True, "dynamic transmission error delta_m, eq. (24a), compression positive"),
    "mesh_stiffness": ("N/m", True, "time-varying mesh stiffness K_m(theta_p)"),
    "motor_torque": ("N m", True, "motor torque on the rotor, driving sense"),
    "speed": ("m/s", False, "vehicle speed ds/dt"),
    "acceleration": ("m/s^2", False, "vehicle (centre of mass) acceleration"),
    "distance": ("m", False, "distance travelled s"),
}

STATUS_MEANING = (
    "diffrax RESULTS code: 0 successful; other values: see diffrax.RESULTS; -1: non-finite state; "
    "-2: the steady state at t = 0 was not found (equilibrium residual above 1e-3 N)"
)
EQUILIBRIUM_TOLERANCE = 1e-3  # N: the steady state's force residual (converged cases: ~1e-7)


# ---- tables --------------------------------------------------------------------------------
def case_tables(pair, spalls=None, spall_wheelset: int = 0, points_per_mesh: int = 64) -> MeshStiffnessTable:
    """The four mesh stiffness tables, values (4, n): `spalls` on wheelset `spall_wheelset`.

    The healthy table is mesh-periodic, so it is tiled onto the spalled table's period.
    """
    from ..gear._tvms import stiffness_table

    healthy = stiffness_table(pair, None, points_per_mesh=points_per_mesh)
    if spalls is None:
        return MeshStiffnessTable(values=jnp.broadcast_to(healthy.values, (4,) + healthy.values.shape), period=healthy.period)
    bad = stiffness_table(pair, spalls, points_per_mesh=points_per_mesh)
    cycles = bad.values.shape[-1] // points_per_mesh
    h = jnp.tile(healthy.values[:points_per_mesh], cycles)
    vals = jnp.stack([bad.values if i == spall_wheelset else h for i in range(4)])
    return MeshStiffnessTable(values=vals, period=bad.period)


# ---- batching ------------------------------------------------------------------------------
def _leaf_batched(obj, reference) -> object:
    """Pytree of bools: which array leaves of obj carry an extra leading (batch) axis vs reference."""
    return jax.tree.map(lambda a, r: jnp.ndim(a) > jnp.ndim(r), obj, reference)


def _batch_info(vehicle, scenario, spalls, track):
    flags = {}
    sizes = set()
    ref_v = _reference_vehicle(vehicle)
    fv = _leaf_batched(vehicle, ref_v)
    flags["vehicle"] = fv if any(jax.tree.leaves(fv)) else None
    for leaf, b in zip(jax.tree.leaves(vehicle), jax.tree.leaves(fv)):
        if b:
            sizes.add(int(jnp.shape(leaf)[0]))
    fs = jax.tree.map(lambda a: jnp.ndim(a) > 0, scenario)
    flags["scenario"] = fs if any(jax.tree.leaves(fs)) else None
    for leaf, b in zip(jax.tree.leaves(scenario), jax.tree.leaves(fs)):
        if b:
            sizes.add(int(jnp.shape(leaf)[0]))
    if spalls is not None:
        fsp = jax.tree.map(lambda a: jnp.ndim(a) > 0, spalls)
        flags["spalls"] = fsp if any(jax.tree.leaves(fsp)) else None
        for leaf, b in zip(jax.tree.leaves(spalls), jax.tree.leaves(fsp)):
            if b:
                sizes.add(int(jnp.shape(leaf)[0]))
    else:
        flags["spalls"] = None
    if track is not None and jnp.ndim(track.values) > 1:
        flags["track"] = True
        sizes.add(int(track.values.shape[0]))
    else:
        flags["track"] = None
    if len(sizes) > 1:
        raise ValueError(f"batched inputs have different batch sizes: {sorted(sizes)}")
    return flags, (sizes.pop() if sizes else None)


def _as_array(x):
    if isinstance(x, bool) or not isinstance(x, (int, float, np.number)):
        return x
    return jnp.asarray(x, dtype=float if isinstance(x, float) else None)


def _reference_vehicle(vehicle):
    # Same static structure, scalar leaves: the shapes a single case has.
    return jax.tree.map(lambda a: jnp.zeros(()) if jnp.ndim(a) > 0 else a, Vehicle())


def _axes(flag):
    """in_axes for a pytree given its batch flags (None: not batched)."""
    if flag is None:
        return None
    if flag is True:
        return 0
    return jax.tree.map(lambda b: 0 if b else None, flag)


# ---- validation ------------------------------------------------------------------------------
def max_speed_bound(vehicle: Vehicle, scenario: Scenario) -> float:
    """An upper bound of the speed the scenario can reach, m/s (no losses, no resistance).

    For a traction run, integrates v' = 4 T(omega(v)) (z_g/z_p) / (r_w (M + M_rot)) from
    the start speed; for a constant speed, the speed itself.
    """
    v0 = float(jnp.max(jnp.asarray(scenario.initial_speed)))
    if isinstance(scenario, ConstantSpeed):
        return v0
    ratio_r = vehicle.ratio / float(jnp.min(jnp.asarray(vehicle.wheel_radius)))
    m_eq = float(jnp.min(vehicle.total_mass + vehicle.rotating_equivalent_mass))
    t_max = float(jnp.max(jnp.asarray(vehicle.motor_max_torque)))
    p_max = float(jnp.max(jnp.asarray(vehicle.motor_max_power)))
    v, dt = v0, 1e-2
    for _ in range(int(math.ceil(scenario.traction_time / dt))):
        T = min(t_max, p_max / max(v * ratio_r, 1e-9))
        v += dt * 4 * T * ratio_r / m_eq
    return v


def _validate(vehicle, scenario, spalls, sample_rate, dt, track_name):
    if not isinstance(vehicle, Vehicle):
        raise TypeError(f"vehicle must be a railgear_jax.Vehicle, got {type(vehicle).__name__}")
    if not isinstance(scenario, Scenario):
        raise TypeError(f"scenario must be a TractionRun or ConstantSpeed, got {type(scenario).__name__}")
    if not (scenario.duration > 0 and math.isfinite(scenario.duration)):
        raise ValueError(f"the duration must be > 0 s, got {scenario.duration!r}")
    if not (dt > 0 and math.isfinite(dt)):
        raise ValueError(f"dt must be > 0 s, got {dt!r}")
    if not (sample_rate > 0 and math.isfinite(sample_rate)):
        raise ValueError(f"sample_rate must be > 0 Hz, got {sample_rate!r}")
    if sample_rate * dt > 1.0 + 1e-12:
        raise ValueError(f"sample_rate {sample_rate:g} Hz exceeds the integration rate 1/dt = {1 / dt:g} Hz")
    v_max = max_speed_bound(vehicle, scenario)
    f_mesh = vehicle.gear.gear_teeth * v_max / (2 * math.pi * float(jnp.min(jnp.asarray(vehicle.wheel_radius))))
    if sample_rate < 2 * f_mesh:
        raise ValueError(
            f"sample_rate {sample_rate:g} Hz is below twice the highest mesh frequency "
            f"({f_mesh:.0f} Hz at {v_max * 3.6:.1f} km/h); use at least {2 * f_mesh:.0f} Hz"
        )
    if isinstance(scenario, ConstantSpeed) and scenario.motor_torque_set is not None:
        omega = float(jnp.max(jnp.asarray(scenario.speed))) * vehicle.ratio / float(jnp.min(jnp.asarray(vehicle.wheel_radius)))
        avail = float(jnp.min(motor_curve(omega, vehicle.motor_max_torque, vehicle.motor_max_power)))
        if float(jnp.max(jnp.asarray(scenario.motor_torque_set))) > avail * (1 + 1e-9):
            raise ValueError(
                f"motor_torque {float(jnp.max(jnp.asarray(scenario.motor_torque_set))):.1f} N m exceeds the motor "
                f"curve ({avail:.1f} N m at {omega:.0f} rad/s)"
            )
    if spalls is not None:
        from ..gear._tvms import validate_spalls
        from ..gear._spall import as_spall_tuple

        with jax.ensure_compile_time_eval():
            validate_spalls(vehicle.gear, as_spall_tuple(spalls))
    return v_max


def make_track(track, seed: int, length: float, start: float):
    """A TrackProfile from a name in TRACK_SPECTRA ("none" or None: smooth), or a profile as is."""
    from ..track import _track

    if track is None or (isinstance(track, str) and track.lower() in ("none", "smooth")):
        return None
    if isinstance(track, str):
        _track.track_spectrum(track)  # raises for an unknown name, listing the known ones
        return _track.sample_track(track, jax.random.PRNGKey(seed), length, start=start)
    return track


# ---- the compiled pieces ---------------------------------------------------------------------
class _Axes:
    """A hashable in_axes pytree for a Case (None: no batch), for the compile caches."""

    def __init__(self, axes):
        self.axes = axes
        leaves, treedef = jax.tree.flatten(axes, is_leaf=lambda x: x is None)
        self.key = (treedef, tuple(leaves))

    def __hash__(self):
        return hash(self.key)

    def __eq__(self, other):
        return isinstance(other, _Axes) and self.key == other.key


def _case_axes(flags) -> Case:
    """in_axes of a Case: only what depends on a batched input carries the batch axis.

    Keeping the vehicle's assembled matrices unbatched when only spalls, speeds or tracks
    vary turns the batched mat-vec into one matrix product (and keeps it in cache).
    """
    vb = flags["vehicle"] is not None
    tb = vb or flags["spalls"] is not None
    sb = flags["scenario"] is not None
    return Case(
        vehicle=_axes(flags["vehicle"]),
        structure=0 if vb else None,
        tables=0 if tb else None,
        mesh_damping=0 if tb else None,
        scenario=_axes(flags["scenario"]),
        track=0 if flags["track"] else None,
        load=0 if (vb or sb) else None,
    )


@functools.lru_cache(maxsize=None)
def _chunk_runner(n_samples: int, n_sub: int, dt: float, solver: str, batched):
    """A jitted function (y0, t0, case) -> (y1, signals, status) for one chunk of n_samples outputs."""

    def run_one(y0, t0, case):
        if solver == "diffrax":
            # One diffeqsolve per output sample inside a lax.scan: measured 2x faster per step
            # than SaveAt(steps=n_sub, fn=...) on this CPU (that path writes every step's
            # save slot under a cond). max_steps allows one extra clipped step at a sample.
            term, rk = diffrax.ODETerm(vector_field), RK4()

            def sample(y, k):
                ta = t0 + (k * n_sub) * dt
                tb = t0 + ((k + 1) * n_sub) * dt
                sol = diffrax.diffeqsolve(
                    term,
                    rk,
                    ta,
                    tb,
                    (tb - ta) / n_sub,
                    y,
                    args=case,
                    saveat=diffrax.SaveAt(t1=True),
                    stepsize_controller=diffrax.ConstantStepSize(),
                    max_steps=n_sub + 1,
                    throw=False,
                )
                y1 = sol.ys[-1]
                return y1, (signals(tb, y1, case), sol.result._value.astype(jnp.int32))

            y1, (sig, codes) = jax.lax.scan(sample, y0, jnp.arange(n_samples))
            status = jnp.max(codes)
        else:

            def rk4(y, t):
                k1 = vector_field(t, y, case)
                k2 = vector_field(t + dt / 2, y + (dt / 2) * k1, case)
                k3 = vector_field(t + dt / 2, y + (dt / 2) * k2, case)
                k4 = vector_field(t + dt, y + dt * k3, case)
                return y + (dt / 6) * (k1 + 2 * k2 + 2 * k3 + k4)

            def sample(carry, k):
                y, _ = carry
                ts = t0 + (k * n_sub) * dt

                def step(j, y):
                    return rk4(y, ts + j * dt)

                y = jax.lax.fori_loop(0, n_sub, step, y)
                return (y, None), signals(ts + n_sub * dt, y, case)

            (y1, _), sig = jax.lax.scan(sample, (y0, None), jnp.arange(n_samples))
            status = jnp.zeros((), jnp.int32)
        finite = jnp.all(jnp.isfinite(y1))
        status = jnp.where(finite, status, -1)
        return y1, sig, status

    # batched: False, True (every Case leaf batched) or an _Axes spec
    if batched is False:
        return eqx.filter_jit(run_one)
    axes = 0 if batched is True else batched.axes
    return eqx.filter_jit(eqx.filter_vmap(run_one, in_axes=(0, None, axes)))


@functools.lru_cache(maxsize=None)
def _equilibrium_fn(batched):
    if batched is False:
        return eqx.filter_jit(equilibrium)
    axes = 0 if batched is True else batched.axes
    return eqx.filter_jit(eqx.filter_vmap(equilibrium, in_axes=(axes,)))


@functools.lru_cache(maxsize=None)
def _initial_signals_fn(batched):
    f = lambda y, case: signals(0.0, y, case)  # noqa: E731
    if batched is False:
        return eqx.filter_jit(f)
    axes = 0 if batched is True else batched.axes
    return eqx.filter_jit(eqx.filter_vmap(f, in_axes=(0, axes)))


# ---- the pure array-level entry point ----------------------------------------------------------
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
    scenario: Scenario,
    spalls=None,
    *,
    track=None,
    sample_rate: float = 10_000.0,
    dt: float = DEFAULT_STEP,
    spall_wheelset: int = 0,
    points_per_mesh: int = 64,
    seed: int = 0,
) -> Prepared:
    """Validate, build the case(s) (batched if any input is) and solve their steady state."""
    v_max = _validate(vehicle, scenario, spalls, sample_rate, dt, track)
    # Python numbers would be baked into the compiled program (a recompile per value) and
    # cannot be vmapped: make every leaf an array.
    vehicle, scenario, spalls = jax.tree.map(_as_array, (vehicle, scenario, spalls))
    if not (0 <= spall_wheelset < 4):
        raise ValueError(f"spall_wheelset must be 0..3, got {spall_wheelset}")
    n_sub = max(int(round(1.0 / (sample_rate * dt))), 1)
    dt = 1.0 / (sample_rate * n_sub)  # the output falls exactly on steps
    n_samples = int(round(scenario.duration * sample_rate))
    if n_samples < 1:
        raise ValueError(f"the duration {scenario.duration:g} s is shorter than one output sample")
    reach = 8.0 + float(jnp.max(jnp.abs(vehicle.wheelset_positions)))
    profile = make_track(track, seed, length=v_max * scenario.duration + 2 * reach + 200.0, start=-reach - 100.0)
    flags, B = _batch_info(vehicle, scenario, spalls, profile)

    def build(veh, sc, sp, tr):
        tables = case_tables(veh.gear, sp, spall_wheelset, points_per_mesh)
        return make_case(veh, tables, sc, tr)

    if B is None:
        case = build(vehicle, scenario, spalls, profile)
        axes = False
    else:
        in_axes = (_axes(flags["vehicle"]), _axes(flags["scenario"]), _axes(flags["spalls"]), _axes(flags["track"]))
        case_axes = _case_axes(flags)
        case = eqx.filter_vmap(build, in_axes=in_axes, out_axes=case_axes)(vehicle, scenario, spalls, profile)
        axes = _Axes(case_axes)
    eq = _equilibrium_fn(axes)(case)
    return Prepared(case=case, y0=eq.y0, creep=eq.creep, residual=eq.residual, batch=B, axes=axes, n_sub=n_sub, dt=dt, n_samples=n_samples)


def run(prepared: Prepared, *, solver: str = "scan", chunk_time: float = 1.0, progress: bool | None = None):
    """Integrate a prepared case: (times (N+1,), signals dict of arrays, status). Differentiable.

    The run is split into equal chunks of at most `chunk_time` simulated seconds (one
    compiled program per configuration), with progress on stderr when `progress` (default:
    runs longer than 2 s of simulated time).
    """
    if solver not in ("diffrax", "scan"):
        raise ValueError(f"solver must be 'diffrax' or 'scan', got {solver!r}")
    p = prepared
    fs = 1.0 / (p.n_sub * p.dt)
    n_total = p.n_samples
    per_chunk = max(int(round(chunk_time * fs)), 1)
    n_chunks = max(int(math.ceil(n_total / per_chunk)), 1)
    chunk = int(math.ceil(n_total / n_chunks))
    batched = p.batch is not None
    runner = _chunk_runner(chunk, p.n_sub, p.dt, solver, p.axes)
    if progress is None:
        progress = n_total / fs > 2.0
    sig0 = _initial_signals_fn(p.axes)(p.y0, p.case)
    pieces = [sig0]
    y = p.y0
    status = jnp.zeros((p.batch,) if batched else (), jnp.int32)
    start = _time.perf_counter()
    for c in range(n_chunks):
        t0 = c * chunk * p.n_sub * p.dt
        y, sig, st = runner(y, t0, p.case)
        status = jnp.where(status != 0, status, st)
        pieces.append(sig)
        if progress:
            jax.block_until_ready(y)
            el = _time.perf_counter() - start
            done = (c + 1) / n_chunks
            print(
                f"\rrailgear simulate: {min((c + 1) * chunk, n_total) / fs:7.2f} / {n_total / fs:.2f} s simulated "
                f"({100 * done:5.1f}%), {el:6.1f} s wall, ETA {el / done - el:6.1f} s",
                end="",
                file=sys.stderr,
                flush=True,
            )
    if progress:
        print(file=sys.stderr)
    t_axis = 1 if batched else 0

    def join(first, *rest):
        first = jnp.expand_dims(first, t_axis)
        out = jnp.concatenate([first, *rest], axis=t_axis)
        return jax.lax.slice_in_dim(out, 0, n_total + 1, axis=t_axis)

    sig = jax.tree.map(join, pieces[0], *pieces[1:])
    times = jnp.arange(n_total + 1) / fs
    return times, sig, status


# ---- the user's way in -------------------------------------------------------------------------
def simulate(
    vehicle: Vehicle | None = None,
    scenario: Scenario | None = None,
    spalls=None,
    *,
    track=None,
    seed: int = 0,
    sample_rate: float = 10_000.0,
    dt: float = DEFAULT_STEP,
    spall_wheelset: int = 0,
    points_per_mesh: int = 64,
    solver: str = "scan",
    chunk_time: float = 1.0,
    progress: bool | None = None,
):
    """Simulate the vehicle and return an xarray.Dataset of named signals.

    Args:
        vehicle: a `Vehicle` (default `Vehicle()`: Table 1 plus the documented assumptions).
        scenario: `TractionRun()` (default, the paper's run) or `ConstantSpeed(speed, ...)`.
        spalls: a `Spall`, a sequence of them, or None (healthy); on gearbox `spall_wheelset`.
        track: a name in `railgear_jax.TRACK_SPECTRA`, "none"/None (smooth), or a TrackProfile.
        seed: the track sample's random seed.
        sample_rate: output rate, Hz (at least twice the highest mesh frequency).
        dt: integration step, s (rounded so that the output falls on steps).
        solver: "scan" (default: hand-written lax.scan RK4) or "diffrax" (the reference: the same
            RK4 tableau through diffrax.diffeqsolve). Same method; scan is 1.6x faster for
            one case and 3-4x faster per case in vmapped batches (benchmarks/simulate.py).
        chunk_time: simulated seconds per compiled chunk (progress granularity).
        progress: print progress on stderr (default: runs longer than 2 s).

    Leaves of vehicle/scenario/spalls given with a leading axis of length B make a batch of
    B cases (dimension "case").

    Returns:
        xarray.Dataset with coordinates time (s) and wheelset (1..4) [and case], the
        variables of `SIGNALS` (units in attrs), `status` (per case, 0 = success) and
        `creep_at_start`.
    """
    import xarray as xr

    vehicle = Vehicle() if vehicle is None else vehicle
    scenario = TractionRun() if scenario is None else scenario
    prep = prepare(
        vehicle,
        scenario,
        spalls,
        track=track,
        sample_rate=sample_rate,
        dt=dt,
        spall_wheelset=spall_wheelset,
        points_per_mesh=points_per_mesh,
        seed=seed,
    )
    times, sig, status = run(prep, solver=solver, chunk_time=chunk_time, progress=progress)
    status = jnp.where((status == 0) & ~(prep.residual < EQUILIBRIUM_TOLERANCE), -2, status)
    batched = prep.batch is not None
    lead = ("case",) if batched else ()
    data = {}
    for name, (unit, per_w, desc) in SIGNALS.items():
        dims = lead + (("time", "wheelset") if per_w else ("time",))
        data[name] = xr.Variable(dims, np.asarray(sig[name]), attrs={"units": unit, "long_name": desc})
    data["status"] = xr.Variable(lead, np.asarray(status), attrs={"meaning": STATUS_MEANING})
    data["creep_at_start"] = xr.Variable(lead + ("wheelset",), np.asarray(prep.creep), attrs={"units": "m/s"})
    coords = {"time": ("time", np.asarray(times), {"units": "s"}), "wheelset": np.arange(1, 5)}
    if batched:
        coords["case"] = np.arange(prep.batch)
    ds = xr.Dataset(data, coords=coords)
    ds.attrs.update(
        scenario=type(scenario).__name__,
        duration_s=scenario.duration,
        sample_rate_hz=1.0 / (prep.n_sub * prep.dt),
        dt_s=prep.dt,
        solver=solver,
        initial_speed_kmh=float(np.max(np.asarray(scenario.initial_speed))) * 3.6,
        spall_wheelset=spall_wheelset + 1,
        track=str(track) if (track is None or isinstance(track, str)) else type(track).__name__,
        seed=seed,
        z_axis="downward (paper convention)",
    )
    return ds


def natural_frequencies(vehicle: Vehicle | None = None, scenario: Scenario | None = None):
    """Undamped natural frequencies (Hz, ascending) of the model linearised about its steady state.

    Mesh stiffness frozen at the healthy table's mean, adhesion off (its creep terms are
    velocity-dependent). Returns (frequencies (81,), mode shapes (81, 81), the Case).
    """
    import scipy.linalg

    from ..vehicle._dynamics import stiffness_matrix

    vehicle = Vehicle() if vehicle is None else vehicle
    scenario = ConstantSpeed(speed=40.0 / 3.6) if scenario is None else scenario
    prep = prepare(vehicle, scenario, None)
    K = np.asarray(stiffness_matrix(prep.y0[3 : 3 + 81], prep.case))
    M = np.asarray(prep.case.structure.mass)
    w2, vecs = scipy.linalg.eigh(0.5 * (K + K.T), np.diag(M))
    return np.sqrt(np.clip(w2, 0, None)) / (2 * np.pi), vecs, prep


__all__ = ["simulate", "prepare", "run", "natural_frequencies", "RK4", "case_tables", "SIGNALS", "N_STATE", "running_resistance"]
