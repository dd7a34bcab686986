"""Sweeps: grids or lists of cases, run in vmapped chunks, stored as they complete, resumable.

A sweep is a set of cases over spall length, width, depth, position and tooth, speed,
scenario, track spectrum and seed, motor torque and any array leaf of the `Vehicle` (dotted
paths such as ``"vehicle.kzp"``), given as a grid (outer product) or as an explicit list. Each
chunk of `chunk_size` cases is one vmapped `simulate` call (the last chunk is padded with
copies of one of its cases, so every chunk runs the same compiled program; the padding is
dropped). For each case the indicators of the chosen channels (default: the paper's RMS,
kurtosis, crest factor and variance of the first gearbox housing's vertical and longitudinal
acceleration) are computed in JAX over the last `window_s` seconds, optionally after a
zero-phase high-pass filter, together with the solver status and, optionally, decimated
signals of that window.

The spec (TOML; SI inside, mm and km/h only at this edge, in the key names)::

    [sweep]
    duration_s = 0.2          # simulated time per case, s
    window_s = 0.1            # indicators over the last window_s seconds
    chunk_size = 8            # cases per vmapped simulate call
    track = "none"            # or a name in railgear_jax.TRACK_SPECTRA (also sweepable)
    signals = ["gearbox_acc_z"]   # store these (decimated) signals of the window; default none

    [fixed]                   # one value for every case (optional)
    spall_width_mm = 4
    spall_depth_mm = 4

    [grid]                    # the outer product, in this order (last key varies fastest)
    spall_length_mm = [0, 4, 8, 12]
    speed_kmh = [40, 60]
    seed = [0, 1]
    "vehicle.kzp" = [1.0e6, 1.2e6]

or, instead of ``[grid]``, a list of cases (every case gives the same keys)::

    [[case]]
    spall_length_mm = 4
    speed_kmh = 40

Parameters (in [fixed], [grid] or [[case]]; a one-valued one may also sit in [sweep]):

    ====================================  ===============================================
    spall_length_mm | _m                  a_s along the face width (0: healthy), >= 0
    spall_width_mm | _m                   b_s along the profile, > 0 (default 4 mm, paper)
    spall_depth_mm | _m                   c_s into the tooth, > 0 (default 4 mm, paper)
    spall_position_mm | _m                radius of the spall centre (default: pitch circle)
    spall_tooth, spall_on                 tooth index (0); "pinion" (default) or "gear"
    speed_kmh | _ms                       held speed (ConstantSpeed) or start speed (traction)
    motor_torque_nm                       torque per motor, constant speed only (default:
                                          the motor curve at the speed)
    scenario                              "constant" (default) or "traction" (TractionRun
                                          with traction_stable_s, traction_time_s)
    track, seed                           spectrum name ("none" default) and its seed (0)
    "vehicle.<field>[.<field>]"           any float leaf of `Vehicle`, SI (e.g. "vehicle.kzp",
                                          "vehicle.gear.face_width")
    ====================================  ===============================================

No spall key at all means healthy gears (spalls=None). scenario, track and spall_on fix the
compiled program, so cases that differ in them never share a chunk. Each track seed is
sampled (`sample_track`) over one extent for the whole sweep, long enough for its fastest
case, so a seed gives the same profile in every chunk. Settings ([sweep]) and their
defaults: see `_SETTINGS` (duration_s is required; solver, dt_s, sample_rate_hz and
points_per_mesh default to `simulate`'s own defaults, resolved when the spec is read;
chunk_size 8, channels gearbox_acc_z and gearbox_acc_x, wheelsets [1], the paper's four
indicators, no high-pass, no stored signals).

The store is a directory: ``manifest.json`` (spec, spec hash, completed chunks),
``log.jsonl`` (one line per event: run start, chunk computed, chunk adopted, interrupted,
complete), ``chunks/chunk_NNNNNN.nc`` (one netCDF file per completed chunk, written to a
temporary name and moved into place with `os.replace`, so a file is either complete or
absent) and, once every chunk is done, ``sweep.nc`` (the assembled dataset). A sweep that is
killed and started again with the same spec skips the completed chunks (and adopts a chunk
file that was written but not yet entered in the manifest); a different spec on the same
store is refused. `open_sweep` assembles the labelled dataset: one dimension per swept
parameter for a grid (in the spec's order and units, with the SI value as a second
coordinate), a ``case`` dimension for a list.

Status per case (variable ``status``, with ``message``): the simulator's code as it reports
it, or one of the sweep's own:
    0    success;
    > 0  the diffrax RESULTS code the solver returned (its message is stored);
    -1   non-finite state or signals (the integration blew up);
    -2   (and other negative codes of `simulate`) as in `railgear_jax._simulate.STATUS_MEANING`,
         e.g. -2: the steady state at t = 0 was not found;
    -10  invalid input (the simulator's validation refused the case; message says why);
    -11  not computed yet (only in `open_sweep` of an unfinished store).
Failed cases get NaN indicators and signals and do not affect the other cases (each case
is one lane of the vmapped program).
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import functools
import hashlib
import json
import math
import os
import pathlib
import signal as _signal
import socket
import sys
import threading
import time
import tomllib
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ...signal._filters import ButterworthFilter
from ...signal._indicators import crest_factor, kurtosis, peak_to_peak, rms, skewness, variance

__all__ = [
    "SweepSpec",
    "SweepSpecError",
    "SweepStoreError",
    "SweepReport",
    "SweepInterrupted",
    "load_sweep_spec",
    "spec_from_flags",
    "run_sweep",
    "open_sweep",
    "STATUS_OK",
    "STATUS_NONFINITE",
    "STATUS_INVALID",
    "STATUS_PENDING",
    "SWEEP_INDICATORS",
]

FORMAT = "railgear-sweep/1"
# The simulator's own codes pass through unchanged (0 ok, > 0 diffrax RESULTS, -1
# non-finite state, -2 steady state not found, ...); the sweep's own codes sit apart.
STATUS_OK = 0
STATUS_NONFINITE = -1
STATUS_INVALID = -10
STATUS_PENDING = -11


class SweepSpecError(ValueError):
    """The sweep spec is malformed: the message names the key and what is allowed."""


class SweepStoreError(RuntimeError):
    """The store cannot be used: it holds another sweep, is locked, or is not a sweep store."""


# ---- indicators (pure JAX; reduce over the last axis) ------------------------------------------
SWEEP_INDICATORS: dict[str, Callable] = {
    "rms": rms,
    "kurtosis": kurtosis,
    "crest_factor": crest_factor,
    "variance": variance,
    "peak_to_peak": peak_to_peak,
    "skewness": skewness,
}
_INDICATOR_UNITS = {
    "rms": "{u}",
    "kurtosis": "1",
    "crest_factor": "1",
    "variance": "({u})^2",
    "peak_to_peak": "{u}",
    "skewness": "1",
}
PAPER_INDICATORS = ("rms", "kurtosis", "crest_factor", "variance")

# Signals the sweep can analyse or store: the per-wheelset ones of `simulate` (shape
# (time, wheelset)). Kept as a literal list so that reading a spec does not import the
# simulator; `_simulate_batch` checks them against `SIGNALS` when it runs.
_CHANNELS = (
    "gearbox_acc_x",
    "gearbox_acc_z",
    "wheel_rail_normal_force",
    "adhesion_force",
    "creep_velocity",
    "mesh_force",
    "dte",
    "mesh_stiffness",
    "motor_torque",
)
_CHANNEL_UNITS = {
    "gearbox_acc_x": "m/s^2",
    "gearbox_acc_z": "m/s^2",
    "wheel_rail_normal_force": "N",
    "adhesion_force": "N",
    "creep_velocity": "m/s",
    "mesh_force": "N",
    "dte": "m",
    "mesh_stiffness": "N/m",
    "motor_torque": "N m",
}


# ---- the spec -------------------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class _Param:
    """A sweepable parameter: SI name, SI unit, accepted key suffixes -> factor to SI."""

    name: str
    unit: str
    kind: str  # "float" | "int" | "str"
    units: tuple[tuple[str, float], ...] = ()
    minimum: float | None = None
    strict: bool = False  # minimum excluded
    choices: tuple[str, ...] | None = None
    static: bool = False  # fixes the compiled program: cases are grouped by it
    doc: str = ""


_LEN = (("mm", 1e-3), ("m", 1.0))
_PARAMS: dict[str, _Param] = {
    p.name: p
    for p in (
        _Param("spall_length", "m", "float", _LEN, 0.0, False, doc="a_s, along the face width (0: healthy)"),
        _Param("spall_width", "m", "float", _LEN, 0.0, True, doc="b_s, along the profile"),
        _Param("spall_depth", "m", "float", _LEN, 0.0, True, doc="c_s, into the tooth"),
        _Param("spall_position", "m", "float", _LEN, 0.0, True, doc="radius of the spall centre"),
        _Param("spall_tooth", "", "int", (), 0, False, doc="index of the spalled tooth"),
        _Param("spall_on", "", "str", (), choices=("pinion", "gear"), static=True, doc="member with the spall"),
        _Param("speed", "m/s", "float", (("kmh", 1 / 3.6), ("ms", 1.0)), 0.0, True, doc="held (or start) speed"),
        _Param("motor_torque", "N m", "float", (("nm", 1.0),), 0.0, False, doc="torque per motor (constant speed)"),
        _Param("seed", "", "int", (), 0, False, doc="track irregularity seed"),
        _Param("track", "", "str", (), static=True, doc="track spectrum name or 'none'"),
        _Param("scenario", "", "str", (), choices=("constant", "traction"), static=True, doc="ConstantSpeed or TractionRun"),
    )
}
_VEHICLE_PREFIX = "vehicle."

# settings: key -> (default, kind, doc). _REQUIRED marks no default; _SIMULATOR takes the
# default of `simulate` itself (resolved when the spec is read and then part of its hash,
# so a later change of the simulator's defaults cannot mix results in one store).
_REQUIRED = object()
_SIMULATOR = object()
_SETTINGS: dict[str, tuple[Any, str, str]] = {
    "name": ("", "str", "a label (not part of the spec hash)"),
    "description": ("", "str", "free text (not part of the spec hash)"),
    "duration_s": (_REQUIRED, "float", "simulated time of a constant-speed case, s"),
    "window_s": (None, "float", "indicators over the last window_s seconds (default: the whole record)"),
    "sample_rate_hz": (_SIMULATOR, "float", "output rate of the simulator, Hz"),
    "dt_s": (_SIMULATOR, "float", "integration step, s"),
    "chunk_size": (8, "int", "cases per vmapped simulate call"),
    "solver": (_SIMULATOR, "str", "'scan' (lax.scan RK4, fast) or 'diffrax' (the reference RK4)"),
    "spall_wheelset": (1, "int", "gearbox (1..4) that carries the spall"),
    "points_per_mesh": (_SIMULATOR, "int", "TVMS table samples per mesh period"),
    "channels": (("gearbox_acc_z", "gearbox_acc_x"), "strlist", "signals whose indicators are computed"),
    "wheelsets": ((1,), "intlist", "gearboxes (1..4) whose channels are analysed and stored"),
    "indicators": (PAPER_INDICATORS, "strlist", f"any of {sorted(SWEEP_INDICATORS)}"),
    "highpass_hz": (None, "float", "zero-phase Butterworth high-pass cut-off before the indicators, Hz"),
    "highpass_order": (4, "int", "order of the high-pass (one pass)"),
    "signals": ((), "strlist", "signals of the window to store (decimated to signal_rate_hz)"),
    "signal_rate_hz": (None, "float", "rate of the stored signals, Hz; divides sample_rate_hz (default: it)"),
    "traction_stable_s": (5.0, "float", "TractionRun stable period, s"),
    "traction_time_s": (20.0, "float", "TractionRun traction period, s"),
    "traction_ramp_s": (None, "float", "TractionRun torque ramp, s (default: the model's assumption)"),
}
_UNHASHED = ("name", "description")
_SECTIONS = ("sweep", "fixed", "grid", "case")

# Defaults of parameters that no key gives. Spall width and depth: the paper's 4 mm (sec. 4).
_PARAM_DEFAULTS_SI = {
    "spall_width": 4.0e-3,
    "spall_depth": 4.0e-3,
    "spall_position": None,  # pitch circle
    "spall_tooth": 0,
    "spall_on": "pinion",
    "motor_torque": None,  # the motor curve at the speed
    "seed": 0,
    "track": "none",
    "scenario": "constant",
}
_TRACTION_START_SPEED = 10.0 / 3.6  # TractionRun's default start speed, m/s (paper sec. 4.2)


def _allowed_keys_text() -> str:
    keys = []
    for p in _PARAMS.values():
        keys += [f"{p.name}_{s}" for s, _ in p.units] if p.units else [p.name]
    return ", ".join(keys) + ", or 'vehicle.<field>' (a float leaf of railgear_jax.Vehicle, SI)"


def _parse_key(key: str) -> tuple[str, float, str]:
    """A spec key -> (parameter name, factor to SI, unit as written). Raises SweepSpecError."""
    if key.startswith(_VEHICLE_PREFIX):
        _vehicle_leaf(key[len(_VEHICLE_PREFIX) :], key)  # raises if not a float leaf
        return key, 1.0, "SI"
    if key in _PARAMS and not _PARAMS[key].units:
        return key, 1.0, ""
    if key in _PARAMS:
        p = _PARAMS[key]
        raise SweepSpecError(f"{key!r} needs a unit suffix: one of {[f'{key}_{s}' for s, _ in p.units]}")
    base, _, suffix = key.rpartition("_")
    if base in _PARAMS:
        p = _PARAMS[base]
        for s, f in p.units:
            if s == suffix:
                return base, f, s
        allowed = [f"{base}_{s}" for s, _ in p.units] if p.units else [base]
        raise SweepSpecError(f"{key!r}: unit {suffix!r} is not allowed for {base}; use one of {allowed}")
    if key in _SETTINGS:
        raise SweepSpecError(f"{key!r} is a setting: put it in the [sweep] table, not among the parameters")
    raise SweepSpecError(f"unknown parameter {key!r}; allowed: {_allowed_keys_text()}")


@functools.lru_cache(maxsize=None)
def _vehicle_leaf(path: str, key: str) -> float:
    """Check that `path` names a float leaf of Vehicle(); return its default value."""
    from ...vehicle._vehicle import Vehicle

    obj: Any = Vehicle()
    parts = path.split(".")
    for i, part in enumerate(parts):
        if not dataclasses.is_dataclass(obj):
            raise SweepSpecError(f"{key!r}: {'.'.join(parts[:i])} is not a Module with fields")
        fields = {f.name: f for f in dataclasses.fields(obj)}
        if part not in fields:
            floats = sorted(n for n, f in fields.items() if not f.metadata.get("static", False) and _is_scalar(getattr(obj, n, None)))
            raise SweepSpecError(f"{key!r}: {type(obj).__name__} has no field {part!r}; its float fields: {floats}")
        if fields[part].metadata.get("static", False):
            raise SweepSpecError(f"{key!r}: {type(obj).__name__}.{part} is static (it fixes shapes) and cannot be swept")
        obj = getattr(obj, part)
    if dataclasses.is_dataclass(obj) or obj is None or isinstance(obj, (bool, str)):
        raise SweepSpecError(f"{key!r} is not a number leaf of Vehicle (got {type(obj).__name__})")
    if not _is_scalar(obj):
        raise SweepSpecError(f"{key!r} is an array of shape {jnp.shape(obj)}; only scalar leaves can be swept")
    return float(obj)


def _is_scalar(v) -> bool:
    """A float-like scalar leaf (Python number or 0-d array), not a Module."""
    if isinstance(v, bool) or v is None or dataclasses.is_dataclass(v):
        return False
    return isinstance(v, (int, float)) or (hasattr(v, "ndim") and v.ndim == 0 and jnp.issubdtype(v.dtype, jnp.number))


def _check_value(key: str, pname: str, v: Any, where: str) -> Any:
    """Type- and range-check one value of parameter `pname` (as written); return it normalised."""
    if pname.startswith(_VEHICLE_PREFIX):
        p = _Param(pname, "SI", "float")
    else:
        p = _PARAMS[pname]
    if p.kind == "str":
        if not isinstance(v, str):
            raise SweepSpecError(f"{where}: {key} must be a string, got {v!r}")
        if p.name == "track":
            from ...track._track import TRACK_SPECTRA

            names = ["none"] + sorted(TRACK_SPECTRA)
            if v.lower() not in names:
                raise SweepSpecError(f"{where}: track {v!r} is unknown; allowed: {names}")
            return v.lower()
        if p.choices and v not in p.choices:
            raise SweepSpecError(f"{where}: {key} = {v!r} is not allowed; allowed: {list(p.choices)}")
        return v
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise SweepSpecError(f"{where}: {key} must be a number, got {v!r}")
    if p.kind == "int":
        if not isinstance(v, int):
            raise SweepSpecError(f"{where}: {key} must be an integer, got {v!r}")
    else:
        v = float(v)
    if not math.isfinite(v):
        raise SweepSpecError(f"{where}: {key} must be finite, got {v!r}")
    if p.minimum is not None and (v <= p.minimum if p.strict else v < p.minimum):
        rel = ">" if p.strict else ">="
        raise SweepSpecError(f"{where}: {key} must be {rel} {p.minimum:g}, got {v!r}")
    return v


def _flatten(table: Mapping, prefix: str = "") -> dict[str, Any]:
    # TOML turns an unquoted `vehicle.kzp = 1` into {"vehicle": {"kzp": 1}}: accept both.
    out = {}
    for k, v in table.items():
        if isinstance(v, Mapping):
            out.update(_flatten(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def _check_setting(key: str, v: Any) -> Any:
    default, kind, doc = _SETTINGS[key]
    where = f"[sweep] {key}"
    if kind == "str":
        if not isinstance(v, str):
            raise SweepSpecError(f"{where} must be a string ({doc}), got {v!r}")
        return v
    if kind in ("strlist", "intlist"):
        if isinstance(v, (str, int)) and not isinstance(v, bool):
            v = [v]
        if not isinstance(v, list) or any(isinstance(x, bool) for x in v):
            raise SweepSpecError(f"{where} must be a list ({doc}), got {v!r}")
        want = str if kind == "strlist" else int
        if any(not isinstance(x, want) for x in v):
            raise SweepSpecError(f"{where}: every entry must be {'a string' if want is str else 'an integer'}, got {v!r}")
        if len(set(v)) != len(v):
            raise SweepSpecError(f"{where} has repeated entries: {v!r}")
        return tuple(v)
    if v is None:
        return None
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise SweepSpecError(f"{where} must be a number ({doc}), got {v!r}")
    if kind == "int":
        if not isinstance(v, int):
            raise SweepSpecError(f"{where} must be an integer, got {v!r}")
        return v
    v = float(v)
    if not (math.isfinite(v) and v > 0):
        raise SweepSpecError(f"{where} must be finite and > 0, got {v!r}")
    return v


@dataclasses.dataclass(frozen=True)
class SweepSpec:
    """A validated sweep: settings, fixed values, and the grid axes or the case list.

    Build it with `SweepSpec.from_dict` (the parsed TOML) or `load_sweep_spec(path)`.
    Values are kept as written (spec units, e.g. mm and km/h); `cases()` gives them in SI.

    Attributes:
        settings: every setting of `[sweep]`, defaults filled in.
        fixed: (key, value) pairs of `[fixed]`, as written.
        mode: "grid" or "list".
        axes: for a grid, (key, values) per swept key in the spec's order (last fastest).
        case_list: for a list, one tuple of (key, value) pairs per case.
        source: the spec's text (or None), kept in the store for provenance.
    """

    settings: tuple[tuple[str, Any], ...]
    fixed: tuple[tuple[str, Any], ...]
    mode: str
    axes: tuple[tuple[str, tuple], ...] = ()
    case_list: tuple[tuple[tuple[str, Any], ...], ...] = ()
    source: str | None = dataclasses.field(default=None, compare=False)

    # -- construction --------------------------------------------------------------------------
    @classmethod
    def from_dict(cls, d: Mapping, source: str | None = None) -> "SweepSpec":
        """Validate a parsed spec (tables sweep, fixed, grid xor case). Raises SweepSpecError."""
        if not isinstance(d, Mapping):
            raise SweepSpecError(f"a spec is a table, got {type(d).__name__}")
        unknown = [k for k in d if k not in _SECTIONS]
        if unknown:
            raise SweepSpecError(f"unknown section(s) {unknown}; allowed: [sweep], [fixed], [grid] or [[case]]")
        raw = _flatten(d.get("sweep", {}))
        settings = {}
        fixed_in_sweep = {}
        for k, v in raw.items():
            if k not in _SETTINGS:
                if _is_param_key(k):
                    # a parameter with one value may sit in [sweep] (e.g. track = "none"): it is fixed
                    if isinstance(v, list):
                        raise SweepSpecError(f"[sweep] {k} is a list: swept values go in [grid] (or [[case]])")
                    fixed_in_sweep[k] = v
                    continue
                raise SweepSpecError(f"unknown setting [sweep] {k!r}; allowed settings: {sorted(_SETTINGS)}; parameters: {_allowed_keys_text()}")
            settings[k] = _check_setting(k, v)
        for k, (default, _, doc) in _SETTINGS.items():
            if k not in settings:
                if default is _REQUIRED:
                    raise SweepSpecError(f"[sweep] {k} is required ({doc})")
                settings[k] = _simulator_defaults()[k] if default is _SIMULATOR else default
        _check_settings(settings)

        seen: dict[str, str] = {}  # parameter name -> key, to refuse the same parameter twice

        def claim(key, where):
            pname, _, _ = _parse_key(key)
            if pname in seen and seen[pname] != key:
                raise SweepSpecError(f"{where}: {key!r} and {seen[pname]!r} give the same parameter {pname}")
            seen[pname] = key
            return pname

        fixed = {}
        fixed_items = list(fixed_in_sweep.items())
        for k, v in _flatten(d.get("fixed", {})).items():
            if k in fixed_in_sweep:
                raise SweepSpecError(f"{k!r} is in both [sweep] and [fixed]")
            fixed_items.append((k, v))
        for k, v in fixed_items:
            pname = claim(k, "[fixed]")
            if isinstance(v, list):
                raise SweepSpecError(f"[fixed] {k} must be one value; put lists in [grid] or use [[case]]")
            fixed[k] = _check_value(k, pname, v, "[fixed]")
        has_grid, has_list = "grid" in d, "case" in d
        if has_grid == has_list:
            raise SweepSpecError("a spec needs exactly one of [grid] (an outer product) or [[case]] (a list of cases)")
        axes, case_list = [], []
        if has_grid:
            grid = _flatten(d["grid"])
            if not grid:
                raise SweepSpecError("[grid] is empty: give at least one key = [values]")
            for k, vals in grid.items():
                pname = claim(k, "[grid]")
                if k in fixed:
                    raise SweepSpecError(f"{k!r} is in both [fixed] and [grid]")
                if not isinstance(vals, list):
                    raise SweepSpecError(f"[grid] {k} must be a list of values, got {vals!r}")
                if not vals:
                    raise SweepSpecError(f"[grid] {k} is an empty list: give at least one value")
                vals = tuple(_check_value(k, pname, v, f"[grid] {k}") for v in vals)
                if len(set(vals)) != len(vals):
                    raise SweepSpecError(f"[grid] {k} has repeated values {list(vals)}: a grid axis needs distinct values")
                axes.append((k, vals))
        else:
            cases = d["case"]
            if not isinstance(cases, list) or not cases or not all(isinstance(c, Mapping) for c in cases):
                raise SweepSpecError("[[case]] must be a non-empty array of tables")
            keys0 = None
            for i, c in enumerate(cases):
                c = _flatten(c)
                if not c:
                    raise SweepSpecError(f"[[case]] {i} is empty")
                if keys0 is None:
                    keys0 = list(c)
                elif set(c) != set(keys0):
                    missing, extra = sorted(set(keys0) - set(c)), sorted(set(c) - set(keys0))
                    raise SweepSpecError(
                        f"[[case]] {i} has keys {sorted(c)} but case 0 has {sorted(keys0)} (missing {missing}, extra "
                        f"{extra}): give every case the same keys, and shared values in [fixed]"
                    )
                row = []
                for k in keys0:
                    pname = claim(k, f"[[case]] {i}")
                    if k in fixed:
                        raise SweepSpecError(f"{k!r} is in both [fixed] and [[case]]")
                    row.append((k, _check_value(k, pname, c[k], f"[[case]] {i}")))
                case_list.append(tuple(row))
        spec = cls(
            settings=tuple(settings.items()),
            fixed=tuple(fixed.items()),
            mode="grid" if has_grid else "list",
            axes=tuple(axes),
            case_list=tuple(case_list),
            source=source,
        )
        spec._check_combinations()
        return spec

    @property
    def s(self) -> dict[str, Any]:
        """The settings as a dict."""
        return dict(self.settings)

    # -- identity ------------------------------------------------------------------------------
    def canonical(self) -> dict:
        """A JSON-able description that determines the results (the hash is taken over it)."""
        return {
            "format": FORMAT,
            "settings": {k: (list(v) if isinstance(v, tuple) else v) for k, v in self.settings if k not in _UNHASHED},
            "fixed": {k: v for k, v in self.fixed},
            "mode": self.mode,
            "grid": [[k, list(v)] for k, v in self.axes],
            "cases": [{k: v for k, v in c} for c in self.case_list],
        }

    @property
    def hash(self) -> str:
        """sha256 of the canonical description (order of grid axes and cases matters)."""
        text = json.dumps(self.canonical(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()

    # -- the cases -----------------------------------------------------------------------------
    @property
    def n_cases(self) -> int:
        return int(np.prod([len(v) for _, v in self.axes])) if self.mode == "grid" else len(self.case_list)

    @property
    def swept_keys(self) -> tuple[str, ...]:
        """The keys that vary between cases, as written, in the spec's order."""
        if self.mode == "grid":
            return tuple(k for k, _ in self.axes)
        return tuple(k for k, _ in self.case_list[0])

    def case_values(self) -> dict[str, np.ndarray]:
        """The swept keys' values per case (spec units), case index order: {key: (n_cases,)}."""
        if self.mode == "grid":
            shape = tuple(len(v) for _, v in self.axes)
            idx = np.indices(shape).reshape(len(shape), -1)  # C order: the last axis fastest
            return {k: np.asarray(v, dtype=object)[idx[i]] for i, (k, v) in enumerate(self.axes)}
        return {k: np.asarray([dict(c)[k] for c in self.case_list], dtype=object) for k in self.swept_keys}

    def cases(self) -> dict[str, np.ndarray]:
        """Every parameter of every case in SI: {parameter name: (n_cases,) array}.

        Parameters that no key gives take their defaults; spall parameters are absent
        (healthy gears, spalls=None) when no spall key is given.
        """
        n = self.n_cases
        cols: dict[str, np.ndarray] = {}
        written = dict(self.fixed)
        per_case = self.case_values()
        for k in list(written) + list(per_case):
            pname, factor, _ = _parse_key(k)
            vals = np.full(n, written[k], dtype=object) if k in written else per_case[k]
            p = _PARAMS.get(pname)
            if p is not None and p.kind == "str":
                cols[pname] = vals.astype(str)
            elif p is not None and p.kind == "int":
                cols[pname] = vals.astype(np.int64)
            else:
                cols[pname] = vals.astype(float) * factor
        has_spall = any(name.startswith("spall_") for name in cols)
        for name, default in _PARAM_DEFAULTS_SI.items():
            if name in cols or (name.startswith("spall_") and not has_spall):
                continue
            if default is None:
                continue
            kind = _PARAMS[name].kind
            # (np.full with dtype=str would truncate the strings to one character)
            cols[name] = np.asarray([default] * n, dtype=str if kind == "str" else (np.int64 if kind == "int" else float))
        if has_spall and "spall_length" not in cols:
            raise SweepSpecError("spall parameters are given but no spall length: add spall_length_mm")
        if "speed" not in cols:
            scen = cols["scenario"]
            if np.any(scen == "constant"):
                raise SweepSpecError("speed_kmh (or speed_ms) is required for constant-speed cases: give it in [fixed] or [grid]")
            cols["speed"] = np.full(n, _TRACTION_START_SPEED)
        return cols

    def _check_combinations(self) -> None:
        cols = self.cases()
        if "motor_torque" in cols and np.any(cols["scenario"] == "traction"):
            raise SweepSpecError("motor_torque_nm applies to scenario 'constant' only (a traction run follows the motor curve)")
        s = self.s
        durations = np.where(cols["scenario"] == "traction", s["traction_stable_s"] + s["traction_time_s"], s["duration_s"])
        if s["window_s"] is None and np.ptp(durations) > 0:
            raise SweepSpecError("[sweep] window_s is required when the cases' records differ in length (constant-speed and traction runs)")
        if s["window_s"] is not None:
            if s["window_s"] > float(np.min(durations)) + 1e-12:
                raise SweepSpecError(f"[sweep] window_s = {s['window_s']:g} s is longer than the simulated time {float(np.min(durations)):g} s")

    # -- the plan: chunks of cases that share the compiled program ----------------------------------
    def chunks(self) -> list[tuple[int, ...]]:
        """The chunks, in order: tuples of case indices of at most `chunk_size` cases.

        Cases that need different compiled programs (another scenario, track spectrum or
        spalled member) never share a chunk: the cases are grouped by those (in the order of
        their first case), each group cut into chunks in case order.
        """
        cols = self.cases()
        static = [p.name for p in _PARAMS.values() if p.static and p.name in cols]
        keys = list(zip(*(cols[name] for name in static))) if static else [()] * self.n_cases
        groups: dict[tuple, list[int]] = {}
        for i, key in enumerate(keys):
            groups.setdefault(tuple(key), []).append(i)
        size = self.s["chunk_size"]
        out = []
        for members in groups.values():
            out += [tuple(members[j : j + size]) for j in range(0, len(members), size)]
        return out


