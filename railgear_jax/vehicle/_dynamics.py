"""The vector field of the 81-DOF vehicle (paper eqs. 11-18 with the forces of eqs. 1-25).

State (flat, 165 = 3 + 81 + 81), perturbations about the rigid rolling motion (docs/design.md sec. 3):

    y = [s, v, xi, q (81), q_dot (81)]

s: distance travelled (m), v = ds/dt (m/s), xi: integral of the speed error (m, the PI
controller's state), q: body-major (27, 3) coordinates (x, z, beta) of every body relative
to its nominal rolling motion: body x = s + X_nominal + q_x, rolling angles
beta = rho s + q_beta (rho = `Vehicle.rolling_rates`), everything else absolute.

The reference motion follows the centre of mass: s'' = (sum of external longitudinal
forces) / M_total, so that every q_x, q_x'' = Q_x / m - s'' and q_beta'' = Q_beta / I - rho s''
are exact and stay small (internal deformations, slip angles).

Linear elements enter through assembled matrices (K, C from `ElementSet.assemble`, mass
inverse folded in); the nonlinear ones (gear mesh, Hertz contact, adhesion, motor torque,
resistance) through one scatter matrix built from the table
`railgear_jax.vehicle._forces.NONLINEAR_FORCES`. The (81, 162 + F) operator [A, -scatter^T]
is 7 % non-zero: each drive's 18 coordinates (axlebox, wheelset, pinion, gearbox, rotor,
motor) couple only to each other, to their bogie and to their own wheelset's forces. One
evaluation applies it as four (18, 46) drive blocks (one batched product) and the dense
rows of the car body and bogies (`Structure`), about a third of the dense work, plus a
few dozen element-wise operations on arrays of 4.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from ._forces import GB_X, GB_Z, W_Z, Kinematics, evaluate_forces, force_rows, force_sizes, mesh_coefficients, mesh_rows, take
from ._forces import M_B as M_B, P_B as P_B, R_B as R_B, W_B as W_B, W_X as W_X
from ._mesh import mesh_energy
from ._scenario import AbstractScenario
from ..gear._table import MeshStiffnessTable
from ._bodies import AXLEBOX, BOGIE, CAR, GEARBOX, GRAVITY, MOTOR, N_BODIES, N_DOF, PINION, ROTOR, WHEELSET
from ._bodies import N_WHEELSETS, WHEELSET_BOGIE
from ._vehicle import Vehicle
from ._wheel_rail import hertz_energy

N_STATE = 3 + 2 * N_DOF
IQ = slice(3, 3 + N_DOF)
IQD = slice(3 + N_DOF, N_STATE)

_DRIVE_BODIES = np.stack([AXLEBOX, WHEELSET, PINION, GEARBOX, ROTOR, MOTOR], axis=1)  # (4 drives, 6 bodies)
DRIVE_COORDS = (3 * _DRIVE_BODIES[:, :, None] + np.arange(3)).reshape(4, 18)
"""(4, 18) the coordinates of each wheelset's drive, body-major."""
FRAME_COORDS = (3 * np.array([CAR, *BOGIE])[:, None] + np.arange(3)).reshape(-1)
"""(9,) the coordinates of the car body and the two bogies."""
_BOGIE_COORDS = 3 * np.asarray(BOGIE)[WHEELSET_BOGIE][:, None] + np.arange(3)  # (4, 3) each drive's bogie
# where the rows of [frame; drives] land in the (81,) coordinate vector
_ROW_ORDER = np.argsort(np.concatenate([FRAME_COORDS, DRIVE_COORDS.reshape(-1)]))
assert np.array_equal(np.sort(np.concatenate([FRAME_COORDS, DRIVE_COORDS.reshape(-1)])), np.arange(N_DOF))


