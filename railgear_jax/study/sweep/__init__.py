"""Sweeps: grids or lists of cases, run in vmapped chunks, stored as they complete, resumable.

A sweep is a set of cases over spall length, width, depth, position and tooth, speed,
scenario, track spectrum and seed, motor torque and any array leaf of the `Vehicle` (dotted
paths such as ``"vehicle.kzp"``), given as a grid (outer product) or as an explicit list. Each
chunk of up to `chunk_size` cases is one vmapped `simulate` call with as many lanes as the
largest chunk of the sweep (a shorter chunk fills them with copies of one of its cases, so
every chunk runs the same compiled program; the copies are dropped; a sweep smaller than
`chunk_size` is not padded to it). For each case the indicators of the chosen channels (default: the paper's RMS,
kurtosis, crest factor and variance of the first gearbox housing's vertical and longitudinal
acceleration) are computed in JAX over the last `window_s` seconds, optionally after a
zero-phase high-pass filter, together with the solver status and, optionally, decimated
signals of that window.

The spec (TOML; SI inside, mm and km/h only at this edge, in the key names)::

    [sweep]
    duration_s = 0.2          # simulated time per case, s
    window_s = 0.1            # indicators over the last window_s seconds
    chunk_size = 8            # cases per vmapped simulate call
    track = "none"            # or a name in railgear_jax.TRACK_SPECTRA (also sweepable)
    signals = ["gearbox_acc_z"]   # store these (decimated) signals of the window; default none

    [fixed]                   # one value for every case (optional)
    spall_width_mm = 4
    spall_depth_mm = 4

    [grid]                    # the outer product, in this order (last key varies fastest)
    spall_length_mm = [0, 4, 8, 12]
    speed_kmh = [40, 60]
    seed = [0, 1]
    "vehicle.kzp" = [1.0e6, 1.2e6]

or, instead of ``[grid]``, a list of cases (every case gives the same keys)::

    [[case]]
    spall_length_mm = 4
    speed_kmh = 40

Parameters (in [fixed], [grid] or [[case]]; a one-valued one may also sit in [sweep]):

    ====================================  ===============================================
    spall_length_mm | _m                  a_s along the face width (0: healthy), >= 0
    spall_width_mm | _m                   b_s along the profile, > 0 (default 4 mm, paper)
    spall_depth_mm | _m                   c_s into the tooth, > 0 (default 4 mm, paper)
    spall_position_mm | _m                radius of the spall centre (default: pitch circle)
    spall_tooth, spall_on                 tooth index (0); "pinion" (default) or "gear"
    speed_kmh | _ms                       held speed (ConstantSpeed) or start speed (traction)
    motor_torque_nm                       torque per motor, constant speed only (default:
                                          the motor curve at the speed)
    scenario                              a name in railgear_jax.vehicle.SCENARIOS: "constant"
                                          (default) or "traction" (with traction_stable_s,
                                          traction_time_s, traction_ramp_s)
    track, seed                           spectrum name ("none" default) and its seed (0)
    "vehicle.<field>[.<field>]"           any float leaf of `Vehicle`, SI (e.g. "vehicle.kzp",
                                          "vehicle.gear.face_width")
    ====================================  ===============================================

No spall key at all means healthy gears (spalls=None). scenario, track and spall_on fix the
compiled program, so cases that differ in them never share a chunk. Each track seed is
sampled (`sample_track`) over one extent for the whole sweep, long enough for its fastest
case, so a seed gives the same profile in every chunk. Settings ([sweep]) and their
defaults: see `_spec._SETTINGS` (duration_s is required; dt_s, sample_rate_hz and
points_per_mesh default to `railgear_jax.simulation`'s DEFAULT_STEP, DEFAULT_SAMPLE_RATE and
DEFAULT_POINTS_PER_MESH, resolved when the spec is read; chunk_size 8, channels
gearbox_acc_z and gearbox_acc_x, wheelsets [1], the paper's four indicators (`INDICATORS`
of `railgear_jax.signal` names the others), no high-pass, no stored signals). The number
of cases is counted from the spec without enumerating them and is refused above
`max_cases` (default 1,000,000; raise it in [sweep]); a chunk's cases are enumerated
when it runs. An indicator window holds at least 8 samples.

The store is a directory: ``manifest.json`` (spec, spec hash, and per completed chunk its
file, size and sha256), ``log.jsonl`` (one line per event), ``chunks/chunk_NNNNNN.nc`` (one
netCDF file per completed chunk, written to a temporary name and moved into place with
`os.replace`, so a file is either complete or absent), ``sweep.nc`` (the assembled dataset,
once every chunk is done) and ``quarantine/`` (damaged or foreign files, moved aside, never
deleted); see `_store`. A sweep that is killed and started again with the same spec checks
every stored chunk against its checksum, recomputes a missing or damaged one (saying so on
stderr and in the log), adopts a chunk file written but not yet entered in the manifest,
and skips the rest; a different spec on the same store is refused. `open_sweep` assembles the labelled dataset: one dimension per swept
parameter for a grid (in the spec's order and units, with the SI value as a second
coordinate), a ``case`` dimension for a list; its variables are dask arrays with one block
per chunk file, read only when asked for, so a store of many chunks opens in the time of
its checksums.

On many cores or machines, `run_sweep(..., workers=N)` (``railgear sweep --workers N``)
computes the chunks as tasks on a dask.distributed LocalCluster of N single-threaded
worker processes, and `run_sweep(..., scheduler=ADDRESS)` (``--scheduler``) on an existing
cluster (e.g. started on SLURM: docs/sweeps_cluster.md); see `_dask`. The workers only
compute; this process writes every chunk and the manifest, so the store, its lock, resume,
adoption and repair are the same as for a run in one process, and the stored values are
the same bit for bit. A chunk whose worker dies is computed again on another worker and
stored once. The workers share a persistent XLA compilation cache (default
STORE/.jax_cache), so a program is compiled once for all of them.

Status per case (variable ``status``, with ``message``): a `railgear_jax.Status` code
(`railgear_jax._status.STATUS_MEANING`): the simulator's, or NONFINITE (-1) for a case
whose signals or indicators are not finite (no non-finite number is stored under status
0), INVALID_INPUT (-10) for a case the simulation layer's validation refused (the message
says why), NOT_COMPUTED (-11) in `open_sweep` of an unfinished or damaged store. Failed
cases get NaN indicators and signals and do not affect the other cases (each case is one
lane of the vmapped program).
"""

