"""Sweeps: grids or lists of cases, run in vmapped chunks, stored as they complete, resumable.

A spec (TOML, `SweepSpec`, its settings a `SweepSettings`) names the swept parameters and
the settings; `run_sweep` computes its chunks (in this process or on a Dask cluster) into a
store directory of self-checking chunk files; `open_sweep` reads the labelled dataset.
The user's guide, with the spec format, the settings, the store's layout and the status
codes, is docs/sweeps.md (clusters: docs/sweeps_cluster.md).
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
