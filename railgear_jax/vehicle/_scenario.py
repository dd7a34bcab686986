"""Scenarios: what the motors do and which speed is held.

* `TractionRun`: the paper's run (Section 4.2): start at `initial_speed` (10 km/h), hold it
  for `stable_time` (5 s) with the speed controller, then full traction along the motor
  curve (Fig. 7) for `traction_time` (20 s), reached by a linear ramp of `ramp_time`.
* `ConstantSpeed`: hold `speed` for `duration` with the motors delivering `motor_torque` each (default:
  the curve's torque at that speed, the gear load of the paper's traction phase). The load
  that balances it (a coupler force, as in a train or a roller rig) acts on the car body,
  and a PI speed controller trims the motor torque around its feed-forward value.

Scenario objects are equinox Modules: speeds and gains are array leaves (vmap over them);
durations are static (they fix the number of steps). A new scenario (braking, coasting, a
measured speed profile) is one subclass of `AbstractScenario`: it registers itself in
`SCENARIOS` under its `name`, and simulate, sweeps and validation use only its methods.
"""

from __future__ import annotations

import abc
import functools
import math
from collections.abc import Mapping
from typing import Any, ClassVar

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array

from .._assumptions import ASSUMPTIONS
from .._defaults import DEFAULT_START_SPEED as DEFAULT_START_SPEED
from .._defaults import TRACTION_STABLE_TIME, TRACTION_TIME
from ..gear._geometry import _concrete
from ._motor import motor_curve, pi_torque

#: name -> scenario class, filled by `AbstractScenario.__init_subclass__`.
SCENARIOS: dict[str, type] = {}


def running_resistance(vehicle, v):
    """Davis resistance A + B v + C v^2 on the car body, N (v in m/s, v >= 0 assumed)."""
    return vehicle.davis_a + vehicle.davis_b * v + vehicle.davis_c * v * v


def _positive(name, v, allow_zero=False):
    """A real number or array of them (not a string or bool), finite and > 0 (>= 0) where concrete."""
    with jax.ensure_compile_time_eval():
        if isinstance(v, (str, bytes, bool)) or v is None:
            raise TypeError(f"{name} must be a number (float or array of floats), got {v!r} ({type(v).__name__})")
        if not isinstance(v, jax.core.Tracer):
            try:
                kind = np.dtype(v.dtype).kind if isinstance(v, jax.Array) else np.asarray(v).dtype.kind
            except (TypeError, ValueError):
                kind = "O"
            if kind not in "iuf":
                raise TypeError(f"{name} must be a number (float or array of floats), got {v!r}")
        if _concrete(v):
            a = np.asarray(v)
            ok = (a >= 0) if allow_zero else (a > 0)
            if not bool(np.all(ok & np.isfinite(a))):
                rel = ">= 0" if allow_zero else "> 0"
                raise ValueError(f"{name} must be finite and {rel}, got {v!r}")


def _static_time(name, v, allow_zero=True):
    """A static duration: a finite Python/numpy real number (it fixes the number of steps)."""
    if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
        raise TypeError(f"{name} must be a number of seconds (float), got {v!r} ({type(v).__name__})")
    rel = ">= 0" if allow_zero else "> 0"
    if not math.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        raise ValueError(f"{name} must be finite and {rel} s, got {v!r}")


def _gains(cls_name, scenario):
    """The speed controller's gains: finite and >= 0 (a negative gain drives the speed away)."""
    _positive(f"{cls_name}.kp (N m per m/s)", scenario.kp, allow_zero=True)
    _positive(f"{cls_name}.ki (N m per m)", scenario.ki, allow_zero=True)


