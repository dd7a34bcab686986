"""The nonlinear forces of the vehicle as a table: gear mesh (eqs. 23-25), wheel-rail normal
force (eq. 19), adhesion (eqs. 20-22), motor torque and running resistance.

Each `NonlinearForce` entry gives

* `rows(vehicle) -> (m, 81)`: the generalised force per unit force, Q = f @ rows (body-major
  coordinates, see railgear_jax.vehicle._elements for the kinematics), for its m force
  values (one per wheelset, or one);
* `law(ctx, done) -> (f (m,), signals)`: the force values from the state `ctx`
  (`Kinematics`) and the forces of the entries before it (`done`, by name), plus the
  named output signals the law computes on the way;
* `signals`: name -> `Signal` (unit, per wheelset, description) of what the law returns.

The vector field assembles one scatter matrix from the rows of all entries and the
reference motion's acceleration from their longitudinal parts (the net x force of the
internal forces, mesh and motor torque, is zero by construction). Adding a nonlinear force
is one entry in `NONLINEAR_FORCES` (docs/design.md sec. 5).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from ._mesh import mesh_force, transmission_error
from ._scenario import running_resistance
from ._bodies import CAR, GEARBOX, MOTOR, N_DOF, N_WHEELSETS, PINION, ROTOR, WHEELSET
from ._vehicle import Vehicle
from ..gear._geometry import array_namespace
from ._wheel_rail import adhesion_coefficient, hertz_force


class Signal(NamedTuple):
    """An output signal's unit, whether it has one value per wheelset, and its meaning."""

    unit: str
    per_wheelset: bool
    description: str


def dof_index(bodies, dof: int) -> np.ndarray:
    """Indices in the (81,) coordinate vector of coordinate `dof` (0 x, 1 z, 2 beta) of `bodies`."""
    return np.asarray(bodies) * 3 + dof


def take(x: Array, idx) -> Array:
    """x[..., idx] for a constant 1-D index array `idx`, as a strided slice where `idx` is
    evenly spaced (as every per-wheelset coordinate set of `dof_index` is): XLA fuses a slice
    into the arithmetic that reads it, while a gather is a kernel of its own, launched at every
    evaluation of the vector field."""
    idx = np.asarray(idx)
    if idx.ndim == 1 and idx.size:
        step = int(idx[1] - idx[0]) if idx.size > 1 else 1
        if step > 0 and np.array_equal(idx, idx[0] + step * np.arange(idx.size)):
            return x[..., int(idx[0]) : int(idx[-1]) + 1 : step]
    return x[..., idx]


W_X, W_Z, W_B = dof_index(WHEELSET, 0), dof_index(WHEELSET, 1), dof_index(WHEELSET, 2)
P_X, P_Z, P_B = dof_index(PINION, 0), dof_index(PINION, 1), dof_index(PINION, 2)
R_B = dof_index(ROTOR, 2)
M_B = dof_index(MOTOR, 2)
GB_X, GB_Z = dof_index(GEARBOX, 0), dof_index(GEARBOX, 1)


class Kinematics(NamedTuple):
    """What a force law reads: time (s), s (m), v (m/s), xi (m), q, qd (81,), the Case."""

    t: Array
    s: Array
    v: Array
    xi: Array
    q: Array
    qd: Array
    case: object


class NonlinearForce(NamedTuple):
    """One nonlinear force element (see the module docstring)."""

    name: str
    rows: Callable[[Vehicle], Float[Array, "m 81"]]
    law: Callable[[Kinematics, dict], tuple[Float[Array, " m"], dict]]
    signals: dict[str, Signal]


def _per_wheelset_rows(*columns) -> Float[Array, "4 81"]:
    """(4, 81) rows with value v at coordinate index idx[i] of row i, for (idx, v) pairs."""
    rows = jnp.zeros((N_WHEELSETS, N_DOF))
    each = np.arange(N_WHEELSETS)
    for idx, value in columns:
        rows = rows.at[each, idx].set(value)
    return rows


