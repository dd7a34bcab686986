"""Time integration of the vehicle: energy, quiet start, kinematics, traction, independent
integration (scipy), step convergence, gradients, batches. Runs are tenths of a second."""

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from railgear_jax.vehicle import frozen, mechanical_energy, signals, vector_field
from railgear_jax.vehicle import ConstantSpeed, TractionRun, running_resistance
from railgear_jax.simulation import DEFAULT_STEP, prepare, run, simulate
from railgear_jax.simulation import max_speed_bound
from railgear_jax.simulation import chunk_runner
from railgear_jax.gear import Spall
from railgear_jax.gear import MeshStiffnessTable
from railgear_jax.vehicle import N_DOF

from _shared import VEHICLE as VEH
V40 = 40 / 3.6
FS = 10_000.0


def _constant_mesh(p, k=1.4e9):
    return eqx.tree_at(lambda p: p.case.tables, p, MeshStiffnessTable(values=jnp.full((4, 8), k), period=2 * np.pi))


def test_energy_conserved():
    """Damping, adhesion, traction, resistance and TE off, smooth track, constant mesh stiffness."""
    veh = VEH.without_damping().without_adhesion().without_transmission_error().without_resistance()
    sc = ConstantSpeed(speed=V40, duration=1.0, motor_torque=0.0, kp=0.0, ki=0.0)
    p = prepare(veh, sc)
    case = frozen(p.case, transmission_error=False)
    e_eq = mechanical_energy(p.y0, case)
    # kick the car body, a bogie and a wheelset, twist a pinion into its mesh
    y0 = p.y0.at[3 + N_DOF + 1].add(0.05).at[3 + N_DOF + 5].add(0.02)
    y0 = y0.at[3 + 33 + 2].add(-2e-4).at[3 + N_DOF + 3 * 7 + 1].add(0.01)
    e0 = mechanical_energy(y0, case)
    y1, sig, status = chunk_runner(10_000, 10, 1e-5, "diffrax", False)(y0, 0.0, case)
    assert int(status) == 0
    e1 = mechanical_energy(y1, case)
    assert float(e0 - e_eq) > 10.0  # a real perturbation (J)
    assert abs(float(e1 - e0)) / float(e0 - e_eq) < 1e-5
    assert float(jnp.min(sig["mesh_force"])) == 0.0  # the teeth did separate: contact loss exercised


def test_quiet_start():
    """Constant speed, smooth track, frozen mesh, no TE: the steady state stays put."""
    p = prepare(VEH.without_transmission_error(), ConstantSpeed(speed=V40, duration=0.2))
    p = eqx.tree_at(lambda p: p.case, p, frozen(p.case))
    _, sig, status = run(p, solver="scan")
    assert int(status) == 0
    assert float(jnp.max(jnp.abs(sig["gearbox_acc_z"]))) < 1e-6
    assert float(jnp.max(jnp.abs(sig["gearbox_acc_x"]))) < 1e-6
    assert float(jnp.max(jnp.abs(sig["speed"] - V40))) < 1e-9


@pytest.fixture(scope="module")
def spall_pair():
    """Healthy and 16 mm spall on pinion tooth 0 of gearbox 1, one vmapped batch, 0.5 s."""
    ds = simulate(
        VEH,
        ConstantSpeed(speed=V40, duration=0.5),
        Spall(length=jnp.array([0.0, 16e-3]), width=4e-3, depth=4e-3),
        sample_rate=FS,
        solver="scan",
    )
    return ds


def _peak(y, fs, fmin):
    y = y - y.mean()
    n = len(y)
    Y = np.abs(np.fft.rfft(y * np.hanning(n)))
    f = np.fft.rfftfreq(n, 1 / fs)
    k = int(np.argmax(np.where(f > fmin, Y, 0)))
    a, b, c = np.log(Y[k - 1 : k + 2])
    return (k + 0.5 * (a - c) / (a - 2 * b + c)) * fs / n


def test_batch_status_and_dims(spall_pair):
    ds = spall_pair
    assert ds.status.dims == ("case",) and list(ds.status.values) == [0, 0]
    assert ds.gearbox_acc_z.dims == ("case", "time", "wheelset")
    assert ds.gearbox_acc_z.attrs["units"] == "m/s^2"
    assert ds.time.size == 5001 and ds.time.values[1] == pytest.approx(1 / FS)


