"""What a sweep spec may say: the settings of ``[sweep]`` (`SweepSettings`) and the sweepable
parameters (`PARAMS`), each value checked by the library's own validator, whose refusal is
said at its place in the spec."""

from __future__ import annotations

import dataclasses
import difflib
import functools
import math
import numbers
from collections.abc import Callable, Collection, Mapping
from typing import Any

import numpy as np

from ... import _defaults as D
from ..._assumptions import ASSUMPTIONS
from ..._units import KMH, MM
from ...signal import _registry
from ...signal._registry import PAPER_INDICATORS
from ...simulation import _validate as V
from ...vehicle._bodies import N_WHEELSETS

#: Largest number of cases a spec may describe unless it raises [sweep] max_cases.
DEFAULT_MAX_CASES = 1_000_000

#: Fewest samples an indicator window may hold: kurtosis, skewness and the crest factor of
#: fewer samples are dominated by the window's edges (and 1 sample gives 0/0).
MIN_WINDOW_SAMPLES = 8

#: Relative slack of floating-point comparisons of times and rates given in the spec.
TIME_RTOL = 1e-12

VEHICLE_PREFIX = "vehicle."

#: [sweep] settings of the scenarios -> the scenario classes' settings (`from_settings`).
SCENARIO_SETTINGS = {"duration_s": "duration", "traction_stable_s": "stable_time", "traction_time_s": "traction_time", "traction_ramp_s": "ramp_time"}


class SweepSpecError(ValueError):
    """The sweep spec is malformed: the message names the key and what is allowed."""


def refuse(where: str, e: Exception) -> SweepSpecError:
    """A library validator's refusal, said at its place in the spec."""
    return e if isinstance(e, SweepSpecError) else SweepSpecError(f"{where}: {e}")


# ---- settings ([sweep]) -------------------------------------------------------------------------
def channel_units() -> dict[str, str]:
    """The per-wheelset signals of `simulation.SIGNALS` (what a sweep analyses and stores) -> unit."""
    from ...simulation._signals import SIGNALS

    return {n: s.unit for n, s in SIGNALS.items() if s.per_wheelset}


def _names(k: str, v, allowed: Callable[[], Collection], kind: type = str, what: str = "") -> tuple:
    """A list of distinct names (or integers) from `allowed()` (a single one is a list of one)."""
    where, allowed = f"[sweep] {k}{what}", allowed()
    v = [v] if isinstance(v, (str, int)) and not isinstance(v, bool) else v
    if not isinstance(v, (list, tuple)) or any(isinstance(x, bool) or not isinstance(x, kind) for x in v):
        raise SweepSpecError(f"{where} must be a list of {'names' if kind is str else 'integers'}, got {v!r}")
    if len(set(v)) != len(v):
        raise SweepSpecError(f"{where} has repeated entries: {list(v)!r}")
    bad = [x for x in v if x not in allowed]
    if bad:
        raise SweepSpecError(f"{where}: unknown {bad}; allowed: {sorted(allowed)}")
    return tuple(v)


def _text(k, v):
    if not isinstance(v, str):
        raise SweepSpecError(f"[sweep] {k} must be a string, got {v!r}")
    return v


def _solver(k, v):
    if not isinstance(v, str):
        raise TypeError(f"solver must be a name, got {v!r}")
    V.check_solver(v)
    return v


def _setting(default, check, **check_args):
    """A field of SweepSettings and its check: check(name, value, **check_args) -> the value as
    kept (a None, an optional setting not given, is not checked)."""
    return dataclasses.field(default=default, metadata={"check": functools.partial(check, **check_args)})


