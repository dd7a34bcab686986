"""The sweep spec: checked, hashed, its cases counted and enumerated per index (never all at once)."""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import math
from collections.abc import Mapping
from typing import Any

import jax
import numpy as np

from .._toml import flatten_table
from ._chunks import ChunkPlan
from ._schema import (
    MIN_WINDOW_SAMPLES,
    PARAMS,
    TIME_RTOL,
    VEHICLE_PREFIX,
    SweepSettings,
    SweepSpecError,
    check_values,
    is_param_key,
    parse_key,
    refuse,
)

#: Store and spec format; part of the spec hash, so a store of another format is refused.
FORMAT = "railgear-sweep/3"

_SECTIONS = ("sweep", "fixed", "grid", "case")


def _claim(seen: dict[str, str], key: str, where: str) -> None:
    """Refuse the same parameter under two keys (e.g. spall_length_mm and spall_length_m)."""
    name = parse_key(key)[0].name
    if seen.setdefault(name, key) != key:
        raise SweepSpecError(f"{where}: {key!r} and {seen[name]!r} give the same parameter {name}")


def _column(seen: dict, fixed: dict, section: str, k: str, values: list) -> list:
    """The checked values of key `k` in `section` ([grid] or [[case]]), a parameter given once and not in [fixed]."""
    _claim(seen, k, section)
    if k in fixed:
        raise SweepSpecError(f"{k!r} is in both [fixed] and {section}")
    return check_values(k, values, f"{section} {k}")


def _read_fixed(d: Mapping, in_sweep: dict, seen: dict) -> dict:
    fixed = dict(in_sweep)
    for k, v in flatten_table(d.get("fixed", {})).items():
        if k in in_sweep:
            raise SweepSpecError(f"{k!r} is in both [sweep] and [fixed]")
        fixed[k] = v
    for k, v in fixed.items():
        _claim(seen, k, "[fixed]")
        if isinstance(v, list):
            raise SweepSpecError(f"[fixed] {k} must be one value; put lists in [grid] or use [[case]]")
        fixed[k] = check_values(k, [v], "[fixed]")[0]
    return fixed


def _read_grid(table: Any, fixed: dict, seen: dict) -> list:
    grid = flatten_table(table) if isinstance(table, Mapping) else None
    if not grid:
        raise SweepSpecError("[grid] is empty: give at least one key = [values]")
    axes = []
    for k, vals in grid.items():
        if not isinstance(vals, list):
            raise SweepSpecError(f"[grid] {k} must be a list of values, got {vals!r}")
        if not vals:
            raise SweepSpecError(f"[grid] {k} is an empty list: give at least one value")
        vals = tuple(_column(seen, fixed, "[grid]", k, vals))
        if len(set(vals)) != len(vals):
            raise SweepSpecError(f"[grid] {k} has repeated values {list(vals)}: a grid axis needs distinct values")
        axes.append((k, vals))
    return axes


def _read_cases(cases: Any, fixed: dict, seen: dict, max_cases: int) -> list:
    if not isinstance(cases, list) or not cases or not all(isinstance(c, Mapping) for c in cases):
        raise SweepSpecError("[[case]] must be a non-empty array of tables")
    if len(cases) > max_cases:
        raise SweepSpecError(f"[[case]] lists {len(cases)} cases, above [sweep] max_cases = {max_cases}; raise max_cases to run it")
    rows = [flatten_table(c) for c in cases]
    keys = list(rows[0])
    for i, c in enumerate(rows):
        if not c:
            raise SweepSpecError(f"[[case]] {i} is empty")
        if set(c) != set(keys):
            missing, extra = sorted(set(keys) - set(c)), sorted(set(c) - set(keys))
            raise SweepSpecError(
                f"[[case]] {i} has keys {sorted(c)} but case 0 has {sorted(keys)} (missing {missing}, extra "
                f"{extra}): give every case the same keys, and shared values in [fixed]"
            )
    columns = {k: _column(seen, fixed, "[[case]]", k, [c[k] for c in rows]) for k in keys}
    return [tuple((k, columns[k][i]) for k in keys) for i in range(len(rows))]


