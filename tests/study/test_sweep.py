"""Sweeps: spec validation, case grid, chunked runs into a store, kill-and-resume, failures.

Every simulation here is tiny (0.05 s of simulated time at fixed speeds, chunks of 2) and
every in-process sweep uses the same batched leaves (spall sizes, speed, vehicle.kb), so
the simulator compiles once for the whole module. The kill test runs the CLI in
subprocesses that share a persistent JAX compilation cache.
"""

from __future__ import annotations

import collections
import json
import os
import pathlib
import signal
import socket
import subprocess
import sys
import time

import equinox as eqx
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.signal
import scipy.stats

import railgear_jax as rg
from railgear_jax import (
    SweepSpec,
    SweepSpecError,
    SweepStoreError,
    load_sweep_spec,
    open_sweep,
    run_sweep,
)
from railgear_jax.study.sweep import _compute, spec_from_flags

# The scenario registry of the simulation layer (railgear_jax.vehicle.SCENARIOS by contract).
from railgear_jax.vehicle import SCENARIOS

REPO = pathlib.Path(__file__).resolve().parents[2]

SPEC_TOML = """
[sweep]
duration_s = 0.05
chunk_size = 2
signals = ["gearbox_acc_z"]
signal_rate_hz = 5000

[fixed]
spall_width_mm = 4
spall_depth_mm = 4

[grid]
spall_length_mm = [0, 8, 16, 20]
speed_kmh = [40, 60]
"vehicle.kb" = [1.0e8]
"""
LENGTHS_MM = [0.0, 8.0, 16.0, 20.0]
SPEEDS_KMH = [40.0, 60.0]


def _base(**settings):
    return {
        "sweep": {"duration_s": 0.05, "chunk_size": 2, **settings},
        "fixed": {"spall_width_mm": 4, "spall_depth_mm": 4},
    }


@pytest.fixture(scope="module")
def spec_file(tmp_path_factory):
    p = tmp_path_factory.mktemp("spec") / "sweep.toml"
    p.write_text(SPEC_TOML)
    return p


@pytest.fixture(scope="module")
def reference(spec_file, tmp_path_factory):
    """An uninterrupted run of the spec, in this process."""
    store = tmp_path_factory.mktemp("ref") / "store"
    rep = run_sweep(load_sweep_spec(spec_file), store, progress=False)
    assert rep.complete and rep.computed == [0, 1, 2, 3]
    return store


# ---- the spec -------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "edit, words",
    [
        (lambda d: d["grid"].update(spall_length_cm=[1]), ["spall_length_cm", "unit 'cm'", "spall_length_mm"]),
        (lambda d: d["grid"].update(spall_lenght_mm=[1]), ["unknown parameter", "spall_lenght_mm", "spall_length_mm"]),
        (lambda d: d["grid"].update(speed_kmh=[]), ["speed_kmh", "empty"]),
        (lambda d: d["grid"].update(speed_kmh=40), ["speed_kmh", "list"]),
        (lambda d: d["grid"].update(speed_kmh=[40, 40]), ["speed_kmh", "repeated"]),
        (lambda d: d["grid"].update(speed_kmh=["fast"]), ["speed_kmh", "number"]),
        (lambda d: d["grid"].update(speed_kmh=[-5]), ["speed_kmh", "> 0"]),
        (lambda d: d["sweep"].update(chunk_sise=4), ["chunk_sise", "chunk_size"]),
        (lambda d: d["sweep"].update(window_s=1.0), ["window_s", "longer"]),
        (lambda d: d["sweep"].update(channels=["gearbox_acc_y"]), ["gearbox_acc_y", "gearbox_acc_z"]),
        (lambda d: d["sweep"].update(indicators=["rmss"]), ["rmss", "crest_factor"]),
        (lambda d: d.update(plot={}), ["plot", "[grid]"]),
        (lambda d: d.update(case=[{"speed_kmh": 40}]), ["exactly one of [grid]"]),
        (lambda d: d["grid"].update({"vehicle.kzz": [1.0]}), ["vehicle.kzz", "kzp"]),
        (lambda d: d["grid"].update({"vehicle.gear.pinion_teeth": [21]}), ["pinion_teeth", "static"]),
        (lambda d: d["grid"].update(spall_length_m=[0.004]), ["spall_length_m", "spall_length_mm", "same parameter"]),
        (lambda d: d["sweep"].pop("duration_s"), ["duration_s", "required"]),
        (lambda d: d["grid"].update(track=["fra9"]), ["fra9", "fra6"]),
    ],
)
def test_spec_errors_name_the_key_and_what_is_allowed(edit, words):
    d = _base()
    d["grid"] = {"spall_length_mm": [0, 4], "speed_kmh": [40, 60]}
    SweepSpec.from_dict(d)  # the unedited spec is valid
    edit(d)
    with pytest.raises(SweepSpecError) as e:
        SweepSpec.from_dict(d)
    for w in words:
        assert w in str(e.value), (w, str(e.value))