@dataclasses.dataclass(frozen=True)
class SweepSettings:
    """The settings of a sweep (``[sweep]``; the table in docs/sweeps.md), each checked by the
    library's validator when it is made: SI, the unit in the name. The simulator's defaults
    are resolved here, so they are part of the spec hash; `UNHASHED` are not."""

    duration_s: float = _setting(dataclasses.MISSING, V._real)
    name: str = _setting("", _text)
    description: str = _setting("", _text)
    max_cases: int = _setting(DEFAULT_MAX_CASES, V.check_int, lo=1)
    window_s: float | None = _setting(None, V._real)
    sample_rate_hz: float = _setting(D.DEFAULT_SAMPLE_RATE, V._real)
    dt_s: float = _setting(D.DEFAULT_STEP, V._real)
    chunk_size: int = _setting(8, V.check_int, lo=1)
    solver: str = _setting(D.DEFAULT_SOLVER, _solver)
    dtype: str = _setting("float64", lambda k, v: V.check_dtype(v).name)
    spall_wheelset: int = _setting(1, V.check_int, lo=1, hi=N_WHEELSETS)
    points_per_mesh: int = _setting(D.DEFAULT_POINTS_PER_MESH, V.check_int, lo=D.MIN_POINTS_PER_MESH,
                                    why=" (the table must resolve the double-contact steps of one mesh cycle)")
    channels: tuple[str, ...] = _setting(("gearbox_acc_z", "gearbox_acc_x"), _names, allowed=channel_units)
    wheelsets: tuple[int, ...] = _setting((1,), _names, allowed=lambda: range(1, N_WHEELSETS + 1), kind=int, what=f" (1..{N_WHEELSETS})")
    indicators: tuple[str, ...] = _setting(PAPER_INDICATORS, _names, allowed=lambda: _registry.INDICATORS)  # live: one may be added
    highpass_hz: float | None = _setting(None, V._real)
    highpass_order: int = _setting(int(ASSUMPTIONS["highpass_order"].value), V.check_int, lo=1)
    signals: tuple[str, ...] = _setting((), _names, allowed=channel_units)
    signal_rate_hz: float | None = _setting(None, V._real)
    # the traction run checks its periods as its own (`SweepSpec` asks it)
    traction_stable_s: float = _setting(D.TRACTION_STABLE_TIME, V._real, positive=False)
    traction_time_s: float = _setting(D.TRACTION_TIME, V._real, positive=False)
    traction_ramp_s: float | None = _setting(None, V._real, positive=False)

    UNHASHED = ("name", "description", "max_cases")

    @classmethod
    def from_table(cls, table: Mapping[str, Any]) -> SweepSettings:
        """The settings of a parsed ``[sweep]`` table (parameters removed). Raises SweepSpecError."""
        keys = [f.name for f in dataclasses.fields(cls)]
        for k in table:
            if k not in keys:
                close = difflib.get_close_matches(k, keys, n=3)
                raise SweepSpecError(f"unknown setting [sweep] {k!r}{f' (did you mean {close})' if close else ''}; allowed settings: {keys}")
        if "duration_s" not in table:
            raise SweepSpecError("[sweep] duration_s is required (simulated time of a case, s)")
        return cls(**table)

    def __post_init__(self):
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            try:
                if v is not None:
                    object.__setattr__(self, f.name, f.metadata["check"](f.name, v))
            except (TypeError, ValueError) as e:
                raise refuse("[sweep]", e) from None
        if not self.channels or not self.indicators or not self.wheelsets:
            raise SweepSpecError("[sweep] channels, wheelsets and indicators must each name at least one")
        fs = self.sample_rate_hz
        if self.dt_s * fs > 1.0 + TIME_RTOL:
            raise SweepSpecError(f"[sweep] sample_rate_hz {fs:g} exceeds the integration rate 1/dt_s = {1 / self.dt_s:g} Hz")
        if self.window_s is not None and self.window_s > self.duration_s * (1 + TIME_RTOL):
            raise SweepSpecError(f"[sweep] window_s = {self.window_s:g} s is longer than duration_s = {self.duration_s:g} s")
        if self.highpass_hz is not None and not self.highpass_hz < fs / 2:
            raise SweepSpecError(f"[sweep] highpass_hz must be below the Nyquist frequency {fs / 2:g} Hz, got {self.highpass_hz:g}")
        if self.signal_rate_hz is not None:
            ratio = fs / self.signal_rate_hz
            if ratio < 1 - 1e-9 or abs(ratio - round(ratio)) > 1e-9:
                raise SweepSpecError(f"[sweep] signal_rate_hz = {self.signal_rate_hz:g} must divide sample_rate_hz = {fs:g} (a whole decimation factor)")

    @property
    def stride(self) -> int:
        """Samples of the record per stored signal sample."""
        return round(self.sample_rate_hz / (self.signal_rate_hz or self.sample_rate_hz))

    def hashed(self) -> dict[str, Any]:
        """The settings that determine the results, JSON-able."""
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in dataclasses.asdict(self).items() if k not in self.UNHASHED}

    def scenario(self, name: str, speed, motor_torque=None):
        """The scenario `name` of `vehicle.SCENARIOS` at `speed` (m/s) with these settings."""
        from ...vehicle import SCENARIOS

        cls = SCENARIOS[name]
        given = {arg: getattr(self, k) for k, arg in SCENARIO_SETTINGS.items()} | {"motor_torque": motor_torque}
        return cls.from_settings(speed, {k: v for k, v in given.items() if k in cls.settings_defaults and v is not None})

    def check_given(self, given, scenarios) -> None:
        """Refuse a setting given in [sweep] (a key of `given`) that does nothing here: a
        scenario's setting that none of `scenarios` takes, an option without what it qualifies."""
        from ...vehicle import SCENARIOS

        for key, arg in SCENARIO_SETTINGS.items():
            if key in given and key != "duration_s" and not any(arg in SCENARIOS[n].settings_defaults for n in scenarios):
                holding = [n for n, c in SCENARIOS.items() if arg in c.settings_defaults]
                raise SweepSpecError(
                    f"[sweep] {key} = {given[key]!r} applies to scenario(s) {holding} only, and this sweep's are {scenarios}: "
                    f"remove it, or sweep scenario = {holding[0]!r}"
                )
        for key, needs, what in (("highpass_order", "highpass_hz", "the high-pass cut-off, Hz"), ("signal_rate_hz", "signals", "the signals to store")):
            if key in given and not getattr(self, needs):
                raise SweepSpecError(f"[sweep] {key} = {given[key]!r} does nothing without {needs} ({what}): give {needs}, or remove {key}")


