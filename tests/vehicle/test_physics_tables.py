"""The model's tables: bodies, linear elements and nonlinear forces; adding one element or
one force is one entry, checked against hand formulas."""

import jax.numpy as jnp
import numpy as np
import pytest

from railgear_jax.simulation import SIGNALS
from railgear_jax.vehicle import BODY_GROUPS, NONLINEAR_FORCES, ConstantSpeed, NonlinearForce
from railgear_jax.vehicle import _forces, _linear_elements
from railgear_jax.vehicle import build_structure, generalised_forces, make_case
from railgear_jax.vehicle import group, translation_row
from railgear_jax.vehicle import BOGIE, CAR, N_BODIES, N_DOF

from _shared import VEHICLE as VEH


def test_mass_vector_from_the_body_table():
    m = np.asarray(VEH.mass_vector).reshape(N_BODIES, 3)
    # Table 1 masses, the axleboxes counted left and right
    assert m[CAR, 0] == 35400.0 and m[CAR, 2] == 1970300.0
    assert np.all(m[3:7, 0] == 2 * 85.0) and np.all(m[3:7, 2] == 2 * 2.45)
    total = 35400 + 2 * 3188 + 4 * (2 * 85 + 1024 + 5.15 + 149.75 + 178.36 + 422.82)
    assert float(VEH.total_mass) == pytest.approx(total, rel=1e-12)
    assert sum(g.count for g in BODY_GROUPS) == N_BODIES == 27


def test_one_extra_spring_entry_changes_K_by_the_hand_formula(monkeypatch):
    """A vertical spring k between the car body (at l_x = 2 m ahead of its centre) and the
    front bogie's centre adds k [B_a; -B_b][B_a; -B_b]^T: car z-z k, car z-beta k l_x,
    car beta-beta k l_x^2, bogie z-z k, car z - bogie z -k, car beta - bogie z -k l_x."""
    k, lx = 3.0e5, 2.0
    K0 = np.asarray(VEH.elements().assemble(N_BODIES)[0])

    def extra(v):
        ra = translation_row("z", lx, 0.0)
        rb = translation_row("z", 0.0, 0.0)
        return [group("extra_spring", [CAR], [BOGIE[0]], ra, rb, k, 0.0, 1)]

    monkeypatch.setattr(_linear_elements, "LINEAR_ELEMENTS", [*_linear_elements.LINEAR_ELEMENTS, extra])
    K1 = np.asarray(VEH.elements().assemble(N_BODIES)[0])
    dK = K1 - K0
    cz, cb, bz = 3 * CAR + 1, 3 * CAR + 2, 3 * BOGIE[0] + 1
    expect = np.zeros((N_DOF, N_DOF))
    expect[cz, cz], expect[cz, cb], expect[cb, cz], expect[cb, cb] = k, k * lx, k * lx, k * lx * lx
    expect[bz, bz] = k
    expect[cz, bz] = expect[bz, cz] = -k
    expect[cb, bz] = expect[bz, cb] = -k * lx
    np.testing.assert_allclose(dK, expect, atol=1e-6 * k)


def test_one_extra_nonlinear_force_entry(monkeypatch):
    """A constant 1 kN upward push on the car body (z downward) as one table entry adds
    exactly -1000 N to the car's z generalised force and nothing else, and its signal."""
    from railgear_jax.gear import stiffness_table
    from railgear_jax.gear import MeshStiffnessTable

    t = stiffness_table(VEH.gear, None, points_per_mesh=16)
    tables = MeshStiffnessTable(values=jnp.broadcast_to(t.values, (4,) + t.values.shape), period=t.period)
    sc = ConstantSpeed(speed=10.0, duration=0.1)
    q = jnp.zeros(N_DOF)
    q0 = generalised_forces(q, q, make_case(VEH, tables, sc))
    push = NonlinearForce(
        "push",
        lambda v: jnp.zeros((1, N_DOF)).at[0, 3 * CAR + 1].set(-1.0),
        lambda k, done: (jnp.full((1,), 1000.0), {}),
        {},
    )
    monkeypatch.setattr(_forces, "NONLINEAR_FORCES", (*NONLINEAR_FORCES, push))
    case = make_case(VEH, tables, sc)
    assert build_structure(VEH).scatter.shape[0] == 18  # 4 + 4 + 4 + 4 + 1 + the new one
    q1 = generalised_forces(q, q, case)
    d = np.asarray(q1 - q0)
    expect = np.zeros(N_DOF)
    expect[3 * CAR + 1] = -1000.0
    np.testing.assert_allclose(d, expect, atol=1e-6)


def test_a_force_outside_the_drive_blocks_is_refused(monkeypatch):
    """One value pushing all four gearboxes lies outside every drive's block (the blocks read
    only their own wheelset's forces): building the structure names the coupling instead of
    dropping it from the block product."""
    from railgear_jax.vehicle import GEARBOX

    push = NonlinearForce("push", lambda v: jnp.zeros((1, N_DOF)).at[0, 3 * GEARBOX + 1].set(-1.0), lambda k, done: (jnp.ones(1), {}), {})
    monkeypatch.setattr(_forces, "NONLINEAR_FORCES", (*NONLINEAR_FORCES, push))
    with pytest.raises(ValueError, match="couples drive coordinate .* outside its drive block"):
        build_structure(VEH)


def test_signals_table_matches_the_vector_field():
    from railgear_jax.simulation import prepare
    from railgear_jax.vehicle import signals

    p = prepare(VEH, ConstantSpeed(speed=10.0, duration=0.01), points_per_mesh=16)
    aux = signals(0.0, p.y0, p.case)
    assert set(aux) == set(SIGNALS)
    for name, s in SIGNALS.items():
        assert jnp.shape(aux[name]) == ((4,) if s.per_wheelset else ()), name
        unit, per_w, desc = s  # a NamedTuple: unpacking works
        assert unit and desc
    # the reference motion's acceleration comes from the forces' longitudinal parts: at a
    # held speed the adhesion forces balance resistance and load, so s'' = 0
    assert abs(float(aux["acceleration"])) < 1e-6


def test_take_is_a_strided_slice_where_the_indices_are_evenly_spaced():
    """`take` reads the per-wheelset coordinates the force laws use as x[idx] does, without a
    gather where the indices are evenly spaced (each `dof_index` set), with one otherwise."""
    import jax

    F = _forces
    x = jnp.arange(81.0) ** 1.5
    sets = [F.W_X, F.W_Z, F.W_B, F.P_B, F.R_B, F.GB_X, F.GB_Z, *F.MESH_DOFS.T]
    for idx in sets:
        np.testing.assert_array_equal(np.asarray(F.take(x, idx)), np.asarray(x)[idx])
        prims = {e.primitive.name for e in jax.make_jaxpr(lambda x, idx=idx: F.take(x, idx))(x).jaxpr.eqns}
        assert "gather" not in prims, (idx, prims)
    for uneven in (np.array([3, 4, 9]), np.array([9, 6, 3]), F.MESH_DOFS):
        np.testing.assert_array_equal(np.asarray(F.take(x, uneven)), np.asarray(x)[uneven])
        prims = {e.primitive.name for e in jax.make_jaxpr(lambda x, idx=uneven: F.take(x, idx))(x).jaxpr.eqns}
        assert "gather" in prims