def test_list_cases_need_the_same_keys():
    d = _base()
    d["case"] = [{"speed_kmh": 40, "spall_length_mm": 4}, {"speed_kmh": 60}]
    with pytest.raises(SweepSpecError, match="missing.*spall_length_mm"):
        SweepSpec.from_dict(d)


def test_grid_enumeration_units_and_hash(spec_file):
    spec = load_sweep_spec(spec_file)
    assert spec.n_cases == 8 and spec.mode == "grid"
    assert spec.swept_keys == ("spall_length_mm", "speed_kmh", "vehicle.kb")
    cols = spec.cases()
    # C order, the last key fastest; SI inside
    np.testing.assert_allclose(cols["spall_length"], np.repeat(LENGTHS_MM, 2) * 1e-3)
    np.testing.assert_allclose(cols["speed"], np.tile(SPEEDS_KMH, 4) / 3.6)
    np.testing.assert_allclose(cols["spall_width"], 4e-3)
    assert list(cols["track"]) == ["none"] * 8 and list(cols["seed"]) == [0] * 8
    assert spec.chunks() == [(0, 1), (2, 3), (4, 5), (6, 7)]
    # the hash ignores the label, not the physics; 4 and 4.0 are the same value
    same = load_sweep_spec(spec_file, overrides={"sweep": {"name": "renamed"}, "fixed": {"spall_width_mm": 4.0}})
    assert same.hash == spec.hash
    assert load_sweep_spec(spec_file, overrides={"fixed": {"spall_width_mm": 5}}).hash != spec.hash
    assert load_sweep_spec(spec_file, overrides={"sweep": {"chunk_size": 4}}).hash != spec.hash


def test_static_parameters_never_share_a_chunk():
    d = _base(chunk_size=3)
    del d["fixed"]
    d["grid"] = {"speed_kmh": [40, 50, 60, 70], "track": ["none", "fra6"]}  # track fastest: interleaved
    spec = SweepSpec.from_dict(d)
    chunks = spec.chunks()
    assert sorted(i for c in chunks for i in c) == list(range(8))
    track = spec.cases()["track"]
    for c in chunks:
        assert len(c) <= 3 and len({track[i] for i in c}) == 1
    assert chunks == [(0, 2, 4), (6,), (1, 3, 5), (7,)]


def test_cli_flags_make_a_spec():
    d = spec_from_flags(grid=["spall_length_mm=0,4,8", "track=none,fra6"], fixed=["spall_width_mm=3.5", "speed_kmh=50"], settings=["duration_s=0.1", "signals=[\"dte\"]"])
    spec = SweepSpec.from_dict(d)
    assert dict(spec.axes) == {"spall_length_mm": (0.0, 4.0, 8.0), "track": ("none", "fra6")}
    assert spec.settings.signals == ("dte",) and spec.settings.duration_s == 0.1
    assert dict(spec.fixed) == {"spall_width_mm": 3.5, "speed_kmh": 50.0}


