"""Chunks as dask.distributed tasks: the worker set-up, the task, and the client's loop.

The workers only compute; the client, which holds the store's lock, writes every chunk
file, each once, however often a task lost with its worker is rerun (docs/sweeps_cluster.md).
"""

from __future__ import annotations

import os
import pathlib
import socket
import time

from distributed import WorkerPlugin

from ._store import SweepClusterError

#: Seconds to wait for a scheduler: a reachable one answers in well under this.
CONNECT_TIMEOUT_S = 5.0

#: XLA flags that keep one worker process on one thread (one Eigen pool, no intra-op split),
#: so N single-threaded workers use N cores without oversubscribing them.
SINGLE_THREAD_XLA_FLAGS = ("--xla_cpu_multi_thread_eigen=false", "intra_op_parallelism_threads=1")


def _with_flags(existing: str | None) -> str:
    have = (existing or "").split()
    return " ".join([*have, *(f for f in SINGLE_THREAD_XLA_FLAGS if f not in have)])


def single_thread_env() -> dict[str, str]:
    """The environment variables of a single-threaded worker process (XLA_FLAGS, OMP/MKL threads)."""
    return {"XLA_FLAGS": _with_flags(os.environ.get("XLA_FLAGS")), "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}


class WorkerSetup(WorkerPlugin):
    """Prepare a worker for sweep chunks: x64 as in the client, one XLA thread pool, the shared
    cache. Registered by the client, so it also runs on workers that join later; the XLA flags
    take effect where JAX's backend is not yet initialised (a fresh worker)."""

    name = "railgear-sweep-setup"

    def __init__(self, enable_x64: bool, cache_dir: str | None):
        self.enable_x64 = bool(enable_x64)
        self.cache_dir = cache_dir

    def setup(self, worker=None):
        os.environ["XLA_FLAGS"] = _with_flags(os.environ.get("XLA_FLAGS"))
        import jax

        jax.config.update("jax_enable_x64", self.enable_x64)
        if self.cache_dir is not None:
            use_compilation_cache(self.cache_dir)


def use_compilation_cache(cache_dir: str | os.PathLike) -> None:
    """Read and write this process's compiled programs in the persistent XLA cache `cache_dir`
    (created if missing). Every program is worth caching here, the cheap ones too and
    whatever their size: a sweep's or a batch of records' programs are met again in the
    next run."""
    import jax

    pathlib.Path(cache_dir).mkdir(parents=True, exist_ok=True)
    jax.config.update("jax_compilation_cache_dir", str(cache_dir))
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)


def local_cluster(n_workers: int, **kwargs):
    """A LocalCluster of `n_workers` single-threaded worker processes, spawned (never forked
    after JAX has started its threads), each with `single_thread_env()`; keyword arguments
    go to `distributed.LocalCluster`."""
    import dask
    from distributed import LocalCluster

    with dask.config.set({"distributed.worker.multiprocessing-method": "spawn"}):
        return LocalCluster(
            n_workers=n_workers,
            threads_per_worker=1,
            processes=True,
            env=single_thread_env(),
            dashboard_address=kwargs.pop("dashboard_address", None),
            **kwargs,
        )


_CONTEXTS: dict = {}


def chunk_task(spec, chunk_id: int):
    """Compute one chunk on a worker: (chunk_id, dataset, compute wall time s, "host:pid")."""
    from ._compute import ChunkContext, compute_chunk

    ctx = _CONTEXTS.get(spec.hash)
    if ctx is None:
        # one context per sweep per worker process (its track extents are reused by later chunks)
        _CONTEXTS.clear()
        ctx = _CONTEXTS[spec.hash] = ChunkContext(spec)
    t0 = time.perf_counter()
    ds = compute_chunk(ctx, chunk_id)
    return chunk_id, ds, time.perf_counter() - t0, f"{socket.gethostname()}:{os.getpid()}"


def cache_is_cold(cache_dir: str | None) -> bool:
    """True when the compilation cache holds no entry yet (or there is none)."""
    if cache_dir is None:
        return True
    p = pathlib.Path(cache_dir)
    return not (p.is_dir() and any(p.iterdir()))


