"""The default integrator (RK4Substeps through diffrax) against the hand-written lax.scan RK4:
the same method at the same step, so the same numbers to round-off; and the solver option at
the API edge."""

import jax.numpy as jnp
import numpy as np
import pytest

from railgear_jax import ConstantSpeed
from railgear_jax.gear import Spall
from railgear_jax.simulation import DEFAULT_INTEGRATOR, Integrator, prepare, run, simulate

from _shared import VEHICLE as VEH


@pytest.fixture(scope="module")
def batch():
    """Two cases (healthy, 16 mm spall) at 60 km/h on FRA class 6 track, 0.05 s."""
    spall = Spall(length=jnp.array([0.0, 16e-3]), width=4e-3, depth=4e-3)
    return prepare(VEH, ConstantSpeed(speed=60 / 3.6, duration=0.05), spall, track="fra6", seed=3)


def test_default_is_diffrax():
    assert DEFAULT_INTEGRATOR is Integrator.DIFFRAX


def test_diffrax_equals_scan_to_round_off(batch):
    """Every signal at every sample of both cases; diffrax's step times t0 + k (t1 - t0) / N
    differ from the scan's t0 + k n_sub dt by round-off only."""
    _, a, sa = run(batch, solver=Integrator.DIFFRAX, progress=False)
    _, b, sb = run(batch, solver=Integrator.SCAN, progress=False)
    assert list(np.asarray(sa)) == [0, 0] and list(np.asarray(sb)) == [0, 0]
    for name in a:
        x, y = np.asarray(a[name]), np.asarray(b[name])
        scale = np.max(np.abs(y)) + 1e-300
        # 60 ms of a lightly damped 81-DOF system: round-off grows to ~1e-11 relative (measured)
        assert np.max(np.abs(x - y)) <= 1e-9 * scale, name


def test_solver_names_accepted_and_unknown_refused(batch):
    _, a, _ = run(batch, solver="diffrax", progress=False)
    _, b, _ = run(batch, solver=Integrator.DIFFRAX, progress=False)
    assert np.array_equal(np.asarray(a["dte"]), np.asarray(b["dte"]))
    with pytest.raises(ValueError, match="solver must be one of .*'rk45'"):
        simulate(VEH, ConstantSpeed(speed=10.0, duration=0.01), solver="rk45")


def test_batch_split_over_devices_equals_one_device():
    """Three cases (a healthy one, two spalls; FRA 6) split over the two CPU devices of the
    test process (conftest), one padded, against the same batch on one device: the same
    per-case program on fewer cases, so equal to round-off; and every case's own signals,
    not a neighbour's (the spalled wheelset's mesh stiffness differs between the cases)."""
    import jax

    assert jax.local_device_count() == 2
    spall = Spall(length=jnp.array([0.0, 8e-3, 16e-3]), width=4e-3, depth=4e-3)
    p = prepare(VEH, ConstantSpeed(speed=60 / 3.6, duration=0.01), spall, track="fra6", seed=3)
    _, one, s1 = run(p, devices=1, progress=False)
    _, two, s2 = run(p, devices=2, progress=False)
    assert np.array_equal(np.asarray(s1), np.asarray(s2))
    for name in one:
        x, y = np.asarray(two[name]), np.asarray(one[name])
        assert x.shape == y.shape, name
        assert np.max(np.abs(x - y)) <= 1e-10 * (np.max(np.abs(y)) + 1e-300), name
    k = np.asarray(two["mesh_stiffness"])[:, :, 0]  # the spalled wheelset 1
    assert np.max(np.abs(k[0] - k[2])) > 1e7 and np.max(np.abs(k[1] - k[2])) > 1e6