from ..._lazy import lazy_getattr as _lazy_getattr
from ._spec import DEFAULT_MAX_CASES as DEFAULT_MAX_CASES
from ._spec import SweepSpec as SweepSpec
from ._spec import SweepSpecError as SweepSpecError
from ._specfile import load_sweep_spec as load_sweep_spec
from ._specfile import merge_spec as merge_spec
from ._specfile import spec_from_flags as spec_from_flags
from ._store import SweepClusterError as SweepClusterError
from ._store import SweepStoreError as SweepStoreError

# The names that need JAX are imported on first use (PEP 562): a spec is read and checked
# (`railgear sweep`'s spec errors) without starting it.
_NEED_JAX = {
    "ChunkContext": "._compute",
    "compute_chunk": "._compute",
    "SweepStoreWarning": "._open",
    "open_sweep": "._open",
    "SweepInterrupted": "._runner",
    "SweepReport": "._runner",
    "run_sweep": "._runner",
}
__getattr__ = _lazy_getattr(__name__, _NEED_JAX, globals())

__all__ = sorted(
    [
        "DEFAULT_MAX_CASES",
        "SweepClusterError",
        "SweepSpec",
        "SweepSpecError",
        "SweepStoreError",
        "load_sweep_spec",
        "merge_spec",
        "spec_from_flags",
        *_NEED_JAX,
    ]
)
