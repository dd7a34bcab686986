"""Scenarios: what the motors do and which speed is held.

* `TractionRun`: the paper's run (Section 4.2): start at `initial_speed` (10 km/h), hold it
  for `stable_time` (5 s) with the speed controller, then full traction along the motor
  curve (Fig. 7) for `traction_time` (20 s), reached by a linear ramp of `ramp_time`.
* `ConstantSpeed`: hold `speed` with the motors delivering `motor_torque` each (default:
  the curve's torque at that speed, the gear load of the paper's traction phase). The load
  that balances it (a coupler force, as in a train or a roller rig) acts on the car body,
  and a PI speed controller trims the motor torque around its feed-forward value.

Scenario objects are equinox Modules: speeds and gains are array leaves (vmap over them);
durations are static (they fix the number of steps).
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
from jaxtyping import Array

from .._assumptions import ASSUMPTIONS
from ..gear._geometry import _concrete
from ._motor import motor_curve, pi_torque


def running_resistance(vehicle, v):
    """Davis resistance A + B v + C v^2 on the car body, N (v in m/s, v >= 0 assumed)."""
    return vehicle.davis_a + vehicle.davis_b * v + vehicle.davis_c * v * v


def _positive(name, v, allow_zero=False):
    with jax.ensure_compile_time_eval():
        if _concrete(v):
            a = jnp.asarray(v)
            ok = (a >= 0) if allow_zero else (a > 0)
            if not bool(jnp.all(ok & jnp.isfinite(a))):
                rel = ">= 0" if allow_zero else "> 0"
                raise ValueError(f"{name} must be finite and {rel}, got {v!r}")


class Scenario(eqx.Module):
    """Base class: `duration` (s), `initial_speed` (m/s) and the torque law."""

    @property
    def duration(self) -> float:
        raise NotImplementedError

    @property
    def initial_speed(self):
        raise NotImplementedError

    def target_speed(self, t):
        raise NotImplementedError

    def feedforward_torque(self, vehicle) -> Array:
        raise NotImplementedError

    def load_force(self, vehicle) -> Array:
        """Extra longitudinal force opposing the motion on the car body, N."""
        raise NotImplementedError

    def motor_torque(self, t, v, integral, omega, vehicle) -> Array:
        """Torque per motor (N m, driving sense), shape of omega (rotor speeds, rad/s)."""
        raise NotImplementedError


class TractionRun(Scenario):
    """The paper's traction run: stable period at constant speed, then full traction.

    Attributes:
        start_speed: m/s (default 10 km/h).
        stable_time, traction_time, ramp_time: s (static).
        kp, ki: speed-controller gains during the stable period, N m per m/s, N m per m.
    """

    start_speed: float | Array = 10.0 / 3.6
    stable_time: float = eqx.field(static=True, default=5.0)
    traction_time: float = eqx.field(static=True, default=20.0)
    ramp_time: float = eqx.field(static=True, default=ASSUMPTIONS["torque_ramp_time"].value)
    kp: float | Array = ASSUMPTIONS["speed_controller_kp"].value
    ki: float | Array = ASSUMPTIONS["speed_controller_ki"].value

    def __check_init__(self):
        _positive("TractionRun.start_speed", self.start_speed)
        for name in ("stable_time", "traction_time", "ramp_time"):
            _positive(f"TractionRun.{name}", getattr(self, name), allow_zero=True)
        if self.stable_time + self.traction_time <= 0:
            raise ValueError("TractionRun duration (stable_time + traction_time) must be > 0 s")
        if self.stable_time == 0 and self.ramp_time == 0:
            raise ValueError("TractionRun needs stable_time > 0 or ramp_time > 0 to start from equilibrium")

    @property
    def duration(self) -> float:
        return float(self.stable_time + self.traction_time)

    @property
    def initial_speed(self):
        return self.start_speed

    def target_speed(self, t):
        return self.start_speed

    def feedforward_torque(self, vehicle):
        return running_resistance(vehicle, self.start_speed) * vehicle.wheel_radius / (4.0 * vehicle.ratio)

    def load_force(self, vehicle):
        return jnp.zeros(())

    def traction_fraction(self, t):
        """0 during the stable period, ramping linearly to 1 over ramp_time."""
        if self.ramp_time > 0:
            return jnp.clip((t - self.stable_time) / self.ramp_time, 0.0, 1.0)
        return jnp.where(t >= self.stable_time, 1.0, 0.0)

    def motor_torque(self, t, v, integral, omega, vehicle):
        limit = motor_curve(omega, vehicle.motor_max_torque, vehicle.motor_max_power)
        held = pi_torque(self.feedforward_torque(vehicle), self.start_speed - v, integral, self.kp, self.ki, limit)
        f = self.traction_fraction(t)
        return (1.0 - f) * held + f * limit


class ConstantSpeed(Scenario):
    """Constant speed under a held motor torque.

    Attributes:
        speed: m/s.
        time: duration, s (static).
        motor_torque_set: torque per motor, N m; None = the motor curve at `speed`.
        kp, ki: speed-controller gains, N m per m/s, N m per m.
    """

    speed: float | Array
    time: float = eqx.field(static=True, default=1.0)
    motor_torque_set: float | Array | None = None
    kp: float | Array = ASSUMPTIONS["speed_controller_kp"].value
    ki: float | Array = ASSUMPTIONS["speed_controller_ki"].value

    def __check_init__(self):
        _positive("ConstantSpeed.speed", self.speed)
        _positive("ConstantSpeed.time (duration)", self.time)
        if self.motor_torque_set is not None:
            _positive("ConstantSpeed.motor_torque_set", self.motor_torque_set, allow_zero=True)

    @property
    def duration(self) -> float:
        return float(self.time)

    @property
    def initial_speed(self):
        return self.speed

    def target_speed(self, t):
        return self.speed

    def feedforward_torque(self, vehicle):
        if self.motor_torque_set is None:
            omega = self.speed * vehicle.ratio / vehicle.wheel_radius
            return motor_curve(omega, vehicle.motor_max_torque, vehicle.motor_max_power)
        return jnp.asarray(self.motor_torque_set, dtype=float)

    def load_force(self, vehicle):
        traction = 4.0 * self.feedforward_torque(vehicle) * vehicle.ratio / vehicle.wheel_radius
        return traction - running_resistance(vehicle, self.speed)

    def motor_torque(self, t, v, integral, omega, vehicle):
        limit = motor_curve(omega, vehicle.motor_max_torque, vehicle.motor_max_power)
        limit = jnp.maximum(limit, self.feedforward_torque(vehicle))
        return pi_torque(self.feedforward_torque(vehicle), self.speed - v, integral, self.kp, self.ki, limit)
