"""Faults of a sweep store and careless inputs: each detected, reported, repaired or refused, nothing lost.

One small reference sweep (3 chunks of 2 cases, 0.05 s each, the same batched leaves and
shapes as tests/study/test_sweep.py, so the compiled programs are shared) is run once; every
fault test damages a copy of it and checks that a rerun restores the reference bit for bit.
"""

from __future__ import annotations

import errno
import hashlib
import json
import os
import pathlib
import shutil
import socket
import subprocess
import sys
import time

import numpy as np
import pytest

import railgear_jax as rg
from railgear_jax import (
    SweepSpec,
    SweepSpecError,
    SweepStoreError,
    open_sweep,
    run_sweep,
)
from railgear_jax.study.sweep import SweepStoreWarning, _compute, _store

SPEC = {
    "sweep": {"duration_s": 0.05, "chunk_size": 2, "signals": ["gearbox_acc_z"], "signal_rate_hz": 5000},
    "fixed": {"spall_width_mm": 4, "spall_depth_mm": 4},
    "grid": {"spall_length_mm": [0, 8, 16], "speed_kmh": [40, 60], "vehicle.kb": [1.0e8]},
}


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    store = tmp_path_factory.mktemp("ref") / "store"
    rep = run_sweep(SPEC, store, progress=False)
    assert rep.complete and rep.computed == [0, 1, 2] and rep.n_failed == 0
    return store


@pytest.fixture
def copy(reference, tmp_path):
    store = tmp_path / "store"
    shutil.copytree(reference, store)
    return store


def _events(store, name):
    return [e for e in _store.Store(store).events() if e["event"] == name]


def _same_as_reference(store, reference):
    got, want = open_sweep(store), open_sweep(reference)
    assert got.attrs["complete"] == 1
    for name in want.data_vars:
        np.testing.assert_array_equal(got[name].values, want[name].values, err_msg=name)


def _digests(store):
    return {str(p.relative_to(store)): hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(store.rglob("*")) if p.is_file()}


# ---- damaged chunk files ------------------------------------------------------------------------
@pytest.mark.parametrize("damage", ["truncate", "delete", "foreign_listed"])
def test_damaged_listed_chunk_is_detected_reported_and_recomputed(copy, reference, damage, capsys):
    chunk = copy / "chunks" / "chunk_000001.nc"
    if damage == "truncate":
        with open(chunk, "r+b") as f:
            f.truncate(5000)
    elif damage == "delete":
        chunk.unlink()
    else:  # another chunk's (valid netCDF) file in its place
        shutil.copy(copy / "chunks" / "chunk_000000.nc", chunk)
    (copy / "sweep.nc").unlink()
    # reading the damaged store raises, naming the chunk and the repair
    with pytest.raises(SweepStoreError, match=r"chunk\(s\) 1 \(.*\) are missing or damaged; run the same `railgear sweep`"):
        open_sweep(copy)
    # or, asked for, returns the intact chunks, warns, and marks the chunk's cases not computed
    with pytest.warns(SweepStoreWarning, match="chunk"):
        ds = open_sweep(copy, allow_partial=True)
    assert ds.attrs["complete"] == 0
    lost = ds["status"].values.reshape(-1)[2:4]
    assert np.all(lost == rg.Status.NOT_COMPUTED) and np.all(np.isnan(ds["rms"].values.reshape(6, -1)[2:4]))
    capsys.readouterr()
    rep = run_sweep(SPEC, copy, progress=False)
    assert rep.repaired == [1] and rep.computed == [1] and rep.skipped == [0, 2] and rep.complete
    err = capsys.readouterr().err
    assert "chunk 1 is damaged" in err and "recomputed" in err
    assert [e["chunk"] for e in _events(copy, "chunk_damaged")] == [1]
    if damage != "delete":  # the damaged bytes are moved aside, not deleted
        assert len(list((copy / "quarantine").glob("chunk_000001.nc.*"))) == 1
    _same_as_reference(copy, reference)


