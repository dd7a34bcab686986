"""The sweep spec: parameters, settings, validation, and lazy enumeration of cases and chunks.

Nothing here simulates; the number of cases is counted from the spec (a product of axis
lengths) and a case's values are computed from its index, so a spec of any size is checked
without materialising its cases, and a chunk's cases are enumerated on demand.
"""

from __future__ import annotations

import dataclasses
import difflib
import functools
import hashlib
import json
import math
import sys
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ...signal._registry import INDICATORS as _INDICATORS
from ...signal._registry import PAPER_INDICATORS
from ...simulation._signals import SIGNALS as _SIGNALS
from ...track._spectra import TRACK_SPECTRA as _TRACK_SPECTRA
from ...vehicle import _scenario as _scenario_module  # noqa: F401 - fills SCENARIOS

# The registries' names, read from the live registries.
CHANNEL_UNITS = {n: s.unit for n, s in _SIGNALS.items() if s.per_wheelset}
INDICATOR_NAMES = tuple(_INDICATORS)
TRACK_SPECTRUM_NAMES = tuple(_TRACK_SPECTRA)
ScenarioFacts = Any
SCENARIO_FACTS: dict[str, Any] = {}


def registered(module: str, registry: str, builtin) -> tuple[str, ...]:
    return tuple(getattr(sys.modules[module], registry))


def vehicle_leaf_paths() -> tuple[str, ...]:
    from ...vehicle._vehicle import Vehicle

    return Vehicle().leaf_paths()


from ..._defaults import DTYPES, MIN_POINTS_PER_MESH, SOLVERS, TRACTION_STABLE_TIME, TRACTION_TIME
from .._toml import flatten_table

__all__ = ["DEFAULT_MAX_CASES", "FORMAT", "MIN_WINDOW_SAMPLES", "SweepSpec", "SweepSpecError"]

#: Store and spec format; part of the spec hash, so a store of another format is refused.
FORMAT = "railgear-sweep/2"

#: Largest number of cases a spec may describe unless it raises [sweep] max_cases.
DEFAULT_MAX_CASES = 1_000_000

#: Fewest samples an indicator window may hold: kurtosis, skewness and the crest factor of
#: fewer samples are dominated by the window's edges (and 1 sample gives 0/0).
MIN_WINDOW_SAMPLES = 8

#: Relative slack of floating-point comparisons of times and rates given in the spec.
_TIME_RTOL = 1e-12
#: Tolerance of a decimation factor (sample rate / stored signal rate) being a whole number.
_RATIO_TOL = 1e-9

_VEHICLE_PREFIX = "vehicle."


class SweepSpecError(ValueError):
    """The sweep spec is malformed: the message names the key and what is allowed."""


# ---- parameters ---------------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class _Param:
    """A sweepable parameter: SI name, SI unit, accepted key suffixes -> factor to SI."""

    name: str
    unit: str
    kind: str  # "float" | "int" | "str"
    units: tuple[tuple[str, float], ...] = ()
    minimum: float | None = None
    strict: bool = False  # minimum excluded
    static: bool = False  # fixes the compiled program: cases are grouped by it
    doc: str = ""


_LEN = (("mm", 1e-3), ("m", 1.0))
_KMH = 1 / 3.6
_PARAMS: dict[str, _Param] = {
    p.name: p
    for p in (
        _Param("spall_length", "m", "float", _LEN, 0.0, False, doc="a_s, along the face width (0: healthy)"),
        _Param("spall_width", "m", "float", _LEN, 0.0, True, doc="b_s, along the profile"),
        _Param("spall_depth", "m", "float", _LEN, 0.0, True, doc="c_s, into the tooth"),
        _Param("spall_position", "m", "float", _LEN, 0.0, True, doc="radius of the spall centre"),
        _Param("spall_tooth", "", "int", (), 0, False, doc="index of the spalled tooth"),
        _Param("spall_on", "", "str", (), static=True, doc="member with the spall: 'pinion' or 'gear'"),
        _Param("speed", "m/s", "float", (("kmh", _KMH), ("ms", 1.0)), 0.0, True, doc="held (or start) speed"),
        _Param("motor_torque", "N m", "float", (("nm", 1.0),), 0.0, False, doc="torque per motor (scenarios that hold one)"),
        _Param("seed", "", "int", (), 0, False, doc="track irregularity seed"),
        _Param("track", "", "str", (), static=True, doc="track spectrum name or 'none'"),
        _Param("scenario", "", "str", (), static=True, doc="a name in railgear_jax.vehicle.SCENARIOS"),
    )
}
_SPALL_MEMBERS = ("pinion", "gear")

