"""`identify_many`'s batches as dask.distributed tasks, on the layer `railgear sweep` uses
(`study.sweep._dask`: the local cluster of single-threaded worker processes, the worker set-up
with the shared compilation cache).

The workers only compute (`batch_task` returns the batch's `Identification`s); the driving
process writes every result file. A worker lost mid-batch loses only its task: the scheduler
runs it again on another worker (up to `distributed.scheduler.allowed-failures` times), and a
result delivered twice is stored once.
"""

from __future__ import annotations

import contextlib
import os
import socket


def batch_task(sets, vehicle, run_kw: dict, windows: dict, given: bool):
    """Identify one batch of records ({drive: Problem} each) on a worker: (its `Identification`s, "host:pid")."""
    from ._identify import identify_drives

    return identify_drives(sets, vehicle, given=given, **run_kw, windows=windows), f"{socket.gethostname()}:{os.getpid()}"


def run_on_cluster(run, batches, size: int, *, workers, scheduler, cache_dir) -> None:
    """Every batch as a task; `run.take` / `run.fail` store each result as it arrives. A batch
    that raises is split into its records, each a task again (padded to `size` with itself)."""
    from distributed import Client

    from ..study.sweep._dask import connect, local_cluster

    with contextlib.ExitStack() as stack:  # closes the client, then the cluster, however the loop ends
        if scheduler is None:
            client = stack.enter_context(Client(stack.enter_context(local_cluster(workers))))
        else:
            client = stack.enter_context(connect(scheduler))  # the sweeps' connection: one timeout, one message
        _run(client, run, batches, size, where=f"a LocalCluster of {workers} worker processes" if scheduler is None
             else f"the cluster at {scheduler}", cache_dir=cache_dir)


def _run(client, run, batches, size: int, *, where: str, cache_dir) -> None:
    """The workers set up (x64, one thread, the shared cache), the batches submitted, each result stored."""
    import dask
    import jax
    from distributed import KilledWorker, as_completed

    from ..study.sweep._dask import WorkerSetup

    client.register_plugin(WorkerSetup(jax.config.jax_enable_x64, cache_dir), name=WorkerSetup.name)
    vehicle = client.scatter(run.vehicle, broadcast=True)
    run.progress.say(f"identifying on {where}; compilation cache {cache_dir}")
    meta = {}

    def submit(idx, probs, windows):
        fut = client.submit(batch_task, probs, vehicle, run.run_kw, windows, run.given, pure=False)
        meta[fut.key] = (idx, windows)
        return fut

    ac = as_completed([submit(*b) for b in batches])
    for fut in ac:
        idx, windows = meta.pop(fut.key)
        try:
            results, _host = fut.result()
        except KilledWorker as e:
            lost = f"lost with its worker {dask.config.get('distributed.scheduler.allowed-failures') + 1} times"
            run.fail(idx, RuntimeError(f"{lost} (the last on {getattr(getattr(e, 'last_worker', None), 'address', '?')})"))
            continue
        except Exception as e:  # noqa: BLE001 - a failing record gets its row; the others go on
            if len(idx) == 1:
                run.fail(idx, e)
            else:
                for i in idx:
                    ac.add(submit([i], [run.problems[i]] * size, windows))
            continue
        finally:
            fut.release()
        run.take(idx, results, windows)