def test_foreign_chunk_file_is_set_aside_and_recomputed(copy, reference, capsys):
    import xarray as xr

    path = copy / "chunks" / "chunk_000002.nc"
    with xr.open_dataset(path, engine="h5netcdf") as ds:
        foreign = ds.load()
    foreign.attrs["spec_hash"] = "0" * 64  # the same cases, made by another spec
    path.unlink()
    foreign.to_netcdf(path, engine="h5netcdf")
    stray = copy / "chunks" / "chunk_000009.nc"  # a chunk number this sweep does not have
    shutil.copy(path, stray)
    rep = run_sweep(SPEC, copy, progress=False)
    assert rep.repaired == [2] and rep.computed == [2] and rep.complete
    err = capsys.readouterr().err
    assert "chunk_000002.nc is not a chunk of this sweep (made by another spec" in err
    assert "chunk_000009.nc is not a chunk of this sweep (chunk number 9" in err
    assert sorted(p.name.split(".nc")[0] for p in (copy / "quarantine").iterdir()) == ["chunk_000002", "chunk_000009"]
    _same_as_reference(copy, reference)


def test_missing_or_damaged_assembled_file_is_rewritten(copy, reference, capsys):
    (copy / "sweep.nc").unlink()
    rep = run_sweep(SPEC, copy, progress=False)
    assert rep.computed == [] and (copy / "sweep.nc").exists()
    assert "sweep.nc is missing" in capsys.readouterr().err
    with open(copy / "sweep.nc", "r+b") as f:
        f.truncate(100)
    run_sweep(SPEC, copy, progress=False)
    assert "sweep.nc is damaged" in capsys.readouterr().err
    import xarray as xr

    with xr.open_dataset(copy / "sweep.nc", engine="h5netcdf") as f:
        np.testing.assert_array_equal(f["rms"].values, open_sweep(reference)["rms"].values)


# ---- the manifest -------------------------------------------------------------------------------
def test_corrupt_manifest_is_refused_untouched_then_rebuilt_from_the_spec(copy, reference, capsys):
    (copy / "manifest.json").write_text('{"format": "railgear-sweep/2", "chunks": {"0": ')  # torn by hand
    before = _digests(copy)
    with pytest.raises(SweepStoreError, match="manifest.json is damaged.*move it aside"):
        run_sweep(SPEC, copy, progress=False)
    with pytest.raises(SweepStoreError, match="manifest.json is damaged"):
        open_sweep(copy)
    assert _digests(copy) == before and not (copy / ".lock").exists()
    os.replace(copy / "manifest.json", copy / "manifest.json.bad")
    rep = run_sweep(SPEC, copy, progress=False)
    assert rep.skipped == [0, 1, 2] and rep.computed == [] and rep.complete
    assert "manifest.json is missing: rebuilding it" in capsys.readouterr().err
    _same_as_reference(copy, reference)


# ---- the lock -----------------------------------------------------------------------------------
def _dead_pid() -> int:
    return int(subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], check=True, capture_output=True, text=True).stdout)


def test_stale_and_empty_locks(copy, capsys):
    lock = copy / ".lock"
    lock.write_text(f"{_dead_pid()} {socket.gethostname()} time\n")
    assert run_sweep(SPEC, copy, progress=False).complete
    assert "removed a stale lock of process" in capsys.readouterr().err
    assert len(_events(copy, "stale_lock_removed")) == 1 and not lock.exists()
    lock.write_text("")  # fresh and empty: another process may be writing it
    with pytest.raises(SweepStoreError, match="unreadable lock"):
        run_sweep(SPEC, copy, progress=False)
    assert lock.exists()
    old = time.time() - 2 * _store.LOCK_GRACE_S
    os.utime(lock, (old, old))  # an empty lock past the grace time is stale
    assert run_sweep(SPEC, copy, progress=False).complete
    assert "removed an unreadable lock" in capsys.readouterr().err and not lock.exists()


def test_a_lock_of_another_host_is_never_judged_stale(tmp_path):
    """A cluster sweep's client may have run on another node: its pid means nothing here."""
    st = _store.Store(tmp_path / "s")
    st.root.mkdir()
    st.lock_path.write_text(f"{_dead_pid()} another-node.cluster time\n")  # dead here, maybe alive there
    with pytest.raises(SweepStoreError, match="in use by process .* on host another-node.cluster.*delete the lock"):
        st.acquire()
    assert st.lock_path.read_text().split()[1] == "another-node.cluster"