# Parameters a case takes when no key gives them. Spall width and depth: the paper's 4 mm.
_PARAM_DEFAULTS_SI: dict[str, Any] = {
    "spall_width": 4.0e-3,
    "spall_depth": 4.0e-3,
    "spall_tooth": 0,
    "spall_on": "pinion",
    "seed": 0,
    "track": "none",
    "scenario": "constant",
}
# A held speed has no default; scenarios not listed start at DEFAULT_START_SPEED.
_SPEED_REQUIRED_FOR = ("constant",)

# ---- settings ([sweep]) -------------------------------------------------------------------------
# key -> (default, kind, doc). _REQUIRED: no default; _SIMULATOR: the simulation package's own
# default, resolved when the spec is read and then part of its hash (a later change of the
# simulator's defaults cannot mix results in one store).
_REQUIRED = object()
_SIMULATOR = object()
_SETTINGS: dict[str, tuple[Any, str, str]] = {
    "name": ("", "str", "a label (not part of the spec hash)"),
    "description": ("", "str", "free text (not part of the spec hash)"),
    "max_cases": (DEFAULT_MAX_CASES, "int", "refuse a spec of more cases than this (not part of the spec hash)"),
    "duration_s": (_REQUIRED, "float", "simulated time of a constant-speed case, s"),
    "window_s": (None, "float", "indicators over the last window_s seconds (default: the whole record)"),
    "sample_rate_hz": (_SIMULATOR, "float", "output rate of the simulator, Hz"),
    "dt_s": (_SIMULATOR, "float", "integration step, s"),
    "chunk_size": (8, "int", "cases per vmapped simulate call"),
    "solver": (_SIMULATOR, "str", "'diffrax' (default) or 'scan' (the same RK4 as a lax.scan)"),
    "dtype": ("float64", "str", "floating-point precision of the simulation: 'float64' or 'float32'"),
    "spall_wheelset": (1, "int", "gearbox (1..4) that carries the spall"),
    "points_per_mesh": (_SIMULATOR, "int", "TVMS table samples per mesh period"),
    "channels": (("gearbox_acc_z", "gearbox_acc_x"), "strlist", "signals whose indicators are computed"),
    "wheelsets": ((1,), "intlist", "gearboxes (1..4) whose channels are analysed and stored"),
    "indicators": (None, "strlist", "names in railgear_jax.signal INDICATORS (default: the paper's four)"),
    "highpass_hz": (None, "float", "zero-phase Butterworth high-pass cut-off before the indicators, Hz"),
    "highpass_order": (4, "int", "order of the high-pass (one pass)"),
    "signals": ((), "strlist", "signals of the window to store (decimated to signal_rate_hz)"),
    "signal_rate_hz": (None, "float", "rate of the stored signals, Hz; divides sample_rate_hz (default: it)"),
    "traction_stable_s": (TRACTION_STABLE_TIME, "float", "traction run: stable period, s"),
    "traction_time_s": (TRACTION_TIME, "float", "traction run: traction period, s"),
    "traction_ramp_s": (None, "float", "traction run: torque ramp, s (default: the model's assumption)"),
}
_UNHASHED = ("name", "description", "max_cases")
_SECTIONS = ("sweep", "fixed", "grid", "case")
_N_WHEELSETS = 4

#: Scenario settings (`AbstractScenario.from_settings` keys, SI) -> the spec settings that give them.
SCENARIO_SETTINGS = {
    "duration": "duration_s",
    "stable_time": "traction_stable_s",
    "traction_time": "traction_time_s",
    "ramp_time": "traction_ramp_s",
}