# ---- parameters ---------------------------------------------------------------------------------
def _spall(**kw):
    """A Spall of the given field (a value or a batch) and the default others: its own checks."""
    from ...gear._spall import Spall

    (value,) = kw.values()
    shape, size = (np.shape(value) if not isinstance(value, str) else ()), D.DEFAULT_SPALL_SIZE
    return Spall(**{"length": np.zeros(shape), "width": np.full(shape, size), "depth": np.full(shape, size), **kw})


def _constant(**kw):
    from ...vehicle._scenario import ConstantSpeed

    return ConstantSpeed(**{"speed": 1.0, **kw})


def _scenario_name(v: str) -> None:
    from ...vehicle import SCENARIOS

    if v not in SCENARIOS:
        raise ValueError(f"scenario {v!r} is unknown; allowed: {sorted(SCENARIOS)}")


@dataclasses.dataclass(frozen=True)
class Param:
    """A sweepable parameter: SI name and unit, value type, key suffixes -> factor to SI, the
    library check of a batch of its SI values, and whether it fixes the compiled program."""

    name: str
    unit: str
    kind: type
    check: Callable[[Any], Any]
    units: tuple[tuple[str, float], ...] = ()
    static: bool = False
    default: Any = None


_LEN = (("mm", MM), ("m", 1.0))
PARAMS: dict[str, Param] = {
    p.name: p
    for p in (
        Param("spall_length", "m", float, lambda v: _spall(length=v), _LEN),
        Param("spall_width", "m", float, lambda v: _spall(width=v), _LEN, default=D.DEFAULT_SPALL_SIZE),
        Param("spall_depth", "m", float, lambda v: _spall(depth=v), _LEN, default=D.DEFAULT_SPALL_SIZE),
        Param("spall_position", "m", float, lambda v: _spall(position=v), _LEN),
        Param("spall_tooth", "", int, lambda v: _spall(tooth=v), default=0),
        Param("spall_on", "", str, lambda v: _spall(on=v), static=True, default="pinion"),
        Param("speed", "m/s", float, lambda v: _constant(speed=v), (("kmh", KMH), ("ms", 1.0))),
        Param("motor_torque", "N m", float, lambda v: _constant(motor_torque=v), (("nm", 1.0),)),
        Param("seed", "", int, V.check_seed, default=0),
        Param("track", "", str, V.check_track_name, static=True, default="none"),
        Param("scenario", "", str, _scenario_name, static=True, default="constant"),
    )
}


