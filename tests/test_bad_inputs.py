"""Bad input across the package, as a careless user gives it: each case asserts its outcome class.

Outcome classes (the CASES tables below name one per case):

* REFUSED: an exception of the expected type whose message names the parameter (and, where
  it helps, the value or the allowed range), raised fast (< FAST_S of wall time) and before
  any program of the library is compiled: no XLA compilation of a function defined in
  railgear_jax (eager op-by-op dispatch compiles single jax primitives, which is allowed)
  and none longer than COMPILE_S. The CLI form: exit status 2, one line
  on stderr naming the flag, no traceback.
* STATUS: the input runs (or is checked at run time) and the result says why it is not
  usable: a non-zero `Status` with its meaning, a run-time error naming the check, or NaN.
* ACCEPTED: a valid edge of the allowed range runs / constructs.

The step check's eigenproblem (cached per vehicle; its healthy stiffness peak is evaluated
eagerly, nothing compiled: `test_stability_check_runs_no_compiled_program`) is solved once
by a module fixture, so that the timing of the other refusals measures the refusal itself.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
import textwrap
import time

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import railgear_jax as rg
from railgear_jax import Status, cli
from railgear_jax.gear import GearPair, Spall, mesh_stiffness, spall_bounds, stiffness_table
from railgear_jax.simulation import max_stable_step, prepare, run, simulate, validate_inputs
from railgear_jax.study.sweep import SweepSpec, SweepSpecError, SweepStoreError, load_sweep_spec, open_sweep, run_sweep
from railgear_jax.track import TrackProfile, sample_track
from railgear_jax.vehicle import ConstantSpeed, TractionRun, Vehicle, mesh_frequency
from _cli_args import fill, sim_args

FAST_S = 2.0  # a refusal takes milliseconds; the smallest compiled run takes 10+ s here
COMPILE_S = 1.5  # no single compilation this long: op-by-op dispatch compiles one primitive in ~10 ms

PAIR = GearPair()
from _shared import VEHICLE as VEH
KMH = 1 / 3.6
SC = ConstantSpeed(60 * KMH, duration=0.02)
NAN, INF = float("nan"), float("inf")


# ---- compile watch ----------------------------------------------------------------------------
_COMPILES: list[tuple[str, float]] = []


def _on_event(event: str, duration: float, **kw):
    if event == "/jax/core/compile/backend_compile_duration":
        _COMPILES.append((str(kw.get("fun_name")), float(duration)))


jax.monitoring.register_event_duration_secs_listener(_on_event)


def _library_function_names() -> frozenset[str]:
    """Names of the functions defined in railgear_jax's source (a compiled one is a program of the library)."""
    import pathlib
    import re

    root = pathlib.Path(rg.__file__).parent
    names = set()
    for f in root.rglob("*.py"):
        names.update(re.findall(r"^\s*def (\w+)", f.read_text(), flags=re.MULTILINE))
    # a library function that shares a jax.numpy / lax name would be indistinguishable from the primitive
    return frozenset(names - set(dir(jnp)) - set(dir(jax.lax)))


_LIBRARY = _library_function_names()


def _is_program(fun_name: str) -> bool:
    inner = fun_name[4:-1] if fun_name.startswith("jit(") and fun_name.endswith(")") else fun_name
    return inner in _LIBRARY or inner == "<lambda>"


class _Watch:
    """Wall time and the XLA compilations of a block."""

    def __enter__(self):
        self.n0 = len(_COMPILES)
        self.t0 = time.perf_counter()
        return self

    def __exit__(self, *exc):
        self.wall = time.perf_counter() - self.t0
        self.compiles = _COMPILES[self.n0 :]
        return False

    def assert_nothing_compiled(self):
        programs = [(n, round(d, 2)) for n, d in self.compiles if _is_program(n) or d > COMPILE_S]
        assert not programs, f"compiled before the refusal: {programs}"
        assert self.wall < FAST_S, f"{self.wall:.2f} s before the refusal"


@pytest.fixture(scope="module", autouse=True)
def warm_step_check():
    """The step check's eigenproblem for Vehicle(), once per process."""
    return max_stable_step(VEH)


# ---- Python API: refused before compilation ----------------------------------------------------
def _profile(start, stop, n=60):
    return TrackProfile.from_samples(np.linspace(start, stop, n), np.zeros(n))


def _vi(**kw):
    """validate_inputs with valid defaults, `kw` replacing them (vehicle, scenario, spalls too)."""
    args = dict(vehicle=VEH, scenario=SC, spalls=None, sample_rate=1e4, dt=2e-5)
    args.update(kw)
    v, s, sp = args.pop("vehicle"), args.pop("scenario"), args.pop("spalls")
    return lambda: validate_inputs(v, s, sp, **args)


def _sp(**kw):
    args = dict(length=1e-3, width=4e-3, depth=4e-3)
    args.update(kw)
    return lambda: Spall(**args)