def _is_param_key(k: str) -> bool:
    try:
        _parse_key(k)
        return True
    except SweepSpecError:
        return False


def _check_settings(s: dict) -> None:
    if s["chunk_size"] < 1:
        raise SweepSpecError(f"[sweep] chunk_size must be >= 1, got {s['chunk_size']}")
    if s["solver"] not in ("diffrax", "scan"):
        raise SweepSpecError(f"[sweep] solver must be 'diffrax' or 'scan', got {s['solver']!r}")
    if not 1 <= s["spall_wheelset"] <= 4:
        raise SweepSpecError(f"[sweep] spall_wheelset must be 1..4, got {s['spall_wheelset']}")
    if s["points_per_mesh"] < 4:
        raise SweepSpecError(f"[sweep] points_per_mesh must be >= 4, got {s['points_per_mesh']}")
    for key in ("channels", "signals"):
        bad = [c for c in s[key] if c not in _CHANNELS]
        if bad:
            raise SweepSpecError(f"[sweep] {key}: unknown signal(s) {bad}; allowed: {list(_CHANNELS)}")
    if not s["channels"]:
        raise SweepSpecError("[sweep] channels is empty: give at least one signal to compute indicators of")
    if not s["indicators"]:
        raise SweepSpecError("[sweep] indicators is empty")
    bad = [c for c in s["indicators"] if c not in SWEEP_INDICATORS]
    if bad:
        raise SweepSpecError(f"[sweep] indicators: unknown {bad}; allowed: {sorted(SWEEP_INDICATORS)}")
    if not s["wheelsets"] or any(not 1 <= w <= 4 for w in s["wheelsets"]):
        raise SweepSpecError(f"[sweep] wheelsets must be a non-empty list of 1..4, got {list(s['wheelsets'])}")
    fs = s["sample_rate_hz"]
    if s["dt_s"] * fs > 1.0 + 1e-12:
        raise SweepSpecError(f"[sweep] sample_rate_hz {fs:g} exceeds the integration rate 1/dt_s = {1 / s['dt_s']:g} Hz")
    if s["window_s"] is not None and s["window_s"] > s["duration_s"] + 1e-12:
        raise SweepSpecError(f"[sweep] window_s = {s['window_s']:g} s is longer than duration_s = {s['duration_s']:g} s")
    if s["window_s"] is not None and round(s["window_s"] * fs) < 8:
        raise SweepSpecError(f"[sweep] window_s = {s['window_s']:g} s holds fewer than 8 samples at {fs:g} Hz")
    if s["highpass_hz"] is not None and not s["highpass_hz"] < fs / 2:
        raise SweepSpecError(f"[sweep] highpass_hz must be below the Nyquist frequency {fs / 2:g} Hz, got {s['highpass_hz']:g}")
    if s["highpass_order"] < 1:
        raise SweepSpecError(f"[sweep] highpass_order must be >= 1, got {s['highpass_order']}")
    if s["signal_rate_hz"] is not None:
        ratio = fs / s["signal_rate_hz"]
        if ratio < 1 - 1e-9 or abs(ratio - round(ratio)) > 1e-9:
            raise SweepSpecError(
                f"[sweep] signal_rate_hz = {s['signal_rate_hz']:g} must divide sample_rate_hz = {fs:g} (a whole decimation factor)"
            )


