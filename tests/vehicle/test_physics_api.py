"""The physics API's edges: scenarios, Vehicle.replace, validation before compilation, x64,
1-based wheelsets, one source for shared facts."""

import math
import time

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from railgear_jax import Status
from railgear_jax.gear import GearPair
from railgear_jax.gear import Spall
from railgear_jax.simulation import track_extent, validate_inputs
from railgear_jax.track import TrackProfile
from railgear_jax.vehicle import (
    DEFAULT_START_SPEED,
    SCENARIOS,
    AbstractScenario,
    ConstantSpeed,
    TractionRun,
    Vehicle,
    mesh_frequency,
)

from _shared import VEHICLE as VEH
SC = ConstantSpeed(speed=40 / 3.6, duration=0.05)
OK = dict(sample_rate=10_000.0, dt=2e-5)


def test_scenario_registry_and_settings():
    assert SCENARIOS["constant"] is ConstantSpeed and SCENARIOS["traction"] is TractionRun
    c = SCENARIOS["constant"].from_settings(12.0, {"duration": 0.3, "motor_torque": 100.0})
    assert (c.speed, c.duration, c.motor_torque) == (12.0, 0.3, 100.0)
    t = SCENARIOS["traction"].from_settings(5.0, {"traction_time": 2.0})
    assert t.duration == pytest.approx(5.0 + 2.0) and t.start_speed == 5.0
    with pytest.raises(ValueError, match="motor_torque_nm"):
        ConstantSpeed.from_settings(1.0, {"motor_torque_nm": 1.0})
    assert TractionRun().start_speed == DEFAULT_START_SPEED == pytest.approx(10 / 3.6)
    with pytest.raises(TypeError):
        AbstractScenario()  # abstract


def test_a_new_scenario_is_one_class():
    class Coast(ConstantSpeed):
        name = "coast_test"

    assert SCENARIOS.pop("coast_test") is Coast


def test_traction_speed_bound_exceeds_a_hand_estimate():
    # constant torque phase: v' <= 4 T (z_g/z_p) / (r_w M): a lower bound for 1 s from 10 km/h
    sc = TractionRun(stable_time=0.0, traction_time=1.0, ramp_time=0.1)
    a = 4 * float(VEH.motor_max_torque) * VEH.ratio / float(VEH.wheel_radius) / float(VEH.total_mass + VEH.rotating_equivalent_mass)
    assert sc.max_speed_bound(VEH) == pytest.approx(DEFAULT_START_SPEED + a * 1.0, rel=1e-6)


def test_traction_speed_bound_of_a_batch_is_its_fastest_lane():
    """A batch of vehicles (the wheel radius and the car body's mass per case, as a sweep or a
    global study gives them) is bounded by the fastest of its cases, each bound computed alone,
    and passes the checks before compilation."""
    sc = TractionRun(start_speed=20 / 3.6, stable_time=0.0, traction_time=1.0)
    radii, masses = np.array([0.40, 0.46]), np.array([1.0, 1.15]) * float(VEH.car_mass)
    batch = VEH.replace({"wheel_radius": jnp.asarray(radii), "car_mass": jnp.asarray(masses)})
    alone = [sc.max_speed_bound(VEH.replace({"wheel_radius": r, "car_mass": m})) for r, m in zip(radii, masses)]
    # the bound combines the batch's extremes (smallest radius, lightest car): at least the fastest lane's
    assert sc.max_speed_bound(batch) >= max(alone) - 1e-12
    assert sc.max_speed_bound(batch) == pytest.approx(
        sc.max_speed_bound(VEH.replace({"wheel_radius": radii.min(), "car_mass": masses.min()})), rel=1e-12)
    assert validate_inputs(batch, sc, **OK) == pytest.approx(sc.max_speed_bound(batch))


def test_mesh_frequency_formula():
    v = 60 / 3.6
    assert float(mesh_frequency(VEH, v)) == pytest.approx(133 * v / (2 * math.pi * float(VEH.wheel_radius)))


def test_track_extent_covers_the_wheels():
    length, start = track_extent(VEH, SC)
    pos = np.asarray(VEH.wheelset_positions)
    assert start < pos.min() and start + length > SC.speed * SC.duration + pos.max()


def test_vehicle_replace_and_leaf_paths():
    paths = VEH.leaf_paths()
    assert "kzp" in paths and "gear.face_width" in paths and "gear.pinion_teeth" not in paths
    assert len(paths) == len(jax.tree.leaves(VEH))
    v = VEH.replace({"kzp": 2.0e6, "gear.face_width": 0.05, "gear.pinion_teeth": 23})
    assert float(v.kzp) == 2.0e6 and float(v.gear.face_width) == 0.05 and v.gear.pinion_teeth == 23
    assert float(VEH.kzp) != 2.0e6  # a copy
    with pytest.raises(ValueError, match="kzp"):
        VEH.replace({"kzpp": 1.0})
    with pytest.raises(ValueError, match="must be > 0"):
        VEH.replace({"car_mass": -1.0})  # validated again


def _mismatched_spall():
    # leaves of batch lengths 3 and 2 (tree_at skips Spall's own checks)
    sp = Spall(length=4e-3, width=4e-3, depth=4e-3)
    return eqx.tree_at(lambda s: (s.length, s.width), sp, (jnp.full(3, 4e-3), jnp.full(2, 4e-3)))


