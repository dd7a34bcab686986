"""The dask.distributed layer of sweeps and `identify_many`: single-threaded worker processes,
their set-up (x64, the shared compilation cache), the connection, and one task loop in which
the workers only compute and the driving process takes each result (docs/sweeps_cluster.md).

`distributed` is imported on first use: importing this module costs nothing.
"""

from __future__ import annotations

import contextlib
import itertools
import os
import pathlib
from collections.abc import Callable, Iterable
from typing import Any

#: Seconds to wait for a scheduler: a reachable one answers in well under this.
CONNECT_TIMEOUT_S = 5.0

#: XLA flags that keep one worker process on one thread (one Eigen pool, no intra-op split),
#: so N single-threaded workers use N cores without oversubscribing them.
SINGLE_THREAD_XLA_FLAGS = ("--xla_cpu_multi_thread_eigen=false", "intra_op_parallelism_threads=1")


class ClusterError(RuntimeError):
    """The cluster cannot do the work: its scheduler is unreachable, or a task was lost with
    its worker too many times. What was done so far is stored."""


def check_cluster_options(who: str, workers, scheduler) -> None:
    """Refuse, before any work, `workers` and `scheduler` both given, a worker count that is not
    a positive integer, or a scheduler that is not an address (ValueError naming `who`)."""
    from .simulation._validate import check_int

    if workers is not None and scheduler is not None:
        raise ValueError(f"{who}: give workers ({workers!r}) or scheduler ({scheduler!r}), not both")
    try:
        if workers is not None:
            check_int("workers", workers, 1, None, " (a positive number of worker processes)")
    except (TypeError, ValueError) as e:
        raise ValueError(f"{who}: {e}") from None
    if scheduler is not None and not (isinstance(scheduler, str) and scheduler):
        raise ValueError(f"{who}: scheduler must be a scheduler address such as 'tcp://host:8786', got {scheduler!r}")


def _with_flags(existing: str | None) -> str:
    have = (existing or "").split()
    return " ".join([*have, *(f for f in SINGLE_THREAD_XLA_FLAGS if f not in have)])


