"""FALLBACKS for contract names that another branch is adding: remove this module at merge.

Each function uses the contract's name where the package already has it and otherwise a
local stand-in with the same signature and meaning:

- `track_extent(vehicle, scenario) -> (length_m, start_m)`: railgear_jax.simulation.track_extent
- `DEFAULT_START_SPEED` (m/s): railgear_jax.vehicle.DEFAULT_START_SPEED
- `mesh_frequency(vehicle, speed) -> Hz`: railgear_jax.vehicle.mesh_frequency
- `replace_vehicle(vehicle, mapping)`: Vehicle.replace(mapping)
- `vehicle_leaf_paths(vehicle)`: Vehicle.leaf_paths()
- `constant_speed(speed, duration, motor_torque)`: ConstantSpeed(speed, duration=..., motor_torque=...)
- `validate_inputs`: railgear_jax.simulation.validate_inputs, or None

Everything that uses them imports them from here, so the merge replaces one import per user.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
from collections.abc import Mapping
from typing import Any

from ... import simulation as _simulation
from ... import vehicle as _vehicle_pkg

try:
    from ...simulation import track_extent
except ImportError:

    def track_extent(vehicle, scenario) -> tuple[float, float]:
        """Track the wheels need (length_m, start_m): the same formula `simulate` uses."""
        import jax.numpy as jnp

        from ...simulation._simulate import max_speed_bound

        reach = 8.0 + float(jnp.max(jnp.abs(jnp.asarray(vehicle.wheelset_positions))))
        length = max_speed_bound(vehicle, scenario) * scenario.duration + 2 * reach + 200.0
        return length, -reach - 100.0


try:
    from ...vehicle import DEFAULT_START_SPEED
except ImportError:
    DEFAULT_START_SPEED = 10.0 / 3.6  # TractionRun's default start speed, m/s

try:
    from ...vehicle import mesh_frequency
except ImportError:

    def mesh_frequency(vehicle, speed):
        """f_m = z_g v / (2 pi r_w), Hz (speed in m/s; broadcasts)."""
        return vehicle.gear.gear_teeth * speed / (2 * math.pi * float(vehicle.wheel_radius))


validate_inputs = getattr(_simulation, "validate_inputs", None)


def _is_module(x) -> bool:
    import equinox as eqx

    return isinstance(x, eqx.Module)


def vehicle_leaf_paths(vehicle) -> tuple[str, ...]:
    """Every float (array) leaf's dotted path, e.g. "kzp", "gear.face_width"."""
    if hasattr(vehicle, "leaf_paths"):
        return tuple(vehicle.leaf_paths())
    import numpy as np

    paths = []

    def walk(obj, prefix):
        for f in dataclasses.fields(obj):
            if f.metadata.get("static", False):
                continue
            v = getattr(obj, f.name)
            if _is_module(v):
                walk(v, prefix + f.name + ".")
            elif isinstance(v, (float, np.floating)) or (hasattr(v, "dtype") and np.issubdtype(v.dtype, np.floating)):
                paths.append(prefix + f.name)

    walk(vehicle, "")
    return tuple(paths)


def replace_vehicle(vehicle, mapping: Mapping[str, Any]):
    """`vehicle` with the leaves at the dotted paths of `mapping` replaced (SI values).

    Raises ValueError for an unknown path (listing close names), TypeError for a
    non-numeric value.
    """
    if hasattr(type(vehicle), "replace"):
        return vehicle.replace(mapping)
    import equinox as eqx
    import jax.numpy as jnp

    known = vehicle_leaf_paths(vehicle)
    for path, value in mapping.items():
        if path not in known:
            close = difflib.get_close_matches(path, known, n=5)
            hint = f"; close names: {', '.join(close)}" if close else f"; {len(known)} paths, e.g. {', '.join(known[:5])}"
            raise ValueError(f"vehicle parameter {path!r} does not exist{hint}")
        if isinstance(value, bool) or not isinstance(value, (int, float, list, tuple)):
            raise TypeError(f"vehicle parameter {path!r}: expected a number (SI), got {type(value).__name__} {value!r}")
        parts = path.split(".")

        def get(v, parts=parts):
            for p in parts:
                v = getattr(v, p)
            return v

        vehicle = eqx.tree_at(get, vehicle, jnp.asarray(value, dtype=float))
    _check_all(vehicle)
    return vehicle


def _check_all(module) -> None:
    """Run every (nested) module's __check_init__: tree_at does not construct anew."""
    for f in dataclasses.fields(module):
        v = getattr(module, f.name, None)
        if _is_module(v):
            _check_all(v)
    if hasattr(module, "__check_init__"):
        module.__check_init__()


def constant_speed(speed: float, duration: float, motor_torque: float | None = None):
    """ConstantSpeed(speed m/s, duration s, motor torque N m per motor or None: the curve)."""
    cls = _vehicle_pkg.ConstantSpeed if hasattr(_vehicle_pkg, "ConstantSpeed") else None
    if cls is None:
        from ...vehicle._scenario import ConstantSpeed as cls
    names = {f.name for f in dataclasses.fields(cls)}
    kw = {"duration" if "duration" in names else "time": duration}
    kw["motor_torque" if "motor_torque" in names else "motor_torque_set"] = motor_torque
    return cls(speed=speed, **kw)