@pytest.mark.parametrize(
    "make, exc, name",
    [
        (lambda: Vehicle(kzp="1e6"), TypeError, "Vehicle.kzp"),
        (lambda: Vehicle(car_cg_height=float("nan")), ValueError, "Vehicle.car_cg_height"),
        (lambda: Vehicle(eccentricity_phase=float("inf")), ValueError, "Vehicle.eccentricity_phase"),
        (lambda: ConstantSpeed(speed="10"), TypeError, "ConstantSpeed.speed"),
        (lambda: ConstantSpeed(speed=10.0, duration="1"), TypeError, "ConstantSpeed.duration"),
        (lambda: validate_inputs(VEH, SC, sample_rate=10_000.0, dt="2e-5"), TypeError, "dt"),
        (lambda: validate_inputs(VEH, SC, sample_rate=float("nan"), dt=2e-5), ValueError, "sample_rate"),
        (lambda: validate_inputs(VEH, SC, track=123, **OK), TypeError, "track"),
        (lambda: validate_inputs(VEH, SC, track="fra9", **OK), ValueError, "track"),
        (lambda: validate_inputs(VEH, SC, spall_wheelset=0, **OK), ValueError, "spall_wheelset"),
        (lambda: validate_inputs(VEH, SC, spall_wheelset=2.0, **OK), TypeError, "spall_wheelset"),
        (lambda: validate_inputs(VEH, SC, points_per_mesh=1, **OK), ValueError, "points_per_mesh"),
        (lambda: validate_inputs(VEH, ConstantSpeed(speed=jnp.ones((2, 2)), duration=0.1), **OK), ValueError, "scenario"),
        (lambda: validate_inputs(VEH, ConstantSpeed(speed=10.0, duration=0.1, motor_torque=5000.0), **OK), ValueError, "motor_torque"),
        (lambda: validate_inputs(VEH, SC, _mismatched_spall(), **OK), ValueError, "batch sizes"),
        (lambda: validate_inputs("car", SC, **OK), TypeError, "vehicle"),
        (lambda: validate_inputs(VEH, 3.0, **OK), TypeError, "scenario"),
    ],
)
def test_bad_input_named_before_compilation(make, exc, name):
    t = time.perf_counter()
    with pytest.raises(exc, match=name):
        make()
    assert time.perf_counter() - t < 5.0


def test_seed_and_solver_refused_before_compilation():
    from railgear_jax.simulation import simulate

    for kw, name in (({"seed": "abc"}, "seed"), ({"seed": 2**70}, "seed"), ({"solver": "euler"}, "solver")):
        t = time.perf_counter()
        with pytest.raises((TypeError, ValueError), match=name):
            simulate(VEH, SC, **kw)
        assert time.perf_counter() - t < 5.0


def test_measured_profile_must_cover_the_wheels():
    short = TrackProfile.from_samples(np.linspace(0.0, 5.0, 51), np.zeros(51))
    with pytest.raises(ValueError, match=r"covers 0.00 .. 5.00 m, but the wheels run over"):
        validate_inputs(VEH, SC, track=short, **OK)
    pos = np.asarray(VEH.wheelset_positions)
    s = np.linspace(pos.min() - 2.0, SC.speed * SC.duration + pos.max() + 2.0, 400)
    validate_inputs(VEH, SC, track=TrackProfile.from_samples(s, 1e-3 * np.sin(s)), **OK)


def test_x64_required():
    from railgear_jax.simulation import natural_frequencies, prepare, simulate

    jax.config.update("jax_enable_x64", False)
    try:
        for f in (simulate, prepare, natural_frequencies):
            with pytest.raises(RuntimeError, match="jax_enable_x64"):
                f(VEH, SC)
    finally:
        jax.config.update("jax_enable_x64", True)


def test_status_codes_are_the_package_codes():
    from railgear_jax.simulation import combine_status

    ok = combine_status(jnp.int32(0), jnp.zeros(3), jnp.asarray(False))
    nan = combine_status(jnp.int32(0), jnp.array([0.0, jnp.nan]), jnp.asarray(False))
    div = combine_status(jnp.int32(0), jnp.zeros(3), jnp.asarray(True))
    assert (int(ok), int(nan), int(div)) == (Status.OK, Status.NONFINITE, Status.DIVERGED)


@pytest.mark.slow
def test_batch_with_a_non_default_gear_and_one_based_wheelset():
    """A batch of two spalls on a 23-tooth pinion, spall on gearbox 2 (1-based): only gearbox 2's
    mesh stiffness differs between the cases, and the attribute says 2."""
    from railgear_jax.simulation import simulate

    veh = Vehicle(gear=GearPair(pinion_teeth=23))
    sp = Spall(length=jnp.array([0.0, 12e-3]), width=4e-3, depth=4e-3)
    ds = simulate(veh, ConstantSpeed(speed=30 / 3.6, duration=0.01), sp, spall_wheelset=2, points_per_mesh=16)
    assert ds.attrs["spall_wheelset"] == 2 and list(ds.status.values) == [0, 0]
    k = ds.mesh_stiffness.values  # (case, time, wheelset)
    diff = np.abs(k[1] - k[0]).max(axis=0)
    # gearbox 2 reads the spalled table; the others the healthy one, at pinion angles that
    # differ between the cases only by the tiny coupled vibration (2e-7 of K_m)
    assert diff[1] > 1e7 and np.all(diff[[0, 2, 3]] < 1e-5 * k.mean())
