"""Sweeps on a dask.distributed cluster of 2 local worker processes.

The store two workers write equals a one-worker run bit for bit, and a worker killed with
SIGKILL in the middle of a chunk loses nothing: the chunk is computed again on another worker
and entered in the store once. The reference runs on one worker so that both sides run the
same single-threaded programs: this process's XLA kernels use both cores, whose sums in
another order differ in the last bits (about 3e-12 relative in `rms`). The spec has the shapes
of tests/study/test_sweep.py (8 cases of 0.05 s, chunks of 2); the workers share one
persistent compilation cache for the module.
"""

from __future__ import annotations

import collections
import json
import os
import signal
import threading
import time

import numpy as np
import pytest

from railgear_jax import _cluster, open_sweep, run_sweep

SPEC = {
    "sweep": {"duration_s": 0.05, "chunk_size": 2, "signals": ["gearbox_acc_z"], "signal_rate_hz": 5000},
    "fixed": {"spall_width_mm": 4, "spall_depth_mm": 4},
    "grid": {"spall_length_mm": [0, 8, 16, 20], "speed_kmh": [40, 60], "vehicle.kb": [1.0e8]},
}
N_CHUNKS = 4

# A test that starts worker processes waits for them to import JAX and trace the simulator
# (tens of seconds on a busy 2-core machine, more with a cold compilation cache): over the
# budget of the default run, so those are marked slow.


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("jax-cache")


@pytest.fixture(scope="module")
def reference(tmp_path_factory, cache):
    """The same sweep on a cluster of one worker, one chunk after another."""
    store = tmp_path_factory.mktemp("ref") / "store"
    rep = run_sweep(SPEC, store, workers=1, compilation_cache=cache, progress=False)
    assert rep.complete and sorted(rep.computed) == list(range(N_CHUNKS))
    return store


def _events(store, name):
    return [json.loads(line) for line in (store / "log.jsonl").read_text().splitlines() if json.loads(line)["event"] == name]


def _same_as_reference(store, reference):
    got, want = open_sweep(store), open_sweep(reference)
    assert got.attrs["complete"] == 1 and got.attrs["spec_hash"] == want.attrs["spec_hash"]
    assert set(got.data_vars) == set(want.data_vars)
    for name in want.data_vars:
        assert got[name].dims == want[name].dims
        np.testing.assert_array_equal(got[name].values, want[name].values, err_msg=name)


def _each_chunk_written_once(store) -> dict[int, str]:
    done = collections.Counter(e["chunk"] for e in _events(store, "chunk_done"))
    assert sorted(done) == list(range(N_CHUNKS)) and set(done.values()) == {1}, done
    return {e["chunk"]: e["worker"] for e in _events(store, "chunk_done")}


@pytest.mark.slow
def test_two_workers_store_equals_a_one_worker_run(reference, cache, tmp_path):
    store = tmp_path / "store"
    rep = run_sweep(SPEC, store, workers=2, compilation_cache=cache, progress=False)
    assert rep.complete and sorted(rep.computed) == list(range(N_CHUNKS)) and rep.n_failed == 0
    where = _each_chunk_written_once(store)
    pids = {int(w.rsplit(":", 1)[1]) for w in where.values()}
    assert os.getpid() not in pids  # computed by the worker processes, written here
    assert not (store / ".lock").exists()
    assert any(cache.iterdir())  # the workers filled the shared compilation cache
    _same_as_reference(store, reference)
    # resuming a complete store computes nothing and starts no cluster
    again = run_sweep(SPEC, store, workers=2, compilation_cache=cache, progress=False)
    assert again.computed == [] and again.skipped == list(range(N_CHUNKS))
    assert len(_events(store, "run_start")) == 2


def _executing(dask_worker):
    return os.getpid(), [str(ts.key) for ts in dask_worker.state.executing]


@pytest.mark.slow
def test_worker_killed_mid_chunk_is_recomputed_elsewhere_and_written_once(reference, cache, tmp_path):
    from distributed import Client

    store = tmp_path / "store"
    with _cluster.local_cluster(2) as cluster, Client(cluster) as client:
        result: dict = {}

        def sweep():
            try:
                result["rep"] = run_sweep(SPEC, store, scheduler=cluster.scheduler_address, compilation_cache=cache, progress=False)
            except BaseException as e:  # noqa: BLE001 - handed to the test thread
                result["error"] = e

        t = threading.Thread(target=sweep)
        t.start()
        killed = None
        t0 = time.monotonic()
        while killed is None and t.is_alive():
            assert time.monotonic() - t0 < 300, "no chunk task started in time"
            for pid, keys in client.run(_executing).values():
                if keys:
                    os.kill(pid, signal.SIGKILL)  # mid-chunk: its task is executing
                    killed = pid, keys[0]
                    break
            time.sleep(0.05)
        t.join(timeout=600)
        assert not t.is_alive()
    assert "error" not in result, result.get("error")
    assert killed is not None, "the sweep ended before a worker could be killed"
    assert result["rep"].complete
    pid, key = killed
    chunk = int(key.rsplit("-", 1)[1])
    where = _each_chunk_written_once(store)
    assert int(where[chunk].rsplit(":", 1)[1]) != pid  # the killed chunk was computed by another worker
    assert _events(store, "chunk_duplicate_ignored") == []
    _same_as_reference(store, reference)


