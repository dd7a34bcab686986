"""Specs from their sources: a TOML file, CLI flags, and the canonical form kept in a store."""

from __future__ import annotations

import os
import pathlib
import tomllib
from collections.abc import Mapping, Sequence

from ._spec import SweepSpec, SweepSpecError

__all__ = ["load_sweep_spec", "merge_spec", "spec_dict_from_canonical", "spec_from_flags"]


# ---- reading a spec -----------------------------------------------------------------------------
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


def spec_dict_from_canonical(c: dict, max_cases: int | None = None) -> dict:
    """The spec dict that `SweepSpec.canonical()` describes (for reading a store)."""
    d = {"sweep": {k: v for k, v in c["settings"].items() if v is not None}}
    if max_cases is not None:
        d["sweep"]["max_cases"] = max_cases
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
