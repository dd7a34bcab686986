"""TRANSITIONAL: the names `railgear_jax/__init__.py` imports from here live in the package
`railgear_jax.study.sweep` now; delete this module once the package root imports from there."""

from . import (
    SweepInterrupted,
    SweepSpec,
    SweepSpecError,
    SweepStoreError,
    load_sweep_spec,
    open_sweep,
    run_sweep,
    spec_from_flags,
)

__all__ = ["SweepInterrupted", "SweepSpec", "SweepSpecError", "SweepStoreError", "load_sweep_spec", "open_sweep", "run_sweep", "spec_from_flags"]