class AbstractScenario(eqx.Module):
    """A driving scenario: how long, from which speed, which speed is held, and the torque law.

    Subclasses set `name` (the key in `SCENARIOS`, used by sweeps and the CLI) and
    `settings_defaults` (the keys `from_settings` accepts, SI units, no suffix) and implement
    the abstract methods. Durations are static; speeds, torques and gains are array leaves.
    """

    name: ClassVar[str]
    settings_defaults: ClassVar[dict[str, Any]]

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        name = cls.__dict__.get("name")
        if isinstance(name, str):
            SCENARIOS[name] = cls

    @property
    @abc.abstractmethod
    def duration(self) -> float:
        """Simulated time, s."""

    @property
    @abc.abstractmethod
    def initial_speed(self) -> float | Array:
        """Speed at t = 0, m/s."""

    @abc.abstractmethod
    def target_speed(self, t) -> Array:
        """The speed the controller holds at time t, m/s."""

    @abc.abstractmethod
    def feedforward_torque(self, vehicle) -> Array:
        """Motor torque per motor at t = 0, N m (the steady state's load)."""

    @abc.abstractmethod
    def load_force(self, vehicle) -> Array:
        """Extra longitudinal force opposing the motion on the car body, N."""

    @abc.abstractmethod
    def drive_torque(self, t, v, integral, omega, vehicle) -> Array:
        """Torque per motor (N m, driving sense), shape of omega (rotor speeds, rad/s)."""

    @abc.abstractmethod
    def max_speed_bound(self, vehicle) -> float:
        """An upper bound of the speed reached during the run, m/s (Python float, eager)."""

    @classmethod
    @abc.abstractmethod
    def from_settings(cls, speed: float, settings: Mapping[str, Any]) -> "AbstractScenario":
        """The scenario at `speed` (m/s) with `settings` (keys of `settings_defaults`, SI)."""

    def validate(self, vehicle) -> None:
        """Scenario-specific checks against the vehicle, eager (raise ValueError naming the field)."""

    @classmethod
    def _settings(cls, settings: Mapping[str, Any]) -> dict[str, Any]:
        unknown = sorted(set(settings) - set(cls.settings_defaults))
        if unknown:
            raise ValueError(
                f"{cls.__name__} settings: unknown key(s) {unknown}; allowed: {sorted(cls.settings_defaults)}"
            )
        return {**cls.settings_defaults, **settings}


def _lanes(vehicle) -> list:
    """The single-case vehicles of a batch (each leaf with a leading case axis taken lane by
    lane, as NumPy), or [vehicle] when nothing is batched: the derived quantities (the masses'
    vectors, the rolling rates) are written for one case."""
    n = max((np.shape(a)[0] for a in jax.tree.leaves(vehicle) if np.ndim(a) > 0), default=0)
    if n == 0:
        return [vehicle]
    return [jax.tree.map(lambda a: np.asarray(a)[i] if np.ndim(a) > 0 else a, vehicle) for i in range(n)]


def traction_speed_bound(vehicle, v0: float, duration: float) -> float:
    """Upper bound of the speed after `duration` s of full traction from v0, m/s; over a batch
    of vehicles, the fastest combination (`full_traction_speed_bound`)."""
    return full_traction_speed_bound(
        float(v0), float(duration), ratio_per_radius=vehicle.ratio / float(np.min(vehicle.wheel_radius)),
        equivalent_mass=min(float(v.total_mass + v.rotating_equivalent_mass) for v in _lanes(vehicle)),
        max_torque=float(np.max(vehicle.motor_max_torque)),
        max_power=float(np.max(vehicle.motor_max_power)),
    )


@functools.lru_cache(maxsize=256)
def full_traction_speed_bound(v0: float, duration: float, *, ratio_per_radius: float, equivalent_mass: float,
                              max_torque: float, max_power: float) -> float:
    """Upper bound of the speed after `duration` s of full traction from v0, m/s.

    Integrates v' = 4 T(omega(v)) (z_g/z_p) / (r_w (M + M_rot)) with omega = v (z_g/z_p) / r_w
    (`ratio_per_radius`, 1/m) and T the motor curve (`motor_curve`), no losses and no
    resistance, by explicit Euler steps of 10 ms; T(omega) is concave-decreasing, so Euler
    overestimates. Concrete numbers only (Python floats: `motor_curve` runs in NumPy, also
    while a caller is traced).
    """
    v, dt = v0, 1e-2
    for _ in range(int(math.ceil(duration / dt))):
        torque = float(motor_curve(v * ratio_per_radius, max_torque, max_power))
        v += dt * 4 * torque * ratio_per_radius / equivalent_mass
    return v


def held_torque_problem(torque: float, speed: float, vehicle) -> str | None:
    """Why a torque per motor held at `speed` (m/s) is not available from `vehicle`'s motor
    curve, or None: the message names the torque, the curve's value there (the smallest over
    a batch of vehicles) and the allowed range."""
    omega = speed * vehicle.ratio / float(np.min(vehicle.wheel_radius))
    avail = float(np.min(motor_curve(omega, np.asarray(vehicle.motor_max_torque), np.asarray(vehicle.motor_max_power))))
    if torque > avail * (1 + 1e-9):
        return (f"{torque:.1f} N m exceeds the motor curve ({avail:.1f} N m at {omega:.0f} rad/s); "
                f"allowed: 0 .. {avail:.1f} N m")
    return None