# ---- the numerical core ---------------------------------------------------------------------------
def test_window_indicators_match_numpy_and_scipy():
    rng = np.random.default_rng(1)
    fs, n, window = 10_000.0, 1001, 400
    x = rng.standard_normal((3, 2, 1, n)) + np.sin(2 * np.pi * 900 * np.arange(n) / fs)
    x[2, 1, 0, 17] = np.nan  # one blown-up case
    prog = _compute.analysis_program(("rms", "kurtosis", "crest_factor", "variance"), window)
    filt = rg.ButterworthFilter(4, 350.0, fs, btype="highpass")
    for f in (None, filt):
        ind, finite = prog(jnp.asarray(x), f)
        assert list(np.asarray(finite)) == [True, True, False]
        y = x[:2] if f is None else scipy.signal.sosfiltfilt(scipy.signal.butter(4, 350.0, "highpass", fs=fs, output="sos"), x[:2], axis=-1)
        w = y[..., -window:]
        want = np.stack(
            [np.sqrt(np.mean(w**2, -1)), scipy.stats.kurtosis(w, -1, fisher=False), np.max(np.abs(w), -1) / np.sqrt(np.mean(w**2, -1)), np.var(w, -1)],
            axis=1,
        )
        np.testing.assert_allclose(np.asarray(ind)[:2], want, rtol=1e-9)
    taken, fin = _compute.window_program(window, 2)(jnp.asarray(x[:2]))
    np.testing.assert_array_equal(np.asarray(taken), x[:2, ..., -window:][..., 1::2])
    assert bool(np.all(np.asarray(fin)))


# ---- runs ----------------------------------------------------------------------------------------
def test_grid_store_is_labelled_as_the_spec(reference, spec_file):
    ds = open_sweep(reference)
    assert ds.attrs["complete"] == 1 and ds.attrs["spec_hash"] == load_sweep_spec(spec_file).hash
    assert ds["rms"].dims == ("spall_length_mm", "speed_kmh", "vehicle.kb", "channel", "wheelset")
    np.testing.assert_array_equal(ds["spall_length_mm"].values, LENGTHS_MM)
    np.testing.assert_array_equal(ds["speed_kmh"].values, SPEEDS_KMH)
    np.testing.assert_array_equal(ds["vehicle.kb"].values, [1e8])
    np.testing.assert_allclose(ds["spall_length"].values, np.asarray(LENGTHS_MM) * 1e-3)
    np.testing.assert_allclose(ds["speed"].values, np.asarray(SPEEDS_KMH) / 3.6)
    assert list(ds["channel"].values) == ["gearbox_acc_z", "gearbox_acc_x"] and list(ds["wheelset"].values) == [1]
    assert ds["case_index"].sel(spall_length_mm=16, speed_kmh=60).item() == 5
    assert np.all(ds["status"].values == 0) and np.all(ds["message"].values == "")
    assert np.all(np.isfinite(ds["crest_factor"].values))
    # 0.05 s at 5 kHz: 250 samples of the window, ending on the last one
    assert ds["gearbox_acc_z"].shape == (4, 2, 1, 250, 1)
    assert ds["signal_time"].values[-1] == 0.0
    np.testing.assert_allclose(np.diff(ds["signal_time"].values), 2e-4)
    # the assembled file written at completion holds the same
    import xarray as xr

    with xr.open_dataset(reference / "sweep.nc", engine="h5netcdf") as f:
        np.testing.assert_array_equal(f["rms"].values, ds["rms"].values)


