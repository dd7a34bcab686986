"""Where a sweep spec comes from: a TOML file, CLI flags, both merged."""

from __future__ import annotations

import os
import pathlib
import re
import tomllib
from collections.abc import Mapping, Sequence

from ._schema import SweepSpecError
from ._spec import SweepSpec


def load_sweep_spec(path: str | os.PathLike, overrides: Mapping | None = None) -> SweepSpec:
    """Read and check a TOML sweep spec; `overrides` (same layout) replace or add entries."""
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
        # tomllib says where, not what (a key given twice: "Cannot overwrite a value"): show the line
        at = re.search(r"at line (\d+)", str(e))
        line = text.splitlines()[int(at.group(1)) - 1].strip() if at and int(at.group(1)) <= len(text.splitlines()) else ""
        raise SweepSpecError(f"{path}: not valid TOML: {e}{f': {line!r}' if line else ''}") from None
    return SweepSpec.from_dict(merge_spec(d, overrides) if overrides else d, source=text)


def merge_spec(d: Mapping, overrides: Mapping) -> dict:
    """d with the tables of `overrides` merged in (entries replace; a [grid] replaces [[case]])."""
    out = {k: (dict(v) if isinstance(v, Mapping) else v) for k, v in d.items()}
    for section, table in overrides.items():
        if section == "grid":
            out.pop("case", None)
        if isinstance(table, Mapping):
            out.setdefault(section, {}).update(table)
        else:
            out[section] = table
    return out


def _toml_value(text: str):
    """A CLI value in TOML syntax (4, 4.5, "fra6", [1, 2]); a bare word is a string."""
    try:
        return tomllib.loads(f"x = {text}")["x"]
    except tomllib.TOMLDecodeError:
        return text.strip()


def spec_from_flags(grid: Sequence[str] = (), fixed: Sequence[str] = (), settings: Sequence[str] = ()) -> dict:
    """A spec dict from CLI "KEY=VALUE" strings: --set (settings), --fixed, --grid KEY=V1,V2,..."""
    out: dict[str, dict] = {}
    for flag, section, items in (("--set", "sweep", settings), ("--fixed", "fixed", fixed), ("--grid", "grid", grid)):
        for item in items:
            if "=" not in item:
                raise SweepSpecError(f"{flag} {item!r}: expected KEY=VALUE")
            k, v = (x.strip() for x in item.split("=", 1))
            if k in out.get(section, {}):
                raise SweepSpecError(
                    f"{flag} {k} is given twice ({k}={v!r} after an earlier {flag} {k}): give each key once"
                    + (f" (one --grid {k}=V1,V2,... lists all of an axis's values)" if section == "grid" else "")
                )
            if section != "grid":
                value = _toml_value(v)
            else:
                value = _toml_value(v) if v.startswith("[") else [_toml_value(p) for p in v.split(",") if p.strip()]
                value = value if isinstance(value, list) else [value]
            out.setdefault(section, {})[k] = value
    return out
