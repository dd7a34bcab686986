"""Many runs: the TVMS study (`_tvms_study`), sweeps (`railgear_jax.study.sweep`) and the
paper's Section 4 study (`railgear_jax.study.reproduce`) and its findings as measured
quantities (`railgear_jax.study.findings`) and their robustness to the assumptions
(`railgear_jax.study.robustness`)."""

_SUBPACKAGES = ("sweep", "reproduce", "findings", "robustness")


def __getattr__(name: str):
    if name in _SUBPACKAGES:  # `railgear_jax.study.sweep.X` without importing the subpackage first
        import importlib

        return importlib.import_module(f".{name}", __name__)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
