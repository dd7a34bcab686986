"""Gear mesh force (paper Section 2.3, eqs. 23-25).

The dynamic transmission error (consistent derivation, replacing eq. 24a's (-1)^i):

    delta_i = n_i . (q_p - q_w) - r_bp beta_p - r_bg beta_w - e_i,

n_i the unit normal of the loaded line of action (force on the gear, `Vehicle.mesh_normals`),
r_b the base radii (the lever of a force along the line of action tangent to both base
circles; the paper's r_p, r_g). Positive delta is tooth compression. The force (23) is

    F_m = max(K_m(theta_p) delta + c_m delta_dot, 0) when delta > 0, else 0,

(no tensile tooth force: contact loss, no back-flank contact), and acts as +F n on the gear
(wheelset), -F n on the pinion, with moments +F r_bg on the wheelset and +F r_bp on the
pinion (eqs. 14-15, derived).

Static transmission error (25), with the paper's typo resolved (docs/design.md sec. 6) (the eccentricity term
turns once per pinion revolution, the manufacturing term at mesh order):

    e = A_l cos(theta_p + phi_s) + A_s cos(z_p theta_p + phi_m),

theta_p the pinion angle in its driving sense (the stiffness table's angle).
"""

from __future__ import annotations

import jax.numpy as jnp
from jaxtyping import Array, ArrayLike, Float


def mesh_force(delta: ArrayLike, delta_dot: ArrayLike, stiffness: ArrayLike, damping: ArrayLike) -> Float[Array, "..."]:
    """F_m of eq. (23) with tooth contact loss, N. Inputs in m, m/s, N/m, N s/m."""
    delta = jnp.asarray(delta)
    f = stiffness * delta + damping * delta_dot
    return jnp.where(delta > 0, jnp.maximum(f, 0.0), 0.0)


def mesh_energy(delta: ArrayLike, stiffness: ArrayLike) -> Float[Array, "..."]:
    """K delta^2 / 2 for delta > 0 (constant stiffness), J."""
    delta = jnp.asarray(delta)
    return jnp.where(delta > 0, 0.5 * stiffness * delta * delta, 0.0)


def transmission_error(
    theta: ArrayLike,
    theta_dot: ArrayLike,
    pinion_teeth: int,
    eccentricity: ArrayLike,
    manufacturing: ArrayLike,
    eccentricity_phase: ArrayLike = 0.0,
    manufacturing_phase: ArrayLike = 0.0,
) -> tuple[Float[Array, "..."], Float[Array, "..."]]:
    """(e, de/dt) of eq. (25) (corrected orders), m and m/s; theta in rad, theta_dot in rad/s."""
    a1 = theta + eccentricity_phase
    a2 = pinion_teeth * theta + manufacturing_phase
    e = eccentricity * jnp.cos(a1) + manufacturing * jnp.cos(a2)
    e_dot = -(eccentricity * jnp.sin(a1) + pinion_teeth * manufacturing * jnp.sin(a2)) * theta_dot
    return e, e_dot