class TractionRun(AbstractScenario):
    """The paper's traction run: stable period at constant speed, then full traction.

    Attributes:
        start_speed: m/s (default `DEFAULT_START_SPEED`, 10 km/h).
        stable_time, traction_time, ramp_time: s (static).
        kp, ki: speed-controller gains during the stable period, N m per m/s, N m per m.
    """

    name: ClassVar[str] = "traction"
    settings_defaults: ClassVar[dict[str, Any]] = {
        "stable_time": TRACTION_STABLE_TIME,
        "traction_time": TRACTION_TIME,
        "ramp_time": ASSUMPTIONS["torque_ramp_time"].value,
    }

    start_speed: float | Array = DEFAULT_START_SPEED
    stable_time: float = eqx.field(static=True, default=TRACTION_STABLE_TIME)
    traction_time: float = eqx.field(static=True, default=TRACTION_TIME)
    ramp_time: float = eqx.field(static=True, default=ASSUMPTIONS["torque_ramp_time"].value)
    kp: float | Array = ASSUMPTIONS["speed_controller_kp"].value
    ki: float | Array = ASSUMPTIONS["speed_controller_ki"].value

    def __check_init__(self):
        _positive("TractionRun.start_speed", self.start_speed)
        _gains("TractionRun", self)
        for name in ("stable_time", "traction_time", "ramp_time"):
            _static_time(f"TractionRun.{name}", getattr(self, name))
        if self.stable_time + self.traction_time <= 0:
            raise ValueError("TractionRun duration (stable_time + traction_time) must be > 0 s")
        if self.stable_time == 0 and self.ramp_time == 0:
            raise ValueError("TractionRun needs stable_time > 0 or ramp_time > 0 to start from equilibrium")

    @classmethod
    def from_settings(cls, speed, settings):
        s = cls._settings(settings)
        return cls(start_speed=speed, stable_time=s["stable_time"], traction_time=s["traction_time"], ramp_time=s["ramp_time"])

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

    def drive_torque(self, t, v, integral, omega, vehicle):
        limit = motor_curve(omega, vehicle.motor_max_torque, vehicle.motor_max_power)
        held = pi_torque(self.feedforward_torque(vehicle), self.start_speed - v, integral, self.kp, self.ki, limit)
        f = self.traction_fraction(t)
        return (1.0 - f) * held + f * limit

    def max_speed_bound(self, vehicle) -> float:
        v0 = float(np.max(self.start_speed))
        return traction_speed_bound(vehicle, v0, self.traction_time)


class ConstantSpeed(AbstractScenario):
    """Constant speed under a held motor torque.

    Attributes:
        speed: m/s.
        duration: simulated time, s (static).
        motor_torque: torque per motor, N m; None = the motor curve at `speed`.
        kp, ki: speed-controller gains, N m per m/s, N m per m.
    """

    name: ClassVar[str] = "constant"
    settings_defaults: ClassVar[dict[str, Any]] = {"duration": 1.0, "motor_torque": None}

    speed: float | Array
    duration: float = eqx.field(static=True, default=1.0)
    motor_torque: float | Array | None = None
    kp: float | Array = ASSUMPTIONS["speed_controller_kp"].value
    ki: float | Array = ASSUMPTIONS["speed_controller_ki"].value

    def __check_init__(self):
        _positive("ConstantSpeed.speed", self.speed)
        _gains("ConstantSpeed", self)
        _static_time("ConstantSpeed.duration", self.duration, allow_zero=False)
        if self.motor_torque is not None:
            _positive("ConstantSpeed.motor_torque", self.motor_torque, allow_zero=True)

    @classmethod
    def from_settings(cls, speed, settings):
        s = cls._settings(settings)
        return cls(speed=speed, duration=s["duration"], motor_torque=s["motor_torque"])

    @property
    def initial_speed(self):
        return self.speed

    def target_speed(self, t):
        return self.speed

    def feedforward_torque(self, vehicle):
        if self.motor_torque is None:
            omega = self.speed * vehicle.ratio / vehicle.wheel_radius
            return motor_curve(omega, vehicle.motor_max_torque, vehicle.motor_max_power)
        return jnp.asarray(self.motor_torque)

    def load_force(self, vehicle):
        traction = 4.0 * self.feedforward_torque(vehicle) * vehicle.ratio / vehicle.wheel_radius
        return traction - running_resistance(vehicle, self.speed)

    def drive_torque(self, t, v, integral, omega, vehicle):
        limit = motor_curve(omega, vehicle.motor_max_torque, vehicle.motor_max_power)
        limit = jnp.maximum(limit, self.feedforward_torque(vehicle))
        return pi_torque(self.feedforward_torque(vehicle), self.speed - v, integral, self.kp, self.ki, limit)

    def max_speed_bound(self, vehicle) -> float:
        return float(np.max(self.speed))

    def validate(self, vehicle) -> None:
        """The held torque must be available from the motor curve at the held speed."""
        if self.motor_torque is None:
            return
        problem = held_torque_problem(
            float(np.max(self.motor_torque)), float(np.max(self.speed)), vehicle
        )
        if problem is not None:
            raise ValueError(f"ConstantSpeed.motor_torque {problem}")