def load_sweep_spec(path: str | os.PathLike, overrides: Mapping | None = None) -> SweepSpec:
    """Read and validate a TOML sweep spec; `overrides` (same layout) replace or add entries."""
    path = pathlib.Path(path)
    if path.suffix.lower() in (".yaml", ".yml"):
        raise SweepSpecError(f"{path}: YAML specs are not supported (no YAML parser installed); write the spec in TOML")
    try:
        text = path.read_text()
    except OSError as e:
        raise SweepSpecError(f"cannot read the spec {path}: {e.strerror}") from None
    try:
        d = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise SweepSpecError(f"{path}: not valid TOML: {e}") from None
    if overrides:
        d = merge_spec(d, overrides)
    return SweepSpec.from_dict(d, source=text)


def merge_spec(d: Mapping, overrides: Mapping) -> dict:
    """d with the tables of `overrides` merged in (entries replace; a [grid] replaces [[case]])."""
    out = {k: (dict(v) if isinstance(v, Mapping) else v) for k, v in d.items()}
    for section, table in overrides.items():
        if section == "grid":
            out.pop("case", None)
        if isinstance(table, Mapping):
            out.setdefault(section, {})
            out[section].update(table)
        else:
            out[section] = table
    return out


# ---- the simulator adapter: the only code that knows simulate's API ---------------------------------
@functools.lru_cache(maxsize=None)
def _simulator_status_meanings() -> dict[int, str]:
    """The simulator's negative status codes -> meaning, read from its STATUS_MEANING text."""
    import re

    from ...simulation import _simulate

    text = getattr(_simulate, "STATUS_MEANING", "")
    return {int(c): m.strip() for c, m in re.findall(r"(-\d+):\s*([^;]+)", text)}