A = pytest.param
API_REFUSED = [
    # GearPair
    A(lambda: GearPair(face_width=-1.0), ValueError, ("face_width", "-1"), id="gearpair-face-width-negative"),
    A(lambda: GearPair(face_width=NAN), ValueError, ("face_width",), id="gearpair-face-width-nan"),
    A(lambda: GearPair(module=0.0), ValueError, ("module",), id="gearpair-module-zero"),
    A(lambda: GearPair(pinion_teeth=17.5), ValueError, ("pinion_teeth", "17.5"), id="gearpair-teeth-float"),
    A(lambda: GearPair(gear_teeth=5), ValueError, ("gear_teeth", "12"), id="gearpair-teeth-too-few"),
    A(lambda: GearPair(poisson_ratio=0.7), ValueError, ("poisson_ratio",), id="gearpair-poisson-over-half"),
    # Spall: type, shape, finiteness, range
    A(_sp(length=-1e-3), ValueError, ("Spall.length", ">= 0"), id="spall-length-negative"),
    A(_sp(length=NAN), ValueError, ("Spall.length", "nan"), id="spall-length-nan"),
    A(_sp(length=INF), ValueError, ("Spall.length",), id="spall-length-inf"),
    A(_sp(width=0.0), ValueError, ("Spall.width", "> 0"), id="spall-width-zero"),
    A(_sp(depth=-4e-3), ValueError, ("Spall.depth",), id="spall-depth-negative"),
    A(_sp(length="1"), TypeError, ("Spall.length", "'1'"), id="spall-length-string"),
    A(_sp(length=True), TypeError, ("Spall.length", "bool"), id="spall-length-bool"),
    A(_sp(length=jnp.ones(3) * 1e-3, width=jnp.ones(2) * 4e-3), ValueError, ("length (3,)", "width (2,)"), id="spall-leaves-3-and-2"),
    A(_sp(length=jnp.ones(2) * 1e-3, tooth=jnp.array([0, 1, 2])), ValueError, ("Spall.tooth", "(3,)", "(2,)"), id="spall-tooth-shape"),
    A(_sp(length=jnp.ones(2) * 1e-3, position=jnp.ones(3) * 0.055), ValueError, ("Spall.position", "(3,)"), id="spall-position-shape"),
    A(_sp(tooth=1.5), ValueError, ("Spall.tooth", "1.5"), id="spall-tooth-float"),
    A(_sp(tooth=-1), ValueError, ("Spall.tooth",), id="spall-tooth-negative"),
    A(_sp(position=-0.05), ValueError, ("Spall.position",), id="spall-position-negative"),
    A(_sp(on="wheel"), ValueError, ("Spall.on", "'wheel'"), id="spall-on-unknown"),
    A(_sp(on=1), TypeError, ("Spall.on",), id="spall-on-not-a-string"),
    # mesh_stiffness / stiffness_table: the spall against the pair, the table resolution
    A(lambda: mesh_stiffness(PAIR, 0.1, Spall(0.5, 4e-3, 4e-3)), ValueError, ("length", "face width"), id="mesh-stiffness-length-over-face-width"),
    A(lambda: mesh_stiffness(PAIR, 0.1, Spall(1e-3, 4e-3, 4e-3, tooth=99)), ValueError, ("tooth 99", "0..21"), id="mesh-stiffness-tooth-past-last"),
    A(lambda: mesh_stiffness(PAIR, 0.1, Spall(1e-3, 4e-3, 0.5)), ValueError, ("depth", "thick"), id="mesh-stiffness-depth-too-deep"),
    A(lambda: mesh_stiffness(PAIR, 0.1, Spall(1e-3, 0.1, 4e-3)), ValueError, ("active flank",), id="mesh-stiffness-width-off-flank"),
    A(lambda: mesh_stiffness(PAIR, 0.1, [1.0]), TypeError, ("spalls",), id="mesh-stiffness-spalls-not-spall"),
    A(lambda: stiffness_table(PAIR, None, points_per_mesh=1), ValueError, ("points_per_mesh", ">= 8", "got 1"), id="table-points-per-mesh-1"),
    A(lambda: stiffness_table(PAIR, None, points_per_mesh=0), ValueError, ("points_per_mesh", "got 0"), id="table-points-per-mesh-0"),
    A(lambda: stiffness_table(PAIR, None, points_per_mesh=8.0), TypeError, ("points_per_mesh", "float"), id="table-points-per-mesh-float"),
    A(lambda: stiffness_table(PAIR, None, points_per_mesh="64"), TypeError, ("points_per_mesh",), id="table-points-per-mesh-string"),
    # Vehicle and Vehicle.replace
    A(lambda: Vehicle(kzp="1e6"), TypeError, ("Vehicle.kzp", "'1e6'"), id="vehicle-float-as-string"),
    A(lambda: Vehicle(kzp=-1.0), ValueError, ("Vehicle.kzp", "> 0"), id="vehicle-stiffness-negative"),
    A(lambda: Vehicle(kzp=None), TypeError, ("Vehicle.kzp",), id="vehicle-none"),
    A(lambda: Vehicle(car_cg_height=NAN), ValueError, ("Vehicle.car_cg_height", "finite"), id="vehicle-height-nan"),
    A(lambda: Vehicle(eccentricity_phase=INF), ValueError, ("Vehicle.eccentricity_phase", "finite"), id="vehicle-phase-inf"),
    A(lambda: Vehicle(gear="big"), TypeError, ("Vehicle.gear", "GearPair"), id="vehicle-gear-not-a-pair"),
    A(lambda: VEH.replace({"kzpp": 1.0}), ValueError, ("'kzpp'", "kzp"), id="replace-unknown-path"),
    A(lambda: VEH.replace([("kzp", 1.0)]), TypeError, ("Vehicle.replace", "mapping"), id="replace-not-a-mapping"),
    A(lambda: VEH.replace({"kzp": "abc"}), TypeError, ("Vehicle.kzp",), id="replace-string-value"),
    A(lambda: VEH.replace({"kzp": NAN}), ValueError, ("Vehicle.kzp", "finite"), id="replace-nan"),
    A(lambda: VEH.replace({"gear.face_width": -0.07}), ValueError, ("face_width",), id="replace-nested-negative"),
    A(lambda: VEH.replace({"gear.pinion_teeth": 3}), ValueError, ("pinion_teeth",), id="replace-static-teeth"),
    # scenarios
    A(lambda: ConstantSpeed("60"), TypeError, ("ConstantSpeed.speed", "'60'"), id="constant-speed-string"),
    A(lambda: ConstantSpeed(-1.0), ValueError, ("ConstantSpeed.speed", "> 0"), id="constant-speed-negative"),
    A(lambda: ConstantSpeed(NAN), ValueError, ("ConstantSpeed.speed", "finite"), id="constant-speed-nan"),
    A(lambda: ConstantSpeed(True), TypeError, ("ConstantSpeed.speed", "bool"), id="constant-speed-bool"),
    A(lambda: ConstantSpeed(10.0, duration=0.0), ValueError, ("ConstantSpeed.duration", "> 0"), id="constant-duration-zero"),
    A(lambda: ConstantSpeed(10.0, duration="1"), TypeError, ("ConstantSpeed.duration",), id="constant-duration-string"),
    A(lambda: ConstantSpeed(10.0, duration=NAN), ValueError, ("ConstantSpeed.duration",), id="constant-duration-nan"),
    A(lambda: ConstantSpeed(10.0, motor_torque=-1.0), ValueError, ("ConstantSpeed.motor_torque", ">= 0"), id="constant-torque-negative"),
    A(lambda: ConstantSpeed(10.0, kp="a"), TypeError, ("ConstantSpeed.kp",), id="constant-kp-string"),
    A(lambda: ConstantSpeed(10.0, ki=-1.0), ValueError, ("ConstantSpeed.ki", ">= 0"), id="constant-ki-negative"),
    A(lambda: TractionRun(start_speed=0.0), ValueError, ("TractionRun.start_speed", "> 0"), id="traction-start-speed-zero"),
    A(lambda: TractionRun(stable_time=NAN), ValueError, ("TractionRun.stable_time",), id="traction-stable-nan"),
    A(lambda: TractionRun(traction_time=-1.0), ValueError, ("TractionRun.traction_time",), id="traction-time-negative"),
    A(lambda: TractionRun(stable_time=0.0, ramp_time=0.0), ValueError, ("stable_time", "ramp_time"), id="traction-no-start-equilibrium"),
    A(lambda: TractionRun(kp=NAN), ValueError, ("TractionRun.kp",), id="traction-kp-nan"),
    # validate_inputs (every check simulate makes before compiling)
    A(_vi(dt="2e-5"), TypeError, ("dt", "'2e-5'"), id="dt-string"),
    A(_vi(dt=-2e-5), ValueError, ("dt", "> 0"), id="dt-negative"),
    A(_vi(dt=NAN), ValueError, ("dt",), id="dt-nan"),
    A(_vi(dt=1.5e-4, sample_rate=3333.3333333333), ValueError, ("dt", "stability limit", "8.5"), id="dt-1.5e-4-past-rk4-limit"),
    A(_vi(dt=1e-4, sample_rate=5000.0), ValueError, ("dt", "stability limit"), id="dt-1e-4-past-rk4-limit"),
    A(_vi(sample_rate="1e4"), TypeError, ("sample_rate",), id="sample-rate-string"),
    A(_vi(sample_rate=100.0), ValueError, ("sample_rate", "twice the highest mesh frequency"), id="sample-rate-below-2x-mesh"),
    A(_vi(sample_rate=1e6), ValueError, ("sample_rate", "integration rate"), id="sample-rate-above-1-over-dt"),
    A(_vi(spall_wheelset=5), ValueError, ("spall_wheelset", "1..4"), id="spall-wheelset-5"),
    A(_vi(spall_wheelset=0), ValueError, ("spall_wheelset", "1..4"), id="spall-wheelset-0"),
    A(_vi(spall_wheelset=1.0), TypeError, ("spall_wheelset",), id="spall-wheelset-float"),
    A(_vi(points_per_mesh=1), ValueError, ("points_per_mesh", ">= 8"), id="points-per-mesh-1"),
    A(_vi(points_per_mesh="64"), TypeError, ("points_per_mesh",), id="points-per-mesh-string"),
    A(_vi(vehicle="v"), TypeError, ("vehicle", "Vehicle"), id="vehicle-not-a-vehicle"),
    A(_vi(scenario=60.0), TypeError, ("scenario", "ConstantSpeed"), id="scenario-a-number"),
    A(_vi(track=123), TypeError, ("track", "TrackProfile"), id="track-a-number"),
    A(_vi(track="cobblestones"), ValueError, ("track", "'cobblestones'"), id="track-unknown-name"),
    A(_vi(track=_profile(0.0, 5.0)), ValueError, ("track", "0.00 .. 5.00", "wheels run over"), id="track-profile-0-to-5-m"),
    A(_vi(track=_profile(1000.0, 1005.0)), ValueError, ("track", "1000.00 .. 1005.00"), id="track-profile-at-1000-m"),
    A(_vi(track=_profile(-1005.0, -1000.0)), ValueError, ("track", "-1005.00 .. -1000.00"), id="track-profile-at-minus-1000-m"),
    A(_vi(scenario=ConstantSpeed(jnp.full((2, 2), 10.0), duration=0.02)), ValueError, ("scenario.speed", "(2, 2)"), id="speeds-2d-batch"),
    A(_vi(scenario=ConstantSpeed(jnp.array([10.0, 20.0]), duration=0.02), spalls=Spall(jnp.array([1e-3, 2e-3, 3e-3]), 4e-3, 4e-3)), ValueError, ("batch sizes", "[2, 3]"), id="batch-sizes-differ"),
    A(_vi(spalls=Spall(0.2, 4e-3, 4e-3)), ValueError, ("length", "face width"), id="spall-longer-than-face"),
    A(_vi(scenario=ConstantSpeed(10.0, motor_torque=1e6, duration=0.02)), ValueError, ("ConstantSpeed.motor_torque", "motor curve"), id="motor-torque-over-curve"),
    # prepare / simulate / run
    A(lambda: prepare(VEH, SC, seed="abc"), TypeError, ("seed", "'abc'"), id="seed-string"),
    A(lambda: prepare(VEH, SC, seed=2**70), ValueError, ("seed", "4294967295"), id="seed-2-pow-70"),
    A(lambda: prepare(VEH, SC, seed=-1), ValueError, ("seed",), id="seed-negative"),
    A(lambda: simulate(VEH, SC, solver="euler"), ValueError, ("solver", "'euler'", "scan"), id="solver-unknown"),
    A(lambda: simulate(VEH, ConstantSpeed(10.0, duration=1e-6)), ValueError, ("duration", "one output sample"), id="duration-below-one-sample"),
    A(lambda: simulate(VEH, SC, track=123), TypeError, ("track",), id="simulate-track-a-number"),
    A(lambda: run(None, chunk_time=NAN), ValueError, ("chunk_time", "nan"), id="chunk-time-nan"),
    A(lambda: run(None, solver="rk45"), ValueError, ("solver",), id="run-solver-unknown"),
    # TrackProfile and sample_track
    A(lambda: TrackProfile(values=jnp.zeros(5), slopes=jnp.zeros(5), dx=-1.0), ValueError, ("TrackProfile.dx", "> 0"), id="profile-dx-negative"),
    A(lambda: TrackProfile(values=jnp.zeros(5), slopes=jnp.zeros(4)), ValueError, ("values and slopes", "(5,)", "(4,)"), id="profile-shapes-differ"),
    A(lambda: TrackProfile(values=jnp.full(5, NAN), slopes=jnp.zeros(5)), ValueError, ("TrackProfile.values", "finite"), id="profile-nan"),
    A(lambda: TrackProfile(values=jnp.zeros(1), slopes=jnp.zeros(1)), ValueError, ("TrackProfile.values", "n >= 2"), id="profile-one-node"),
    A(lambda: TrackProfile(values=jnp.zeros(5), slopes=jnp.zeros(5), start=NAN), ValueError, ("TrackProfile.start",), id="profile-start-nan"),
    A(lambda: TrackProfile(values=[0.0, 0.0], slopes=[0.0, 0.0]), TypeError, ("TrackProfile.values",), id="profile-list"),
    A(lambda: TrackProfile.from_samples([0.0, 2.0, 1.0], [0.0, 0.0, 0.0]), ValueError, ("strictly increasing",), id="measured-not-increasing"),
    A(lambda: TrackProfile.from_samples([0.0, 1.0], [0.0, 0.0]), ValueError, ("at least 3",), id="measured-two-points"),
    A(lambda: TrackProfile.from_samples([0.0, 1.0, NAN], [0.0, 0.0, 0.0]), ValueError, ("non-finite", "sample 2"), id="measured-nan-distance"),
    A(lambda: sample_track("bogus", jax.random.PRNGKey(0), 200.0), ValueError, ("'bogus'", "fra5"), id="sample-track-unknown"),
    A(lambda: sample_track("fra5", jax.random.PRNGKey(0), "abc"), TypeError, ("length", "'abc'"), id="sample-track-length-string"),
    A(lambda: sample_track("fra5", jax.random.PRNGKey(0), 10.0), ValueError, ("length", "longest wavelength"), id="sample-track-too-short"),
    A(lambda: sample_track("fra5", jax.random.PRNGKey(0), 200.0, start=NAN), ValueError, ("start", "finite"), id="sample-track-start-nan"),
    A(lambda: sample_track("fra5", jax.random.PRNGKey(0), 200.0, dx=1.0), ValueError, ("dx", "lambda_min / 2"), id="sample-track-dx-coarse"),
    A(lambda: sample_track("fra5", jax.random.PRNGKey(0), 200.0, wavelength_band=(5.0, 1.0)), ValueError, ("wavelength_band",), id="sample-track-band-reversed"),
    A(lambda: sample_track("fra5", jax.random.PRNGKey(0), 200.0, quadrature_order=0), ValueError, ("quadrature_order",), id="sample-track-quadrature-0"),
    # filters and indicators
    A(lambda: rg.ButterworthFilter(4, -1.0, 1e4), ValueError, ("cut-off", "-1.0"), id="filter-cutoff-negative"),
    A(lambda: rg.ButterworthFilter(4, 6000.0, 1e4), ValueError, ("cut-off", "5000"), id="filter-cutoff-above-nyquist"),
    A(lambda: rg.ButterworthFilter(0, 350.0, 1e4), ValueError, ("order",), id="filter-order-0"),
    A(lambda: rg.ButterworthFilter(4, 350.0, 1e4, btype="notch"), ValueError, ("btype", "'notch'"), id="filter-btype-unknown"),
    A(lambda: rg.ButterworthFilter.paper_highpass(sample_rate_hz=100.0), ValueError, ("cut-off", "50"), id="paper-highpass-rate-too-low"),
    A(lambda: rg.signal.Windows(length=0, hop=1), ValueError, ("window length",), id="windows-length-0"),
    A(lambda: rg.signal.Windows.from_seconds(1e4, -1.0), ValueError, ("window_s",), id="windows-negative-seconds"),
]