def _simulator_defaults() -> dict[str, Any]:
    from ... import _defaults as c

    return {
        "sample_rate_hz": float(c.DEFAULT_SAMPLE_RATE),
        "dt_s": float(c.DEFAULT_STEP),
        "solver": str(c.DEFAULT_SOLVER),
        "points_per_mesh": int(c.DEFAULT_POINTS_PER_MESH),
    }


# The spec is checked against the live registries' names.
_ROOT = __name__.split(".")[0]


def _scenario_facts() -> dict[str, ScenarioFacts | None]:
    """name -> facts of every scenario a spec may name (None: a scenario registered by the user,
    whose duration is read from an instance)."""
    module = sys.modules.get(f"{_ROOT}.vehicle._scenario")
    if module is None:
        return dict(SCENARIO_FACTS)
    return {n: SCENARIO_FACTS.get(n) for n in module.SCENARIOS}


def _scenario_settings(name: str) -> tuple[str, ...]:
    facts = _scenario_facts()[name]
    if facts is not None:
        return facts.settings
    from ...vehicle import SCENARIOS

    return tuple(SCENARIOS[name].settings_defaults)


def channel_units() -> dict[str, str]:
    """The per-wheelset signals of the simulator -> unit (the channels a sweep can analyse)."""
    return dict(CHANNEL_UNITS)


# ---- keys and values ----------------------------------------------------------------------------
def _allowed_keys_text() -> str:
    keys = []
    for p in _PARAMS.values():
        keys += [f"{p.name}_{s}" for s, _ in p.units] if p.units else [p.name]
    return ", ".join(keys) + ", or 'vehicle.<field>' (a float leaf of railgear_jax.Vehicle, SI)"


def parse_key(key: str) -> tuple[str, float, str]:
    """A spec key -> (parameter name, factor to SI, unit as written). Raises SweepSpecError."""
    if key.startswith(_VEHICLE_PREFIX):
        _vehicle_leaf(key[len(_VEHICLE_PREFIX) :], key)
        return key, 1.0, "SI"
    if key in _PARAMS and not _PARAMS[key].units:
        return key, 1.0, ""
    if key in _PARAMS:
        raise SweepSpecError(f"{key!r} needs a unit suffix: one of {[f'{key}_{s}' for s, _ in _PARAMS[key].units]}")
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


def _is_param_key(k: str) -> bool:
    try:
        parse_key(k)
        return True
    except SweepSpecError:
        return False


def param_unit(pname: str) -> str:
    """The SI unit of a parameter name (as `parse_key` returns it)."""
    return "SI" if pname.startswith(_VEHICLE_PREFIX) else _PARAMS[pname].unit


def _vehicle_leaf(path: str, key: str) -> None:
    """Check that `path` is a float leaf of Vehicle() (every leaf of `Vehicle()` is a scalar)."""
    paths = vehicle_leaf_paths()
    if path not in paths:
        close = difflib.get_close_matches(path, paths, n=6, cutoff=0.5)
        raise SweepSpecError(
            f"{key!r} is not a float leaf of Vehicle (static fields such as tooth counts fix shapes and cannot be swept); "
            f"close names: {['vehicle.' + p for p in close]}; all: Vehicle.leaf_paths()"
        )


def _check_str(key: str, pname: str, v: Any, where: str) -> str:
    if not isinstance(v, str):
        raise SweepSpecError(f"{where}: {key} must be a string, got {v!r}")
    if pname == "track":
        names = sorted({"none", *registered(f"{_ROOT}.track._spectra", "TRACK_SPECTRA", TRACK_SPECTRUM_NAMES)})
        if v.lower() not in names:
            raise SweepSpecError(f"{where}: track {v!r} is unknown; allowed: {names}")
        return v.lower()
    choices = sorted(_scenario_facts()) if pname == "scenario" else list(_SPALL_MEMBERS) if pname == "spall_on" else None
    if choices is not None and v not in choices:
        raise SweepSpecError(f"{where}: {key} = {v!r} is not allowed; allowed: {choices}")
    return v


