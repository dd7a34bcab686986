"""Floating-point precision at the package's entry points.

Importing railgear_jax changes no global JAX setting. The model runs in float64 by
default (mesh deflections are micrometres against stiffnesses of 1e9 N/m); the entry
points check that the process has float64 enabled and say how to enable it, instead of
silently computing in float32.
"""

from __future__ import annotations

import jax


X64_HINT = 'jax.config.update("jax_enable_x64", True)  # at the top of the program, before any JAX array is made'


def require_x64(where: str) -> None:
    """Raise a RuntimeError naming `where` and the one-line fix when float64 is off."""
    if not jax.config.jax_enable_x64:
        raise RuntimeError(
            f"{where} computes in float64, but float64 is disabled in this process. Enable it with\n"
            f"    {X64_HINT}"
        )