def test_workers_and_scheduler_are_checked_before_any_work(tmp_path):
    from railgear_jax.cli import main

    for kw, words in [
        ({"workers": 0}, ["workers", "0", "positive"]),
        ({"workers": 2, "scheduler": "tcp://x:1"}, ["not both"]),
        ({"scheduler": ""}, ["scheduler", "address"]),
    ]:
        with pytest.raises(ValueError) as e:
            run_sweep(SPEC, tmp_path / "s", progress=False, **kw)
        assert all(w in str(e.value) for w in words), str(e.value)
    assert not (tmp_path / "s").exists()
    assert main(["sweep", "--set", "duration_s=0.05", "--grid", "speed_kmh=40", "--out", str(tmp_path / "c"), "--workers", "0"]) == 2
    assert main(["sweep", "--set", "duration_s=0.05", "--grid", "speed_kmh=40", "--out", str(tmp_path / "c"), "--workers", "2", "--scheduler", "tcp://x:1"]) == 2
    assert not (tmp_path / "c").exists()


def test_an_unreachable_scheduler_is_a_clear_error(tmp_path, capsys):
    import dask
    import distributed  # noqa: F401 - its config defaults loaded before `dask.config.set` saves the config to restore

    from railgear_jax.cli import main
    from railgear_jax.study.sweep import SweepClusterError

    with dask.config.set({"distributed.comm.timeouts.connect": "1s"}):
        with pytest.raises(SweepClusterError, match="scheduler 'tcp://127.0.0.1:9'.*cannot connect"):
            run_sweep(SPEC, tmp_path / "s", scheduler="tcp://127.0.0.1:9", progress=False)
        assert not (tmp_path / "s").exists()  # connected before anything is written
        argv = ["sweep", "--set", "duration_s=0.05", "--grid", "speed_kmh=40", "--out", str(tmp_path / "c"), "--scheduler", "tcp://127.0.0.1:9"]
        assert main(argv) == 2
    assert "cluster error: scheduler 'tcp://127.0.0.1:9'" in capsys.readouterr().err


# ---- reading a large store lazily ---------------------------------------------------------------
def _benchmark_module():
    import importlib.util
    import pathlib

    path = pathlib.Path(__file__).resolve().parents[2] / "benchmarks" / "sweep.py"
    spec = importlib.util.spec_from_file_location("railgear_benchmark_sweep", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.parametrize("track_axis", [False, True])
def test_open_sweep_is_lazy_and_reads_each_chunk_in_place(tmp_path, monkeypatch, track_axis):
    """A synthetic store (random indicators written by the runner's own writer, no simulation):
    opening reads no chunk's data; one indicator reads that variable once per chunk file;
    the values are each file's, at its cases' places, also when the chunks hold cases out of
    order (a track axis that varies fastest: its groups interleave)."""
    import xarray as xr

    from railgear_jax.study.sweep import SweepSpec, _open

    bench = _benchmark_module()
    d = bench.synthetic_spec(6, 10, chunk_size=20)
    if track_axis:
        d["grid"]["track"] = ["none", "fra6"]
    store = tmp_path / "store"
    bench.write_synthetic_store(store, d)
    spec = SweepSpec.from_dict(d)
    assert (spec.chunk(0) != tuple(range(20))) == track_axis  # the out-of-order case is exercised

    reads = collections.Counter()
    real = _open._read_variable

    def counting(path, name, dtype):
        reads[name] += 1
        return real(path, name, dtype)

    monkeypatch.setattr(_open, "_read_variable", counting)
    ds = open_sweep(store)
    assert sum(reads.values()) == 0  # opening verified the checksums and read no data
    rms = ds["rms"].values
    assert reads == {"rms": spec.n_chunks}
    want = np.full((spec.n_cases, 2, 1), np.nan)
    for k in range(spec.n_chunks):
        with xr.open_dataset(store / "chunks" / f"chunk_{k:06d}.nc", engine="h5netcdf") as f:
            want[f["case"].values] = f["rms"].values
    assert np.all(np.isfinite(want))
    np.testing.assert_array_equal(rms.reshape(spec.n_cases, 2, 1), want)
    np.testing.assert_array_equal(ds["status"].values.reshape(-1), np.zeros(spec.n_cases))
    np.testing.assert_array_equal(ds["case_index"].values.reshape(-1), np.arange(spec.n_cases))
    assert list(np.unique(ds["message"].values)) == [""]