def test_lock_is_created_with_its_pid_in_one_step(tmp_path, monkeypatch):
    st = _store.Store(tmp_path / "s")
    seen = []
    real_link = os.link

    def link(src, dst):
        seen.append(pathlib.Path(src).read_text())  # the content the lock appears with
        return real_link(src, dst)

    monkeypatch.setattr(os, "link", link)
    st.acquire()
    assert seen and seen[0].split()[0] == str(os.getpid())
    assert st.lock_path.read_text() == seen[0]
    with pytest.raises(SweepStoreError, match="in use by process"):
        # a second holder is refused while this process lives (the pid is checked, not the age)
        other = _store.Store(tmp_path / "s")
        monkeypatch.setattr(os, "getpid", lambda: -1)
        other.acquire()
    monkeypatch.undo()
    st.release()
    assert not st.lock_path.exists() and not list((tmp_path / "s").glob(".lock.*"))


# ---- a full disk --------------------------------------------------------------------------------
def _failing_writer(monkeypatch, name: str, after: int = 0):
    real = _store.atomic_write
    calls = {"n": 0}

    def write(path, fn):
        if path.name == name:
            calls["n"] += 1
            if calls["n"] > after:

                def full(tmp):
                    fn(tmp)  # part of the data reached the disk before it filled up
                    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

                return real(path, full)
        return real(path, fn)

    monkeypatch.setattr(_store, "atomic_write", write)


def test_full_disk_on_a_chunk_keeps_the_store_and_resumes(reference, tmp_path, monkeypatch):
    store = tmp_path / "store"
    _failing_writer(monkeypatch, "chunk_000001.nc")
    with pytest.raises(SweepStoreError, match="cannot write chunk 1 .*No space left.*keeps its 1 completed chunk.*free disk space"):
        run_sweep(SPEC, store, progress=False)
    spec = SweepSpec.from_dict(SPEC)
    assert sorted(p.name for p in (store / "chunks").iterdir()) == ["chunk_000000.nc"]
    assert _store.Store(store).check_chunk(spec, 0) == (None, _store.ChunkSummary(2, 0, 0, ""))
    assert not list(store.rglob(".*.tmp")) and not (store / ".lock").exists()
    assert [e["chunk"] for e in _events(store, "write_failed")] == [1]
    monkeypatch.undo()
    rep = run_sweep(SPEC, store, progress=False)
    assert rep.computed == [1, 2] and rep.skipped == [0]
    _same_as_reference(store, reference)


def test_full_disk_after_the_chunks_loses_no_chunk(reference, tmp_path, monkeypatch):
    """The disk fills up writing sweep.nc after every chunk: the chunks are kept; a rerun
    computes nothing and writes sweep.nc. The manifest, written before any work, is refused
    before any work when it cannot be written."""
    store = tmp_path / "store"
    _failing_writer(monkeypatch, "manifest.json")
    with pytest.raises(SweepStoreError, match="cannot write .*manifest.json.*nothing was computed"):
        run_sweep(SPEC, store, progress=False)
    assert not list((store / "chunks").glob("*")) if (store / "chunks").exists() else True
    monkeypatch.undo()
    _failing_writer(monkeypatch, "sweep.nc")
    with pytest.raises(SweepStoreError, match="cannot write .*sweep.nc.*every chunk is stored"):
        run_sweep(SPEC, store, progress=False)
    assert len(list((store / "chunks").glob("chunk_*.nc"))) == 3 and not (store / "sweep.nc").exists()
    monkeypatch.undo()
    rep = run_sweep(SPEC, store, progress=False)
    assert rep.computed == [] and rep.skipped == [0, 1, 2] and (store / "sweep.nc").exists()
    _same_as_reference(store, reference)


# ---- one record of what is done: the chunk files ------------------------------------------------
def test_swapped_chunk_is_recomputed(copy, reference, capsys):
    """Chunk 2's (whole, valid) file put in chunk 1's place, with any checksum recorded for
    it copied along: its own record (chunk number, cases) gives it away; it is recomputed."""
    shutil.copy(copy / "chunks" / "chunk_000002.nc", copy / "chunks" / "chunk_000001.nc")
    m = json.loads((copy / "manifest.json").read_text())
    if "chunks" in m:
        m["chunks"]["1"] = dict(m["chunks"]["2"])
        (copy / "manifest.json").write_text(json.dumps(m))
    (copy / "sweep.nc").unlink()
    with pytest.raises(SweepStoreError, match=r"chunk\(s\) 1 \(it holds chunk 2, not 1\)"):
        open_sweep(copy)
    rep = run_sweep(SPEC, copy, progress=False)
    assert rep.repaired == [1] and rep.computed == [1]
    assert "chunk 1 is damaged (it holds chunk 2, not 1)" in capsys.readouterr().err
    _same_as_reference(copy, reference)