def test_mesh_frequency_peak(spall_pair):
    ds = spall_pair
    sel = ds.time.values >= 0.1
    y = ds.gearbox_acc_z.isel(case=0, wheelset=0).values[sel]
    f_peak = _peak(y, FS, 100.0)
    f_nominal = VEH.gear.gear_teeth * V40 / (2 * math.pi * VEH.wheel_radius)
    # the wheel turns at (v + creep) / r_w: traction creep shifts the mesh frequency
    creep = float(ds.creep_velocity.isel(case=0, wheelset=0)[sel].mean())
    f_wheel = VEH.gear.gear_teeth * (V40 + creep) / (2 * math.pi * VEH.wheel_radius)
    harmonic = round(f_peak / f_nominal)
    assert harmonic in (1, 2, 3)
    assert abs(f_peak / harmonic - f_nominal) / f_nominal < 0.01
    assert abs(f_peak / harmonic - f_wheel) / f_wheel < 1e-3


def test_spall_repeats_once_per_pinion_revolution(spall_pair):
    ds = spall_pair
    sel = ds.time.values >= 0.05
    a = ds.gearbox_acc_z.isel(wheelset=0).values[:, sel]
    d = a[1] - a[0]
    assert np.std(d) > 1e-3 * np.std(a[0])
    # only gearbox 1 is spalled: the others differ far less
    other = ds.gearbox_acc_z.isel(wheelset=2).values[:, sel]
    assert np.std(other[1] - other[0]) < 0.2 * np.std(d)
    creep = float(ds.creep_velocity.isel(case=1, wheelset=0)[sel].mean())
    f_rev = (V40 + creep) * VEH.ratio / (2 * math.pi * VEH.wheel_radius)
    d = d - d.mean()
    ac = np.correlate(d, d, "full")[len(d) - 1 :]
    lo, hi = int(0.7 / f_rev * FS), int(1.3 / f_rev * FS)
    k = lo + int(np.argmax(ac[lo:hi]))
    k = k + 0.5 * (ac[k - 1] - ac[k + 1]) / (ac[k - 1] - 2 * ac[k] + ac[k + 1])
    assert abs(k / FS * f_rev - 1.0) < 0.01
    # the pinion-revolution sidebands: the difference spectrum lives at multiples of f_rev
    f_peak = _peak(d, FS, 100.0)
    assert abs(f_peak / f_rev - round(f_peak / f_rev)) < 0.1


def test_traction_acceleration_and_speed_bound():
    sc = TractionRun(stable_time=0.1, traction_time=0.5)
    ds = simulate(VEH, sc, sample_rate=FS, solver="scan")
    assert int(ds.status) == 0
    t, v = ds.time.values, ds.speed.values
    sel = t > 0.35
    a_fit = np.polyfit(t[sel], v[sel], 1)[0]
    R = float(running_resistance(VEH, v[sel].mean()))
    m_eq = float(VEH.total_mass + VEH.rotating_equivalent_mass)
    a_pred = (4 * VEH.motor_max_torque * VEH.ratio / VEH.wheel_radius - R) / m_eq
    assert abs(a_fit - a_pred) / a_pred < 0.02
    assert np.max(v) <= max_speed_bound(VEH, sc) + 1e-9
    assert np.all(ds.motor_torque.values <= VEH.motor_max_torque + 1e-9)
    # the stable period held the start speed
    assert np.max(np.abs(v[t < 0.1] - 10 / 3.6)) < 1e-4


@pytest.fixture(scope="module")
def short_case():
    return prepare(VEH, ConstantSpeed(speed=V40, duration=0.2), Spall(length=16e-3, width=4e-3, depth=4e-3))


def test_solve_ivp_agrees_smooth_mesh():
    """scipy RK45 (rtol 1e-9) on the same jitted vector field vs the diffrax run.

    Constant mesh stiffness: with the piecewise-linear TVMS table RK4 drops to second order
    at the table's kinks (1.2e-3 at dt = 1e-5 over 0.2 s, the same as its own step halving:
    see the report), so the 1e-5 agreement is checked where RK4 has its full order.
    """
    import scipy.integrate

    # dt = 1e-5 s (half the default): RK4's own error at the default step is ~1e-4 here.
    p = _constant_mesh(prepare(VEH, ConstantSpeed(speed=V40, duration=0.05), dt=1e-5))
    times, sig, status = run(p, solver="diffrax")
    a = np.asarray(sig["gearbox_acc_z"])
    f = jax.jit(lambda t, y: vector_field(t, y, p.case))
    sol = scipy.integrate.solve_ivp(
        lambda t, y: np.asarray(f(t, y)), (0.0, float(times[-1])), np.asarray(p.y0),
        method="RK45", rtol=1e-9, atol=1e-12, t_eval=np.asarray(times),
    )
    assert sol.status == 0
    g = jax.jit(jax.vmap(lambda t, y: signals(t, y, p.case)["gearbox_acc_z"]))
    b = np.asarray(g(jnp.asarray(sol.t), jnp.asarray(sol.y.T)))
    assert np.max(np.abs(a - b)) / np.max(np.abs(b)) < 1e-5
    # and the scan path is the same method (diffrax may add a clipped step at a
    # sample, hence not bit-identical: 3e-7 measured)
    _, sig_scan, _ = run(p, solver="scan")
    assert np.max(np.abs(np.asarray(sig_scan["gearbox_acc_z"]) - a)) / np.max(np.abs(a)) < 1e-5