def _check_value(key: str, pname: str, v: Any, where: str) -> Any:
    """Type- and range-check one value of parameter `pname` (as written); return it normalised."""
    p = _Param(pname, "SI", "float") if pname.startswith(_VEHICLE_PREFIX) else _PARAMS[pname]
    if p.kind == "str":
        return _check_str(key, pname, v, where)
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise SweepSpecError(f"{where}: {key} must be a number, got {v!r}")
    if p.kind == "int" and not isinstance(v, int):
        raise SweepSpecError(f"{where}: {key} must be an integer, got {v!r}")
    if p.kind == "float":
        v = float(v)
    if not math.isfinite(v):
        raise SweepSpecError(f"{where}: {key} must be finite, got {v!r}")
    if p.minimum is not None and (v <= p.minimum if p.strict else v < p.minimum):
        raise SweepSpecError(f"{where}: {key} must be {'>' if p.strict else '>='} {p.minimum:g}, got {v!r}")
    return v




# ---- settings -----------------------------------------------------------------------------------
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
        if key == "points_per_mesh" and v < MIN_POINTS_PER_MESH:
            raise SweepSpecError(f"{where} must be >= {MIN_POINTS_PER_MESH} (the table must resolve the contact switches), got {v}")
        return v
    v = float(v)
    if not (math.isfinite(v) and v > 0):
        raise SweepSpecError(f"{where} must be finite and > 0, got {v!r}")
    return v


def _read_settings(d: Mapping) -> tuple[dict, dict]:
    """([sweep] settings with defaults, parameters given in [sweep] as fixed values)."""
    settings, fixed_in_sweep = {}, {}
    for k, v in flatten_table(d.get("sweep", {})).items():
        if k in _SETTINGS:
            settings[k] = _check_setting(k, v)
        elif _is_param_key(k):
            # a parameter with one value may sit in [sweep] (e.g. track = "none"): it is fixed
            if isinstance(v, list):
                raise SweepSpecError(f"[sweep] {k} is a list: swept values go in [grid] (or [[case]])")
            fixed_in_sweep[k] = v
        else:
            raise SweepSpecError(f"unknown setting [sweep] {k!r}; allowed settings: {sorted(_SETTINGS)}; parameters: {_allowed_keys_text()}")
    for k, (default, _, doc) in _SETTINGS.items():
        if k not in settings or (k == "indicators" and settings[k] is None):
            if default is _REQUIRED:
                raise SweepSpecError(f"[sweep] {k} is required ({doc})")
            settings[k] = _simulator_defaults()[k] if default is _SIMULATOR else default
    if settings["indicators"] is None:
        settings["indicators"] = PAPER_INDICATORS
    _check_settings(settings)
    return settings, fixed_in_sweep


def _check_signal_settings(s: dict) -> None:
    indicators = registered(f"{_ROOT}.signal._registry", "INDICATORS", INDICATOR_NAMES)
    channels = CHANNEL_UNITS
    for key in ("channels", "signals"):
        bad = [c for c in s[key] if c not in channels]
        if bad:
            raise SweepSpecError(f"[sweep] {key}: unknown signal(s) {bad}; allowed (per-wheelset signals): {list(channels)}")
    if not s["channels"]:
        raise SweepSpecError("[sweep] channels is empty: give at least one signal to compute indicators of")
    if not s["indicators"]:
        raise SweepSpecError("[sweep] indicators is empty")
    bad = [c for c in s["indicators"] if c not in indicators]
    if bad:
        raise SweepSpecError(f"[sweep] indicators: unknown {bad}; allowed: {sorted(indicators)}")
    if not s["wheelsets"] or any(not 1 <= w <= _N_WHEELSETS for w in s["wheelsets"]):
        raise SweepSpecError(f"[sweep] wheelsets must be a non-empty list of 1..{_N_WHEELSETS}, got {list(s['wheelsets'])}")


