"""The vehicle model without time integration: equilibrium, symmetry, modes, laws, input checks."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from railgear_jax.vehicle import N_STATE, generalised_forces, stiffness_matrix
from railgear_jax.vehicle import wheel_loads
from railgear_jax.vehicle import ConstantSpeed, TractionRun
from railgear_jax.simulation import DEFAULT_STEP, natural_frequencies, prepare
from railgear_jax.gear import Spall
from railgear_jax.vehicle import GRAVITY, N_DOF
from railgear_jax.vehicle import Vehicle
from railgear_jax.vehicle import adhesion_coefficient, adhesion_peak, hertz_force

from _shared import VEHICLE as VEH


@pytest.fixture(scope="module")
def loaded():
    """Constant speed 40 km/h under full motor torque: the traction preload."""
    return prepare(VEH, ConstantSpeed(speed=40 / 3.6, duration=0.1))


@pytest.fixture(scope="module")
def modes():
    return natural_frequencies(VEH, ConstantSpeed(speed=40 / 3.6, duration=0.1))


def test_state_size():
    assert N_DOF == 81 and N_STATE == 165
    assert len(VEH.elements().names) == 90


@pytest.mark.parametrize("scenario", [ConstantSpeed(speed=40 / 3.6, duration=0.1), TractionRun()])
def test_wheel_loads_sum_to_weight(scenario):
    p = prepare(VEH, scenario)
    n = wheel_loads(p.y0, p.case)
    weight = float(VEH.total_mass) * GRAVITY
    assert abs(2 * float(jnp.sum(n)) - weight) / weight < 1e-6
    assert np.all(np.asarray(n) > 0)


def test_equilibrium_is_steady(loaded):
    """All accelerations vanish at the start (frozen mesh), the creep carries the traction."""
    p = loaded
    from railgear_jax.vehicle import frozen, vector_field

    dy = vector_field(0.0, p.y0, frozen(p.case))
    acc = np.asarray(dy[3 + N_DOF :])
    assert np.max(np.abs(acc)) < 1e-6
    assert abs(float(dy[1])) < 1e-9  # s'' = 0: traction balances the load
    # 4 motors at 900 N m through the 133/22 gears: the adhesion forces carry it all
    creep = np.asarray(p.creep)
    assert np.all(creep > 0) and np.all(creep < 0.5)


def test_stiffness_matrix_symmetric(loaded):
    K = np.asarray(stiffness_matrix(loaded.y0[3 : 3 + N_DOF], loaded.case))
    assert np.max(np.abs(K - K.T)) / np.max(np.abs(K)) < 1e-9
    # and the diagonal is non-negative (a stable structure)
    assert np.all(np.diag(K) >= 0)


def test_action_equals_reaction(loaded):
    """Internal forces have no net longitudinal or vertical resultant (random displacements)."""
    case = loaded.case
    st = case.structure
    rng = np.random.default_rng(0)
    q = jnp.asarray(rng.normal(size=N_DOF) * 1e-3)
    qd = jnp.asarray(rng.normal(size=N_DOF) * 1e-2)
    Q = -(st.K @ q + st.C @ qd)
    assert abs(float(jnp.sum(Q[0::3]))) < 1e-9 * float(jnp.max(jnp.abs(Q)))
    assert abs(float(jnp.sum(Q[1::3]))) < 1e-9 * float(jnp.max(jnp.abs(Q)))
    # mesh forces: equal and opposite on pinion and gear
    rows = np.asarray(st.mesh_rows)
    assert np.allclose(rows[:, 0::3].sum(axis=1), 0, atol=1e-15)
    assert np.allclose(rows[:, 1::3].sum(axis=1), 0, atol=1e-15)


@pytest.mark.parametrize("vehicle", [VEH, Vehicle(kzp=2.3e6, kxgh=4.1e7, motor_inertia=3.1)], ids=["default", "altered"])
def test_block_product_equals_the_dense_operator(vehicle):
    """The vector field's block product (drives, then car body and bogies) equals the dense
    (81, 162 + F) operator [M^-1 [K C], -scatter^T] and s'' = longitudinal . f / M, for
    random states and forces: no coupling outside the blocks is dropped."""
    from railgear_jax.vehicle import build_structure, linear_part
    from railgear_jax.vehicle import mesh_deflection

    st = build_structure(vehicle)
    F = st.scatter.shape[0]
    rng = np.random.default_rng(3)
    dense = np.concatenate([np.asarray(st.A), -np.asarray(st.scatter).T], axis=1)
    for _ in range(3):
        x = rng.normal(size=2 * N_DOF + F) * np.concatenate([np.full(2 * N_DOF, 1e-3), np.full(F, 1e4)])
        out, s_dd = linear_part(jnp.asarray(x), st)
        ref = dense @ x
        assert np.max(np.abs(np.asarray(out) - ref)) <= 1e-12 * np.max(np.abs(ref))
        want = float(np.asarray(st.longitudinal) @ x[2 * N_DOF :]) / float(st.total_mass)
        assert abs(float(s_dd) - want) <= 1e-12 * abs(want)
        q = x[:N_DOF]
        assert np.allclose(np.asarray(mesh_deflection(jnp.asarray(q), st.mesh_coefficients)), np.asarray(st.mesh_rows) @ q, rtol=1e-13, atol=0)


def _hand_vertical_car_stiffness(v):
    per_bogie = 1.0 / (1.0 / (2 * v.kzs) + 1.0 / (8 * v.kzp))  # secondary in series with primary
    return per_bogie


def test_car_body_bounce_and_pitch(modes):
    f, vecs, p = modes
    M = np.asarray(p.case.structure.mass)
    # participation of the car body's z and beta in each mode (mass-normalised)
    pz = (vecs[1] ** 2) * M[1]
    pb = (vecs[2] ** 2) * M[2]
    bounce = f[np.argmax(pz)]
    pitch = f[np.argmax(pb)]
    k = _hand_vertical_car_stiffness(VEH)
    f_bounce = math.sqrt(2 * k / VEH.car_mass) / (2 * math.pi)
    f_pitch = math.sqrt(2 * k * VEH.l_skc**2 / VEH.car_inertia) / (2 * math.pi)
    assert abs(bounce - f_bounce) / f_bounce < 0.01
    assert abs(pitch - f_pitch) / f_pitch < 0.02
    # the rigid-bogie formula, sqrt(4 K_zs / M_c) / 2 pi = 0.768 Hz
    simple = math.sqrt(4 * VEH.kzs / VEH.car_mass) / (2 * math.pi)
    assert abs(bounce - simple) / simple < 0.03


def test_highest_modes_and_step(modes):
    f = modes[0]
    # 5 zero modes: the longitudinal rigid motion and each drive train's rolling
    assert np.sum(f < 1e-3) == 5
    assert 3e3 < f[-1] < 6e3  # pinion on the mesh (3-5 kHz)
    # RK4 stability limit on the imaginary axis is 2.83 / (omega dt)
    assert 2 * math.pi * f[-1] * DEFAULT_STEP < 2.83 / 4


def test_hertz_and_adhesion_laws():
    g = VEH.hertz_constant
    d = 6e-5
    assert float(hertz_force(d, g)) == pytest.approx((d / g) ** 1.5, rel=1e-12)
    assert float(hertz_force(-1e-5, g)) == 0.0
    dn = jax.grad(lambda x: hertz_force(x, g))
    assert float(dn(0.0)) == 0.0 and np.isfinite(float(dn(-1e-6)))
    a, b, c, dd = VEH.adhesion_a, VEH.adhesion_b, VEH.adhesion_c, VEH.adhesion_d
    mu = lambda v: adhesion_coefficient(v, a, b, c, dd)  # noqa: E731
    v_star, mu_star = adhesion_peak(a, b, c, dd)
    assert 0.28 <= mu_star <= 0.30 and 1 / 3.6 <= v_star <= 3 / 3.6
    assert float(mu(v_star)) == pytest.approx(mu_star, rel=1e-12)
    assert float(mu(-0.3)) == pytest.approx(-float(mu(0.3)), rel=1e-14)
    assert float(jax.grad(mu)(0.0)) == pytest.approx(c * (b - a), rel=1e-9)
    # the series branch joins the exact law
    assert float(mu(2e-6)) == pytest.approx(float(c * (np.exp(-a * 2e-6) - np.exp(-b * 2e-6))), rel=1e-9)


def test_mesh_direction_drives_forward(loaded):
    """The mesh force's moment on each wheelset is forwards (+F r_bg), the pinions react."""
    from railgear_jax.vehicle import W_B, frozen

    q = loaded.y0[3 : 3 + N_DOF]
    Q = np.asarray(generalised_forces(q, loaded.y0[3 + N_DOF :], frozen(loaded.case)))

    # at steady state the adhesion moment balances the mesh moment: the wheel torque of the
    # adhesion force is -2 F_x r_w < 0, so the mesh moment is positive.
    f_mesh = np.asarray(loaded.case.structure.mesh_rows @ q)
    assert np.all(f_mesh > 0)  # compressed teeth under traction, every gearbox
    assert np.allclose(Q[W_B], 0.0, atol=1e-6)