def test_step_convergence(short_case):
    """Indicators of the gearbox vertical acceleration change < 1% when the step is halved."""

    def indicators(dt):
        p = prepare(VEH, ConstantSpeed(speed=V40, duration=0.2), Spall(length=16e-3, width=4e-3, depth=4e-3), dt=dt)
        _, sig, _ = run(p, solver="scan")
        a = np.asarray(sig["gearbox_acc_z"][:, 0])
        a = a - a.mean()
        rms = np.sqrt(np.mean(a * a))
        return np.array([rms, np.max(np.abs(a)) / rms, np.mean(a**4) / rms**4])

    i1, i2 = indicators(DEFAULT_STEP), indicators(0.5 * DEFAULT_STEP)
    assert np.all(np.abs(i1 - i2) / np.abs(i2) < 0.01)


def test_gradient_wrt_spall_matches_finite_differences():
    def rms(x):
        p = prepare(VEH, ConstantSpeed(speed=V40, duration=0.2), Spall(length=x[0], width=x[1], depth=x[2]))
        _, sig, _ = run(p)
        a = sig["gearbox_acc_z"][:, 0]
        a = a - jnp.mean(a)
        return jnp.sqrt(jnp.mean(a * a))

    x0 = jnp.array([16e-3, 4e-3, 4e-3])
    g = np.asarray(jax.grad(rms)(x0))
    assert np.all(np.isfinite(g))
    for i in range(3):
        h = 1e-3 * float(x0[i])
        e = jnp.zeros(3).at[i].set(h)
        fd = float((rms(x0 + e) - rms(x0 - e)) / (2 * h))
        assert abs(g[i] - fd) <= 1e-3 * abs(fd)


def test_vmap_over_speeds_and_stiffness():
    """Batches over a scenario leaf and a vehicle leaf (one compiled program each)."""
    ds = simulate(VEH, ConstantSpeed(speed=jnp.array([30 / 3.6, 50 / 3.6]), duration=0.05), solver="scan")
    assert list(ds.status.values) == [0, 0]
    assert np.allclose(ds.speed.values[:, -1], [30 / 3.6, 50 / 3.6], rtol=2e-5)
    veh = eqx.tree_at(lambda v: v.kzs, VEH, jnp.array([2.06e5, 3.0e5]))
    ds = simulate(veh, ConstantSpeed(speed=V40, duration=0.05), solver="scan")
    assert list(ds.status.values) == [0, 0]


def test_status_reports_failure_per_case():
    """A case driven unstable (dt far beyond the RK4 limit) is flagged, the other is not."""
    p = prepare(VEH, ConstantSpeed(speed=V40, duration=0.05), Spall(length=jnp.array([0.0, 0.0]), width=4e-3, depth=4e-3))
    assert p.case.tables.values.shape[0] == 2  # one table set per case
    # make case 1's pinion mesh absurdly stiff: its mode leaves RK4's stability region
    vals = p.case.tables.values.at[1].multiply(1e4)
    p = eqx.tree_at(lambda p: p.case.tables.values, p, vals)
    _, _, status = run(p)
    status = np.asarray(status)
    assert status[0] == 0 and status[1] != 0


@pytest.mark.slow
def test_paper_traction_run_full():
    """The paper's run: 10 km/h, 5 s stable, 20 s full traction; speed within the motor curve's bound."""
    sc = TractionRun()
    ds = simulate(VEH, sc, solver="scan", progress=False)
    assert int(ds.status) == 0
    v = ds.speed.values
    assert np.max(v) <= max_speed_bound(VEH, sc) + 1e-9
    assert np.all(np.diff(v[ds.time.values > 5.3]) > 0)  # accelerating throughout the traction phase
    om = VEH.motor_max_power / VEH.motor_max_torque
    assert np.all(ds.motor_torque.values <= np.minimum(VEH.motor_max_torque, VEH.motor_max_power / np.maximum(
        np.abs(v[:, None] * VEH.ratio / VEH.wheel_radius), om)) * (1 + 1e-2) + 1e-9)
