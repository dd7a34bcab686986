"""Many records in one call (`identify_many`, `railgear identify ... --out DIR`): a row per record,
bad records beside good ones, resume after a kill, a changed file recomputed, one program per
group of records, outputs checked before anything compiles.

The fast tests replace the compiled fit (`_identify.identify_problems`, or the Dask task) by a
cheap stand-in (`_many_stand_in.py`) whose result depends on each record's own features and on
the windows it is run with, so that a record run in another batch, another group or not at all
shows; the slow test runs the real fit on 0.4 s records (2 iterations, 5 profile points).
"""

import csv
import json
import math

import numpy as np
import pytest
from _many_stand_in import stand_in_fit
from _shared import record

import railgear_jax as rg
from railgear_jax.identification import (
    SUMMARY_COLUMNS,
    RecordError,
    _identify,
    identify_many,
)

KMH = rg.KMH
FAST = {"iterations": 2, "profile_points": 5}


@pytest.fixture
def stand_in(monkeypatch):
    calls = []

    def fake(problems, vehicle, **kw):
        calls.append((len(problems), kw["windows"]["n_window"]))
        return stand_in_fit(problems, vehicle, **kw)

    monkeypatch.setattr(_identify, "identify_problems", fake)
    return calls


def _records(d, speeds_kmh=(62.0, 65.0, 63.0, 66.0, 64.0), fs=10_000.0):
    """One record per speed (0.4 s), .nc and .csv alternating; the default speeds are in one speed
    band (59.8-71.1 km/h)."""
    d.mkdir(exist_ok=True)
    paths = []
    for k, v in enumerate(speeds_kmh):
        ds = record(duration=0.4, fs=fs, v=v * KMH)
        ds["gearbox_acc_z"].values[:, 0] *= 1.0 + 0.1 * k  # a different record each
        if k % 2:
            p = d / f"r{k}.csv"
            z, x = ds.gearbox_acc_z.values, ds.gearbox_acc_x.values
            np.savetxt(p, np.column_stack([ds.time.values, z[:, 0], x[:, 0], ds.speed.values]), delimiter=",",
                       header="time_s,acc_z_1_m_s2,acc_x_1_m_s2,speed_m_s", comments="")
        else:
            p = d / f"r{k}.nc"
            ds.to_netcdf(p)
        paths.append(p)
    return paths


def _summary(out):
    with open(out / "summary.csv") as f:
        return list(csv.DictReader(f))


def _results(out, paths):
    return {p.name: json.loads((out / f"{p.stem}.json").read_text()) for p in paths}


def _same(a, b):
    keys = ("estimate_mm", "interval_95_mm", "status", "detected", "detection_statistic", "record_sha256", "model_windows")
    return {k: a[k] for k in keys} == {k: b[k] for k in keys}


def test_every_record_has_its_row_and_a_bad_record_its_reason(tmp_path, stand_in):
    paths = _records(tmp_path / "in")
    bad = tmp_path / "in" / "nan.nc"
    ds = record(duration=0.4)
    ds["gearbox_acc_z"].values[7, 0] = np.nan
    ds.to_netcdf(bad)
    rep = identify_many([tmp_path / "in"], tmp_path / "out", progress=False, **FAST)
    rows = _summary(tmp_path / "out")
    names = sorted(p.name for p in [*paths, bad])
    assert [r["record"] for r in rows] == names and list(rows[0]) == list(SUMMARY_COLUMNS)
    by = {r["record"]: r for r in rows}
    assert by["nan.nc"]["status"] == "refused" and "NaN" in by["nan.nc"]["reason"] and by["nan.nc"]["length_mm"] == ""
    for p in paths:
        r = by[p.name]
        assert r["status"] == "converged" and r["reason"] == ""
        assert float(r["length_lo_mm"]) < float(r["length_mm"]) < float(r["length_hi_mm"])
        assert r["detected"] in ("True", "False") and float(r["D0_likelihood_ratio"]) > 0
        # one housing, drive 1: the drive found when detected, none (empty) when not
        assert math.isclose(float(r["record_s"]), 0.4) and r["drive"] == ("1" if r["detected"] == "True" else "")
    assert rep.n_failed == 0 and len(rep.computed) == len(paths)
    # one group (same sample rate and housing): every batch is one program of the default batch size
    assert {c for c in stand_in} == {(4, stand_in[0][1])} and rep.groups == 1
    stored = json.loads((tmp_path / "out" / "r0.json").read_text())
    import hashlib

    assert stored["record_sha256"] == hashlib.sha256(paths[0].read_bytes()).hexdigest()
    assert stored["wheelset"] == (1 if stored["detected"] else None) and stored["settings"]["iterations"] == 2
    assert list(stored["drives"]) == ["1"] and stored["settings"]["wheelset"] == "auto"