def test_store_values_equal_a_direct_simulation(reference, spec_file):
    """Independent wiring check: one case simulated directly, indicators by numpy."""
    from railgear_jax import Spall, Vehicle, simulate

    two = lambda v: jnp.full(2, v)
    veh = eqx.tree_at(lambda v: v.kb, Vehicle(), two(1e8))
    spall = Spall(two(16e-3), two(4e-3), two(4e-3), None, jnp.zeros(2, dtype=int))
    solver = load_sweep_spec(spec_file).settings.solver
    assert rg.simulation.Integrator(solver) is rg.simulation.DEFAULT_INTEGRATOR  # the simulator's default integrator
    sim = simulate(veh, SCENARIOS["constant"].from_settings(two(60 / 3.6), {"duration": 0.05}), spall, track=None, solver=solver, progress=False)
    ds = open_sweep(reference).sel(spall_length_mm=16, speed_kmh=60).isel({"vehicle.kb": 0})
    for ch in ("gearbox_acc_z", "gearbox_acc_x"):
        w = sim[ch].isel(case=0).sel(wheelset=1).values[-500:]
        got = ds.sel(channel=ch, wheelset=1)
        np.testing.assert_allclose(got["rms"].values.item(), np.sqrt(np.mean(w**2)), rtol=1e-12)
        np.testing.assert_allclose(got["variance"].values.item(), np.var(w), rtol=1e-10)
        np.testing.assert_allclose(got["kurtosis"].values.item(), scipy.stats.kurtosis(w, fisher=False), rtol=1e-10)
        np.testing.assert_allclose(got["crest_factor"].values.item(), np.max(np.abs(w)) / np.sqrt(np.mean(w**2)), rtol=1e-12)
    np.testing.assert_allclose(ds["gearbox_acc_z"].sel(wheelset=1).values, sim["gearbox_acc_z"].isel(case=0).sel(wheelset=1).values[-500:][1::2], rtol=1e-12)


def test_changed_spec_is_refused_on_the_same_store(reference, spec_file):
    before = (reference / "manifest.json").read_text()
    other = load_sweep_spec(spec_file, overrides={"grid": {"speed_kmh": [40, 80]}})
    with pytest.raises(SweepStoreError, match="another sweep spec"):
        run_sweep(other, reference, progress=False)
    assert (reference / "manifest.json").read_text() == before
    # and the same spec again computes nothing
    rep = run_sweep(load_sweep_spec(spec_file), reference, progress=False)
    assert rep.computed == [] and rep.skipped == [0, 1, 2, 3] and rep.complete


def test_not_a_store_and_cli_errors(tmp_path, spec_file, capsys):
    from railgear_jax.cli import main

    (tmp_path / "x.txt").write_text("mine")
    with pytest.raises(SweepStoreError, match="not a sweep store"):
        run_sweep(load_sweep_spec(spec_file), tmp_path, progress=False)
    bad = tmp_path / "bad.toml"
    bad.write_text('[sweep]\nduration_s = 0.05\n[grid]\nspeed_mph = [30]\n')
    assert main(["sweep", str(bad), "--out", str(tmp_path / "s")]) == 2
    assert "speed_mph" in capsys.readouterr().err


def test_failed_case_is_recorded_and_spoils_nothing(tmp_path):
    """A case whose integration blows up (bearing stiffness 1e14 N/m: RK4 at 1e-5 s is
    unstable: the step check refuses it, naming RK4's limit) and a case the simulator refuses
    (spall longer than the face width) are recorded with their status and the simulator's
    own message; the other cases equal a sweep without them, bit for bit."""
    ok = [(0, 40.0, 1e8), (8, 40.0, 1e8), (16, 60.0, 1e8)]
    blowup, invalid = (8, 60.0, 1e14), (80, 40.0, 1e8)
    rows = [ok[0], ok[1], blowup, ok[2], invalid]
    as_case = lambda r: {"spall_length_mm": r[0], "speed_kmh": r[1], "vehicle.kb": r[2]}
    rep = run_sweep({**_base(), "case": [as_case(r) for r in rows]}, tmp_path / "a", progress=False)
    assert rep.complete and rep.n_failed == 2
    run_sweep({**_base(), "case": [as_case(r) for r in ok]}, tmp_path / "b", progress=False)
    a, b = open_sweep(tmp_path / "a"), open_sweep(tmp_path / "b")
    # the sweep records what the simulator itself says of the too-stiff case
    from railgear_jax import Spall, Vehicle
    from railgear_jax.simulation import validate_inputs

    with pytest.raises(ValueError, match="stability limit") as refused:
        validate_inputs(
            Vehicle().replace({"kb": 1e14}),
            SCENARIOS["constant"].from_settings(60 / 3.6, {"duration": 0.05}),
            Spall(8e-3, 4e-3, 4e-3),
            sample_rate=rg.simulation.DEFAULT_SAMPLE_RATE,
            dt=rg.simulation.DEFAULT_STEP,
        )
    assert a["status"].values.tolist() == [0, 0, rg.Status.INVALID_INPUT, 0, rg.Status.INVALID_INPUT]
    assert "stability limit" in a["message"].values[2] and "stability limit" in str(refused.value)
    assert "face width" in a["message"].values[4]
    for name in ("rms", "kurtosis", "crest_factor", "variance"):
        assert np.all(np.isnan(a[name].values[[2, 4]]))
        np.testing.assert_array_equal(a[name].values[[0, 1, 3]], b[name].values)
    assert np.all(np.isfinite(b["rms"].values)) and np.all(b["status"].values == 0)
    # the list's coordinates are the spec's
    np.testing.assert_array_equal(a["vehicle.kb"].values, [r[2] for r in rows])
    np.testing.assert_array_equal(a["spall_length_mm"].values, [r[0] for r in rows])