def _drive_columns(force_sizes) -> np.ndarray:
    """(4, 46) the columns of x = [q, q_dot, f] a drive's rows read: its own q and q_dot, its
    bogie's, and the values of the per-wheelset forces at its wheelset (table order)."""
    offsets = np.cumsum([0, *force_sizes[:-1]])
    own = np.array([[2 * N_DOF + o + i for o, m in zip(offsets, force_sizes) if m == N_WHEELSETS] for i in range(N_WHEELSETS)])
    return np.concatenate([DRIVE_COORDS, N_DOF + DRIVE_COORDS, _BOGIE_COORDS, N_DOF + _BOGIE_COORDS, own], axis=1)


def _check_blocks(linear, columns) -> None:
    """ValueError if [A, -scatter^T] (concrete) has a non-zero entry in a drive's rows outside
    the columns its block reads: an element or force coupling a drive to a body other than
    its bogie, or a force of another wheelset or a single-valued force acting on a drive."""
    if isinstance(linear, jax.core.Tracer):
        return
    outside = np.ones(linear.shape, bool)
    outside[DRIVE_COORDS[:, :, None], columns[:, None, :]] = False
    outside[FRAME_COORDS] = False
    rows, cols = np.nonzero(np.asarray(linear) * outside)
    if rows.size:
        raise ValueError(
            f"the linear operator couples drive coordinate {int(rows[0])} to column {int(cols[0])} of [q, q_dot, f], "
            "outside its drive block (own bodies, its bogie, its wheelset's forces): extend _drive_columns"
        )


class Structure(eqx.Module):
    """Everything the vector field needs from the Vehicle, precomputed (array leaves).

    Attributes:
        A: (81, 162) M^-1 [K C] of the linear elements.
        drive_block: (4, 18, 46) the rows of [A, -scatter^T] at each drive's coordinates
            (`DRIVE_COORDS`), at the columns of x = [q, q_dot, f] they read
            (`drive_columns`); every other entry of those rows is zero.
        frame_block: (10, 162 + F) the rows of [A, -scatter^T] at the car body and bogies
            (`FRAME_COORDS`), and l^T = [0, longitudinal / M], so that l x = s'', the
            reference acceleration (last row). Then q'' = gravity - [A, -scatter^T] x -
            chi s''. Batched over cases with a shared vehicle, both products are GEMMs.
        drive_columns: (4, 46) column indices (static, nested tuples).
        total_mass: M, the sum of the body masses (kg, the x coordinates' masses).
        gravity: (81,) M^-1 (gravity loads), m/s^2.
        scatter: (F, 81) M^-1 times the generalised-force rows of the nonlinear forces
            (`railgear_jax.vehicle._forces.NONLINEAR_FORCES`, in table order).
        longitudinal: (F,) net longitudinal force per unit force value (drives s'').
        reference: (81,) chi: 1 on x coordinates, rho on rolling angles (q'' -= chi s'').
        mesh_rows: (4, 81) d(delta)/dq of the four meshes.
        mesh_coefficients: (4, 6) its non-zero entries, at `_forces.MESH_DOFS`.
        K, C, mass: (81, 81), (81, 81), (81,) for energy and linear analysis.
        G: (E, 81) element kinematics (for element forces and energy).
    """

    A: Float[Array, "81 162"]
    drive_block: Float[Array, "4 18 46"]
    frame_block: Float[Array, "10 G"]
    total_mass: Float[Array, ""]
    gravity: Float[Array, " 81"]
    scatter: Float[Array, "F 81"]
    longitudinal: Float[Array, " F"]
    reference: Float[Array, " 81"]
    mesh_rows: Float[Array, "4 81"]
    mesh_coefficients: Float[Array, "4 6"]
    K: Float[Array, "81 81"]
    C: Float[Array, "81 81"]
    mass: Float[Array, " 81"]
    G: Float[Array, "E 81"]
    stiffness: Float[Array, " E"]
    multiplicity: Float[Array, " E"]
    drive_columns: tuple = eqx.field(static=True)


