"""`identify_many`'s batches as dask.distributed tasks, on the cluster layer sweeps use
(`railgear_jax._cluster`: single-threaded worker processes sharing the compilation cache).

The workers only compute (`batch_task` returns the batch's `Identification`s); the driving
process writes every result file. A worker lost mid-batch loses only its task: the scheduler
runs it again on another worker (up to `distributed.scheduler.allowed-failures` times), and a
result delivered twice is stored once.
"""

from __future__ import annotations

import os
import socket

from .._cluster import ClusterError, cluster_client, run_tasks


def batch_task(sets, vehicle, run_kw: dict, windows: dict, given: bool):
    """Identify one batch of records ({drive: Problem} each) on a worker: (its `Identification`s, "host:pid")."""
    from ._identify import identify_drives

    return identify_drives(sets, vehicle, given=given, **run_kw, windows=windows), f"{socket.gethostname()}:{os.getpid()}"


def run_on_cluster(run, batches, size: int, *, workers, scheduler, cache_dir) -> None:
    """Every batch as a task; `run.take` / `run.fail` store each result as it arrives. A batch
    that raises is split into its records, each a task again (padded to `size` with itself)."""
    with cluster_client(workers, scheduler) as client:
        where = f"a LocalCluster of {workers} worker processes" if scheduler is None else f"the cluster at {scheduler}"
        run.progress.say(f"identifying on {where}; compilation cache {cache_dir}")
        vehicle = client.scatter(run.vehicle, broadcast=True)
        task = lambda idx, probs, windows: ((idx, windows), (probs, vehicle, run.run_kw, windows, run.given))

        def failed(tag, error):
            idx, windows = tag
            if len(idx) == 1 or isinstance(error, ClusterError):  # a lost batch is not split
                run.fail(idx, error)
                return []
            return [task([i], [run.problems[i]] * size, windows) for i in idx]

        run_tasks(client, batch_task, (task(*b) for b in batches), lambda tag, out: run.take(tag[0], out[0], tag[1]),
                  on_error=failed, cache_dir=cache_dir)