@functools.lru_cache(maxsize=None)
def _simulator_defaults() -> dict[str, Any]:
    """The defaults of `simulate` for the settings that mirror its arguments."""
    import inspect

    from ...simulation._simulate import simulate

    par = inspect.signature(simulate).parameters
    return {
        "sample_rate_hz": float(par["sample_rate"].default),
        "dt_s": float(par["dt"].default),
        "solver": str(par["solver"].default),
        "points_per_mesh": int(par["points_per_mesh"].default),
    }


def _build_inputs(s: dict, cols: Mapping[str, np.ndarray], static: Mapping[str, str], swept: frozenset = frozenset()):
    """(vehicle, scenario, spalls, track name) for a batch of cases in SI columns (B,).

    Speed and the spall sizes always carry the batch axis (so every sweep is a batch);
    a vehicle leaf only when it is swept (in `swept`): a fixed one stays a scalar, shared
    by the batch, which keeps the vehicle's matrices one product for all cases.
    """
    from ...vehicle._scenario import ConstantSpeed, TractionRun
    from ...gear._spall import Spall
    from ...vehicle._vehicle import Vehicle

    vehicle = Vehicle()
    vpaths = [k for k in cols if k.startswith(_VEHICLE_PREFIX)]
    if vpaths:

        def where(v):
            out = []
            for k in vpaths:
                obj = v
                for part in k[len(_VEHICLE_PREFIX) :].split("."):
                    obj = getattr(obj, part)
                out.append(obj)
            return out

        # a swept leaf has the batch axis in every chunk (even one whose values happen to be
        # equal), so one compiled program serves the sweep
        vals = [jnp.asarray(cols[k], dtype=float) if k in swept else jnp.asarray(float(cols[k][0])) for k in vpaths]
        vehicle = eqx.tree_at(where, vehicle, vals)
    speed = jnp.asarray(cols["speed"], dtype=float)
    if static.get("scenario", "constant") == "traction":
        kw = dict(stable_time=s["traction_stable_s"], traction_time=s["traction_time_s"])
        if s["traction_ramp_s"] is not None:
            kw["ramp_time"] = s["traction_ramp_s"]
        scenario = TractionRun(start_speed=speed, **kw)
    else:
        torque = None if "motor_torque" not in cols else jnp.asarray(cols["motor_torque"], dtype=float)
        scenario = ConstantSpeed(speed=speed, time=s["duration_s"], motor_torque_set=torque)
    spalls = None
    if "spall_length" in cols:
        spalls = Spall(
            jnp.asarray(cols["spall_length"], dtype=float),
            jnp.asarray(cols["spall_width"], dtype=float),
            jnp.asarray(cols["spall_depth"], dtype=float),
            None if "spall_position" not in cols else jnp.asarray(cols["spall_position"], dtype=float),
            jnp.asarray(cols["spall_tooth"]),
            static.get("spall_on", "pinion"),
        )
    return vehicle, scenario, spalls, static.get("track", "none")