def build_structure(vehicle: Vehicle) -> Structure:
    """Assemble the matrices of `Structure` from the vehicle's elements and masses."""
    el = vehicle.elements()
    K, C = el.assemble(N_BODIES)
    G = el.kinematic_matrix(N_BODIES)
    m = vehicle.mass_vector
    minv = 1.0 / m
    A = minv[:, None] * jnp.concatenate([K, C], axis=1)
    grav = jnp.zeros((N_BODIES, 3)).at[:, 1].set(GRAVITY).reshape(-1) * jnp.where(
        jnp.arange(N_DOF) % 3 == 1, 1.0, 0.0
    )
    # gravity acceleration g on every z coordinate: (m g) / m
    rows = force_rows(vehicle)
    x_mask = jnp.where(jnp.arange(N_DOF) % 3 == 0, 1.0, 0.0)
    S = rows * minv[None, :]
    ref = jnp.where(jnp.arange(N_DOF) % 3 == 0, 1.0, 0.0) + vehicle.rolling_rates
    total_mass = jnp.sum(m.reshape(N_BODIES, 3)[:, 0])
    longitudinal = rows @ x_mask
    l_row = jnp.concatenate([jnp.zeros(2 * N_DOF), longitudinal / total_mass])
    linear = jnp.concatenate([A, -S.T], axis=1)
    columns = _drive_columns(force_sizes(vehicle))
    _check_blocks(linear, columns)
    return Structure(
        A=A,
        drive_block=linear[DRIVE_COORDS[:, :, None], columns[:, None, :]],
        frame_block=jnp.concatenate([linear[FRAME_COORDS], l_row[None, :]], axis=0),
        total_mass=total_mass,
        gravity=grav,
        scatter=S,
        longitudinal=longitudinal,
        reference=ref,
        mesh_rows=mesh_rows(vehicle),
        mesh_coefficients=mesh_coefficients(vehicle),
        K=K,
        C=C,
        mass=m,
        G=G,
        stiffness=el.stiffness,
        multiplicity=jnp.asarray(el.multiplicity, dtype=float),
        drive_columns=tuple(map(tuple, columns.tolist())),
    )


class Case(eqx.Module):
    """One case: the vehicle, its structure, the four mesh stiffness tables, scenario and track.

    Attributes:
        vehicle: the Vehicle (its leaves are used inside the vector field).
        structure: `build_structure(vehicle)`.
        tables: one MeshStiffnessTable with values (4, n): wheelset i's K_m(theta_p).
        mesh_damping: c_m, N s/m.
        scenario: the scenario (an AbstractScenario).
        track: an object with .elevation(s) (m), or None for a smooth track.
        load: the scenario's extra resistance on the car body, N.
    """

    vehicle: Vehicle
    structure: Structure
    tables: MeshStiffnessTable
    mesh_damping: Float[Array, ""]
    scenario: AbstractScenario
    track: object
    load: Float[Array, ""]


def make_case(vehicle: Vehicle, tables: MeshStiffnessTable, scenario: AbstractScenario, track=None) -> Case:
    """Assemble a Case (pure; vmap it over batched inputs)."""
    structure = build_structure(vehicle)
    k_mean = jnp.mean(tables.values)
    c_m = 2.0 * vehicle.mesh_damping_ratio * jnp.sqrt(k_mean * vehicle.mesh_equivalent_mass())
    return Case(
        vehicle=vehicle,
        structure=structure,
        tables=tables,
        mesh_damping=c_m,
        scenario=scenario,
        track=track,
        load=jnp.asarray(scenario.load_force(vehicle), dtype=float),
    )


def _evaluate(t, y, case: Case):
    """(dy/dt, named signals) at time t, state y (165,)."""
    st = case.structure
    s, v, xi = y[0], y[1], y[2]
    q, qd = y[IQ], y[IQD]
    f_nl, sig = evaluate_forces(Kinematics(t, s, v, xi, q, qd, case))
    # Some force laws hold float64 constants; the state's dtype is the computation's (a
    # float32 run keeps float32 matrices and state).
    f_nl = f_nl.astype(y.dtype)
    sig = {k: jnp.asarray(val).astype(y.dtype) for k, val in sig.items()}
    x = jnp.concatenate([y[3:], f_nl])
    out, s_dd = linear_part(x, st)
    # the reference motion follows the centre of mass: s'' = net external longitudinal force / M
    acc = st.gravity - out - st.reference * s_dd
    head = jnp.stack([v, s_dd, jnp.asarray(case.scenario.target_speed(t) - v, dtype=y.dtype)])
    dy = jnp.concatenate([head, qd, acc])
    aux = dict(
        gearbox_acc_x=take(acc, GB_X) + s_dd,
        gearbox_acc_z=take(acc, GB_Z),
        **sig,
        speed=v,
        acceleration=s_dd,
        distance=s,
    )
    return dy, aux


