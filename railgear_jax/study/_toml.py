"""TOML tables of the study layer: spec files of sweeps and vehicles."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any


def flatten_table(table: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested tables to dotted keys: TOML reads an unquoted `vehicle.kzp = 1` (or a
    `[gear]` table) as {"vehicle": {"kzp": 1}}; both forms give "vehicle.kzp"."""
    out = {}
    for k, v in table.items():
        if isinstance(v, Mapping):
            out.update(flatten_table(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out