def test_chunk_of_another_spec_hash_is_recomputed(copy, reference, capsys):
    """A chunk file whose data are whole but whose spec hash is not this spec's (edited in
    place) is not this sweep's: set aside, recomputed."""
    import h5py

    path = copy / "chunks" / "chunk_000001.nc"
    with h5py.File(path, "r+") as f:
        f.attrs["spec_hash"] = "1" * 64
    with pytest.raises(SweepStoreError, match=r"chunk\(s\) 1 \(made by another spec \(hash 111111111111"):
        open_sweep(copy)
    rep = run_sweep(SPEC, copy, progress=False)
    assert rep.repaired == [1] and rep.computed == [1]
    assert "chunk_000001.nc is not a chunk of this sweep (made by another spec" in capsys.readouterr().err
    assert [e["chunk"] for e in _events(copy, "chunk_damaged")] == [1]
    _same_as_reference(copy, reference)


def test_chunk_whose_data_do_not_match_its_checksum_is_recomputed(copy, reference, capsys):
    """One stored number changed in place (the file stays valid netCDF): its variable's digest
    says so when the variable is read, and the rerun's full check finds and recomputes it."""
    import h5py

    path = copy / "chunks" / "chunk_000000.nc"
    with h5py.File(path, "r+") as f:
        f["rms"][0, 0, 0] = 1.0
    ds = open_sweep(copy)  # the records are whole: the values are checked when read
    np.testing.assert_array_equal(ds["kurtosis"].values, open_sweep(reference)["kurtosis"].values)
    with pytest.raises(SweepStoreError, match=r"chunk_000000.nc: variable rms does not match its checksum.*railgear sweep"):
        ds["rms"].values  # noqa: B018
    assert run_sweep(SPEC, copy, progress=False).repaired == [0]
    assert "chunk 0 is damaged (its variable rms does not match its checksum)" in capsys.readouterr().err
    _same_as_reference(copy, reference)


