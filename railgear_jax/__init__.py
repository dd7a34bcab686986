"""railgear_jax: a JAX-accelerated, differentiable simulator of a railway vehicle with
its traction gear drive, for studying tooth spalling on the traction gear.

The top level holds the entry points a user starts from; the building blocks live in the
subpackages, each of which lists its own public names in its ``__init__``:
`railgear_jax.gear` (geometry, spalls, mesh stiffness), `.track` (irregularity spectra and
profiles), `.vehicle` (bodies, elements, forces, scenarios, vector field), `.simulation`
(validation, integrators, batching), `.signal` (filters, spectra, order tracking,
indicators), `.study` (sweeps, the paper's study) and `.identification`.

Importing the package changes no global setting and starts no JAX: each name below is
imported on first use (PEP 562). The model computes in float64: enable it once per
process, ``jax.config.update("jax_enable_x64", True)``; the entry points say so when it is
off. The `railgear` command enables it itself.
"""

from ._lazy import lazy_getattr as _lazy_getattr

__version__ = "0.1.0"

# name -> the public module it comes from (relative to this package): the one list of the
# top-level API.
_PUBLIC: dict[str, str] = {
    # model inputs
    "GearPair": ".gear",
    "Spall": ".gear",
    "Vehicle": ".vehicle",
    "ConstantSpeed": ".vehicle",
    "TractionRun": ".vehicle",
    "TrackProfile": ".track",
    "TRACK_SPECTRA": ".track",
    "DEFAULT_TRACK": ".track",
    "sample_track": ".track",
    "track_spectrum": ".track",
    # mesh stiffness
    "mesh_stiffness": ".gear",
    "stiffness_table": ".gear",
    "MeshStiffnessTable": ".gear",
    "spall_bounds": ".gear",
    # simulation
    "simulate": ".simulation",
    "max_stable_step": ".simulation",
    "natural_frequencies": ".simulation",
    "SIGNALS": ".simulation",
    "Status": "._status",
    "STATUS_MEANING": "._status",
    "status_message": "._status",
    # signal processing and indicators
    "ButterworthFilter": ".signal",
    "rms": ".signal",
    "variance": ".signal",
    "kurtosis": ".signal",
    "crest_factor": ".signal",
    "paper_indicators": ".signal",
    "relative_change": ".signal",
    "INDICATORS": ".signal",
    "PAPER_INDICATORS": ".signal",
    "Indicator": ".signal",
    "register_indicator": ".signal",
    # studies
    "reproduce": ".study.reproduce",
    "robustness": ".study.robustness",
    "SweepSpec": ".study.sweep",
    "load_sweep_spec": ".study.sweep",
    "run_sweep": ".study.sweep",
    "open_sweep": ".study.sweep",
    "SweepSpecError": ".study.sweep",
    "SweepStoreError": ".study.sweep",
    # identification
    "identify": ".identification",
    "identify_many": ".identification",
    "Identification": ".identification",
    "record_from_arrays": ".identification",
    "read_record_csv": ".identification",
    "RecordError": ".identification",
    # the parameters the paper does not give; float64
    "ASSUMPTIONS": "._assumptions",
    "Assumption": "._assumptions",
    "assumptions_table": "._assumptions",
    "with_assumption": "._assumption_model",
    "require_x64": "._precision",
    # unit factors of the edges (SI inside)
    "KMH": "._units",
    "MM": "._units",
}
__all__ = sorted(_PUBLIC)

_SUBPACKAGES = ("gear", "track", "vehicle", "simulation", "signal", "study", "identification")

_name_getattr = _lazy_getattr(__name__, _PUBLIC, globals())


def __getattr__(name: str):
    if name in _SUBPACKAGES:  # `railgear_jax.signal.sosfilt` without importing the subpackage first
        import importlib

        return importlib.import_module(f".{name}", __name__)
    return _name_getattr(name)


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_PUBLIC) | set(_SUBPACKAGES))