def _message(e: BaseException) -> str:
    return " ".join(str(e).split())


@pytest.mark.parametrize("call,exc,names", API_REFUSED)
def test_api_refuses_before_compiling(call, exc, names):
    with _Watch() as w, pytest.raises(exc) as info:
        call()
    msg = _message(info.value)
    for name in names:
        assert name in msg, f"{name!r} not in: {msg}"
    w.assert_nothing_compiled()


# Refusals whose message names the parameter (and lists a name once), whether or not
# something was compiled first.
API_NAMING = [
    A(lambda: GearPair(face_width="a"), TypeError, ("face_width",), id="gearpair-string-unnamed",),
    A(lambda: rg.ButterworthFilter("four", 350.0, 1e4), TypeError, ("order",), id="filter-order-string-unnamed",),
    A(lambda: rg.ButterworthFilter(4, 350.0, NAN), ValueError, ("sample_rate_hz",), id="filter-rate-nan-unnamed",),
    A(lambda: rg.signal.Windows.from_seconds(NAN, 0.1), ValueError, ("sample_rate_hz",), id="windows-rate-nan-unnamed",),
    A(lambda: rg.rms("abc"), TypeError, ("x",), id="indicator-string-unnamed",),
    A(_vi(track="cobblestones"), ValueError, ("allowed names: 'none', 'fra1'", "'china_mainline'"), id="track-message-lists-none-once",),
]