def _check_settings(s: dict) -> None:
    if s["chunk_size"] < 1:
        raise SweepSpecError(f"[sweep] chunk_size must be >= 1, got {s['chunk_size']}")
    if s["max_cases"] < 1:
        raise SweepSpecError(f"[sweep] max_cases must be >= 1, got {s['max_cases']}")
    if s["solver"] not in SOLVERS:
        raise SweepSpecError(f"[sweep] solver must be one of {list(SOLVERS)}, got {s['solver']!r}")
    if s["dtype"] not in DTYPES:
        raise SweepSpecError(f"[sweep] dtype must be one of {list(DTYPES)}, got {s['dtype']!r}")
    if not 1 <= s["spall_wheelset"] <= _N_WHEELSETS:
        raise SweepSpecError(f"[sweep] spall_wheelset must be 1..{_N_WHEELSETS}, got {s['spall_wheelset']}")
    _check_signal_settings(s)
    fs = s["sample_rate_hz"]
    if s["dt_s"] * fs > 1.0 + _TIME_RTOL:
        raise SweepSpecError(f"[sweep] sample_rate_hz {fs:g} exceeds the integration rate 1/dt_s = {1 / s['dt_s']:g} Hz")
    if s["window_s"] is not None and s["window_s"] > s["duration_s"] * (1 + _TIME_RTOL):
        raise SweepSpecError(f"[sweep] window_s = {s['window_s']:g} s is longer than duration_s = {s['duration_s']:g} s")
    if s["highpass_hz"] is not None and not s["highpass_hz"] < fs / 2:
        raise SweepSpecError(f"[sweep] highpass_hz must be below the Nyquist frequency {fs / 2:g} Hz, got {s['highpass_hz']:g}")
    if s["highpass_order"] < 1:
        raise SweepSpecError(f"[sweep] highpass_order must be >= 1, got {s['highpass_order']}")
    if s["signal_rate_hz"] is not None:
        ratio = fs / s["signal_rate_hz"]
        if ratio < 1 - _RATIO_TOL or abs(ratio - round(ratio)) > _RATIO_TOL:
            raise SweepSpecError(
                f"[sweep] signal_rate_hz = {s['signal_rate_hz']:g} must divide sample_rate_hz = {fs:g} (a whole decimation factor)"
            )


# ---- the parameters' tables ---------------------------------------------------------------------
class _Claims:
    """Refuses the same parameter under two keys (e.g. spall_length_mm and spall_length_m)."""

    def __init__(self):
        self.seen: dict[str, str] = {}

    def __call__(self, key: str, where: str) -> str:
        pname, _, _ = parse_key(key)
        if pname in self.seen and self.seen[pname] != key:
            raise SweepSpecError(f"{where}: {key!r} and {self.seen[pname]!r} give the same parameter {pname}")
        self.seen[pname] = key
        return pname


def _read_fixed(d: Mapping, fixed_in_sweep: dict, claim: _Claims) -> dict:
    items = list(fixed_in_sweep.items())
    for k, v in flatten_table(d.get("fixed", {})).items():
        if k in fixed_in_sweep:
            raise SweepSpecError(f"{k!r} is in both [sweep] and [fixed]")
        items.append((k, v))
    fixed = {}
    for k, v in items:
        pname = claim(k, "[fixed]")
        if isinstance(v, list):
            raise SweepSpecError(f"[fixed] {k} must be one value; put lists in [grid] or use [[case]]")
        fixed[k] = _check_value(k, pname, v, "[fixed]")
    return fixed


def _read_grid(table: Mapping, fixed: dict, claim: _Claims) -> list:
    grid = flatten_table(table)
    if not grid:
        raise SweepSpecError("[grid] is empty: give at least one key = [values]")
    axes = []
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
    return axes


def _read_cases(cases: Any, fixed: dict, claim: _Claims, max_cases: int) -> list:
    if not isinstance(cases, list) or not cases or not all(isinstance(c, Mapping) for c in cases):
        raise SweepSpecError("[[case]] must be a non-empty array of tables")
    if len(cases) > max_cases:
        raise SweepSpecError(f"[[case]] lists {len(cases)} cases, above [sweep] max_cases = {max_cases}; raise max_cases to run it")
    keys0, out = None, []
    for i, c in enumerate(cases):
        c = flatten_table(c)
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
        out.append(tuple(row))
    return out