def _validate_batch(s: dict, cols, static, swept) -> None:
    """Run the simulator's own input checks on a batch of cases (raises ValueError)."""
    from ...simulation import _simulate
    from ...vehicle._vehicle import check_vehicle

    vehicle, scenario, spalls, track = _build_inputs(s, cols, static, swept)
    check_vehicle(vehicle)
    check = getattr(_simulate, "_validate", None)
    if check is not None:
        check(vehicle, scenario, spalls, s["sample_rate_hz"], s["dt_s"], track)


def _track_extent(s: dict, cols, static, swept) -> tuple[float, float]:
    """(length, start) of the track profiles of a sweep: one extent for all its cases.

    The same formula as `simulate` uses for one case, with the sweep's fastest case, so a
    seed gives the same profile in every chunk (and in a sweep that differs only in other
    cases with the same speeds and durations).
    """
    from ...simulation import _simulate

    vehicle, scenario, _, _ = _build_inputs(s, cols, static, swept)
    v_max = float(_simulate.max_speed_bound(vehicle, scenario))
    reach = 8.0 + float(jnp.max(jnp.abs(vehicle.wheelset_positions)))
    return v_max * scenario.duration + 2 * reach + 200.0, -reach - 100.0


def _simulate_batch(s: dict, cols, static, swept, extent) -> tuple[dict[str, np.ndarray], np.ndarray, float]:
    """Simulate a batch of B cases: ({signal: (B, time, 4)}, status (B,), output rate Hz)."""
    from ...simulation._simulate import SIGNALS, simulate
    from ...track._track import sample_track

    vehicle, scenario, spalls, track = _build_inputs(s, cols, static, swept)
    profile = None
    if track != "none":
        length, start = extent
        keys = jax.vmap(jax.random.PRNGKey)(jnp.asarray(cols["seed"]))
        profile = jax.vmap(lambda k: sample_track(track, k, length, start=start))(keys)
    ds = simulate(
        vehicle,
        scenario,
        spalls,
        track=profile,
        sample_rate=s["sample_rate_hz"],
        dt=s["dt_s"],
        spall_wheelset=s["spall_wheelset"] - 1,
        points_per_mesh=s["points_per_mesh"],
        solver=s["solver"],
        progress=False,
    )
    names = set(s["channels"]) | set(s["signals"])
    missing = names - set(SIGNALS)
    if missing:
        raise RuntimeError(f"the simulator no longer provides {sorted(missing)}")
    sig = {n: ds[n].transpose("case", "time", "wheelset").values for n in names}
    return sig, ds["status"].values.astype(np.int64), float(ds.attrs["sample_rate_hz"])


# ---- the numerical core of a chunk (pure JAX) -------------------------------------------------------
@functools.lru_cache(maxsize=None)
def _analysis_program(indicators: tuple[str, ...], window: int):
    """A jitted (x (B, C, W, T), filter | None) -> (indicators (B, I, C, W), finite (B,)).

    The filter runs over the whole record (its end transients stay outside the window),
    then the indicators reduce over the last `window` samples. `finite` is False for a
    case with any non-finite sample of any channel (a blown-up integration).
    """

    def analyse(x, filt):
        finite = jnp.all(jnp.isfinite(x), axis=(1, 2, 3))
        y = x if filt is None else filt(x)
        w = y[..., y.shape[-1] - window :]
        return jnp.stack([SWEEP_INDICATORS[name](w) for name in indicators], axis=1), finite

    return eqx.filter_jit(analyse)


@functools.lru_cache(maxsize=None)
def _window_program(window: int, stride: int):
    """A jitted x (..., T) -> (the last `window` samples every `stride`-th, ending on the last; finite (B,))."""

    def take(x):
        w = x[..., x.shape[-1] - window :]
        w = jnp.flip(jnp.flip(w, axis=-1)[..., ::stride], axis=-1)
        return w, jnp.all(jnp.isfinite(x), axis=tuple(range(1, x.ndim)))

    return jax.jit(take)


def _status_message(code: int) -> str:
    """A sentence for a status code: the sweep's own, the simulator's, or diffrax's."""
    if code == STATUS_OK:
        return ""
    if code == STATUS_NONFINITE:
        return "status -1: non-finite state or signals (the integration blew up)"
    if code == STATUS_PENDING:
        return "not computed yet"
    if code == STATUS_INVALID:
        return "invalid input"
    if code < 0:
        meaning = _simulator_status_meanings()
        return f"status {code}: {meaning.get(code, 'simulator status (see railgear_jax._simulate.STATUS_MEANING)')}"
    try:
        import diffrax

        msg = diffrax.RESULTS._index_to_message[code]
    except Exception:  # noqa: BLE001 - an unknown code still gets a message
        msg = "unknown solver status"
    return f"solver status {code}: {msg}"