# ---- careless inputs ----------------------------------------------------------------------------
def test_output_path_is_checked_before_any_work(tmp_path, capsys):
    from railgear_jax.cli import main

    target = tmp_path / "afile"
    target.write_text("x")
    argv = ["sweep", "--set", "duration_s=0.05", "--grid", "speed_kmh=40", "--quiet"]
    for out in (target, target / "below", pathlib.Path("/proc/railgear-store")):
        t0 = time.perf_counter()
        assert main([*argv, "--out", str(out)]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "--out" in err[0] and str(out) in err[0], err
        assert time.perf_counter() - t0 < 5.0  # refused, not computed
    assert target.read_text() == "x"


def test_every_case_invalid_exits_non_zero(tmp_path, capsys):
    from railgear_jax.cli import main

    # an 80 mm spall is longer than the face width: the simulation layer refuses the case
    argv = ["sweep", "--set", "duration_s=0.05", "--fixed", "speed_kmh=40", "--grid", "spall_length_mm=80,90", "--out", str(tmp_path / "s")]
    assert main(argv) == 1
    err = capsys.readouterr().err
    assert "every case (2) is invalid" in err and "face width" in err
    ds = open_sweep(tmp_path / "s")
    assert np.all(ds["status"].values == rg.Status.INVALID_INPUT)


def test_record_shorter_than_the_indicator_minimum_is_refused():
    # 0.1 ms at 10 kHz: one sample; the default window is the whole record
    d = {"sweep": {"duration_s": 0.0001, "chunk_size": 2, "channels": ["gearbox_acc_z"]}, "grid": {"speed_kmh": [40, 60]}}
    with pytest.raises(SweepSpecError, match="the record .* holds 1 samples .* fewer than the indicators' minimum of 8"):
        SweepSpec.from_dict(d)


def test_a_non_finite_indicator_never_has_status_ok():
    """A constant signal has a finite record but a 0/0 kurtosis: the case gets NONFINITE."""
    s = SweepSpec.from_dict({"sweep": {"duration_s": 0.05}, "grid": {"speed_kmh": [40]}}).settings
    x = np.ones((2, 2, 1, 64))
    x[1] += np.sin(np.arange(64))
    ind, finite = _compute.analysis_program(s.indicators, 32)(x, None)
    ind = np.asarray(ind)
    assert bool(np.all(np.asarray(finite))) and np.isnan(ind[0, list(s.indicators).index("kurtosis")]).all()
    code, msg = _compute._case_status(s, 0, True, ind[0], {})
    assert code == rg.Status.NONFINITE and "kurtosis" in msg
    assert _compute._case_status(s, 0, True, ind[1], {}) == (rg.Status.OK, "")
    assert _compute._case_status(s, 0, True, ind[1], {"gearbox_acc_z": np.array([np.inf])})[0] == rg.Status.NONFINITE


def test_case_count_is_checked_without_enumerating():
    axes = {f"vehicle.{k}": [1.0e6 + i for i in range(10)] for k in ("kzp", "kxp", "kzs", "kxs", "kb", "kc", "kzgh", "kxgh")}
    big = {"sweep": {"duration_s": 0.05}, "fixed": {"speed_kmh": 40}, "grid": {"spall_length_mm": list(range(100)), **axes}}
    t0 = time.perf_counter()
    with pytest.raises(SweepSpecError, match=r"1e\+10 cases .* max_cases = 1000000"):
        SweepSpec.from_dict(big)
    big["sweep"]["max_cases"] = 10**10
    spec = SweepSpec.from_dict(big)  # accepted when the limit is raised: nothing is materialised
    assert spec.n_cases == 10**10 and spec.n_chunks == 10**10 // 8 and spec.lanes == 8
    last = spec.chunk(spec.n_chunks - 1)
    assert last == tuple(range(10**10 - 8, 10**10))
    np.testing.assert_allclose(spec.cases(last[-1:])["spall_length"], [99e-3])
    assert time.perf_counter() - t0 < 5.0
    assert spec.hash == SweepSpec.from_dict({**big, "sweep": {"duration_s": 0.05, "max_cases": 10**11}}).hash


def test_lazy_chunks_equal_an_explicit_grouping():
    d = {
        "sweep": {"duration_s": 0.05, "chunk_size": 3},
        "grid": {"speed_kmh": [40, 50, 60], "spall_on": ["pinion", "gear"], "spall_length_mm": [0, 4], "track": ["none", "fra6"]},
    }
    spec = SweepSpec.from_dict(d)
    cols = spec.cases()
    groups: dict = {}
    for i in range(spec.n_cases):
        groups.setdefault((cols["spall_on"][i], cols["track"][i]), []).append(i)
    want = [tuple(m[j : j + 3]) for m in groups.values() for j in range(0, len(m), 3)]
    assert spec.chunks() == want and spec.lanes == 3


def test_a_sweep_smaller_than_a_chunk_is_not_padded():
    one = SweepSpec.from_dict({"sweep": {"duration_s": 0.05, "chunk_size": 8}, "grid": {"speed_kmh": [40]}})
    assert one.chunks() == [(0,)] and one.lanes == 1
    lst = SweepSpec.from_dict({"sweep": {"duration_s": 0.05, "chunk_size": 8}, "case": [{"speed_kmh": 40, "track": t} for t in ("none", "fra6", "none")]})
    assert lst.chunks() == [(0, 2), (1,)] and lst.lanes == 2


def test_open_sweep_of_no_store_is_a_clear_error(tmp_path):
    with pytest.raises(SweepStoreError, match="no such directory"):
        open_sweep(tmp_path / "absent")
    with pytest.raises(SweepStoreError, match="no manifest.json"):
        open_sweep(tmp_path)


def test_track_extent_is_one_per_group_and_covers_every_case():
    """Every chunk of a track group asks for the same extent: a seed gives one profile."""
    from railgear_jax.simulation import track_extent

    d = {"sweep": {"duration_s": 0.05, "chunk_size": 2}, "grid": {"speed_kmh": [40, 70, 100], "track": ["fra6", "none"], "seed": [0, 1]}}
    spec = SweepSpec.from_dict(d)
    fra6 = [k for k in range(spec.n_chunks) if spec.cases(spec.chunk(k)[:1])["track"][0] == "fra6"]
    extents = {_compute.ChunkContext(spec).extent(k, {"track": "fra6", "scenario": "constant", "spall_on": "pinion"}) for k in fra6}
    assert len(extents) == 1
    (length, start), = extents
    members = [i for k in fra6 for i in spec.chunk(k)]
    veh, scen, _, _ = _compute.build_inputs(spec.settings, spec.cases(members), {"scenario": "constant"}, frozenset())
    assert (length, start) == track_extent(veh, scen)  # the fastest case (100 km/h) sets it
    slow, _ = track_extent(*_compute.build_inputs(spec.settings, spec.cases(members[:2]), {"scenario": "constant"}, frozenset())[:2])
    assert length > slow