def _events(store):
    return [json.loads(line) for line in (store / "log.jsonl").read_text().splitlines() if line.strip()]


def test_killed_sweep_resumes_to_the_same_store(spec_file, reference, tmp_path, tmp_path_factory):
    store = tmp_path / "store"
    env = dict(os.environ)
    env.update(
        JAX_COMPILATION_CACHE_DIR=str(tmp_path_factory.getbasetemp() / "jax-cache"),
        JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS="0",
        JAX_PERSISTENT_CACHE_MIN_ENTRY_SIZE_BYTES="0",
    )
    cmd = [sys.executable, "-m", "railgear_jax.cli", "sweep", str(spec_file), "--out", str(store)]
    proc = subprocess.Popen(cmd, env=env, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    chunks = store / "chunks"
    t0 = time.monotonic()
    try:
        while True:
            if list(chunks.glob("chunk_*.nc")):  # written atomically: each one whole
                break
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() - t0 < 240, "no chunk completed in time"
            time.sleep(0.02)
        os.kill(proc.pid, signal.SIGTERM)
        out, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 128 + signal.SIGTERM, err
    done_before = sorted(int(p.stem.split("_")[1]) for p in chunks.glob("chunk_*.nc"))
    assert 1 <= len(done_before) < 4, f"the kill should land part-way; stored {done_before}"
    assert "interrupted" in err
    assert not (store / ".lock").exists()

    res = subprocess.run(cmd, env=env, cwd=REPO, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr

    ev = _events(store)
    done = collections.Counter(e["chunk"] for e in ev if e["event"] == "chunk_done")
    assert sorted(done) == [0, 1, 2, 3] and set(done.values()) == {1}, done  # no chunk computed twice
    assert [e for e in ev if e["event"] == "chunk_damaged"] == []
    starts = [e for e in ev if e["event"] == "run_start"]
    assert [s["n_done"] for s in starts] == [0, len(done_before)]
    assert [e["signal"] for e in ev if e["event"] == "interrupted"] == [signal.SIGTERM]
    # the first process computed exactly the chunks it stored; the second the rest
    by_pid = collections.defaultdict(list)
    for e in ev:
        if e["event"] == "chunk_done":
            by_pid[e["pid"]].append(e["chunk"])
    assert sorted(map(sorted, by_pid.values())) == sorted([done_before, sorted(set(range(4)) - set(done_before))])

    got, want = open_sweep(store), open_sweep(reference)
    assert got.attrs["spec_hash"] == want.attrs["spec_hash"] and got.attrs["complete"] == 1
    assert set(got.data_vars) == set(want.data_vars)
    for name in want.data_vars:
        assert got[name].dims == want[name].dims
        np.testing.assert_array_equal(got[name].values, want[name].values, err_msg=name)
    for name in want.coords:
        np.testing.assert_array_equal(got[name].values, want[name].values, err_msg=name)


@pytest.mark.parametrize("edit", ["chunk_entry_removed", "n_chunks_lowered", "assembled_deleted"])
def test_edited_manifest_does_not_hide_chunks(reference, spec_file, tmp_path, edit):
    """What is done is read from the chunk files, never from counts in manifest.json: an
    edited manifest (a chunk entry removed, n_chunks lowered) or a deleted sweep.nc neither
    hides a chunk file (its cases NaN) nor makes a rerun compute it again."""
    import shutil

    store = tmp_path / "store"
    shutil.copytree(reference, store)
    m = json.loads((store / "manifest.json").read_text())
    if edit == "chunk_entry_removed":
        m.setdefault("chunks", {}).pop("3", None)
    elif edit == "n_chunks_lowered":
        m["n_chunks"], m["n_cases"] = 3, 6
    (store / "manifest.json").write_text(json.dumps(m))
    (store / "sweep.nc").unlink()
    got, want = open_sweep(store), open_sweep(reference)
    assert got.attrs["complete"] == 1 and np.all(got["status"].values == 0)
    for name in want.data_vars:
        np.testing.assert_array_equal(got[name].values, want[name].values, err_msg=name)
    (store / "chunks" / ".chunk_000002.nc.999.tmp").write_bytes(b"torn")  # a kill mid-write
    rep = run_sweep(load_sweep_spec(spec_file), store, progress=False)
    assert rep.computed == [] and rep.skipped == [0, 1, 2, 3] and rep.complete and (store / "sweep.nc").exists()
    assert not list((store / "chunks").glob(".*.tmp"))
    np.testing.assert_array_equal(open_sweep(store)["rms"].values, want["rms"].values)


def test_store_lock(reference, spec_file, tmp_path):
    import shutil

    store = tmp_path / "store"
    shutil.copytree(reference, store)
    (store / ".lock").write_text(f"{os.getppid()} {socket.gethostname()} time\n")  # a live process holds it
    with pytest.raises(SweepStoreError, match="in use by process"):
        run_sweep(load_sweep_spec(spec_file), store, progress=False)
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True).stdout
    (store / ".lock").write_text(f"{int(dead)} {socket.gethostname()} time\n")  # stale: its process is gone
    assert run_sweep(load_sweep_spec(spec_file), store, progress=False).complete
    assert not (store / ".lock").exists()


def test_dtype_setting_is_checked():
    assert SweepSpec.from_dict(_base(dtype="float32") | {"grid": {"spall_length_mm": [4.0], "speed_kmh": [40.0]}}).settings.dtype == "float32"
    with pytest.raises(SweepSpecError, match=r"\[sweep\]: dtype must be jnp.float32 or jnp.float64, got 'float16'"):
        SweepSpec.from_dict(_base(dtype="float16") | {"grid": {"spall_length_mm": [4.0], "speed_kmh": [40.0]}})


def test_run_sweep_refuses_a_dtype_that_is_not_a_float_precision(tmp_path):
    grid = {"grid": {"spall_length_mm": [4.0], "speed_kmh": [40.0]}}
    with pytest.raises(ValueError, match="dtype must be jnp.float32 or jnp.float64, got 'float16'"):
        run_sweep(_base() | grid, tmp_path / "s", progress=False, dtype="float16")
    assert not (tmp_path / "s").exists()


@pytest.mark.slow
def test_float32_sweep_indicators_within_one_percent_of_float64(tmp_path):
    """The sweep passes its dtype to the simulator: float32 indicators stay within 1 % of float64."""
    grid = {"grid": {"spall_length_mm": [0.0, 16.0], "speed_kmh": [60.0]}}
    a = open_sweep(run_sweep(_base() | grid, tmp_path / "f64", progress=False).store)
    b = open_sweep(run_sweep(_base() | grid, tmp_path / "f32", progress=False, dtype=jnp.float32).store)
    assert json.loads(b.attrs["spec"])["settings"]["dtype"] == "float32"
    assert np.all(b["status"].values == 0)
    for name in ("rms", "kurtosis", "crest_factor", "variance"):
        np.testing.assert_allclose(b[name].values, a[name].values, rtol=1e-2)