class _Plan:
    """What a run needs beyond the spec: SI columns, chunks, invalid cases, track extent."""

    def __init__(self, spec: SweepSpec, validate: bool = True):
        self.spec = spec
        self.s = spec.s
        self.cols = spec.cases()
        self.chunks = spec.chunks()
        self.static_names = [p.name for p in _PARAMS.values() if p.static and p.name in self.cols]
        self.swept = frozenset(k for k in spec.swept_keys if k.startswith(_VEHICLE_PREFIX))
        self.invalid: dict[int, str] = {}
        self.extent: dict[tuple, tuple[float, float]] = {}
        groups: dict[tuple, list[int]] = {}
        for i in range(spec.n_cases):
            groups.setdefault(self.group_of(i), []).append(i)
        for key, members in (groups.items() if validate else ()):
            static = dict(key)
            self._find_invalid(members, static)
            valid = [i for i in members if i not in self.invalid]
            if valid and static.get("track", "none") != "none":
                self.extent[key] = _track_extent(self.s, self.take(valid), static, self.swept)

    def group_of(self, i: int) -> tuple:
        return tuple(self.static_of(i).items())

    def static_of(self, i: int) -> dict[str, str]:
        return {name: str(self.cols[name][i]) for name in self.static_names}

    def take(self, idx) -> dict[str, np.ndarray]:
        idx = np.asarray(idx, dtype=int)
        return {k: v[idx] for k, v in self.cols.items()}

    def _find_invalid(self, members: list[int], static) -> None:
        # One vectorised check of the whole group; bisect only where it fails, so that the
        # few invalid combinations of a grid are named (and skipped) at O(k log n) checks.
        try:
            _validate_batch(self.s, self.take(members), static, self.swept)
        except ValueError as e:
            if len(members) == 1:
                self.invalid[members[0]] = f"invalid input: {e}"
                return
            half = len(members) // 2
            self._find_invalid(members[:half], static)
            self._find_invalid(members[half:], static)


def _compute_chunk(plan: _Plan, chunk_id: int, cases: tuple[int, ...]):
    """Simulate and analyse one chunk; an xarray.Dataset over its cases (dim "case")."""
    import xarray as xr

    s = plan.s
    size = s["chunk_size"]
    n = len(cases)
    valid = [i for i in cases if i not in plan.invalid]
    fs = s["sample_rate_hz"]
    window = int(round((s["window_s"] if s["window_s"] is not None else _record_s(plan, cases[0])) * fs))
    stride = int(round(fs / (s["signal_rate_hz"] or fs)))
    n_sig = len(range(0, window, stride))
    C, W, I = len(s["channels"]), len(s["wheelsets"]), len(s["indicators"])
    ind = np.full((n, I, C, W), np.nan)
    sigs = {name: np.full((n, n_sig, W), np.nan) for name in s["signals"]}
    status = np.full(n, STATUS_INVALID, dtype=np.int64)
    message = np.array([plan.invalid.get(i, "") for i in cases], dtype=object)
    if valid:
        # pad with copies of the last valid case: every chunk has `size` lanes, so one
        # compiled program serves the whole sweep; invalid cases are replaced the same way
        lanes = [i if i in valid else valid[-1] for i in cases] + [valid[-1]] * (size - n)
        static = plan.static_of(valid[0])
        try:
            out, st, fs_out = _simulate_batch(s, plan.take(lanes), static, plan.swept, plan.extent.get(plan.group_of(valid[0])))
        except ValueError as e:
            # the checks of _Plan should have caught this; record it rather than lose the sweep
            out, st, fs_out = None, None, fs
            for j, i in enumerate(cases):
                if i in valid:
                    message[j] = f"invalid input (chunk {chunk_id} refused by the simulator): {e}"
        if out is not None:
            wi = np.asarray(s["wheelsets"]) - 1
            x = np.stack([out[c][:, :, wi] for c in s["channels"]], axis=1)  # (B, C, T, W)
            x = np.moveaxis(x, 2, -1)  # (B, C, W, T)
            filt = None
            if s["highpass_hz"] is not None:
                filt = ButterworthFilter(s["highpass_order"], s["highpass_hz"], fs_out, btype="highpass")
            ind_all, finite = _analysis_program(tuple(s["indicators"]), window)(jnp.asarray(x), filt)
            stored = {}
            if s["signals"]:
                y = np.moveaxis(np.stack([out[c][:, :, wi] for c in s["signals"]], axis=1), 2, -1)  # (B, S, W, T)
                raw, fin2 = _window_program(window, stride)(jnp.asarray(y))
                finite = jnp.logical_and(finite, fin2)
                stored = {c: np.moveaxis(np.asarray(raw[:, k]), -1, 1) for k, c in enumerate(s["signals"])}
            ind_all, finite = np.asarray(ind_all), np.asarray(finite)
            for j, i in enumerate(cases):
                if i not in valid:
                    continue
                code = int(st[j]) if st[j] != 0 else (STATUS_OK if finite[j] else STATUS_NONFINITE)
                status[j] = code
                message[j] = _status_message(code)
                if code == STATUS_OK:
                    ind[j] = ind_all[j]
                    for c in s["signals"]:
                        sigs[c][j] = stored[c][j]
    data = {}
    for k, name in enumerate(s["indicators"]):
        unit = {c: _INDICATOR_UNITS[name].format(u=_CHANNEL_UNITS[c]) for c in s["channels"]}
        data[name] = xr.Variable(
            ("case", "channel", "wheelset"),
            ind[:, k],
            attrs={"long_name": f"{name} over the last {window / fs:g} s" + (f" after a {s['highpass_hz']:g} Hz high-pass" if s["highpass_hz"] else ""), "units_by_channel": json.dumps(unit)},
        )
    for c in s["signals"]:
        data[c] = xr.Variable(("case", "signal_time", "wheelset"), sigs[c], attrs={"units": _CHANNEL_UNITS[c]})
    data["status"] = xr.Variable(("case",), status, attrs={"meaning": _STATUS_DOC})
    data["message"] = xr.Variable(("case",), message.astype(str))
    data["chunk"] = xr.Variable(("case",), np.full(n, chunk_id, dtype=np.int64))
    coords = {
        "case": ("case", np.asarray(cases, dtype=np.int64)),
        "channel": ("channel", np.asarray(s["channels"], dtype=str)),
        "wheelset": ("wheelset", np.asarray(s["wheelsets"], dtype=np.int64)),
    }
    if s["signals"]:
        coords["signal_time"] = ("signal_time", (np.arange(n_sig) * stride - (n_sig - 1) * stride) / fs, {"units": "s", "long_name": "time from the end of the record"})
    return xr.Dataset(data, coords=coords)


_STATUS_DOC = (
    "0 ok; >0 diffrax RESULTS code; -1 non-finite (blew up); other negative codes of simulate as in "
    "railgear_jax._simulate.STATUS_MEANING (-2: steady state not found); -10 invalid input; -11 not computed"
)


def _record_s(plan: _Plan, i: int) -> float:
    s = plan.s
    if plan.cols["scenario"][i] == "traction":
        return s["traction_stable_s"] + s["traction_time_s"]
    return s["duration_s"]


# ---- the store ------------------------------------------------------------------------------------
def _now() -> str:
    return _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="milliseconds")