@pytest.mark.parametrize("call,exc,names", API_NAMING)
def test_api_refusal_names_the_parameter(call, exc, names):
    with pytest.raises(exc) as info:
        call()
    msg = _message(info.value)
    for name in names:
        assert name in msg, msg
    if "none" in msg and ("known" in msg or "allowed names" in msg):
        assert msg.count("'none'") == 1, msg


# ---- Python API: valid edges are accepted ----------------------------------------------------------
def test_valid_edges_are_accepted():
    # the healthy spall (length 0) and sizes just inside spall_bounds
    Spall(0.0, 4e-3, 4e-3)
    sp = Spall(4e-3, 4e-3, 4e-3)
    b = spall_bounds(PAIR, sp)
    edge = Spall(float(b["length"][1]) * (1 - 1e-6), float(b["width"][1]) * (1 - 1e-6), 1e-3)
    validate_inputs(VEH, SC, edge, sample_rate=1e4, dt=2e-5)
    # the step exactly at RK4's limit (the sample rate chosen so that no rounding changes it)
    limit = max_stable_step(VEH)
    n_sub = 4
    fs = 1.0 / (n_sub * limit)
    assert fs >= 2 * float(mesh_frequency(VEH, SC.speed))
    assert validate_inputs(VEH, SC, sample_rate=fs, dt=limit) == pytest.approx(SC.speed)
    # the sample rate at exactly twice the mesh frequency
    fm = float(mesh_frequency(VEH, SC.speed))
    validate_inputs(VEH, SC, sample_rate=2 * fm, dt=1.0 / (2 * fm * 40))
    # a gain of zero (open loop), a torque of zero, a measured profile that covers the path
    ConstantSpeed(10.0, kp=0.0, ki=0.0, motor_torque=0.0)
    validate_inputs(VEH, SC, sample_rate=1e4, dt=2e-5, track=_profile(-20.0, 30.0, 200))
    # a 1-D batch of speeds, the spall's scalar tooth shared by a batch
    validate_inputs(VEH, ConstantSpeed(jnp.array([20.0, 30.0]), duration=0.02), Spall(jnp.array([0.0, 4e-3]), 4e-3, 4e-3), sample_rate=1e4, dt=2e-5)
    # Vehicle.replace of a static field within range; every documented track word
    assert VEH.replace({"gear.pinion_teeth": 23}).gear.pinion_teeth == 23
    for word in ("none", "NONE", "smooth", None):
        validate_inputs(VEH, SC, sample_rate=1e4, dt=2e-5, track=word)


