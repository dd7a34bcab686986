"""Quiet start: the steady state under gravity and the traction preload (docs/design.md sec. 3).

At t = 0 the vehicle runs at the scenario's initial speed with the motors delivering the
scenario's feed-forward torque. The steady state is not static for the drive train: under
traction each wheel creeps (v_slip > 0 so that mu(v_slip) N carries the tractive force),
and the wheel, pinion and rotor perturbation angles grow at constant rates. Unknowns:
the 81 coordinates q and the 4 creep velocities u (m/s), with

    q_dot = 0 except   beta_w' = u / r_w,   beta_p' = beta_mr' = -(z_g / z_p) u / r_w

(rigid drive train, so the mesh and coupling do not deform in time). Equations: all 81
accelerations vanish (in force units, M q''), with two kinds of gauge: the car body's x
equation (redundant, because s'' is the mean acceleration) is replaced by "the mass-weighted
mean of q_x is zero", and four rows fix the wheels' angle perturbation at zero (the rolling
angle of a free drive train has no stiffness). The mesh stiffness is frozen at the table's
mean (`_dynamics.frozen`), the reference about which the dynamic mesh deflection
oscillates; the static transmission error enters at its value at t = 0, so the teeth carry
exactly the steady load at the start (no impulse from e(0) != 0).

Newton's method with a least-squares step (robust to the zero-stiffness directions that
appear when adhesion is off or a mesh is unloaded), a fixed number of iterations (static,
vmap-able), and a final LU Newton step that carries the gradient (implicit function theorem).
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from ._dynamics import IQD, P_B, R_B, W_B, W_Z, Case, _evaluate, frozen
from ._bodies import AXLEBOX, BOGIE, CAR, GEARBOX, GRAVITY, MOTOR, N_DOF, PINION, ROTOR, WHEELSET
from ._wheel_rail import hertz_force

_X = np.arange(0, N_DOF, 3)
_GAUGE_SCALE = 1.0e8


class Equilibrium(eqx.Module):
    """The steady state: y0 (165,), the creep velocities (4,) m/s and the final residual norm (N)."""

    y0: Float[Array, " 165"]
    creep: Float[Array, " 4"]
    residual: Float[Array, ""]


def _state(z, case: Case) -> Float[Array, " 165"]:
    veh = case.vehicle
    q, u = z[:N_DOF], z[N_DOF:]
    qd = jnp.zeros(N_DOF)
    qd = qd.at[W_B].set(u / veh.wheel_radius)
    rate = -veh.ratio * u / veh.wheel_radius
    qd = qd.at[P_B].set(rate).at[R_B].set(rate)
    head = jnp.stack([jnp.zeros(()), jnp.asarray(case.scenario.initial_speed, dtype=float), jnp.zeros(())])
    return jnp.concatenate([head, q, qd])


def _residual(z, case: Case) -> Float[Array, " 85"]:
    st = case.structure
    y = _state(z, case)
    dy, _ = _evaluate(0.0, y, case)
    r = st.mass * dy[IQD]
    q = z[:N_DOF]
    m_x = st.mass[_X]
    r = r.at[0].set(_GAUGE_SCALE * jnp.sum(m_x * q[_X]) / jnp.sum(m_x))
    return jnp.concatenate([r, _GAUGE_SCALE * q[W_B]])


def _initial_guess(case: Case) -> Float[Array, " 85"]:
    veh = case.vehicle
    per_wheel = veh.total_mass * GRAVITY / 8.0
    deflection = veh.hertz_constant * per_wheel ** (2.0 / 3.0)
    # Start Newton with every wheel in contact: on an irregular track the rail under each
    # wheelset sits millimetres away from z = 0 (long waves), far beyond the Hertzian
    # deflection, and a wheel guessed out of contact has no stiffness for Newton to use.
    # Each drive (axlebox, wheelset, pinion, gearbox, rotor, motor) starts on its own rail
    # height so that its gear mesh is neither open nor crushed; frames on their wheelsets'.
    z0 = jnp.zeros(4) if case.track is None else case.track.elevation(veh.wheelset_positions)
    z = jnp.zeros(N_DOF + 4)
    for bodies in (AXLEBOX, WHEELSET, PINION, GEARBOX, ROTOR, MOTOR):
        z = z.at[3 * bodies + 1].set(z0)
    z = z.at[3 * BOGIE + 1].set(0.5 * (z0[0::2] + z0[1::2]))
    z = z.at[3 * CAR + 1].set(jnp.mean(z0))
    return z.at[W_Z].add(deflection)


def equilibrium(case: Case, iterations: int = 12) -> Equilibrium:
    """Solve for the steady state of `case` at t = 0 (see the module docstring)."""
    c = frozen(case)
    f = lambda z: _residual(z, c)  # noqa: E731

    def step(_, z):
        r = f(z)
        J = jax.jacfwd(f)(z)
        dz = jnp.linalg.lstsq(J, r)[0]
        return z - dz

    # Converge without gradients (the SVD of lstsq has no finite derivative when singular
    # values repeat, as they do for four identical drives), then one Newton step by LU with
    # gradients: at the root this is the implicit-function theorem, dz/dp = -J^-1 dr/dp.
    z = jax.lax.stop_gradient(jax.lax.fori_loop(0, iterations, step, _initial_guess(case)))
    r = f(z)
    z_last = z - jnp.linalg.solve(jax.jacfwd(f)(z), r)
    # a singular J (adhesion off, unloaded mesh) leaves the converged lstsq iterate
    z = jnp.where(jnp.all(jnp.isfinite(z_last)), z_last, z + 0.0 * r[0])
    y0 = _state(z, case)
    return Equilibrium(y0=y0, creep=z[N_DOF:], residual=jnp.linalg.norm(f(z)))


def wheel_loads(y0, case: Case) -> Float[Array, " 4"]:
    """Normal force of one wheel of each wheelset at state y0, N (eq. 19)."""
    q = y0[3 : 3 + N_DOF]
    return hertz_force(q[W_Z], case.vehicle.hertz_constant)