def test_a_record_that_raises_fails_alone_and_sets_the_exit_status(tmp_path, stand_in, capsys, monkeypatch):
    from railgear_jax.cli import main

    paths = _records(tmp_path / "in", speeds_kmh=(62.0, 64.0, 63.0))
    pos = _identify.identify_problems

    def failing(problems, vehicle, **kw):
        if any(float(p.shaft) == float(failing.bad) for p in problems):
            raise FloatingPointError("stand-in fit diverged")
        return pos(problems, vehicle, **kw)

    from railgear_jax.identification import build_problem

    failing.bad = build_problem(rg.read_record_csv(paths[1]), rg.Vehicle()).shaft
    monkeypatch.setattr(_identify, "identify_problems", failing)
    rc = main(["identify", *map(str, paths), "--out", str(tmp_path / "out"), "--quiet", "--iterations", "2"])
    rows = {r["record"]: r for r in _summary(tmp_path / "out")}
    assert rc == 1, capsys.readouterr().err
    assert rows["r1.csv"]["status"] == "error" and "FloatingPointError: stand-in fit diverged" in rows["r1.csv"]["reason"]
    assert rows["r0.nc"]["status"] == rows["r2.nc"]["status"] == "converged"
    assert not (tmp_path / "out" / "r1.json").exists()
    assert "3 records: 2 identified" in capsys.readouterr().out


def test_a_killed_run_resumes_to_the_uninterrupted_results(tmp_path, stand_in):
    paths = _records(tmp_path / "in")
    whole = identify_many(paths, tmp_path / "whole", progress=False, batch=2, **FAST)
    seen = []

    def kill_after_3(done, total, row):
        seen.append(row["record"])
        if done == 3:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        identify_many(paths, tmp_path / "part", progress=kill_after_3, batch=2, **FAST)
    assert len(list((tmp_path / "part").glob("r*.json"))) == 3  # the kill lost the record in flight (r3)
    rep = identify_many(paths, tmp_path / "part", progress=False, batch=2, **FAST)
    assert sorted(rep.skipped) == sorted(seen) and sorted(rep.computed) == sorted(p.name for p in paths if p.name not in seen)
    a, b = _results(tmp_path / "whole", paths), _results(tmp_path / "part", paths)
    assert all(_same(a[n], b[n]) for n in a)
    assert [r["status"] for r in whole.rows] == [r["status"] for r in rep.rows] == ["converged"] * len(paths)
    # the same call again computes nothing
    assert identify_many(paths, tmp_path / "part", progress=False, batch=2, **FAST).computed == ()


def test_a_changed_or_damaged_result_is_recomputed(tmp_path, stand_in):
    paths = _records(tmp_path / "in", speeds_kmh=(62.0, 64.0, 63.0))
    out = tmp_path / "out"
    identify_many(paths, out, progress=False, **FAST)
    first = _results(out, paths)
    ds = record(duration=0.4, v=60.0 * KMH)
    ds["gearbox_acc_z"].values[:, 0] *= 3.0
    ds.to_netcdf(paths[0])  # the record file changed
    (out / "r2.json").write_text((out / "r2.json").read_text()[:-40])  # a result cut short
    rep = identify_many(paths, out, progress=False, **FAST)
    assert sorted(rep.computed) == ["r0.nc", "r2.nc"] and rep.skipped == ("r1.csv",)
    again = _results(out, paths)
    assert again["r0.nc"]["record_sha256"] != first["r0.nc"]["record_sha256"]
    assert again["r0.nc"]["estimate_mm"] != first["r0.nc"]["estimate_mm"]
    assert _same(again["r2.nc"], first["r2.nc"])
    # other options: every record again
    assert len(identify_many(paths, out, progress=False, iterations=3, profile_points=5).computed) == 3