# ---- run-time checks: traced values, non-finite angles ---------------------------------------
@pytest.fixture(scope="module")
def traced_stiffness():
    """K_m at one angle inside the spalled tooth's window, and its derivative, as one compiled program."""
    angle = jnp.array([0.5 * 2 * math.pi / PAIR.pinion_teeth])

    def k(length):
        return mesh_stiffness(PAIR, angle, Spall(length, 4e-3, 4e-3))[0]

    return eqx.filter_jit(jax.value_and_grad(k))


def test_traced_invalid_spall_is_caught_when_it_runs(traced_stiffness):
    # the check an optimiser needs: a traced -0.5 mm length used to give a stiffness above the healthy one
    with pytest.raises(Exception, match="length must be finite, >= 0 and smaller than the face width"):
        jax.block_until_ready(traced_stiffness(jnp.asarray(-0.5e-3)))
    with pytest.raises(Exception, match="length must be finite"):
        jax.block_until_ready(traced_stiffness(jnp.asarray(NAN)))
    # a valid traced length runs: finite, below the healthy stiffness, and stiffness falls with length
    k, dk = traced_stiffness(jnp.asarray(10e-3))
    healthy = float(mesh_stiffness(PAIR, jnp.array([0.5 * 2 * math.pi / PAIR.pinion_teeth]))[0])
    assert np.isfinite(float(k)) and float(k) < healthy
    assert float(dk) < 0


def test_non_finite_angle_gives_nan_not_zero():
    k = np.asarray(mesh_stiffness(PAIR, jnp.array([NAN, INF, -INF, 0.1])))
    assert np.all(np.isnan(k[:3])), k
    assert 1e8 < k[3] < 1e10  # a real mesh stiffness, N/m, at the finite angle


# ---- command line ---------------------------------------------------------------------------
def _tvms(*extra, json_path="OUT/case.json"):
    return ["tvms", "--spall-length-mm", "4", *extra, "--json", json_path]


def _sweep(*extra, out="OUT/store"):
    return ["sweep", "--set", "duration_s=0.02", *extra, "--out", out]


CLI_REFUSED = [
    # tvms: output paths before any computation, arguments by flag
    A(_tvms(json_path="/proc/x"), "--json", id="tvms-json-in-proc"),
    A(_tvms(json_path="OUT"), "--json", id="tvms-json-is-a-directory"),
    A(_tvms(json_path="/nonexistent/dir/case.json"), "--json", id="tvms-json-missing-directory"),
    A(["tvms", "--out", "OUT/file.txt"], "--out", id="tvms-out-is-a-file"),
    A(["tvms", "--out", "/proc/railgear"], "--out", id="tvms-out-in-proc"),
    A(["tvms", "--out", "OUT", "--spall-length-mm", "4", "--json", "OUT/c.json"], "--out", id="tvms-out-with-one-case"),
    A(["tvms", "--spall-length-mm", "-5", "--json", "OUT/c.json"], "--spall-length-mm", id="tvms-length-negative"),
    A(["tvms", "--spall-length-mm", "nan", "--json", "OUT/c.json"], "--spall-length-mm", id="tvms-length-nan"),
    A(["tvms", "--spall-length-mm", "four", "--json", "OUT/c.json"], "--spall-length-mm", id="tvms-length-text"),
    A(["tvms", "--spall-length-mm", "4"], "--json", id="tvms-length-without-json"),
    A(["tvms", "--json", "OUT/c.json"], "--spall-length-mm", id="tvms-json-without-length"),
    A(["tvms", "--tooth", "3", "--out", "OUT"], "--tooth", id="tvms-tooth-without-case"),
    A(_tvms("--tooth", "-1"), "--tooth", id="tvms-tooth-negative"),
    A(_tvms("--tooth", "22"), "--tooth", id="tvms-tooth-past-last-pinion"),
    A(_tvms("--on", "gear", "--tooth", "133"), "--tooth", id="tvms-tooth-past-last-gear"),
    A(_tvms("--spall-width-mm", "100"), "--spall-width-mm", id="tvms-width-off-flank"),
    A(_tvms("--spall-depth-mm", "0"), "--spall-depth-mm", id="tvms-depth-zero"),
    A(_tvms("--spall-depth-mm", "-1"), "--spall-depth-mm", id="tvms-depth-negative"),
    A(_tvms("--spall-depth-mm", "30"), "--spall-depth-mm: spall 0", id="tvms-depth-too-deep"),
    A(_tvms("--spall-position-mm", "10"), "--spall-position-mm", id="tvms-position-off-flank"),
    A(["tvms", "--spall-length-mm", "80", "--json", "OUT/c.json"], "face width", id="tvms-length-over-face-width"),
    A(_tvms("--points-per-mesh", "1"), "--points-per-mesh", id="tvms-points-per-mesh-1"),
    A(_tvms("--on", "wheel"), "--on", id="tvms-on-unknown"),
    # simulate: the cases
    A(sim_args("--spall-length-mm", "-5"), "--spall-length-mm", id="simulate-length-negative"),
    A(sim_args("--spall-length-mm", "nan"), "--spall-length-mm", id="simulate-length-nan"),
    A(sim_args("--dt", "1.5e-4", "--sample-rate", "3333.3333333333"), "dt", id="simulate-dt-1.5e-4"),
    A(sim_args("--dt", "1e-4", "--sample-rate", "5000"), "dt", id="simulate-dt-1e-4"),
    A(sim_args("--dt", "-2e-5"), "--dt", id="simulate-dt-negative-space-form"),
    A(["simulate", "--traction", "--motor-torque", "500", "--out", "OUT/x.nc"], "--motor-torque", id="simulate-motor-torque-in-traction"),
    A(sim_args(out="/nonexistent/dir/x.nc"), "--out", id="simulate-out-missing-directory"),
    A(sim_args("--plot", "/nonexistent/p.png"), "--plot", id="simulate-plot-missing-directory"),
    A(sim_args("--track", "cobblestones"), "--track", id="simulate-track-unknown"),
    A(sim_args("--seed", str(2**70)), "--seed", id="simulate-seed-2-pow-70"),
    # sweep: spec errors (one line, exit 2)
    A(["sweep", "--out", "OUT/store"], "SPEC", id="sweep-no-spec"),
    A(_sweep("--set", "bogus=1", "--grid", "speed_kmh=40"), "bogus", id="sweep-unknown-setting"),
    A(_sweep("--grid", "speed_kmh"), "speed_kmh", id="sweep-grid-without-values"),
    A(_sweep("--grid", "speed_kmh=40,fast"), "speed_kmh", id="sweep-grid-text-value"),
    A(_sweep("--grid", "speed_kmh=-40"), "speed_kmh", id="sweep-grid-negative-speed"),
    A(["sweep", "--set", "duration_s=0.0001", "--set", "chunk_size=2", "--set", 'channels=["gearbox_acc_z"]',
       "--grid", "speed_kmh=40,60", "--out", "OUT/store"], "fewer than the indicators' minimum of 8", id="sweep-record-under-8-samples"),
    A(_sweep(*sum((["--grid", f"{k}=" + ",".join(str(1 + i) for i in range(100))] for k in ("speed_kmh", "seed", "spall_tooth", "vehicle.kzp")), [])),
      "max_cases", id="sweep-1e8-cases"),
    A(["sweep", "/nonexistent/spec.toml", "--out", "OUT/store"], "/nonexistent/spec.toml", id="sweep-spec-missing"),
    # reproduce
    A(["reproduce", "--quick", "--out", "OUT/file.txt"], "--out", id="reproduce-out-is-a-file"),
    A(["reproduce", "--quick", "--vehicle-spec", "OUT/none.toml", "--out", "OUT/r"], "--vehicle-spec", id="reproduce-spec-missing"),
    A(["reproduce", "--quick", "--vehicle-spec", "OUT/file.txt", "--out", "OUT/r"], "--vehicle-spec", id="reproduce-spec-not-toml"),
]