MESH_DOFS = np.stack([P_X, P_Z, W_X, W_Z, P_B, W_B], axis=1)
"""(4, 6) the coordinates a mesh's deflection depends on: pinion x, z, wheelset x, z, pinion
and wheelset pitch, of each wheelset's drive."""


def mesh_coefficients(vehicle: Vehicle) -> Float[Array, "4 6"]:
    """d(delta_i)/dq at the coordinates `MESH_DOFS[i]` (eq. 24a): n, -n, -r_bp, -r_bg."""
    xp = array_namespace(vehicle)
    n = vehicle.mesh_normals
    ones = np.ones(n.shape[0])
    rbp, rbg = vehicle.gear.pinion.base_radius, vehicle.gear.gear.base_radius
    return xp.stack([n[:, 0], n[:, 1], -n[:, 0], -n[:, 1], -rbp * ones, -rbg * ones], axis=1)


# (4, 6, 81): 1 where mesh i's coefficient j sits in its row (the coordinate MESH_DOFS[i, j])
_MESH_PLACES = (MESH_DOFS[:, :, None] == np.arange(N_DOF)).astype(float)


def mesh_rows(vehicle: Vehicle) -> Float[Array, "4 81"]:
    """d(delta)/dq of the four meshes, (4, 81): n . (q_p - q_w) - r_bp beta_p - r_bg beta_w (eq. 24a)."""
    c = mesh_coefficients(vehicle)
    # placed by a constant 0/1 selection (exact: one non-zero term per entry)
    return array_namespace(c).einsum("ij,ijd->id", c, _MESH_PLACES.astype(c.dtype))


def mesh_deflection(q: Float[Array, " 81"], coefficients: Float[Array, "4 6"]) -> Float[Array, " 4"]:
    """mesh_rows @ q from the six coordinates each mesh depends on, (4,), m or m/s.

    Element-wise, so that XLA fuses it with the force laws instead of launching a
    mat-vec of mostly zeros (a separate kernel per call, four times per RK4 step).
    """
    return jnp.sum(coefficients * jnp.stack([take(q, c) for c in MESH_DOFS.T], axis=-1), axis=-1)


def _mesh_law(k: Kinematics, done):
    case = k.case
    veh = case.vehicle
    ratio_r = veh.ratio / veh.wheel_radius
    # theta_p in the pinion's driving sense (the stiffness table's angle)
    theta = k.s * ratio_r - take(k.q, P_B)
    theta_dot = k.v * ratio_r - take(k.qd, P_B)
    k_m = case.tables(theta)
    e, e_dot = transmission_error(
        theta,
        theta_dot,
        veh.gear.pinion_teeth,
        veh.eccentricity_error,
        veh.manufacturing_error,
        veh.eccentricity_phase,
        veh.manufacturing_phase,
    )
    delta = mesh_deflection(k.q, case.structure.mesh_coefficients) - e
    delta_dot = mesh_deflection(k.qd, case.structure.mesh_coefficients) - e_dot
    f = mesh_force(delta, delta_dot, k_m, case.mesh_damping)
    return f, {"dte": delta, "mesh_stiffness": k_m}


def _normal_law(k: Kinematics, done):
    veh, track = k.case.vehicle, k.case.track
    positions = k.s + veh.wheelset_positions + take(k.q, W_X)
    z0 = jnp.zeros_like(positions) if track is None else track.elevation(positions)
    return hertz_force(take(k.q, W_Z) - z0, veh.hertz_constant), {}


def _adhesion_law(k: Kinematics, done):
    veh = k.case.vehicle
    v_slip = veh.wheel_radius * take(k.qd, W_B) - take(k.qd, W_X)
    mu = adhesion_coefficient(v_slip, veh.adhesion_a, veh.adhesion_b, veh.adhesion_c, veh.adhesion_d)
    return mu * done["wheel_rail_normal_force"], {"creep_velocity": v_slip}