def single_thread_env() -> dict[str, str]:
    """The environment variables of a single-threaded worker process (XLA_FLAGS, OMP/MKL threads)."""
    return {"XLA_FLAGS": _with_flags(os.environ.get("XLA_FLAGS")), "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}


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


def default_cache_dir(root: pathlib.Path, given: str | os.PathLike | None) -> str:
    """The compilation cache: `given`, else $JAX_COMPILATION_CACHE_DIR, else ROOT/.jax_cache."""
    if given is not None:
        return str(pathlib.Path(given).resolve())
    env = os.environ.get("JAX_COMPILATION_CACHE_DIR")
    if env:
        return str(pathlib.Path(env).resolve())
    return str((pathlib.Path(root) / ".jax_cache").resolve())


def cache_is_cold(cache_dir: str | None) -> bool:
    """True when the compilation cache holds no entry yet (or there is none)."""
    p = pathlib.Path(cache_dir) if cache_dir is not None else None
    return p is None or not (p.is_dir() and any(p.iterdir()))


def set_up_worker(enable_x64: bool, cache_dir: str | None) -> None:
    """Prepare a worker process: x64 as in the client, one XLA thread pool (where JAX's backend
    is not yet initialised: a fresh worker), the shared compilation cache."""
    os.environ["XLA_FLAGS"] = _with_flags(os.environ.get("XLA_FLAGS"))
    import jax

    jax.config.update("jax_enable_x64", bool(enable_x64))
    if cache_dir is not None:
        use_compilation_cache(cache_dir)


def _worker_plugin(enable_x64: bool, cache_dir: str | None):
    """A `distributed.WorkerPlugin` running `set_up_worker`: registered by the client, it also
    runs on workers that join later (made here so that `distributed` loads only when used)."""
    from distributed import WorkerPlugin

    class WorkerSetup(WorkerPlugin):
        name = "railgear-worker-setup"

        def setup(self, worker=None):
            set_up_worker(enable_x64, cache_dir)

    return WorkerSetup()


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


def connect(scheduler: str, timeout_s: float = CONNECT_TIMEOUT_S):
    """A Client of the scheduler at `scheduler` (an address, or the JSON file `dask scheduler
    --scheduler-file` writes); ClusterError within about `timeout_s` if it cannot be reached."""
    from distributed import Client

    try:
        if os.path.isfile(scheduler):
            return Client(scheduler_file=scheduler, timeout=timeout_s)
        return Client(scheduler, timeout=timeout_s)
    except (OSError, TimeoutError, ValueError) as e:
        raise ClusterError(
            f"scheduler {scheduler!r}: cannot connect within {timeout_s:g} s ({type(e).__name__}: {e}); give a running "
            "scheduler's address (tcp://host:8786) or its scheduler file; nothing was written"
        ) from None


@contextlib.contextmanager
def cluster_client(workers: int | None = None, scheduler: str | None = None, client=None):
    """`client` (closed by its owner), else a Client of `scheduler` (`connect`) or of a
    LocalCluster of `workers`, closed on exit."""
    if client is not None:
        yield client
        return
    from distributed import Client

    if scheduler is not None:
        with connect(scheduler) as own:
            yield own
        return
    with local_cluster(workers) as cluster, Client(cluster) as own:
        yield own


def n_threads(client) -> int:
    """The worker threads of `client`'s cluster now (workers may join or leave)."""
    return max(1, sum(client.nthreads().values()))


def run_tasks(client, fn: Callable, tasks: Iterable[tuple[Any, tuple]], on_result: Callable, *, cache_dir: str | None,
              on_error: Callable | None = None, key: Callable | None = None) -> None:
    """Run `fn(*args)` for each `(tag, args)` of `tasks` on `client`'s workers (set up by
    `set_up_worker` with the cache `cache_dir`); in this process, `on_result(tag, result)` as
    each arrives.

    A task whose worker dies is run again on another (up to
    `distributed.scheduler.allowed-failures` times); one that raises, or is lost that often
    (a ClusterError), goes to `on_error(tag, error)`, which returns the `(tag, args)` to run in
    its place, or without `on_error` raises. `tasks` is read lazily, about two per worker
    thread ahead (a sweep may have very many); on a cold cache the first runs alone, so that
    one worker compiles and the others load its programs. `key(tag)`: a task's name.
    """
    import dask
    import jax
    from distributed import KilledWorker, as_completed

    client.register_plugin(_worker_plugin(jax.config.jax_enable_x64, cache_dir), name="railgear-worker-setup")
    todo, tag_of, running = iter(tasks), {}, as_completed()

    def submit(n: int) -> None:
        for tag, args in itertools.islice(todo, max(n, 0)):
            fut = client.submit(fn, *args, key=None if key is None else key(tag), pure=False)
            tag_of[fut.key] = tag
            running.add(fut)

    submit(1 if cache_is_cold(cache_dir) else 2 * n_threads(client))
    for fut in running:
        tag, error = tag_of.pop(fut.key), None
        try:
            result = fut.result()
        except KilledWorker as e:
            last = getattr(getattr(e, "last_worker", None), "address", "?")
            n = dask.config.get("distributed.scheduler.allowed-failures") + 1
            error = ClusterError(f"{fut.key} was lost with its worker {n} times (the last on {last}); what was done "
                                 "so far is stored: run again to resume")
        except Exception as e:  # noqa: BLE001 - handed to on_error
            error = e
        finally:
            fut.release()
        if error is None:
            on_result(tag, result)
        elif on_error is None:
            raise error
        else:
            todo = itertools.chain(on_error(tag, error), todo)
        submit(2 * n_threads(client) - running.count())