def test_records_of_other_shapes_form_their_own_groups(tmp_path, stand_in):
    """Groups by sample rate and speed band; a band's windows are fixed by the band alone, and
    at least a record's own."""
    import xarray as xr

    from railgear_jax.identification import build_problem

    a = _records(tmp_path / "a", speeds_kmh=(62.0, 66.0, 50.0))
    b = _records(tmp_path / "b", speeds_kmh=(62.0,), fs=12_000.0)
    b = [b[0].rename(tmp_path / "b" / "other.nc")]
    rep = identify_many([*a, *b], tmp_path / "out", progress=False, batch=2, **FAST)
    assert rep.groups == 3 and len(stand_in) == 3
    res = _results(tmp_path / "out", [*a, *b])
    w = {n: r["model_windows"] for n, r in res.items()}
    assert w["r0.nc"] == w["r1.csv"] and len({str(x) for x in w.values()}) == 3
    alone = identify_many(a[1:2], tmp_path / "alone", progress=False, **FAST)
    assert alone.groups == 1 and _results(tmp_path / "alone", a[1:2])["r1.csv"]["model_windows"] == w["r1.csv"]
    for p in a:
        rec = rg.read_record_csv(p) if p.suffix == ".csv" else xr.open_dataset(p).load()
        own = build_problem(rec, rg.Vehicle()).settings
        assert all(getattr(own, k) <= v <= 1.2 * getattr(own, k) + 1 for k, v in w[p.name].items()), (p.name, own, w[p.name])


def test_names_and_paths_refused_before_anything_compiles(tmp_path, stand_in, capsys):
    from railgear_jax.cli import main
    from railgear_jax.identification import _fit

    def boom(*a, **k):
        raise AssertionError("compiled before the outputs were checked")

    _fit.fit_program, saved = boom, _fit.fit_program
    try:
        paths = _records(tmp_path / "in", speeds_kmh=(62.0, 64.0))
        (tmp_path / "afile").write_text("")
        cases = [
            ([str(paths[0]), "--out", str(tmp_path / "r.txt")], "--out: '" + str(tmp_path / "r.txt") + "' has suffix '.txt'"),
            ([str(paths[0]), "--out", str(tmp_path / "r.json"), "--plot", str(tmp_path / "f.txt")], "--plot"),
            ([str(paths[0]), "--out", str(tmp_path / "r.json"), "--plot"], "--plot: give the figure's file"),
            ([str(paths[0]), "--out", str(tmp_path / "nodir" / "r.json")], "does not exist"),
            ([*map(str, paths), "--out", str(tmp_path / "r.json")], "2 records need a directory"),
            ([str(paths[0]), "--out", str(tmp_path / "r.json"), "--workers", "2"], "--workers: needs --out DIR"),
            ([str(tmp_path / "in"), "--out", str(tmp_path / "afile")], "exists and is not a directory"),
            ([str(tmp_path / "in" / "*.nope"), "--out", str(tmp_path / "o")], "matches no record file"),
            ([str(tmp_path / "in"), "--out", str(tmp_path / "o"), "--plot", str(tmp_path / "s.nc")], "--plot"),
            ([str(tmp_path / "in"), "--out", str(tmp_path / "o"), "--jax-cache", str(tmp_path / "afile")], "--jax-cache"),
        ]
        for argv, words in cases:
            rc = main(["identify", *argv])
            err = capsys.readouterr().err
            assert rc == 2 and words in err and err.count("\n") == 1, (argv, err)
        paths[0].with_suffix(".csv").write_text("time_s\n")
        rc = main(["identify", str(tmp_path / "in"), "--out", str(tmp_path / "o")])
        assert rc == 2 and "share the name 'r0'" in capsys.readouterr().err
        assert not (tmp_path / "o").exists() and not (tmp_path / "r.json").exists()
        with pytest.raises(RecordError, match="does not exist"):
            identify_many([tmp_path / "missing.nc"], tmp_path / "o")
        with pytest.raises(TypeError, match="unknown option"):
            identify_many(paths, tmp_path / "o", iterationz=3)
    finally:
        _fit.fit_program = saved


