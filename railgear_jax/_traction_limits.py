"""The motor curve's limits on a run, in plain NumPy, importable without JAX.

The library's scenarios check their inputs with these functions on the vehicle's numbers,
and the command line with the same functions on `Vehicle()`'s numbers stored in
`_defaults.DEFAULT_VEHICLE_DRIVE`, before JAX is imported: the formulas and the messages
are written once.
"""

from __future__ import annotations

import math

import numpy as np


def available_torque(omega, max_torque, max_power, xp=np):
    """The motor curve (paper Fig. 7): T(omega) = min(T_max, P_max / |omega|), N m, written
    P_max / max(|omega|, omega_b) with the base speed omega_b = P_max / T_max; omega in rad/s.

    `xp`: the array module (numpy here, jax.numpy in `vehicle.motor_curve`).
    """
    return max_power / xp.maximum(xp.abs(omega), max_power / max_torque)


def full_traction_speed_bound(v0: float, duration: float, *, ratio_per_radius: float, equivalent_mass: float,
                              max_torque: float, max_power: float) -> float:
    """Upper bound of the speed after `duration` s of full traction from v0, m/s.

    Integrates v' = 4 T(omega(v)) (z_g/z_p) / (r_w (M + M_rot)) with omega = v (z_g/z_p) / r_w
    (`ratio_per_radius`, 1/m), no losses and no resistance, by explicit Euler steps of 10 ms;
    T(omega) is concave-decreasing, so Euler overestimates.
    """
    v, dt = float(v0), 1e-2
    for _ in range(int(math.ceil(duration / dt))):
        torque = float(available_torque(v * ratio_per_radius, max_torque, max_power))
        v += dt * 4 * torque * ratio_per_radius / equivalent_mass
    return v


def held_torque_problem(torque: float, speed: float, *, ratio_per_radius: float, max_torque: float,
                        max_power: float) -> str | None:
    """Why a torque per motor held at `speed` (m/s) is not available from the motor curve, or
    None: the message names the torque, the curve's value there and the allowed range."""
    omega = speed * ratio_per_radius
    # the smallest over a batch of vehicles (max_torque, max_power arrays)
    avail = float(np.min(available_torque(omega, np.asarray(max_torque, float), np.asarray(max_power, float))))
    if torque > avail * (1 + 1e-9):
        return (f"{torque:.1f} N m exceeds the motor curve ({avail:.1f} N m at {omega:.0f} rad/s); "
                f"allowed: 0 .. {avail:.1f} N m")
    return None