def _motor_law(k: Kinematics, done):
    veh = k.case.vehicle
    # rotor speed magnitude: the rotor turns negative when driving forwards
    omega = jnp.abs(take(k.qd, R_B) - k.v * veh.ratio / veh.wheel_radius)
    return k.case.scenario.drive_torque(k.t, k.v, k.xi, omega, veh), {}


def _resistance_law(k: Kinematics, done):
    return (running_resistance(k.case.vehicle, k.v) + k.case.load)[None], {}


NONLINEAR_FORCES: tuple[NonlinearForce, ...] = (
    NonlinearForce(
        "mesh_force",
        # Q = -F_m d(delta)/dq
        lambda veh: -mesh_rows(veh),
        _mesh_law,
        {
            "mesh_force": Signal("N", True, "gear mesh force, eq. (23)"),
            "dte": Signal("m", True, "dynamic transmission error delta_m, eq. (24a), compression positive"),
            "mesh_stiffness": Signal("N/m", True, "time-varying mesh stiffness K_m(theta_p)"),
        },
    ),
    NonlinearForce(
        "wheel_rail_normal_force",
        # two wheels per wheelset push it up (z downward)
        lambda veh: _per_wheelset_rows((W_Z, -2.0)),
        _normal_law,
        {"wheel_rail_normal_force": Signal("N", True, "normal force of one wheel (each wheelset has two), eq. (19)")},
    ),
    NonlinearForce(
        "adhesion_force",
        # forward on the axle, and a moment -F r_w on the wheel (two wheels)
        lambda veh: _per_wheelset_rows((W_X, 2.0), (W_B, -2.0 * veh.wheel_radius)),
        _adhesion_law,
        {
            "adhesion_force": Signal("N", True, "longitudinal adhesion force of one wheel, eq. (20)"),
            "creep_velocity": Signal("m/s", True, "v_slip = r_w beta_w' - x_w', eq. (22)"),
        },
    ),
    NonlinearForce(
        "motor_torque",
        # the rotor is driven negative, the stator reacts
        lambda veh: _per_wheelset_rows((R_B, -1.0), (M_B, 1.0)),
        _motor_law,
        {"motor_torque": Signal("N m", True, "motor torque on the rotor, driving sense")},
    ),
    NonlinearForce(
        "running_resistance",
        # Davis resistance plus the scenario's load, backwards on the car body
        lambda veh: jnp.zeros((1, N_DOF)).at[0, 3 * CAR].set(-1.0),
        _resistance_law,
        {},
    ),
)


def force_rows(vehicle: Vehicle, forces=None) -> Float[Array, "F 81"]:
    """All entries' rows stacked, (F, 81): Q = f @ rows with f the concatenated force values."""
    forces = NONLINEAR_FORCES if forces is None else forces
    return jnp.concatenate([jnp.asarray(f.rows(vehicle), dtype=float) for f in forces], axis=0)


def force_sizes(vehicle: Vehicle, forces=None) -> tuple[int, ...]:
    """The number of force values of each entry, in table order (4: one per wheelset)."""
    forces = NONLINEAR_FORCES if forces is None else forces
    return tuple(int(jnp.shape(f.rows(vehicle))[0]) for f in forces)


def evaluate_forces(k: Kinematics, forces=None) -> tuple[Float[Array, " F"], dict]:
    """(concatenated force values (F,), signals {name: value}) of every entry, in table order."""
    forces = NONLINEAR_FORCES if forces is None else forces
    done: dict = {}
    sig: dict = {}
    for f in forces:
        value, extra = f.law(k, done)
        done[f.name] = value
        if f.name in f.signals:
            sig[f.name] = value
        sig.update(extra)
    return jnp.concatenate([jnp.atleast_1d(done[f.name]) for f in forces]), sig
