"""Sweeps: grids or lists of cases, run in vmapped chunks into a store of self-checking chunk
files, resumable, here or on a Dask cluster. The user's guide: docs/sweeps.md, docs/sweeps_cluster.md.
"""

from ..._cluster import ClusterError as SweepClusterError  # noqa: F401 - the sweeps' name of the cluster layer's error
from ._compute import ChunkContext as ChunkContext
from ._compute import compute_chunk as compute_chunk
from ._interrupts import SweepInterrupted as SweepInterrupted
from ._open import SweepStoreWarning as SweepStoreWarning
from ._open import open_sweep as open_sweep
from ._runner import SweepReport as SweepReport
from ._runner import run_sweep as run_sweep
from ._schema import DEFAULT_MAX_CASES as DEFAULT_MAX_CASES
from ._schema import SweepSettings as SweepSettings
from ._schema import SweepSpecError as SweepSpecError
from ._sources import load_sweep_spec as load_sweep_spec
from ._sources import merge_spec as merge_spec
from ._sources import spec_from_flags as spec_from_flags
from ._spec import SweepSpec as SweepSpec
from ._store import Store as Store
from ._store import SweepStoreError as SweepStoreError