def _atomic_write_bytes(path: pathlib.Path, data: bytes) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with open(tmp, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def _atomic_write_netcdf(path: pathlib.Path, ds) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    ds.to_netcdf(tmp, engine="h5netcdf")
    fd = os.open(tmp, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)
    os.replace(tmp, path)


class _Store:
    """The store directory: manifest, log, chunk files, lock."""

    def __init__(self, root: str | os.PathLike):
        self.root = pathlib.Path(root)
        self.manifest_path = self.root / "manifest.json"
        self.log_path = self.root / "log.jsonl"
        self.chunk_dir = self.root / "chunks"
        self.lock_path = self.root / ".lock"

    def chunk_path(self, chunk_id: int) -> pathlib.Path:
        return self.chunk_dir / f"chunk_{chunk_id:06d}.nc"

    def read_manifest(self) -> dict | None:
        if not self.manifest_path.exists():
            return None
        try:
            m = json.loads(self.manifest_path.read_text())
        except (OSError, json.JSONDecodeError) as e:
            raise SweepStoreError(f"{self.manifest_path} is unreadable ({e}); it is written atomically, so this is not a crash left-over") from None
        if m.get("format") != FORMAT:
            raise SweepStoreError(f"{self.root} is not a {FORMAT} store (format {m.get('format')!r})")
        return m

    def write_manifest(self, m: dict) -> None:
        _atomic_write_bytes(self.manifest_path, json.dumps(m, indent=1).encode())

    def log(self, event: str, **fields) -> None:
        line = json.dumps({"time": _now(), "event": event, "pid": os.getpid(), **fields})
        with open(self.log_path, "a") as f:
            f.write(line + "\n")
            f.flush()
            os.fsync(f.fileno())

    def acquire(self) -> None:
        self.root.mkdir(parents=True, exist_ok=True)
        for _ in range(2):
            try:
                fd = os.open(self.lock_path, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
            except FileExistsError:
                try:
                    pid = int(self.lock_path.read_text().split()[0])
                except (OSError, ValueError, IndexError):
                    pid = None
                if pid is not None and pid != os.getpid() and _alive(pid):
                    raise SweepStoreError(f"{self.root} is in use by process {pid} (lock {self.lock_path})") from None
                self.lock_path.unlink(missing_ok=True)  # stale: its process is gone
                continue
            with os.fdopen(fd, "w") as f:
                f.write(f"{os.getpid()} {socket.gethostname()} {_now()}\n")
            return
        raise SweepStoreError(f"cannot take the lock {self.lock_path}")

    def release(self) -> None:
        try:
            if self.lock_path.read_text().split()[0] == str(os.getpid()):
                self.lock_path.unlink()
        except (OSError, IndexError):
            pass

    def events(self) -> list[dict]:
        """The log's events (a torn last line from a kill is skipped)."""
        out = []
        if self.log_path.exists():
            for line in self.log_path.read_text().splitlines():
                try:
                    out.append(json.loads(line))
                except json.JSONDecodeError:
                    pass
        return out


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


class _Interrupts:
    """SIGINT/SIGTERM raise KeyboardInterrupt, but never inside a `critical()` section.

    Writing a chunk (file, log line, manifest) is short; a signal that arrives during it
    is held until the section ends, so the store never records half of a chunk.
    """

    def __init__(self):
        self.pending: int | None = None
        self.depth = 0
        self.previous = {}

    def __enter__(self):
        if threading.current_thread() is threading.main_thread():
            for sig in (_signal.SIGINT, _signal.SIGTERM):
                self.previous[sig] = _signal.signal(sig, self._handler)
        return self

    def __exit__(self, *exc):
        for sig, h in self.previous.items():
            _signal.signal(sig, h)
        return False

    def _handler(self, signum, frame):
        if self.depth > 0:
            self.pending = signum
            return
        raise SweepInterrupted(signum)

    def critical(self):
        outer = self

        class _C:
            def __enter__(self):
                outer.depth += 1

            def __exit__(self, *exc):
                outer.depth -= 1
                if outer.depth == 0 and outer.pending is not None and exc[0] is None:
                    signum, outer.pending = outer.pending, None
                    raise SweepInterrupted(signum)
                return False

        return _C()


class SweepInterrupted(KeyboardInterrupt):
    """Raised by run_sweep on SIGINT/SIGTERM; `signum` is the signal."""

    def __init__(self, signum: int):
        super().__init__(f"interrupted by signal {signum}")
        self.signum = signum


@dataclasses.dataclass
class SweepReport:
    """What one `run_sweep` call did.

    Attributes:
        store: the store directory.
        n_cases, n_chunks: of the whole sweep.
        computed: chunks computed by this call; adopted: chunk files found complete but not
        yet in the manifest (entered without recomputing); skipped: chunks already done.
        n_failed: cases with status != 0 in the store (after this call).
        wall_s: wall time of this call, s; complete: every chunk is done.
    """

    store: pathlib.Path
    n_cases: int
    n_chunks: int
    computed: list[int]
    adopted: list[int]
    skipped: list[int]
    n_failed: int
    wall_s: float
    complete: bool
    cases_computed: int = 0

    @property
    def cases_per_hour(self) -> float:
        """Cases computed per hour of wall time by this call (compilation included)."""
        return float("nan") if self.wall_s <= 0 or self.cases_computed == 0 else self.cases_computed * 3600.0 / self.wall_s


def _fmt_s(t: float) -> str:
    if not math.isfinite(t):
        return "?"
    t = int(round(t))
    return f"{t // 3600}h{t % 3600 // 60:02d}m{t % 60:02d}s" if t >= 3600 else f"{t // 60}m{t % 60:02d}s"


def _as_spec(spec) -> SweepSpec:
    if isinstance(spec, SweepSpec):
        return spec
    if isinstance(spec, Mapping):
        return SweepSpec.from_dict(spec)
    return load_sweep_spec(spec)


def run_sweep(
    spec: SweepSpec | Mapping | str | os.PathLike,
    store: str | os.PathLike,
    *,
    progress: bool = True,
    max_chunks: int | None = None,
) -> SweepReport:
    """Run (or resume) a sweep into `store`, writing each chunk as it completes.

    Args:
        spec: a `SweepSpec`, a parsed spec dict, or the path of a TOML spec.
        store: the store directory (created if absent). A store made by another spec is
            refused (SweepStoreError): the results would not belong together.
        progress: print cases done / total, rate and ETA on stderr after each chunk.
        max_chunks: stop after computing this many chunks (None: all).

    Returns:
        A `SweepReport`. Read the results with `open_sweep(store)`.

    Raises:
        SweepInterrupted (a KeyboardInterrupt) on SIGINT/SIGTERM, after recording every
        chunk completed so far; a restart with the same spec resumes from there.
    """
    spec = _as_spec(spec)
    st = _Store(store)
    t_start = time.perf_counter()
    if st.root.exists() and any(st.root.iterdir()) and not st.manifest_path.exists():
        raise SweepStoreError(f"{st.root} exists and is not a sweep store (no manifest.json); choose an empty or new directory")
    st.acquire()
    try:
        with _Interrupts() as intr:
            return _run_locked(spec, st, intr, progress, max_chunks, t_start)
    finally:
        st.release()


def _run_locked(spec: SweepSpec, st: _Store, intr: _Interrupts, progress: bool, max_chunks, t_start) -> SweepReport:
    chunks = spec.chunks()
    m = st.read_manifest()
    if m is not None and m["spec_hash"] != spec.hash:
        raise SweepStoreError(
            f"{st.root} holds results of another sweep spec (hash {m['spec_hash'][:12]}..., this spec {spec.hash[:12]}...); "
            "the results would not belong together: use another --out directory, or delete this store"
        )
    if m is None:
        m = {
            "format": FORMAT,
            "spec_hash": spec.hash,
            "spec": spec.canonical(),
            "spec_source": spec.source,
            "name": spec.s["name"],
            "n_cases": spec.n_cases,
            "n_chunks": len(chunks),
            "chunk_size": spec.s["chunk_size"],
            "chunk_cases": [list(c) for c in chunks],
            "created": _now(),
            "chunks": {},
        }
        st.chunk_dir.mkdir(parents=True, exist_ok=True)
        st.write_manifest(m)
    st.chunk_dir.mkdir(parents=True, exist_ok=True)
    for tmp in [*st.chunk_dir.glob(".*.tmp"), *st.root.glob(".*.tmp")]:  # a kill mid-write leaves only these
        tmp.unlink(missing_ok=True)
    done = {int(k) for k in m["chunks"]}
    adopted = []
    for cid in range(len(chunks)):
        p = st.chunk_path(cid)
        if cid not in done and p.exists() and _chunk_file_ok(p, spec.hash, chunks[cid]):
            with intr.critical():
                m["chunks"][str(cid)] = {"file": p.name, "n_failed": _chunk_failed(p), "adopted": True, "finished": _now()}
                st.write_manifest(m)
                st.log("chunk_adopted", chunk=cid)
            done.add(cid)
            adopted.append(cid)
    skipped = sorted(done - set(adopted))
    pending = [c for c in range(len(chunks)) if c not in done]
    st.log("run_start", n_chunks=len(chunks), n_done=len(done), n_pending=len(pending), spec_hash=spec.hash)
    total = spec.n_cases
    cases_done = sum(len(chunks[c]) for c in done)
    computed, n_cases_run = [], 0
    t_loop = time.perf_counter()
    t_first = None
    try:
        plan = _Plan(spec, validate=bool(pending))
        if plan.invalid and progress:
            first = min(plan.invalid)
            print(
                f"railgear sweep: {len(plan.invalid)} case(s) are invalid and are recorded with status {STATUS_INVALID}; "
                f"first, case {first}: {plan.invalid[first]}",
                file=sys.stderr,
            )
        for cid in pending:
            if max_chunks is not None and len(computed) >= max_chunks:
                break
            t0 = time.perf_counter()
            ds = _compute_chunk(plan, cid, chunks[cid])
            wall = time.perf_counter() - t0
            ds.attrs.update(spec_hash=spec.hash, chunk=cid, wall_s=wall, finished=_now(), format=FORMAT)
            n_failed = int(np.sum(ds["status"].values != STATUS_OK))
            with intr.critical():
                _atomic_write_netcdf(st.chunk_path(cid), ds)
                st.log("chunk_done", chunk=cid, cases=[int(chunks[cid][0]), int(chunks[cid][-1])], n=len(chunks[cid]), n_failed=n_failed, wall_s=round(wall, 4))
                m["chunks"][str(cid)] = {"file": st.chunk_path(cid).name, "n_failed": n_failed, "wall_s": wall, "finished": _now()}
                st.write_manifest(m)
            computed.append(cid)
            n_cases_run += len(chunks[cid])
            cases_done += len(chunks[cid])
            if t_first is None:
                t_first = time.perf_counter()  # rates after the first chunk leave out compilation
            if progress:
                el = time.perf_counter() - t_loop
                later = n_cases_run - len(chunks[computed[0]])
                rate = later / (time.perf_counter() - t_first) if later > 0 else n_cases_run / el
                eta = (total - cases_done) / rate if rate > 0 else float("inf")
                failed = sum(v.get("n_failed", 0) for v in m["chunks"].values())
                print(
                    f"railgear sweep: {cases_done}/{total} cases ({len(m['chunks'])}/{len(chunks)} chunks), "
                    f"{rate * 3600:.0f} cases/h, elapsed {_fmt_s(el)}, ETA {_fmt_s(eta)}, failed {failed}",
                    file=sys.stderr,
                    flush=True,
                )
    except SweepInterrupted as e:
        st.log("interrupted", signal=e.signum, n_done=len(m["chunks"]))
        if progress:
            print(f"railgear sweep: interrupted (signal {e.signum}) with {len(m['chunks'])}/{len(chunks)} chunks stored; run again to resume", file=sys.stderr)
        raise
    complete = len(m["chunks"]) == len(chunks)
    if complete and (computed or adopted or not (st.root / "sweep.nc").exists()):
        with intr.critical():
            _atomic_write_netcdf(st.root / "sweep.nc", open_sweep(st.root))
            st.log("complete", n_cases=total)
    wall = time.perf_counter() - t_start
    rep = SweepReport(
        store=st.root,
        n_cases=total,
        n_chunks=len(chunks),
        computed=computed,
        adopted=adopted,
        skipped=skipped,
        n_failed=sum(v.get("n_failed", 0) for v in m["chunks"].values()),
        wall_s=wall,
        complete=complete,
        cases_computed=n_cases_run,
    )
    return rep


def _chunk_file_ok(path: pathlib.Path, spec_hash: str, cases) -> bool:
    import xarray as xr

    try:
        with xr.open_dataset(path, engine="h5netcdf") as ds:
            return ds.attrs.get("spec_hash") == spec_hash and list(ds["case"].values) == list(cases)
    except Exception:  # noqa: BLE001 - an unreadable file is recomputed
        return False


def _chunk_failed(path: pathlib.Path) -> int:
    import xarray as xr

    with xr.open_dataset(path, engine="h5netcdf") as ds:
        return int(np.sum(ds["status"].values != STATUS_OK))


# ---- reading a store ------------------------------------------------------------------------------
def open_sweep(store: str | os.PathLike):
    """The sweep's labelled dataset, assembled from the completed chunks of `store`.

    A grid has one dimension per swept key, named and valued as in the spec (e.g.
    ``spall_length_mm``, ``speed_kmh``, ``vehicle.kzp``), with the SI value as a second
    coordinate along it (``spall_length`` in m); a list has a ``case`` dimension with one
    coordinate per key. Variables: one per indicator, dims (*sweep dims, channel,
    wheelset); ``status`` and ``message`` per case; one variable per stored signal, named
    as the signal (e.g. ``gearbox_acc_z``, dims (*sweep dims, signal_time, wheelset), the
    unfiltered window, signal_time counted back from the end of the record); ``case_index`` (the stable case index)
    and ``chunk``. Cases not computed yet have status -11 (STATUS_PENDING) and NaN values; attrs carry the
    spec hash, the spec (JSON) and whether the sweep is complete.
    """
    import xarray as xr

    st = _Store(store)
    m = st.read_manifest()
    if m is None:
        raise SweepStoreError(f"{st.root} is not a sweep store (no manifest.json)")
    spec = SweepSpec.from_dict(_spec_dict_from_canonical(m["spec"]))
    n = m["n_cases"]
    parts = []
    for cid in sorted(int(k) for k in m["chunks"]):
        with xr.open_dataset(st.chunk_path(cid), engine="h5netcdf") as ds:
            parts.append(ds.load())
    s = spec.s
    fs = s["sample_rate_hz"]
    # template for the not-yet-computed cases
    full = {}
    if parts:
        ref = parts[0]
        for name, var in ref.data_vars.items():
            shape = (n,) + var.shape[1:]
            if name == "status":
                arr = np.full(shape, STATUS_PENDING, dtype=np.int64)
            elif name == "chunk":
                arr = np.full(shape, -1, dtype=np.int64)
            elif name == "message":
                arr = np.full(shape, _status_message(STATUS_PENDING), dtype=object)
            else:
                arr = np.full(shape, np.nan)
            for p in parts:
                arr[p["case"].values] = p[name].values
            full[name] = (var.dims, arr, var.attrs)
        coords = {k: ref.coords[k] for k in ref.coords if k != "case"}
    else:
        full["status"] = (("case",), np.full(n, STATUS_PENDING, dtype=np.int64), {"meaning": _STATUS_DOC})
        full["message"] = (("case",), np.full(n, _status_message(STATUS_PENDING), dtype=object), {})
        coords = {}
    full["message"] = (full["message"][0], np.asarray(full["message"][1], dtype=str), full["message"][2])
    full["case_index"] = (("case",), np.arange(n, dtype=np.int64), {"long_name": "stable case index"})
    values = spec.case_values()
    cols = spec.cases()
    if spec.mode == "grid":
        shape = tuple(len(v) for _, v in spec.axes)
        dims = tuple(k for k, _ in spec.axes)
        data = {}
        for name, (vdims, arr, attrs) in full.items():
            data[name] = (dims + tuple(vdims[1:]), arr.reshape(shape + arr.shape[1:]), attrs)
        for k, vals in spec.axes:
            pname, factor, unit = _parse_key(k)
            coords[k] = (k, np.asarray(vals), {"units": unit} if unit else {})
            if pname != k:
                si = np.asarray(vals, dtype=float) * factor
                coords[pname] = (k, si, {"units": _PARAMS[pname].unit})
        ds = xr.Dataset(data, coords=coords)
    else:
        ds = xr.Dataset(full, coords=coords)
        ds = ds.assign_coords(case=np.arange(n))
        for k in spec.swept_keys:
            pname, factor, unit = _parse_key(k)
            ds = ds.assign_coords({k: ("case", np.asarray(list(values[k])), {"units": unit} if unit else {})})
            if pname != k:
                ds = ds.assign_coords({pname: ("case", cols[pname], {"units": _PARAMS[pname].unit})})
    for k, v in spec.fixed:
        ds.attrs[f"fixed.{k}"] = v
    ds.attrs.update(
        format=FORMAT,
        spec_hash=m["spec_hash"],
        spec=json.dumps(m["spec"]),
        complete=int(len(m["chunks"]) == m["n_chunks"]),
        n_cases=n,
        n_done=int(sum(len(m["chunk_cases"][int(c)]) for c in m["chunks"])),
        sample_rate_hz=fs,
        window_s=s["window_s"] if s["window_s"] is not None else s["duration_s"],
        highpass_hz=s["highpass_hz"] if s["highpass_hz"] is not None else 0.0,
        status_meaning=_STATUS_DOC,
    )
    return ds


def _spec_dict_from_canonical(c: dict) -> dict:
    d = {"sweep": {k: v for k, v in c["settings"].items() if v is not None}}
    if c["fixed"]:
        d["fixed"] = dict(c["fixed"])
    if c["mode"] == "grid":
        d["grid"] = {k: v for k, v in c["grid"]}
    else:
        d["case"] = c["cases"]
    return d


def _toml_value(text: str):
    """A CLI value in TOML syntax (4, 4.5, "fra6", [1, 2]); a bare word is a string."""
    try:
        return tomllib.loads(f"x = {text}")["x"]
    except tomllib.TOMLDecodeError:
        return text.strip()


def spec_from_flags(grid: Sequence[str] = (), fixed: Sequence[str] = (), settings: Sequence[str] = ()) -> dict:
    """A spec dict from CLI "KEY=VALUE" strings: --set (settings), --fixed, --grid KEY=V1,V2,..."""

    def split(item: str, what: str):
        if "=" not in item:
            raise SweepSpecError(f"{what} {item!r}: expected KEY=VALUE")
        k, v = item.split("=", 1)
        return k.strip(), v.strip()

    out: dict[str, dict] = {}
    for item in settings:
        k, v = split(item, "--set")
        out.setdefault("sweep", {})[k] = _toml_value(v)
    for item in fixed:
        k, v = split(item, "--fixed")
        out.setdefault("fixed", {})[k] = _toml_value(v)
    for item in grid:
        k, v = split(item, "--grid")
        vals = _toml_value(v) if v.startswith("[") else [_toml_value(p) for p in v.split(",") if p.strip()]
        out.setdefault("grid", {})[k] = vals if isinstance(vals, list) else [vals]
    return out