# ---- the spec -----------------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class SweepSpec:
    """A validated sweep: settings, fixed values, and the grid axes or the case list.

    Build it with `SweepSpec.from_dict` (the parsed TOML) or `load_sweep_spec(path)`.
    Values are kept as written (spec units, e.g. mm and km/h); `cases(idx)` gives them in SI.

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

    @classmethod
    def from_dict(cls, d: Mapping, source: str | None = None) -> SweepSpec:
        """Validate a parsed spec (tables sweep, fixed, grid xor case). Raises SweepSpecError."""
        if not isinstance(d, Mapping):
            raise SweepSpecError(f"a spec is a table, got {type(d).__name__}")
        unknown = [k for k in d if k not in _SECTIONS]
        if unknown:
            raise SweepSpecError(f"unknown section(s) {unknown}; allowed: [sweep], [fixed], [grid] or [[case]]")
        settings, fixed_in_sweep = _read_settings(d)
        claim = _Claims()
        fixed = _read_fixed(d, fixed_in_sweep, claim)
        has_grid, has_list = "grid" in d, "case" in d
        if has_grid == has_list:
            raise SweepSpecError("a spec needs exactly one of [grid] (an outer product) or [[case]] (a list of cases)")
        axes = _read_grid(d["grid"], fixed, claim) if has_grid else []
        case_list = [] if has_grid else _read_cases(d["case"], fixed, claim, settings["max_cases"])
        spec = cls(
            settings=tuple(settings.items()),
            fixed=tuple(fixed.items()),
            mode="grid" if has_grid else "list",
            axes=tuple(axes),
            case_list=tuple(case_list),
            source=source,
        )
        spec._check_size()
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

    @functools.cached_property
    def hash(self) -> str:
        """sha256 of the canonical description (order of grid axes and cases matters)."""
        text = json.dumps(self.canonical(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()

    # -- counting and checking without enumerating -------------------------------------------------
    @property
    def n_cases(self) -> int:
        """The number of cases (an exact Python int: the product of the axis lengths)."""
        return math.prod(len(v) for _, v in self.axes) if self.mode == "grid" else len(self.case_list)

    @property
    def swept_keys(self) -> tuple[str, ...]:
        """The keys that vary between cases, as written, in the spec's order."""
        if self.mode == "grid":
            return tuple(k for k, _ in self.axes)
        return tuple(k for k, _ in self.case_list[0])

    def _check_size(self) -> None:
        n, limit = self.n_cases, self.s["max_cases"]
        if n > limit:
            sizes = " x ".join(f"{len(v)} ({k})" for k, v in self.axes)
            raise SweepSpecError(
                f"the spec describes {n:.4g} cases ({sizes}), above [sweep] max_cases = {limit}; "
                "raise max_cases to run it (the cases are enumerated per chunk, never all at once)"
            )

    def _key_values(self, pname: str) -> list | None:
        """Every value a parameter takes (spec units), or None when no key gives it."""
        for k, v in self.fixed:
            if parse_key(k)[0] == pname:
                return [v]
        for k, vals in self.axes:
            if parse_key(k)[0] == pname:
                return list(vals)
        if self.case_list and any(parse_key(k)[0] == pname for k, _ in self.case_list[0]):
            key = next(k for k, _ in self.case_list[0] if parse_key(k)[0] == pname)
            return [dict(c)[key] for c in self.case_list]
        return None

    def scenario_names(self) -> list[str]:
        """The scenarios the cases use (distinct, in first-use order)."""
        return list(dict.fromkeys(self._key_values("scenario") or [_PARAM_DEFAULTS_SI["scenario"]]))

    def record_s(self, scenario: str) -> float:
        """The simulated time of a case of `scenario`, s (`ScenarioFacts.duration`: the sum of
        those settings)."""
        facts = _scenario_facts()[scenario]
        if facts is None:
            return _build_scenario(self.s, scenario, 1.0, None).duration
        s = self.s
        return float(sum(s[SCENARIO_SETTINGS[k]] for k in facts.duration))

    def window_samples(self, scenario: str) -> int:
        """Samples in the indicator window of a case of `scenario`."""
        s = self.s
        window = s["window_s"] if s["window_s"] is not None else self.record_s(scenario)
        return int(round(window * s["sample_rate_hz"]))

    def _check_combinations(self) -> None:
        s = self.s
        names = self.scenario_names()
        if self._key_values("motor_torque") is not None:
            without = [n for n in names if "motor_torque" not in _scenario_settings(n)]
            if without:
                holding = [n for n in _scenario_facts() if "motor_torque" in _scenario_settings(n)]
                raise SweepSpecError(f"motor_torque_nm applies to scenario(s) {holding} only; the spec also has {without}")
        if self._key_values("speed") is None and any(n in _SPEED_REQUIRED_FOR for n in names):
            raise SweepSpecError("speed_kmh (or speed_ms) is required for constant-speed cases: give it in [fixed] or [grid]")
        present = {parse_key(k)[0] for k in [*dict(self.fixed), *self.swept_keys]}
        if any(p.startswith("spall_") for p in present) and "spall_length" not in present:
            raise SweepSpecError("spall parameters are given but no spall length: add spall_length_mm")
        records = {n: self.record_s(n) for n in names}
        if s["window_s"] is None and len(set(records.values())) > 1:
            raise SweepSpecError(f"[sweep] window_s is required when the cases' records differ in length ({records} s)")
        shortest = min(records.values())
        if s["window_s"] is not None and s["window_s"] > shortest * (1 + _TIME_RTOL):
            raise SweepSpecError(f"[sweep] window_s = {s['window_s']:g} s is longer than the simulated time {shortest:g} s")
        n_win = min(self.window_samples(n) for n in names)
        if n_win < MIN_WINDOW_SAMPLES:
            what = f"window_s = {s['window_s']:g} s" if s["window_s"] is not None else f"the record ({shortest:g} s, the default window)"
            raise SweepSpecError(
                f"[sweep] {what} holds {n_win} samples at {s['sample_rate_hz']:g} Hz, fewer than the indicators' "
                f"minimum of {MIN_WINDOW_SAMPLES}: lengthen duration_s / window_s or raise sample_rate_hz"
            )

    # -- enumerating, per index ------------------------------------------------------------------
    def case_values(self, idx=None) -> dict[str, np.ndarray]:
        """The swept keys' values (spec units) of the cases `idx` (default all): {key: (n,)}."""
        idx = np.arange(self.n_cases) if idx is None else np.asarray(idx, dtype=np.int64)
        if self.mode == "grid":
            shape = tuple(len(v) for _, v in self.axes)
            sub = np.unravel_index(idx, shape)  # C order: the last axis fastest
            return {k: np.asarray(v, dtype=object)[sub[i]] for i, (k, v) in enumerate(self.axes)}
        return {k: np.asarray([dict(self.case_list[i])[k] for i in idx], dtype=object) for k in self.swept_keys}

    def cases(self, idx=None) -> dict[str, np.ndarray]:
        """Every parameter of the cases `idx` (default all) in SI: {parameter name: (n,) array}.

        Parameters that no key gives take their defaults; spall parameters are absent
        (healthy gears) when no spall key is given.
        """
        idx = np.arange(self.n_cases) if idx is None else np.asarray(idx, dtype=np.int64)
        n = len(idx)
        cols: dict[str, np.ndarray] = {}
        written = dict(self.fixed)
        per_case = self.case_values(idx)
        for k in [*written, *per_case]:
            pname, factor, _ = parse_key(k)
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
            kind = _PARAMS[name].kind
            # (np.full with dtype=str would truncate the strings to one character)
            cols[name] = np.asarray([default] * n, dtype=str if kind == "str" else (np.int64 if kind == "int" else float))
        if "speed" not in cols:
            from ...vehicle import DEFAULT_START_SPEED

            cols["speed"] = np.full(n, float(DEFAULT_START_SPEED))
        return cols

    # -- chunks: cases that share the compiled program --------------------------------------------
    @functools.cached_property
    def _plan(self) -> _ChunkPlan:
        return _ChunkPlan(self)

    @property
    def n_chunks(self) -> int:
        return self._plan.n_chunks

    @property
    def lanes(self) -> int:
        """Lanes of the compiled program: the largest chunk (never more than chunk_size)."""
        return self._plan.lanes

    def chunk(self, k: int) -> tuple[int, ...]:
        """The case indices of chunk `k` (in case order)."""
        return self._plan.chunk(k)

    def group_chunks(self, k: int) -> Sequence[int]:
        """The chunks whose cases share chunk `k`'s compiled program (its group), `k` included."""
        return self._plan.group_chunks(k)

    def chunks(self) -> list[tuple[int, ...]]:
        """Every chunk (enumerates the whole sweep: for small sweeps and tests).

        Cases that need different compiled programs (another scenario, track spectrum or
        spalled member) never share a chunk: the cases are grouped by those (groups in the
        order of their first case), each group cut into chunks in case order.
        """
        return [self.chunk(k) for k in range(self.n_chunks)]


