"""The simulation-layer names the sweep uses, in one place.

TRANSITIONAL: every `except` branch below rebuilds a name of the API contract (the
`simulation` and `vehicle` packages' public names) from what this tree has today. When the
physics layer provides the names, this module reduces to the imports of its `try` branches
(delete the fallbacks). Nothing else in `railgear_jax.study.sweep` reaches into private
simulation modules.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any

__all__ = [
    "DEFAULT_POINTS_PER_MESH",
    "DEFAULT_SAMPLE_RATE",
    "DEFAULT_SOLVER",
    "DEFAULT_START_SPEED",
    "DEFAULT_STEP",
    "SCENARIOS",
    "SIGNALS",
    "simulate",
    "track_extent",
    "validate_inputs",
    "vehicle_leaf_paths",
    "vehicle_replace",
]

from ...simulation import _simulate as _sim

# ---- simulation constants and signal table ---------------------------------------------------
try:
    from ...simulation import (
        DEFAULT_POINTS_PER_MESH,
        DEFAULT_SAMPLE_RATE,
        DEFAULT_STEP,
        SIGNALS,
    )
except ImportError:  # fallback until the simulation package exports them
    DEFAULT_STEP = _sim.DEFAULT_STEP
    DEFAULT_SAMPLE_RATE = 10_000.0
    DEFAULT_POINTS_PER_MESH = 64
    SIGNALS = _sim.SIGNALS

try:
    from ...simulation import DEFAULT_SOLVER
except ImportError:  # not in the contract yet: the simulator's default path today
    DEFAULT_SOLVER = "scan"

try:
    from ...vehicle import DEFAULT_START_SPEED
except ImportError:  # fallback: TractionRun's start speed, 10 km/h
    DEFAULT_START_SPEED = 10.0 / 3.6

# ---- simulate with 1-based spall_wheelset ----------------------------------------------------
try:
    from ...simulation import simulate, validate_inputs
except ImportError:  # fallback: today's simulate numbers the spalled wheelset from 0

    def simulate(vehicle, scenario, spalls=None, *, spall_wheelset: int = 1, **kw):
        return _sim.simulate(vehicle, scenario, spalls, spall_wheelset=spall_wheelset - 1, **kw)

    def validate_inputs(vehicle, scenario, spalls=None, *, sample_rate, dt, track=None, spall_wheelset=1, points_per_mesh=64) -> float:
        from ...vehicle._vehicle import check_vehicle

        check_vehicle(vehicle)
        if not 1 <= spall_wheelset <= 4:
            raise ValueError(f"spall_wheelset must be 1..4, got {spall_wheelset!r}")
        return _sim._validate(vehicle, scenario, spalls, sample_rate, dt, None)


try:
    from ...simulation import track_extent
except ImportError:  # fallback: the formula of today's simulate
    _TRACK_WHEEL_MARGIN_M = 8.0
    _TRACK_END_MARGIN_M = 200.0
    _TRACK_START_MARGIN_M = 100.0

    def track_extent(vehicle, scenario) -> tuple[float, float]:
        import jax.numpy as jnp

        v_max = float(_sim.max_speed_bound(vehicle, scenario))
        reach = _TRACK_WHEEL_MARGIN_M + float(jnp.max(jnp.abs(vehicle.wheelset_positions)))
        return v_max * scenario.duration + 2 * reach + _TRACK_END_MARGIN_M, -reach - _TRACK_START_MARGIN_M


# ---- scenarios: name -> class with from_settings(speed, settings) and settings_defaults ------
try:
    from ...vehicle import SCENARIOS
except ImportError:  # fallback adapters around today's ConstantSpeed / TractionRun
    from ..._assumptions import ASSUMPTIONS
    from ...vehicle._scenario import ConstantSpeed as _CS
    from ...vehicle._scenario import TractionRun as _TR

    class _Constant:
        name = "constant"
        settings_defaults = {"duration": 1.0, "motor_torque": None}

        @staticmethod
        def from_settings(speed, settings: Mapping[str, Any]):
            s = {**_Constant.settings_defaults, **settings}
            return _CS(speed=speed, time=s["duration"], motor_torque_set=s["motor_torque"])

    class _Traction:
        name = "traction"
        settings_defaults = {"stable_time": 5.0, "traction_time": 20.0, "ramp_time": ASSUMPTIONS["torque_ramp_time"].value}

        @staticmethod
        def from_settings(speed, settings: Mapping[str, Any]):
            s = {**_Traction.settings_defaults, **settings}
            return _TR(start_speed=speed, stable_time=s["stable_time"], traction_time=s["traction_time"], ramp_time=s["ramp_time"])

    SCENARIOS = {"constant": _Constant, "traction": _Traction}


# ---- Vehicle: dotted-path replace and the float leaves ---------------------------------------
def vehicle_replace(vehicle, mapping: Mapping[str, Any]):
    """`vehicle.replace(mapping)` (dotted paths -> values)."""
    if hasattr(type(vehicle), "replace"):
        return vehicle.replace(mapping)
    # fallback until Vehicle.replace exists
    import equinox as eqx

    paths = list(mapping)

    def where(v):
        out = []
        for k in paths:
            obj = v
            for part in k.split("."):
                obj = getattr(obj, part)
            out.append(obj)
        return out

    return eqx.tree_at(where, vehicle, [mapping[k] for k in paths])


def vehicle_leaf_paths() -> tuple[str, ...]:
    """Every float leaf's dotted path of `Vehicle()` (`Vehicle.leaf_paths()`)."""
    from ...vehicle._vehicle import Vehicle

    if hasattr(Vehicle, "leaf_paths"):
        return tuple(Vehicle().leaf_paths())
    # fallback until Vehicle.leaf_paths exists: walk the non-static dataclass fields
    out = []

    def walk(obj, prefix):
        for f in dataclasses.fields(obj):
            if f.metadata.get("static", False):
                continue
            v = getattr(obj, f.name, None)
            if dataclasses.is_dataclass(v):
                walk(v, f"{prefix}{f.name}.")
            elif isinstance(v, float) and math.isfinite(v) or (hasattr(v, "dtype") and "float" in str(v.dtype)):
                out.append(f"{prefix}{f.name}")

    walk(Vehicle(), "")
    return tuple(out)