@pytest.mark.parametrize("argv,name", CLI_REFUSED)
def test_cli_refuses_in_one_line(argv, name, tmp_path, capsys):
    argv = fill(argv, tmp_path)
    with _Watch() as w:
        rc = cli.main(argv)
    out, err = capsys.readouterr()
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert rc == 2, (rc, err)
    assert len(lines) == 1, err
    assert lines[0].startswith(f"railgear {argv[0]}"), lines[0]
    assert name in lines[0], lines[0]
    assert "Traceback" not in err + out
    w.assert_nothing_compiled()
    # nothing was written where the output was asked for
    assert not (tmp_path / "case.json").exists() and not (tmp_path / "x.nc").exists()


CLI_STORE_PATHS = [
    A(_sweep("--grid", "speed_kmh=40", out="OUT/file.txt"), "--out", id="sweep-out-is-a-file",),
    A(_sweep("--grid", "speed_kmh=40", out="/proc/x"), "--out", id="sweep-out-in-proc",),
]


@pytest.mark.parametrize("argv,name", CLI_STORE_PATHS)
def test_cli_refuses_an_unwritable_sweep_store_in_one_line(argv, name, tmp_path, capsys):
    test_cli_refuses_in_one_line(argv, name, tmp_path, capsys)


# The CLI's error path imports no JAX: a refusal answers in well under a second as a process.
PROCESS_CASES = [
    A(["tvms", "--spall-length-mm", "4", "--json", "/proc/x"], id="tvms-json-in-proc"),
    A(["tvms", "--out", "/etc/hostname"], id="tvms-out-is-a-file"),
    A(["simulate", "--speed-kmh", "60", "--out", "/nonexistent/dir/x.nc"], id="simulate-out-missing-directory"),
    A(["simulate", "--speed-kmh", "60", "--spall-length-mm", "-5", "--out", "x.nc"], id="simulate-length-negative"),
    A(["reproduce", "--out", "/etc/hostname"], id="reproduce-out-is-a-file"),
    A(["sweep", "--set", "duration_s=0.02", "--grid", "speed_kmh=40", "--out", "/etc/hostname"], id="sweep-out-is-a-file",),
]

_PROBE = textwrap.dedent(
    """
    import sys, time
    t0 = time.perf_counter()
    from railgear_jax.cli import main
    rc = main(sys.argv[1:])
    print(rc, int("jax" in sys.modules), time.perf_counter() - t0)
    """
)


@pytest.mark.parametrize("argv", PROCESS_CASES)
def test_cli_error_path_imports_no_jax(argv, tmp_path):
    t0 = time.perf_counter()
    p = subprocess.run([sys.executable, "-c", _PROBE, *argv], capture_output=True, text=True, cwd=tmp_path, timeout=120)
    wall = time.perf_counter() - t0
    rc, has_jax, inner = p.stdout.split()
    lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert int(rc) == 2 and len(lines) == 1 and "Traceback" not in p.stderr, p.stderr
    assert has_jax == "0", "the refusal imported jax"
    assert float(inner) < 1.0 and wall < 3.0, (inner, wall)


class _CompiledProgramCalled(Exception):
    pass


def test_stability_check_runs_no_compiled_program(monkeypatch):
    from railgear_jax.gear import _tvms
    from railgear_jax.simulation import _validate

    def refuse(*args, **kwargs):
        raise _CompiledProgramCalled("the step check called the jitted stiffness table")

    monkeypatch.setattr(_tvms, "_stiffness_table", refuse)
    _validate._omega_max_cached.cache_clear()  # a new process: nothing cached yet
    try:
        with pytest.raises(ValueError, match="stability limit"):
            validate_inputs(VEH, SC, sample_rate=5000.0, dt=1e-4)
    finally:
        _validate._omega_max_cached.cache_clear()


# ---- sweep specs ----------------------------------------------------------------------------
_B = {"duration_s": 0.02}
_G = {"speed_kmh": [40, 60]}