@dataclasses.dataclass(frozen=True)
class SweepSpec:
    """A checked sweep: settings, fixed values, and the grid axes or the case list.

    Build it with `SweepSpec.from_dict` (the parsed TOML) or `load_sweep_spec(path)`.
    Values are kept as written (spec units, e.g. mm and km/h); `cases(idx)` gives them in SI.

    Attributes:
        settings: the `SweepSettings` of ``[sweep]``.
        fixed: (key, value) pairs of ``[fixed]`` (and parameters given in ``[sweep]``).
        mode: "grid" or "list".
        axes: for a grid, (key, values) per swept key in the spec's order (last fastest).
        case_list: for a list, one tuple of (key, value) pairs per case.
        source: the spec's text (or None), kept in the store for provenance.
    """

    settings: SweepSettings
    fixed: tuple[tuple[str, Any], ...]
    mode: str
    axes: tuple[tuple[str, tuple], ...] = ()
    case_list: tuple[tuple[tuple[str, Any], ...], ...] = ()
    source: str | None = dataclasses.field(default=None, compare=False)

    @classmethod
    def from_dict(cls, d: Mapping, source: str | None = None, *, stored: bool = False) -> SweepSpec:
        """Check a parsed spec (tables sweep, fixed, grid xor case). Raises SweepSpecError.

        `stored`: a spec read back from a store, which lists every setting (defaults included)
        and whose step limit was checked when it ran: neither is checked again.
        """
        if not isinstance(d, Mapping):
            raise SweepSpecError(f"a spec is a table, got {type(d).__name__}")
        unknown = [k for k in d if k not in _SECTIONS]
        if unknown:
            raise SweepSpecError(f"unknown section(s) {unknown}; allowed: [sweep], [fixed], [grid] or [[case]]")
        for k in ("sweep", "fixed", "grid"):
            if k in d and not isinstance(d[k], Mapping):
                raise SweepSpecError(f"{k} = {d[k]!r}: [{k}] must be a table (a [{k}] header with key = value lines under it), got {type(d[k]).__name__}")
        table = flatten_table(d.get("sweep", {}))
        names = {f.name for f in dataclasses.fields(SweepSettings)}
        in_sweep = {k: v for k, v in table.items() if k not in names and is_param_key(k)}
        for k, v in in_sweep.items():
            if isinstance(v, list):
                raise SweepSpecError(f"[sweep] {k} is a list: swept values go in [grid] (or [[case]])")
        settings = SweepSettings.from_table({k: v for k, v in table.items() if k not in in_sweep})
        seen: dict[str, str] = {}
        fixed = _read_fixed(d, in_sweep, seen)
        if ("grid" in d) == ("case" in d):
            raise SweepSpecError("a spec needs exactly one of [grid] (an outer product) or [[case]] (a list of cases)")
        grid = "grid" in d
        axes = tuple(_read_grid(d["grid"], fixed, seen)) if grid else ()
        case_list = () if grid else tuple(_read_cases(d["case"], fixed, seen, settings.max_cases))
        spec = cls(settings, tuple(fixed.items()), "grid" if grid else "list", axes, case_list, source)
        spec._check_size()
        spec._check_combinations(step=not stored)
        if not stored:  # a stored spec lists every setting, defaults included
            settings.check_given({k: v for k, v in table.items() if k not in in_sweep}, spec.scenario_names())
        return spec

    # -- identity ------------------------------------------------------------------------------
    def canonical(self) -> dict:
        """A JSON-able description that determines the results (the hash is taken over it)."""
        return {
            "format": FORMAT,
            "settings": self.settings.hashed(),
            "fixed": dict(self.fixed),
            "mode": self.mode,
            "grid": [[k, list(v)] for k, v in self.axes],
            "cases": [dict(c) for c in self.case_list],
        }

    @functools.cached_property
    def hash(self) -> str:
        """sha256 of the canonical description (order of grid axes and cases matters)."""
        return hashlib.sha256(json.dumps(self.canonical(), sort_keys=True, separators=(",", ":")).encode()).hexdigest()

    @classmethod
    def from_canonical(cls, c: Mapping, max_cases: int | None = None) -> SweepSpec:
        """The spec that `canonical()` describes (a store's manifest)."""
        d: dict = {"sweep": {k: v for k, v in c["settings"].items() if v is not None}}
        if max_cases is not None:
            d["sweep"]["max_cases"] = max_cases
        if c["fixed"]:
            d["fixed"] = dict(c["fixed"])
        if c["mode"] == "grid":
            d["grid"] = dict(c["grid"])
        else:
            d["case"] = list(c["cases"])
        return cls.from_dict(d, stored=True)

    # -- counting and checking without enumerating -------------------------------------------------
    @property
    def n_cases(self) -> int:
        """The number of cases (an exact Python int: the product of the axis lengths)."""
        return math.prod(len(v) for _, v in self.axes) if self.mode == "grid" else len(self.case_list)

    @property
    def swept_keys(self) -> tuple[str, ...]:
        """The keys that vary between cases, as written, in the spec's order."""
        return tuple(k for k, _ in (self.axes if self.mode == "grid" else self.case_list[0]))

    def _check_size(self) -> None:
        n, limit = self.n_cases, self.settings.max_cases
        if n > limit:
            sizes = " x ".join(f"{len(v)} ({k})" for k, v in self.axes)
            raise SweepSpecError(
                f"the spec describes {n:.4g} cases ({sizes}), above [sweep] max_cases = {limit}; "
                "raise max_cases to run it (the cases are enumerated per chunk, never all at once)"
            )

    def _key_values(self, name: str) -> list | None:
        """Every value parameter `name` takes (spec units), or None when no key gives it."""
        for k, v in self.fixed:
            if parse_key(k)[0].name == name:
                return [v]
        for k, vals in self.axes:
            if parse_key(k)[0].name == name:
                return list(vals)
        for k, _ in self.case_list[0] if self.case_list else ():
            if parse_key(k)[0].name == name:
                return [dict(c)[k] for c in self.case_list]
        return None

    def scenario_names(self) -> list[str]:
        """The scenarios the cases use (distinct, in first-use order)."""
        return list(dict.fromkeys(self._key_values("scenario") or [PARAMS["scenario"].default]))

    def record_s(self, scenario: str) -> float:
        """The simulated time of a case of `scenario`, s (the scenario's own `duration`)."""
        return float(self.settings.scenario(scenario, 1.0).duration)

    def window_samples(self, scenario: str) -> int:
        """Samples in the indicator window of a case of `scenario`."""
        s = self.settings
        return round((s.window_s if s.window_s is not None else self.record_s(scenario)) * s.sample_rate_hz)

    def _check_combinations(self, step: bool = True) -> None:
        from ...simulation._validate import check_step
        from ...vehicle import SCENARIOS
        from ...vehicle._scenario import ConstantSpeed
        from ._schema import default_vehicle

        s, names = self.settings, self.scenario_names()
        if self._key_values("motor_torque") is not None:
            without = [n for n in names if "motor_torque" not in SCENARIOS[n].settings_defaults]
            if without:
                holding = [n for n, c in SCENARIOS.items() if "motor_torque" in c.settings_defaults]
                raise SweepSpecError(f"motor_torque_nm applies to scenario(s) {holding} only; the spec also has {without}")
        if self._key_values("speed") is None and ConstantSpeed.name in names:
            raise SweepSpecError("speed_kmh (or speed_ms) is required for constant-speed cases: give it in [fixed] or [grid]")
        present = {parse_key(k)[0].name for k in [*dict(self.fixed), *self.swept_keys]}
        if any(p.startswith("spall_") for p in present) and "spall_length" not in present:
            raise SweepSpecError("spall parameters are given but no spall length: add spall_length_mm")
        try:
            records = {n: self.record_s(n) for n in names}  # the scenario classes check their settings
        except (TypeError, ValueError) as e:
            raise refuse("[sweep]", e) from None
        if s.window_s is None and len(set(records.values())) > 1:
            raise SweepSpecError(f"[sweep] window_s is required when the cases' records differ in length ({records} s)")
        shortest = min(records.values())
        if s.window_s is not None and s.window_s > shortest * (1 + TIME_RTOL):
            raise SweepSpecError(f"[sweep] window_s = {s.window_s:g} s is longer than the simulated time {shortest:g} s")
        n_win = min(self.window_samples(n) for n in names)
        if n_win < MIN_WINDOW_SAMPLES:
            what = f"window_s = {s.window_s:g} s" if s.window_s is not None else f"the record ({shortest:g} s, the default window)"
            raise SweepSpecError(
                f"[sweep] {what} holds {n_win} samples at {s.sample_rate_hz:g} Hz, fewer than the indicators' "
                f"minimum of {MIN_WINDOW_SAMPLES}: lengthen duration_s / window_s or raise sample_rate_hz"
            )
        if step and jax.config.jax_enable_x64 and not any(k.startswith(VEHICLE_PREFIX) for k in self.swept_keys):
            # one vehicle for every case: its step limit is the spec's (else each case's, when
            # it runs; the limit is computed in float64, so a process without it checks it then)
            leaves = {k[len(VEHICLE_PREFIX) :]: v for k, v in self.fixed if k.startswith(VEHICLE_PREFIX)}
            try:
                check_step(default_vehicle().replace(leaves) if leaves else default_vehicle(), s.sample_rate_hz, s.dt_s, s.points_per_mesh)
            except ValueError as e:
                raise refuse("[sweep] dt_s", e) from None

    # -- enumerating, per index ------------------------------------------------------------------
    def case_values(self, idx=None) -> dict[str, np.ndarray]:
        """The swept keys' values (spec units) of the cases `idx` (default all): {key: (n,)}."""
        idx = np.arange(self.n_cases) if idx is None else np.asarray(idx, dtype=np.int64)
        if self.mode == "grid":
            sub = np.unravel_index(idx, tuple(len(v) for _, v in self.axes))  # C order: the last axis fastest
            return {k: np.asarray(v, dtype=object)[sub[i]] for i, (k, v) in enumerate(self.axes)}
        return {k: np.asarray([dict(self.case_list[i])[k] for i in idx], dtype=object) for k in self.swept_keys}

    def cases(self, idx=None) -> dict[str, np.ndarray]:
        """Every parameter of the cases `idx` (default all) in SI: {parameter name: (n,) array}.

        Parameters that no key gives take their defaults; spall parameters are absent
        (healthy gears) when no spall key is given; the speed of a scenario that starts on
        its own defaults to `DEFAULT_START_SPEED`.
        """
        from ..._defaults import DEFAULT_START_SPEED

        idx = np.arange(self.n_cases) if idx is None else np.asarray(idx, dtype=np.int64)
        n, written, per_case = len(idx), dict(self.fixed), self.case_values(idx)
        cols: dict[str, np.ndarray] = {}
        for k in [*written, *per_case]:
            p, factor, _ = parse_key(k)
            vals = np.full(n, written[k], dtype=object) if k in written else per_case[k]
            cols[p.name] = vals.astype(str) if p.kind is str else vals.astype(np.int64) if p.kind is int else vals.astype(float) * factor
        has_spall = any(name.startswith("spall_") for name in cols)
        for p in PARAMS.values():
            if p.default is not None and p.name not in cols and (has_spall or not p.name.startswith("spall_")):
                # (np.full with dtype=str would truncate the strings to one character)
                cols[p.name] = np.asarray([p.default] * n, dtype=p.kind if p.kind is not int else np.int64)
        cols.setdefault("speed", np.full(n, float(DEFAULT_START_SPEED)))
        return cols

    # -- chunks: cases that share the compiled program (`_chunks.ChunkPlan`) ------------------------
    @functools.cached_property
    def plan(self) -> ChunkPlan:
        return ChunkPlan(self)

    n_chunks = property(lambda self: self.plan.n_chunks, doc="The number of chunks.")
    lanes = property(lambda self: self.plan.lanes, doc="Lanes of the compiled program: the largest chunk (<= chunk_size).")

    def chunk(self, k: int) -> tuple[int, ...]:
        """The case indices of chunk `k` (in case order)."""
        return self.plan.chunk(k)

    def chunks(self) -> list[tuple[int, ...]]:
        """Every chunk (enumerates the whole sweep: for small sweeps and tests)."""
        return [self.chunk(k) for k in range(self.n_chunks)]
