"""The traction motor's torque-speed characteristic (paper Fig. 7) and a PI speed controller.

Fig. 7's shape: constant torque T_max up to the base speed omega_b = P_max / T_max, then
constant power P_max. The parameters are the Vehicle's leaves (motor_max_torque,
motor_max_power); nothing is hard-wired.
"""

from __future__ import annotations

import jax.numpy as jnp
from jaxtyping import Array, ArrayLike, Float

from ..gear._geometry import array_namespace


def motor_curve(omega: ArrayLike, max_torque: ArrayLike, max_power: ArrayLike) -> Float[Array, "..."]:
    """Available torque T(omega) = min(T_max, P_max / |omega|), N m; omega in rad/s (paper
    Fig. 7), written P_max / max(|omega|, omega_b) with the base speed omega_b = P_max / T_max."""
    xp = array_namespace(omega, max_torque, max_power)
    return max_power / xp.maximum(xp.abs(xp.asarray(omega)), max_power / max_torque)


def base_speed(max_torque: ArrayLike, max_power: ArrayLike) -> Float[Array, "..."]:
    """omega_b = P_max / T_max, rad/s."""
    return jnp.asarray(max_power) / jnp.asarray(max_torque)


def pi_torque(
    feedforward: ArrayLike, error: ArrayLike, integral: ArrayLike, kp: ArrayLike, ki: ArrayLike, limit: ArrayLike
) -> Float[Array, "..."]:
    """T = clip(T_ff + kp e + ki int(e), -limit, limit), N m (e the speed error in m/s)."""
    return jnp.clip(feedforward + kp * error + ki * integral, -limit, limit)
