"""Names a package imports on first use (PEP 562), so that importing it starts no JAX."""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from typing import Any


def lazy_getattr(package: str, modules: Mapping[str, str], namespace: dict) -> Callable[[str], Any]:
    """A module `__getattr__` for `package`: name -> its value from `modules[name]` (a module
    relative to `package`), imported on first use and kept in `namespace` (the package's
    globals), so that the next access is a plain attribute."""

    def __getattr__(name: str):
        try:
            module = modules[name]
        except KeyError:
            raise AttributeError(f"module {package!r} has no attribute {name!r}") from None
        value = getattr(importlib.import_module(module, package), name)
        namespace[name] = value
        return value

    return __getattr__