@functools.cache
def default_vehicle():
    from ...vehicle._vehicle import Vehicle

    return Vehicle()


def _vehicle_leaf(path: str) -> Param:
    leaves = default_vehicle().leaf_paths()
    if path not in leaves:
        close = difflib.get_close_matches(path, leaves, n=6, cutoff=0.5)
        raise SweepSpecError(
            f"'vehicle.{path}' is not a float leaf of Vehicle (static fields such as tooth counts fix shapes and cannot be swept); "
            f"close names: {['vehicle.' + p for p in close]}; all: Vehicle.leaf_paths()"
        )

    return Param(VEHICLE_PREFIX + path, "SI", float, lambda v: default_vehicle().replace({path: v}))


def _allowed_keys() -> str:
    keys = [f"{p.name}_{s}" for p in PARAMS.values() for s, _ in p.units] + [p.name for p in PARAMS.values() if not p.units]
    return ", ".join(keys) + ", or 'vehicle.<field>' (a float leaf of railgear_jax.Vehicle, SI)"


def parse_key(key: str) -> tuple[Param, float, str]:
    """A spec key -> (its parameter, factor to SI, unit as written). Raises SweepSpecError."""
    if key.startswith(VEHICLE_PREFIX):
        return _vehicle_leaf(key[len(VEHICLE_PREFIX) :]), 1.0, "SI"
    p = PARAMS.get(key)
    if p is not None and not p.units:
        return p, 1.0, ""
    if p is not None:
        raise SweepSpecError(f"{key!r} needs a unit suffix: one of {[f'{key}_{s}' for s, _ in p.units]}")
    base, _, suffix = key.rpartition("_")
    if base in PARAMS:
        p = PARAMS[base]
        for s, f in p.units:
            if s == suffix:
                return p, f, s
        raise SweepSpecError(f"{key!r}: unit {suffix!r} is not allowed for {base}; use one of {[f'{base}_{s}' for s, _ in p.units] or [base]}")
    if key in {f.name for f in dataclasses.fields(SweepSettings)}:
        raise SweepSpecError(f"{key!r} is a setting: put it in the [sweep] table, not among the parameters")
    raise SweepSpecError(f"unknown parameter {key!r}; allowed: {_allowed_keys()}")


def is_param_key(key: str) -> bool:
    try:
        parse_key(key)
        return True
    except SweepSpecError:
        return False


def check_values(key: str, values: list, where: str) -> list:
    """The values of `key` (as written), normalised (an integer-valued float parameter is a
    float), each checked by its parameter's library check. Raises SweepSpecError."""
    p, factor, _ = parse_key(key)
    if p.kind is str:
        if any(not isinstance(v, str) for v in values):
            raise SweepSpecError(f"{where}: {key} must be a string, got {values!r}")
        values = [v.lower() if p.name == "track" else v for v in values]
    else:
        bad = [v for v in values if isinstance(v, bool) or not isinstance(v, numbers.Real)]
        if bad:
            raise SweepSpecError(f"{where}: {key} must be a number, got {bad[0]!r}")
        nonfinite = [v for v in values if not math.isfinite(v)]
        if nonfinite:
            raise SweepSpecError(f"{where}: {key} must be finite, got {nonfinite[0]!r}")
        values = [float(v) if p.kind is float else v for v in values]
    batch = p.kind is not str and p.name != "seed"
    try:
        if batch:  # one check of the whole batch: quick; only a refused batch is checked value by value
            p.check(np.asarray(values) * factor if p.kind is float else np.asarray(values))
            return values
    except (TypeError, ValueError):
        pass
    for v in values:
        try:
            p.check(v * factor if p.kind is float else v)
        except (TypeError, ValueError) as e:
            raise refuse(f"{where}: {key} = {v!r}", e) from None
    return values