SPEC_REFUSED = [
    A({"sweep": _B}, ("[grid]", "[[case]]"), id="no-grid-no-case"),
    A({"sweep": _B, "grid": _G, "case": [{"speed_kmh": 40}]}, ("exactly one",), id="grid-and-case"),
    A({"sweep": {}, "grid": _G}, ("duration_s", "required"), id="duration-missing"),
    A({"sweep": {"duration_s": -1}, "grid": _G}, ("duration_s", "-1"), id="duration-negative"),
    A({"sweep": {"duration_s": "0.1"}, "grid": _G}, ("duration_s",), id="duration-string"),
    A({"sweep": {"duration_s": NAN}, "grid": _G}, ("duration_s",), id="duration-nan"),
    A({"sweep": {**_B, "chunk_size": 0}, "grid": _G}, ("chunk_size",), id="chunk-size-0"),
    A({"sweep": {**_B, "solver": "euler"}, "grid": _G}, ("solver", "'euler'"), id="solver-unknown"),
    A({"sweep": {**_B, "channels": ["foo"]}, "grid": _G}, ("channels", "'foo'"), id="channel-unknown"),
    A({"sweep": {**_B, "indicators": ["foo"]}, "grid": _G}, ("indicators", "'foo'"), id="indicator-unknown"),
    A({"sweep": {**_B, "wheelsets": [5]}, "grid": _G}, ("wheelsets", "1..4"), id="wheelset-5"),
    A({"sweep": {**_B, "window_s": 1.0}, "grid": _G}, ("window_s", "duration_s"), id="window-longer-than-run"),
    A({"sweep": {"duration_s": 0.0001, "chunk_size": 2, "channels": ["gearbox_acc_z"]}, "grid": _G}, ("minimum of 8",), id="record-under-8-samples"),
    A({"sweep": {**_B, "highpass_hz": 6000.0}, "grid": _G}, ("highpass_hz", "Nyquist"), id="highpass-above-nyquist"),
    A({"sweep": {**_B, "signal_rate_hz": 3000.0}, "grid": _G}, ("signal_rate_hz",), id="signal-rate-not-a-divisor"),
    A({"sweep": {**_B, "dt_s": 2e-4}, "grid": _G}, ("sample_rate_hz", "1/dt_s"), id="dt-above-output-interval"),
    A({"sweep": _B, "grid": {"sped_kmh": [40]}}, ("'sped_kmh'",), id="parameter-unknown"),
    A({"sweep": _B, "grid": {"vehicle.kzpp": [1.0]}}, ("vehicle.kzpp", "vehicle.kzp"), id="vehicle-path-unknown"),
    A({"sweep": _B, "grid": {"speed_kmh": [NAN]}}, ("speed_kmh", "finite"), id="speed-nan"),
    A({"sweep": _B, "grid": {"speed_kmh": ["fast"]}}, ("speed_kmh", "'fast'"), id="speed-string"),
    A({"sweep": _B, "grid": {"speed_kmh": [0]}}, ("speed_kmh", "> 0"), id="speed-zero"),
    A({"sweep": _B, "grid": {"speed_kmh": []}}, ("speed_kmh", "empty"), id="axis-empty"),
    A({"sweep": _B, "grid": {**_G, "spall_length_mm": [-1, 4]}}, ("spall_length_mm", ">= 0"), id="spall-length-negative"),
    A({"sweep": _B, "grid": {**_G, "spall_tooth": [1.5]}}, ("spall_tooth", "integer"), id="spall-tooth-float"),
    A({"sweep": _B, "grid": {**_G, "seed": [-1]}}, ("seed", "0..4294967295", "-1"), id="seed-negative"),
    A({"sweep": _B, "grid": {**_G, "track": ["bogus"]}}, ("track", "'bogus'"), id="track-unknown"),
    A({"sweep": _B, "grid": {**_G, "scenario": ["braking"]}}, ("scenario", "'braking'"), id="scenario-unknown"),
    A({"sweep": _B, "grid": {**_G, "spall_on": ["wheel"], "spall_length_mm": [4]}}, ("spall_on", "'wheel'"), id="spall-on-unknown"),
    A({"sweep": _B, "grid": {"scenario": ["traction"], "motor_torque_nm": [100.0], "speed_kmh": [10]}}, ("motor_torque_nm", "constant"), id="motor-torque-in-traction"),
    A({"sweep": _B, "case": [{"speed_kmh": 40}, {"spall_length_mm": 4}]}, ("[[case]] 1", "same keys"), id="cases-with-different-keys"),
    A({"sweep": _B, "fixed": {"speed_kmh": 40}, "grid": _G}, ("'speed_kmh'", "[fixed]", "[grid]"), id="key-fixed-and-swept"),
    A({"sweep": _B, "grid": _G, "extra": {}}, ("'extra'",), id="section-unknown"),
    A({"sweep": {**_B, "max_cases": 1}, "grid": _G}, ("max_cases = 1",), id="above-max-cases"),
    A({"sweep": _B, "grid": {k: list(range(1, 101)) for k in ("speed_kmh", "seed", "spall_tooth", "spall_length_mm", "vehicle.kzp",
                                                              "vehicle.czp", "vehicle.kxp", "vehicle.kzs", "vehicle.kc", "vehicle.kb")}},
      ("1e+20 cases", "max_cases"), id="1e20-cases"),
]


@pytest.mark.parametrize("d,names", SPEC_REFUSED)
def test_sweep_spec_refused(d, names):
    with _Watch() as w, pytest.raises(SweepSpecError) as info:
        SweepSpec.from_dict(d)
    msg = _message(info.value)
    for name in names:
        assert name in msg, msg
    w.assert_nothing_compiled()


SPEC_TABLE_AND_NAMES = [
    A({"sweep": {**_B, "points_per_mesh": 1}, "grid": _G}, ("points_per_mesh",), id="points-per-mesh-1-accepted",),
    A({"sweep": _B, "grid": {**_G, "track": ["bogus"]}}, ("allowed names: 'none', 'fra1'", "'china_mainline'"), id="track-message-lists-none-once",),
]


@pytest.mark.parametrize("d,names", SPEC_TABLE_AND_NAMES)
def test_sweep_spec_refuses_a_too_coarse_table_and_names_tracks_once(d, names):
    test_sweep_spec_refused(d, names)