def test_summary_figure_written_in_summary_order(tmp_path, stand_in):
    paths = _records(tmp_path / "in", speeds_kmh=(62.0, 64.0, 63.0))
    rep = identify_many(paths, tmp_path / "out", progress=False, plot=True, **FAST)
    assert rep.plot == tmp_path / "out" / "summary.png" and rep.plot.stat().st_size > 5_000


@pytest.mark.slow
def test_a_worker_killed_mid_record_has_it_redone_once(tmp_path, stand_in, monkeypatch):
    """On 2 Dask workers, the worker computing r1 dies (os._exit) the first time: the scheduler
    runs its task again on a worker, r1 is stored once, and every result equals a run here."""
    import _many_stand_in

    from railgear_jax.identification import _many_dask

    paths = _records(tmp_path / "in", speeds_kmh=(62.0, 64.0, 63.0))
    here = identify_many(paths, tmp_path / "here", progress=False, batch=1, **FAST)
    from railgear_jax.identification import build_problem

    marker = tmp_path / "killed"
    shaft = float(build_problem(rg.read_record_csv(paths[1]), rg.Vehicle()).shaft)
    monkeypatch.setattr(_many_dask, "batch_task", _many_stand_in.dying_task(shaft, str(marker)))
    seen = []
    rep = identify_many(paths, tmp_path / "two", workers=2, progress=lambda d, t, row: seen.append(row["record"]), **FAST)
    assert marker.exists(), "the stand-in worker was not killed"
    assert sorted(seen) == sorted(p.name for p in paths) and rep.n_failed == 0
    a, b = _results(tmp_path / "here", paths), _results(tmp_path / "two", paths)
    assert all(_same(a[n], b[n]) for n in a)
    def strip(rows):
        return [{k: v for k, v in r.items() if k != "wall_s"} for r in rows]

    assert strip(here.rows) == strip(rep.rows)


# ---- the real fit --------------------------------------------------------------------------------------
@pytest.mark.slow
def test_many_on_two_workers_equals_one_worker_and_a_batch_here(tmp_path):
    """The real fit: a record's result is the same here in one batch of 3 and on 2 or 1 Dask
    workers (batches of 1: another program, the same windows)."""
    paths = _records(tmp_path / "in", speeds_kmh=(62.0, 65.0, 63.0))
    here = identify_many(paths, tmp_path / "here", progress=False, batch=3, **FAST)
    two = identify_many(paths, tmp_path / "two", workers=2, progress=False, jax_cache=tmp_path / "cache", **FAST)
    one = identify_many(paths, tmp_path / "one", workers=1, progress=False, jax_cache=tmp_path / "cache", **FAST)
    assert here.n_failed == two.n_failed == one.n_failed == 0
    got, a, b = (_results(tmp_path / d, paths) for d in ("here", "two", "one"))
    assert all(_same(a[n], b[n]) for n in a), (a, b)
    for n in a:
        assert math.isclose(a[n]["estimate_mm"]["length"], got[n]["estimate_mm"]["length"], rel_tol=1e-6, abs_tol=1e-6)
        for x, y in zip(a[n]["interval_95_mm"]["length"], got[n]["interval_95_mm"]["length"]):
            assert math.isclose(x, y, rel_tol=1e-6, abs_tol=1e-6)
        assert a[n]["detected"] == got[n]["detected"] and a[n]["status"] == got[n]["status"]


def test_an_unreachable_scheduler_is_refused_within_10_s(tmp_path, stand_in, capsys):
    import socket
    import time

    from railgear_jax.cli import main

    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    paths = _records(tmp_path / "in", speeds_kmh=(62.0, 64.0))
    t0 = time.perf_counter()
    rc = main(["identify", *map(str, paths), "--out", str(tmp_path / "o"), "--scheduler", f"tcp://127.0.0.1:{port}"])
    err = capsys.readouterr().err
    assert rc == 2 and "cluster error" in err and f"127.0.0.1:{port}" in err, err
    assert time.perf_counter() - t0 < 10.0
    assert not stand_in  # no batch ran