def test_gradient_of_a_batched_run_with_two_devices_available():
    """Reverse mode through a batched run in the two-device test process: the batch runs
    on one device under the transformation, and the gradient with respect to a shared
    (unbatched) operator entry equals the one-device gradient and central differences."""
    import equinox as eqx
    import jax

    p = prepare(VEH, ConstantSpeed(speed=60 / 3.6, duration=0.004), Spall(length=jnp.array([8e-3, 16e-3, 12e-3]), width=4e-3, depth=4e-3))

    def loss(scale, devices):
        case = eqx.tree_at(lambda c: c.structure.frame_block, p.case, p.case.structure.frame_block * scale)
        _, sig, _ = run(eqx.tree_at(lambda q: q.case, p, case), devices=devices, progress=False)
        return jnp.sum(sig["gearbox_acc_z"] ** 2)

    g2 = float(jax.grad(loss)(1.0, None))
    g1 = float(jax.grad(loss)(1.0, 1))
    # a step of 1e-4: below it the loss's round-off (1e-12 of 1e4) dominates the difference
    fd = float((loss(1 + 1e-4, None) - loss(1 - 1e-4, None)) / 2e-4)
    assert abs(g2 - g1) <= 1e-12 * abs(g1)
    assert abs(g2 - fd) <= 1e-5 * abs(fd)


@pytest.mark.parametrize("devices", [0, 3, 1.5, "2", True])
def test_devices_out_of_range_refused(batch, devices):
    with pytest.raises(ValueError, match=r"devices must be None \(all 2 local devices\) or an integer from 1 to 2, got"):
        run(batch, devices=devices, progress=False)


def _dtypes(jaxpr):
    """Every dtype a jaxpr (and the jaxprs inside its equations) computes."""
    out = set()
    for eqn in jaxpr.eqns:
        out.update(str(v.aval.dtype) for v in eqn.outvars if hasattr(v.aval, "dtype"))
        for p in eqn.params.values():
            for sub in p if isinstance(p, (tuple, list)) else (p,):
                inner = getattr(sub, "jaxpr", sub)
                if hasattr(inner, "eqns"):
                    out |= _dtypes(inner)
    return out


@pytest.mark.parametrize("track", [None, "fra6"])
def test_float32_vector_field_computes_in_float32_only(track):
    """A float32 case evaluates its vector field without one float64 value (a float64
    constant would promote its whole expression and cost the float32 speed-up)."""
    import jax

    from railgear_jax.vehicle import vector_field

    p = prepare(VEH, ConstantSpeed(speed=60 / 3.6, duration=0.01), Spall(16e-3, 4e-3, 4e-3), track=track,
                seed=1, dtype=jnp.float32)
    assert p.y0.dtype == jnp.float32
    jaxpr = jax.make_jaxpr(vector_field)(jnp.float32(0.0), p.y0, p.case)
    floats = {d for d in _dtypes(jaxpr.jaxpr) if d.startswith("float")}
    assert floats == {"float32"}, floats


def test_rk4_advance_is_fourth_order_and_its_compensated_sum_agrees():
    """`rk4_advance` (the one RK4 loop of every path) on y' = A y, y(0) = (1, 0), A a lightly
    damped oscillator with the exact solution expm(A t): halving the step divides the error
    at t = 1 by 2^4 (order 4, the classical method); the Kahan-compensated sum gives the plain
    sum's result in float64 to round-off."""
    import jax
    import jax.numpy as jnp

    from railgear_jax.simulation import rk4_advance

    a = jnp.array([[0.0, 1.0], [-25.0, -0.2]])
    f = lambda t, y: a @ y  # noqa: E731
    y0 = jnp.array([1.0, 0.0])
    exact = np.asarray(jax.scipy.linalg.expm(a) @ y0)
    err = []
    for n in (50, 100):
        y1, c = rk4_advance(f, 0.0, y0, None, 1.0 / n, n)
        assert c is None
        err.append(np.max(np.abs(np.asarray(y1) - exact)))
        yk, ck = rk4_advance(f, 0.0, y0, jnp.zeros(2), 1.0 / n, n)
        assert np.max(np.abs(np.asarray(yk) - np.asarray(y1))) <= 1e-13 and ck.shape == (2,)
    assert 14.0 < err[0] / err[1] < 18.0, err