def connect(scheduler: str, timeout_s: float = CONNECT_TIMEOUT_S):
    """A Client of the scheduler at `scheduler` (an address, or the JSON file `dask scheduler
    --scheduler-file` writes); SweepClusterError within about `timeout_s` if it cannot be reached."""
    from distributed import Client

    try:
        if os.path.isfile(scheduler):
            return Client(scheduler_file=scheduler, timeout=timeout_s)
        return Client(scheduler, timeout=timeout_s)
    except (OSError, TimeoutError, ValueError) as e:
        raise SweepClusterError(
            f"scheduler {scheduler!r}: cannot connect within {timeout_s:g} s ({type(e).__name__}: {e}); give a running "
            "scheduler's address (tcp://host:8786) or its scheduler file; nothing was written"
        ) from None


def run_on_cluster(run, pending, max_chunks, *, workers, scheduler, client, cache_dir, on_result) -> None:
    """Compute the `pending` chunks as tasks on a Dask cluster (`client`'s, else a LocalCluster of
    `workers`); `on_result(cid, ds, wall, where)` records each.

    At most about two tasks per worker thread are submitted ahead (the pending chunks are
    produced lazily: a sweep may have very many). On a cold compilation cache the first
    chunk runs alone, so that one worker compiles and the others load its programs.
    """
    import dask
    import jax
    from distributed import Client, KilledWorker, as_completed

    cluster = None
    if client is None:
        cluster = local_cluster(workers)
        client = Client(cluster)
    try:
        client.register_plugin(WorkerSetup(jax.config.jax_enable_x64, cache_dir), name=WorkerSetup.name)
        spec_f = client.scatter(run.spec, broadcast=True)
        n_threads = max(1, sum(client.nthreads().values()))
        where = f"LocalCluster of {workers} worker processes" if cluster is not None else f"the cluster at {scheduler} ({n_threads} worker threads now)"
        run.say(f"computing chunks on {where}; compilation cache {cache_dir}")
        key_of = lambda cid: f"railgear-chunk-{run.spec.hash[:12]}-{cid}"
        it = iter(pending)
        submitted = 0

        def submit_next(ac) -> bool:
            nonlocal submitted
            if max_chunks is not None and submitted >= max_chunks:
                return False
            cid = next(it, None)
            if cid is None:
                return False
            ac.add(client.submit(chunk_task, spec_f, cid, key=key_of(cid), pure=False))
            submitted += 1
            return True

        ac = as_completed()
        first_alone = cache_is_cold(cache_dir)
        submit_next(ac)
        if not first_alone:
            for _ in range(2 * n_threads - 1):
                submit_next(ac)
        for fut in ac:
            try:
                cid, ds, wall, host = fut.result()
            except KilledWorker as e:
                raise SweepClusterError(
                    f"{fut.key} was lost with its worker {dask.config.get('distributed.scheduler.allowed-failures') + 1} times "
                    f"(the last on {e.last_worker.address if getattr(e, 'last_worker', None) else '?'}); the chunks done so far "
                    "are stored: run again to resume"
                ) from None
            fut.release()
            on_result(cid, ds, wall, host)
            n_threads = max(1, sum(client.nthreads().values()))
            while ac.count() < 2 * n_threads and submit_next(ac):
                pass
    finally:
        if cluster is not None:  # a given client is closed by its owner
            client.close(timeout=10)
            cluster.close(timeout=10)


def default_cache_dir(store_root: pathlib.Path, given: str | os.PathLike | None) -> str:
    """The compilation cache: `given`, else $JAX_COMPILATION_CACHE_DIR, else STORE/.jax_cache."""
    if given is not None:
        return str(pathlib.Path(given).resolve())
    env = os.environ.get("JAX_COMPILATION_CACHE_DIR")
    if env:
        return str(pathlib.Path(env).resolve())
    return str((store_root / ".jax_cache").resolve())
