"""A model's parameters: their dotted paths, replacement by path, and the check of a value."""

from __future__ import annotations

import dataclasses
from typing import Any

import equinox as eqx
import jax
import numpy as np


def _is_module(x) -> bool:
    return isinstance(x, eqx.Module)


def _all_paths(obj, prefix: str):
    """Dotted paths of every dataclass field (static ones included), recursing into Modules."""
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        path = prefix + f.name
        if _is_module(value):
            yield from _all_paths(value, path + ".")
        else:
            yield path


def _leaf_paths(obj, prefix: str):
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        if _is_module(value):
            yield from _leaf_paths(value, prefix + f.name + ".")
        elif not f.metadata.get("static", False):
            yield prefix + f.name


def _replace(obj, updates: dict[tuple[str, ...], Any]):
    here = {k[0]: v for k, v in updates.items() if len(k) == 1}
    for name in {k[0] for k in updates if len(k) > 1}:
        sub = {k[1:]: v for k, v in updates.items() if len(k) > 1 and k[0] == name}
        here[name] = _replace(getattr(obj, name), sub)
    return dataclasses.replace(obj, **here)


def _check_real(name: str, v) -> None:
    """A real number or array of them, finite where concrete (heights and phases included)."""
    if isinstance(v, (bool, str, bytes)) or v is None:
        raise TypeError(f"{name} must be a float or an array of floats, got {v!r} ({type(v).__name__})")
    if not isinstance(v, jax.core.Tracer):
        kind = np.asarray(v).dtype.kind if not isinstance(v, jax.Array) else np.dtype(v.dtype).kind
        if kind not in "iuf":
            raise TypeError(f"{name} must be a float or an array of floats, got {v!r}")
        if not bool(np.all(np.isfinite(np.asarray(v)))):
            raise ValueError(f"{name} must be finite, got {v!r}")