def linear_part(x: Float[Array, " G"], st: Structure) -> tuple[Float[Array, " 81"], Float[Array, ""]]:
    """([A, -scatter^T] x (81,), s'' = l x) for x = [q, q_dot, f], by blocks (see `Structure`)."""
    frame = st.frame_block @ x
    drive = jnp.einsum("gij,gj->gi", st.drive_block, x[np.asarray(st.drive_columns)])
    out = jnp.concatenate([frame[:-1], drive.reshape(-1)])[_ROW_ORDER]
    return out, frame[-1]


def vector_field(t, y, case: Case) -> Float[Array, " 165"]:
    """dy/dt of the state (see the module docstring); diffrax signature f(t, y, args)."""
    return _evaluate(t, y, case)[0]


def signals(t, y, case: Case) -> dict:
    """The named output signals at (t, y): accelerations (m/s^2), forces (N), DTE (m), speed (m/s), torque (N m)."""
    return _evaluate(t, y, case)[1]


def generalised_forces(q, qd, case: Case, s=0.0, v=None, t=0.0, xi=0.0) -> Float[Array, " 81"]:
    """M (q'' + chi s''): the generalised forces on the 81 coordinates, N or N m."""
    v = case.scenario.initial_speed if v is None else v
    y = jnp.concatenate([jnp.stack([jnp.asarray(s, float), jnp.asarray(v, float), jnp.asarray(xi, float)]), q, qd])
    dy, aux = _evaluate(t, y, case)
    return case.structure.mass * (dy[IQD] + case.structure.reference * aux["acceleration"])


def mechanical_energy(y, case: Case) -> Float[Array, ""]:
    """Perturbation energy 1/2 qd^T M qd + V(q), J, for a constant-stiffness mesh and no TE.

    V: element strain energy, Hertz energy of the 8 wheels, mesh energy, minus the work of
    gravity. With damping, adhesion, traction and resistance off on a smooth track the
    reference speed is constant and this energy is conserved (the terms linear in v are
    separately conserved momenta).
    """
    st, veh = case.structure, case.vehicle
    q, qd = y[IQ], y[IQD]
    d = st.G @ q
    v_el = 0.5 * jnp.sum(st.multiplicity * st.stiffness * d * d)
    kin = 0.5 * jnp.sum(st.mass * qd * qd)
    grav = -jnp.sum(st.mass * st.gravity * q)
    v_h = 2.0 * jnp.sum(hertz_energy(q[W_Z], veh.hertz_constant))
    k = jnp.mean(case.tables.values, axis=-1)
    v_m = jnp.sum(mesh_energy(st.mesh_rows @ q, k))
    return kin + v_el + grav + v_h + v_m


def frozen(case: Case, transmission_error: bool = True) -> Case:
    """The case with the mesh stiffness frozen at each table's mean (and, optionally, no TE)."""
    mean = jnp.mean(case.tables.values, axis=-1, keepdims=True)
    tables = MeshStiffnessTable(values=mean, period=case.tables.period)
    veh = case.vehicle if transmission_error else case.vehicle.without_transmission_error()
    return eqx.tree_at(lambda c: (c.tables, c.vehicle), case, (tables, veh))


def stiffness_matrix(q, case: Case) -> Float[Array, "81 81"]:
    """-dQ/dq at q (frozen mesh stiffness, adhesion off, zero velocities), N/m, N/rad, N m/rad."""
    c = frozen(case, transmission_error=False)
    c = eqx.tree_at(lambda c: c.vehicle, c, c.vehicle.without_adhesion())
    qd = jnp.zeros(N_DOF)
    return -jax.jacfwd(lambda qq: generalised_forces(qq, qd, c))(q)