@pytest.mark.parametrize(
    "make",
    [
        lambda: Vehicle(car_mass=-1.0),
        lambda: Vehicle(kzs=-2.0e5),
        lambda: Vehicle(pinion_inertia=0.0),
        lambda: ConstantSpeed(speed=0.0),
        lambda: ConstantSpeed(speed=-3.0),
        lambda: ConstantSpeed(speed=10.0, duration=0.0),
        lambda: ConstantSpeed(speed=10.0, duration=-1.0),
        lambda: TractionRun(stable_time=0.0, traction_time=0.0),
        lambda: prepare(VEH, ConstantSpeed(speed=10.0, duration=0.1), Spall(length=0.2, width=4e-3, depth=4e-3)),
        lambda: prepare(VEH, ConstantSpeed(speed=10.0, duration=0.1), track="no_such_track"),
        lambda: prepare(VEH, ConstantSpeed(speed=80 / 3.6, duration=0.1), sample_rate=2000.0),
        lambda: prepare(VEH, ConstantSpeed(speed=10.0, duration=0.1), dt=0.0),
        lambda: prepare(VEH, ConstantSpeed(speed=10.0, duration=0.1, motor_torque=5000.0)),
    ],
)
def test_bad_input_raises_early(make):
    import time

    t = time.perf_counter()
    with pytest.raises(ValueError):
        make()
    assert time.perf_counter() - t < 2.0  # before anything is compiled


def test_equilibrium_on_an_irregular_track():
    # The rail under the front and rear wheelsets differs by millimetres (long waves): the
    # steady state must still be found, every wheel loaded and every mesh closed.
    from railgear_jax.vehicle import signals
    from railgear_jax.vehicle import equilibrium

    p = prepare(VEH, ConstantSpeed(speed=60 / 3.6, duration=0.1), track="fra6", seed=1)
    z0 = np.asarray(p.case.track.elevation(VEH.wheelset_positions))
    assert np.ptp(z0) > 1e-3  # the case really is far from a flat rail
    eq = equilibrium(p.case)
    aux = signals(0.0, p.y0, p.case)
    weight = float(VEH.total_mass) * GRAVITY
    assert 2 * float(np.sum(aux["wheel_rail_normal_force"])) == pytest.approx(weight, rel=1e-6)
    assert np.all(np.asarray(aux["mesh_force"]) > 0)
    assert float(eq.residual) < 1e-3