TOML_REFUSED = [
    A("[sweep]\nduration_s = = 1\n", ("spec.toml",), id="toml-syntax"),
    A("[sweep]\nduration_s = 0.02\n[grid]\nspeed_kmh = [nan]\n", ("speed_kmh", "finite"), id="toml-nan-speed"),
    A("[sweep]\nduration_s = 0.02\n[grid]\nspeed_kmh = 40\n", ("speed_kmh",), id="toml-grid-scalar"),
    A("[sweep]\nduration_s = 0.02\ndt_s = 1e-5\nsample_rate_hz = 1e6\n[grid]\nspeed_kmh = [40]\n", ("sample_rate_hz",), id="toml-rate-above-step"),
]


@pytest.mark.parametrize("text,names", TOML_REFUSED)
def test_sweep_toml_refused(text, names, tmp_path):
    path = tmp_path / "spec.toml"
    path.write_text(text)
    with _Watch() as w, pytest.raises(SweepSpecError) as info:
        load_sweep_spec(path)
    msg = _message(info.value)
    for name in names:
        assert name in msg, msg
    w.assert_nothing_compiled()


def test_sweep_size_is_counted_not_materialised():
    # 1e20 cases: counted exactly from the axis lengths and refused; raising max_cases accepts
    # the spec without enumerating it (a chunk's cases are made when it runs)
    axes = {k: list(range(1, 101)) for k in ("speed_kmh", "seed", "spall_tooth", "spall_length_mm", "vehicle.kzp")}
    with _Watch() as w:
        spec = SweepSpec.from_dict({"sweep": {**_B, "max_cases": 10**10}, "grid": axes})
    assert spec.n_cases == 10**10
    assert w.wall < FAST_S
    first = spec.chunk(0)
    assert len(first) == spec.settings.chunk_size


# ---- stores and statuses after the run ---------------------------------------------------------
@pytest.fixture(scope="module")
def invalid_store(tmp_path_factory):
    """A sweep every case of which fails validation (output rate below twice the mesh frequency)."""
    spec = SweepSpec.from_dict({"sweep": {**_B, "sample_rate_hz": 500.0}, "grid": _G})
    store = tmp_path_factory.mktemp("sweeps") / "invalid"
    rep = run_sweep(spec, store, progress=False)
    return spec, store, rep


def test_every_case_invalid_is_a_status_not_a_number(invalid_store):
    spec, store, rep = invalid_store
    assert rep.complete and rep.all_invalid and rep.n_failed == 2
    assert "sample_rate" in rep.first_invalid
    ds = open_sweep(store)
    assert np.all(ds.status.values == Status.INVALID_INPUT)
    assert str(int(Status.INVALID_INPUT)) in ds.status.attrs.get("meaning", "") or "invalid" in rg.status_message(int(Status.INVALID_INPUT)).lower()
    # no indicator of an invalid case is a number that could be read as a result
    for name, var in ds.data_vars.items():
        if name != "status" and np.issubdtype(var.dtype, np.floating) and "case" in str(var.dims):
            assert np.all(np.isnan(var.values)), name


def test_every_case_invalid_exits_non_zero_on_the_cli(tmp_path, capsys):
    rc = cli.main(["sweep", "--set", "duration_s=0.02", "--set", "sample_rate_hz=500", "--grid", "speed_kmh=40,60",
                   "--out", str(tmp_path / "s"), "--quiet"])
    err = capsys.readouterr().err
    assert rc == 1 and "every case" in err and "invalid" in err, err


def test_unstable_step_in_a_sweep_never_has_status_ok(tmp_path):
    # the sweep with dt_s = 1.5e-4 stored RMS 265 with status 0. With one vehicle for
    # every case the spec is refused by the simulator's step check, before anything is compiled;
    # with a swept vehicle leaf each case is refused as invalid when its chunk runs
    unstable = {**_B, "dt_s": 1.5e-4, "sample_rate_hz": 3333.3333333333}
    with _Watch() as w, pytest.raises(SweepSpecError, match=r"\[sweep\] dt_s: dt 0.00015 s .* exceeds RK4's stability limit"):
        SweepSpec.from_dict({"sweep": unstable, "grid": _G})
    w.assert_nothing_compiled()
    spec = SweepSpec.from_dict({"sweep": unstable, "grid": {**_G, "vehicle.kb": [1.0e8, 1.1e8]}})
    rep = run_sweep(spec, tmp_path / "s", progress=False)
    assert rep.all_invalid and "stability limit" in rep.first_invalid
    assert np.all(open_sweep(tmp_path / "s").status.values == Status.INVALID_INPUT)


def test_store_that_is_not_a_store_is_refused(tmp_path):
    with pytest.raises(SweepStoreError, match="not a sweep store"):
        open_sweep(tmp_path / "nothing")
    (tmp_path / "file").write_text("x")
    with pytest.raises((SweepStoreError, ValueError)):
        open_sweep(tmp_path / "file")


def test_store_of_another_spec_is_refused(invalid_store, tmp_path):
    import shutil

    spec, store, _ = invalid_store
    other = SweepSpec.from_dict({"sweep": {**_B, "sample_rate_hz": 500.0}, "grid": {"speed_kmh": [40, 70]}})
    copy = tmp_path / "copy"
    shutil.copytree(store, copy)
    with pytest.raises(SweepStoreError):
        run_sweep(other, copy, progress=False)


def test_truncated_listed_chunk_is_detected(invalid_store, tmp_path, capsys):
    import shutil

    spec, store, _ = invalid_store
    copy = tmp_path / "copy"
    shutil.copytree(store, copy)
    chunk = sorted((copy / "chunks").glob("chunk_*.nc"))[0]
    size = chunk.stat().st_size
    with open(chunk, "r+b") as f:
        f.truncate(size // 2)
    rep = run_sweep(spec, copy, progress=True)
    err = capsys.readouterr().err
    assert len(rep.computed) >= 1, "the damaged chunk was skipped as complete"
    assert chunk.name in err or "damaged" in err.lower() or "checksum" in err.lower(), err
    assert np.all(open_sweep(copy).status.values == Status.INVALID_INPUT)


def test_manifest_that_is_not_json_is_refused_or_rebuilt(invalid_store, tmp_path):
    import shutil

    spec, store, _ = invalid_store
    copy = tmp_path / "copy"
    shutil.copytree(store, copy)
    (copy / "manifest.json").write_text("{not json")
    try:
        run_sweep(spec, copy, progress=False)
    except SweepStoreError as e:
        assert "manifest" in str(e)
    else:
        json.loads((copy / "manifest.json").read_text())  # rebuilt: valid again
        assert np.all(open_sweep(copy).status.values == Status.INVALID_INPUT)