def _build_scenario(s: Mapping, name: str, speed, motor_torque):
    """The scenario of the cases named `name` at `speed` (SI), from the spec's settings."""
    from ...vehicle import SCENARIOS

    cls = SCENARIOS[name]
    settings = {k: s[spec_key] for k, spec_key in SCENARIO_SETTINGS.items() if k in cls.settings_defaults and s.get(spec_key) is not None}
    if motor_torque is not None:
        settings["motor_torque"] = motor_torque
    return cls.from_settings(speed, settings)


class _ChunkPlan:
    """Chunk k -> case indices, computed from the spec's structure, not from a case list.

    For a grid, a group (one value of every static axis) is the sub-grid of the other axes;
    its members in case order are that sub-grid in C order, so chunk k's cases follow from
    k by index arithmetic. A list is grouped explicitly (it is in memory anyway).
    """

    def __init__(self, spec: SweepSpec):
        self.size = spec.s["chunk_size"]
        if spec.mode == "grid":
            self.shape = tuple(len(v) for _, v in spec.axes)
            self.static_axes = [i for i, (k, _) in enumerate(spec.axes) if _PARAMS.get(parse_key(k)[0], _Param("", "", "")).static]
            self.other_axes = [i for i in range(len(self.shape)) if i not in self.static_axes]
            self.per_group = math.prod(self.shape[i] for i in self.other_axes)
            n_groups = math.prod(self.shape[i] for i in self.static_axes)
            self.per_chunk_group = -(-self.per_group // self.size)
            self.n_chunks = n_groups * self.per_chunk_group
            self.lanes = min(self.size, self.per_group)
            self.lists = None
        else:
            static = [k for k, _ in spec.case_list[0] if _PARAMS.get(parse_key(k)[0], _Param("", "", "")).static]
            groups: dict[tuple, list[int]] = {}
            for i, c in enumerate(spec.case_list):
                d = dict(c)
                groups.setdefault(tuple(d[k] for k in static), []).append(i)
            self.lists, self.group_of = [], []
            for g, m in enumerate(groups.values()):
                for j in range(0, len(m), self.size):
                    self.lists.append(tuple(m[j : j + self.size]))
                    self.group_of.append(g)
            self.n_chunks = len(self.lists)
            self.lanes = max(len(c) for c in self.lists)

    def group_chunks(self, k: int) -> Sequence[int]:
        if self.lists is not None:
            return [c for c, g in enumerate(self.group_of) if g == self.group_of[k]]
        g = k // self.per_chunk_group
        return range(g * self.per_chunk_group, (g + 1) * self.per_chunk_group)

    def chunk(self, k: int) -> tuple[int, ...]:
        if not 0 <= k < self.n_chunks:
            raise IndexError(f"chunk {k} out of range 0..{self.n_chunks - 1}")
        if self.lists is not None:
            return self.lists[k]
        g, j = divmod(k, self.per_chunk_group)
        members = np.arange(j * self.size, min((j + 1) * self.size, self.per_group), dtype=np.int64)
        full = [None] * len(self.shape)
        static_idx = np.unravel_index(g, tuple(self.shape[i] for i in self.static_axes)) if self.static_axes else ()
        for a, v in zip(self.static_axes, static_idx, strict=True):
            full[a] = np.full(len(members), v, dtype=np.int64)
        other_idx = np.unravel_index(members, tuple(self.shape[i] for i in self.other_axes)) if self.other_axes else ()
        for a, v in zip(self.other_axes, other_idx, strict=True):
            full[a] = np.asarray(v, dtype=np.int64)
        return tuple(int(i) for i in np.ravel_multi_index(full, self.shape))
