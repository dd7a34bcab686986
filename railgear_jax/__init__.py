"""railgear_jax: a JAX-accelerated, differentiable simulator of a railway vehicle with
its traction gear drive, for studying tooth spalling on the traction gear.

Importing the package changes no global setting. The model computes in float64 (mesh
deflections are micrometres against stiffnesses of 1e9 N/m): enable it once per process,
``jax.config.update("jax_enable_x64", True)``; the entry points say so when it is off.
The `railgear` command enables it itself.
"""

import ast as _ast
import pathlib as _pathlib

from ._lazy import lazy_getattr as _lazy_getattr

__version__ = "0.1.0"


def _public_names() -> dict[str, str]:
    """name -> defining module (relative), from the `from .x import Y as Y` lines of __init__.pyi."""
    tree = _ast.parse(_pathlib.Path(__file__).with_suffix(".pyi").read_text(encoding="utf-8"))
    return {
        alias.asname or alias.name: "." * node.level + (node.module or "")
        for node in tree.body
        if isinstance(node, _ast.ImportFrom)
        for alias in node.names
    }


# Names are imported on first use (PEP 562), so that `import railgear_jax` and the `railgear`
# command's argument parsing cost no more than they need: JAX, diffrax and SciPy load when a
# name that needs them is first touched.
_PUBLIC = _public_names()
__all__ = sorted(_PUBLIC)


__getattr__ = _lazy_getattr(__name__, _PUBLIC, globals())


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_PUBLIC))
