"""Throughput and memory of a sweep: >= 1,000 short cases at fixed speeds.

    python benchmarks/sweep.py [--store DIR] [--chunk-size 16] [--duration 0.15] [--window 0.1]
                               [--max-chunks K] [--track fra6|none]
    python benchmarks/sweep.py --workers [--n-lengths 8] [--chunk-size 16] [--duration 0.15]
    python benchmarks/sweep.py --open-at-scale [--scale-cases 1000 100] [--chunk-size 16] [--store DIR] [--baseline COMMIT]

--workers: the same sweep on a Dask LocalCluster of 1 and then of 2 single-threaded worker
processes, back to back, cases per hour of each and the ratio, plus the first chunk's time
with a cold and with a warm compilation cache. --open-at-scale: a synthetic store of
LENGTHS x SPEEDS cases (100,000 by default; random indicators in the store's file format,
no simulation), the time `open_sweep` takes to open it and to read one indicator
of every case, in this process and in a fresh one, against `--baseline`'s open_sweep (a
commit, extracted with `git archive`) on the same store in the same run.

The sweep (a grid, 1,000 cases by default): spall length 0..18 mm (10 values) x spall
depth 2..5 mm (4) x speed 30..70 km/h (5) x track seed 0..4 (5 samples of the track
spectrum), width 4 mm, each case `--duration` s of simulated time from the steady state,
indicators (RMS, kurtosis, crest factor, variance of the first gearbox housing's vertical
and longitudinal acceleration) over the last `--window` s. It runs through `run_sweep`
exactly as `railgear sweep` does (chunked vmapped simulate calls, one netCDF file per chunk
with its record), so the figures include the store's I/O.

Reports: wall time, cases per hour (whole run, and steady state without the first chunk,
which compiles), CPU time and cases per CPU-hour (less sensitive to other jobs on a shared
machine), peak resident memory (getrusage), machine and load. With --max-chunks K
only K chunks run and the figures for the whole sweep are extrapolated (and say so).
A store left by an earlier run with the same settings resumes (use a fresh --store).
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import platform
import resource
import shutil
import sys
import tempfile
import time


def machine() -> dict:
    import jax
    from _machine import (
        cpu_name,  # here, not at the top: the tests load this file by path
    )

    cpu = cpu_name()
    mem = ""
    try:
        kb = int(pathlib.Path("/proc/meminfo").read_text().split()[1])
        mem = f"{kb / 2**20:.1f} GiB"
    except (OSError, ValueError, IndexError):
        pass
    return {
        "platform": platform.platform(),
        "python": platform.python_version(),
        "cpu": cpu,
        "cpu_count": os.cpu_count(),
        "memory": mem,
        "jax": jax.__version__,
        "jax_devices": [str(d) for d in jax.devices()],
        "load_average_start": os.getloadavg(),
    }


def synthetic_spec(n_lengths: int, n_speeds: int, chunk_size: int) -> dict:
    """A grid of n_lengths x n_speeds cases (the paper's four indicators, two channels)."""
    return {
        "sweep": {"name": "synthetic", "duration_s": 0.2, "window_s": 0.1, "chunk_size": chunk_size},
        "fixed": {"spall_width_mm": 4, "spall_depth_mm": 4},
        "grid": {"spall_length_mm": [round(20.0 * i / n_lengths, 6) for i in range(n_lengths)], "speed_kmh": [30.0 + i * 0.1 for i in range(n_speeds)]},
    }


def write_synthetic_store(store: pathlib.Path, spec_dict: dict, seed: int = 0) -> None:
    """A complete store of `spec_dict` whose chunks hold random indicators (no simulation).

    Each chunk is the dataset `compute_chunk` would return (built by the same code). The
    first chunk of each size is written by the store's own writer (`Store.write_chunk`);
    the others are copies of it with their values, chunk number and case indices put in
    place and sealed again (`seal`: every variable's digest, the checksum), so every file
    is in the store's format, byte layout included, at a fraction of the writer's cost
    (its xarray encoding is most of a chunk's 70 ms). The manifest is the store's own.
    """
    import shutil

    import h5py
    import numpy as np

    from railgear_jax.study.sweep import Store, SweepSpec
    from railgear_jax.study.sweep import _compute as C
    from railgear_jax.study.sweep import _store as S

    spec = SweepSpec.from_dict(spec_dict)
    st = Store(store)
    st.check_place()
    st.acquire()
    try:
        st.write_manifest(spec)
        st.chunk_dir.mkdir(exist_ok=True)
        s = spec.settings
        window = int(round(s.window_s * s.sample_rate_hz))
        rng = np.random.default_rng(seed)
        template: dict[int, pathlib.Path] = {}
        for cid in range(spec.n_chunks):
            cases = spec.chunk(cid)
            res = C._ChunkResult(s, cases, window, 0, {})
            res.ind[...] = rng.random(res.ind.shape)
            res.status[:] = 0
            ds = C._chunk_dataset(s, cid, cases, res, window, 1, 0).assign_attrs(wall_s=0.0, finished=S.now())
            if len(cases) not in template:
                st.write_chunk(spec, cid, ds)
                template[len(cases)] = st.chunk_path(cid)
                continue

            def write(tmp, ds=ds, cid=cid):
                shutil.copyfile(template[len(ds["case"])], tmp)
                with h5py.File(tmp, "r+") as f:
                    for name in [*ds.data_vars, "case"]:
                        v = ds[name].values
                        f[name][...] = v.astype(object) if v.dtype.kind == "U" else v  # h5py writes text as objects
                    f.attrs.modify("chunk", np.array([cid]))
                    S.seal(f)

            S.atomic_write(st.chunk_path(cid), write)
        st.log("synthetic_store", n_chunks=spec.n_chunks)
    finally:
        st.release()


_OPEN_AND_READ = """
import sys, time, json
import jax
jax.config.update("jax_enable_x64", True)
from {package} import open_sweep
t0 = time.perf_counter()
ds = open_sweep(sys.argv[1])
t1 = time.perf_counter()
rms = ds["rms"].sel(channel="gearbox_acc_z", wheelset=1).values
print(json.dumps([t1 - t0, time.perf_counter() - t1, int(rms.size)]))
"""


def open_at_scale(n_lengths: int = 1000, n_speeds: int = 100, chunk_size: int = 64, store: pathlib.Path | None = None, baseline: str | None = None) -> dict:
    """Time `open_sweep` of a synthetic store of n_lengths x n_speeds cases, and reading one
    indicator: in this process (the spec already checked once, as after a run), and in a
    fresh process as a user opening a store meets it; `baseline` (a commit): its open_sweep
    on the same store in the same way, and the ratios."""
    import subprocess

    import numpy as np


    tmp = None
    if store is None:
        tmp = tempfile.mkdtemp(prefix="railgear-sweep-open-")
        store = pathlib.Path(tmp) / "store"
    try:
        t0 = time.perf_counter()
        spec_dict = synthetic_spec(n_lengths, n_speeds, chunk_size)
        if not (store / "manifest.json").exists():
            write_synthetic_store(store, spec_dict)
        t_write = time.perf_counter() - t0
        for p in store.rglob("*.nc"):  # every file in the page cache, for whichever version runs first
            p.read_bytes()
        versions = {"this": ("railgear_jax", os.path.dirname(os.path.dirname(os.path.abspath(__file__))))}
        if baseline:
            from simulate import extract_baseline

            versions["baseline"] = ("railgear_jax_base", extract_baseline(baseline))
        out = {"n_cases": n_lengths * n_speeds, "chunk_size": chunk_size, "n_chunk_files": len(list((store / "chunks").glob("chunk_*.nc"))), "write_s": t_write}
        for label, (package, path) in versions.items():
            sys.path.insert(0, path)
            mod = __import__(package)
            mod.SweepSpec.from_dict(spec_dict)  # as after a run: whatever checking a spec compiles is compiled
            t0 = time.perf_counter()
            ds = mod.open_sweep(store)
            t_open = time.perf_counter() - t0
            t0 = time.perf_counter()
            rms = ds["rms"].sel(channel="gearbox_acc_z", wheelset=1).values
            out[label] = {"open_s": t_open, "read_one_indicator_s": time.perf_counter() - t0, "all_finite": bool(np.all(np.isfinite(rms)))}
            code = _OPEN_AND_READ.format(package=package)
            fresh = subprocess.run([sys.executable, "-c", code, str(store)], capture_output=True, text=True, env={**os.environ, "PYTHONPATH": path}, check=True)
            t_open, t_read, _ = json.loads(fresh.stdout.strip().splitlines()[-1])
            out[label].update({"open_s (fresh process)": t_open, "read_one_indicator_s (fresh process)": t_read, "load_average": os.getloadavg()})
        if baseline:
            out["baseline"]["commit"] = baseline
            out["speedup (baseline / this)"] = {k: out["baseline"][k] / out["this"][k] for k in out["this"] if "_s" in k}
        out["targets"] = "open_s <= 5, read_one_indicator_s <= 10"
        return out
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)


def _chunk_times(store: pathlib.Path) -> tuple[list[float], list[int]]:
    """(finish time s since the run started, cases) of each chunk_done event of the store's log."""
    import datetime as dt

    ev = [json.loads(line) for line in (store / "log.jsonl").read_text().splitlines() if line.strip()]
    t = lambda e: dt.datetime.fromisoformat(e["time"]).timestamp()
    start = t(next(e for e in ev if e["event"] == "run_start"))
    done = [e for e in ev if e["event"] == "chunk_done"]
    return [t(e) - start for e in done], [e["n"] for e in done]


def compare_workers(args, counts=(1, 2)) -> dict:
    """Cases per hour of the same sweep on a LocalCluster of 1 and of 2 worker processes, back to back.

    A first run of one chunk (1 worker, empty compilation cache) measures the cold start; the
    compared runs share the then warm cache, each into a fresh store. Reported per run: whole
    run (cluster start, the workers' tracing, I/O included) and steady state (from the moment
    every worker has finished its first chunk to the last chunk).
    """
    from railgear_jax import SweepSpec, run_sweep

    d = {
        "sweep": {"name": "workers", "duration_s": args.duration, "window_s": args.window, "chunk_size": args.chunk_size, "track": args.track},
        "fixed": {"spall_width_mm": 4},
        "grid": {"spall_length_mm": [float(x) for x in range(0, 2 * args.n_lengths, 2)], "speed_kmh": [40, 50, 60, 70]},
    }
    spec = SweepSpec.from_dict(d)
    tmp = pathlib.Path(tempfile.mkdtemp(prefix="railgear-sweep-workers-"))
    cache = tmp / "jax_cache"
    out = {"n_cases": spec.n_cases, "n_chunks": spec.n_chunks, "chunk_size": args.chunk_size, "duration_s": args.duration, "runs": {}}
    try:
        for label, cache_dir in (("cold", cache), ("warm", cache)):
            t0 = time.perf_counter()
            rep = run_sweep(spec, tmp / f"start_{label}", workers=1, compilation_cache=cache_dir, max_chunks=1, progress=False)
            out[f"first_chunk_s ({label} compilation cache, 1 worker)"] = _chunk_times(tmp / f"start_{label}")[0][0]
            out[f"one_chunk_run_wall_s ({label})"] = time.perf_counter() - t0
            assert rep.computed == [0]
        for n in counts:
            store = tmp / f"w{n}"
            t0 = time.perf_counter()
            rep = run_sweep(spec, store, workers=n, compilation_cache=cache, progress=True)
            wall = time.perf_counter() - t0
            times, cases = _chunk_times(store)
            # steady state: after each worker's first chunk (its tracing and loading)
            k = min(n, len(times) - 1)
            t_a, t_b = times[k - 1], times[-1]
            steady = sum(cases[k:]) / (t_b - t_a) * 3600.0 if t_b > t_a else float("nan")
            out["runs"][n] = {
                "wall_s": wall,
                "cases_per_hour (whole run)": rep.cases_computed / wall * 3600.0,
                "cases_per_hour (steady state)": steady,
                "load_average_after": os.getloadavg(),
            }
        a, b = out["runs"][counts[0]], out["runs"][counts[-1]]
        out["speedup (whole run)"] = b["cases_per_hour (whole run)"] / a["cases_per_hour (whole run)"]
        out["speedup (steady state)"] = b["cases_per_hour (steady state)"] / a["cases_per_hour (steady state)"]
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--store", type=pathlib.Path, default=None, help="store directory (default: a fresh temporary one, removed after)")
    ap.add_argument("--chunk-size", type=int, default=16)
    ap.add_argument("--duration", type=float, default=0.15, help="simulated seconds per case")
    ap.add_argument("--window", type=float, default=0.1, help="indicator window, s")
    ap.add_argument("--track", default="fra6", help="track spectrum of the seeds ('none': smooth)")
    ap.add_argument("--solver", default=None, help="default: the simulator's")
    ap.add_argument("--dt", type=float, default=None, help="integration step, s (default: the simulator's)")
    ap.add_argument("--max-chunks", type=int, default=None, help="run only this many chunks and extrapolate")
    ap.add_argument("--json", type=pathlib.Path, default=None, help="also write the figures here")
    ap.add_argument("--workers", action="store_true", help="instead: 2 Dask worker processes vs 1 on the same sweep, back to back")
    ap.add_argument("--n-lengths", type=int, default=8, help="with --workers: spall lengths of the grid (x 4 speeds)")
    ap.add_argument("--open-at-scale", action="store_true", help="instead: open_sweep of a synthetic store (no simulation)")
    ap.add_argument("--baseline", default="1cad801", help="with --open-at-scale: the commit whose open_sweep is timed on the same store ('': none)")
    ap.add_argument("--scale-cases", type=int, nargs=2, default=(1000, 100), metavar=("LENGTHS", "SPEEDS"), help="with --open-at-scale: grid size")
    args = ap.parse_args()

    import jax

    jax.config.update("jax_enable_x64", True)
    if args.open_at_scale or args.workers:
        info = machine()
        res = open_at_scale(*args.scale_cases, chunk_size=args.chunk_size, store=args.store, baseline=args.baseline) if args.open_at_scale else compare_workers(args)
        res["machine"] = info
        res["load_average_end"] = os.getloadavg()
        print(json.dumps(res, indent=1, default=str))
        if args.json:
            args.json.write_text(json.dumps(res, indent=1, default=str))
        return
    from railgear_jax import Status, SweepSpec, open_sweep, run_sweep

    spec = SweepSpec.from_dict(
        {
            "sweep": {
                "name": "benchmark",
                "duration_s": args.duration,
                "window_s": args.window,
                "chunk_size": args.chunk_size,
                "track": args.track,
                **({"solver": args.solver} if args.solver else {}),
                **({"dt_s": args.dt} if args.dt else {}),
            },
            "fixed": {"spall_width_mm": 4},
            "grid": {
                "spall_length_mm": [0, 2, 4, 6, 8, 10, 12, 14, 16, 18],
                "spall_depth_mm": [2, 3, 4, 5],
                "speed_kmh": [30, 40, 50, 60, 70],
                "seed": [0, 1, 2, 3, 4],
            },
        }
    )
    tmp = None
    store = args.store
    if store is None:
        tmp = tempfile.mkdtemp(prefix="railgear-sweep-bench-")
        store = pathlib.Path(tmp) / "store"
    n_chunks = spec.n_chunks
    info = machine()
    print(f"sweep benchmark: {spec.n_cases} cases, {n_chunks} chunks of {args.chunk_size}, {args.duration:g} s each -> {store}", file=sys.stderr)
    print(json.dumps(info), file=sys.stderr)
    t0 = time.perf_counter()
    ru0 = resource.getrusage(resource.RUSAGE_SELF)
    rep = run_sweep(spec, store, progress=True, max_chunks=args.max_chunks)
    wall = time.perf_counter() - t0
    ru1 = resource.getrusage(resource.RUSAGE_SELF)
    cpu = (ru1.ru_utime - ru0.ru_utime) + (ru1.ru_stime - ru0.ru_stime)
    from railgear_jax.study.sweep import Store

    done = {e["chunk"]: e for e in Store(store).events() if e["event"] == "chunk_done"}
    walls = [done[c]["wall_s"] for c in rep.computed]
    cases = [done[c]["n"] for c in rep.computed]
    steady = (sum(cases[1:]) / sum(walls[1:]) * 3600.0) if len(walls) > 1 else float("nan")
    ds = open_sweep(store, allow_partial=True)
    peak_kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss  # KiB on Linux
    out = {
        "n_cases_sweep": spec.n_cases,
        "n_chunks": n_chunks,
        "chunk_size": args.chunk_size,
        "simulated_s_per_case": args.duration,
        "window_s": args.window,
        "track": args.track,
        "solver": spec.settings.solver,
        "dt_s": spec.settings.dt_s,
        "sample_rate_hz": spec.settings.sample_rate_hz,
        "cases_computed": rep.cases_computed,
        "chunks_computed": len(rep.computed),
        "wall_s": wall,
        "first_chunk_s (compile + run)": walls[0] if walls else None,
        "cases_per_hour (whole run, incl. compile and I/O)": rep.cases_computed / wall * 3600.0 if rep.cases_computed else None,
        "cases_per_hour (steady state, after the first chunk)": steady,
        "simulated_s_per_wall_s (steady state)": steady * args.duration / 3600.0,
        # CPU seconds of this process (all threads): less sensitive than wall time to other
        # jobs sharing the cores; cases per CPU-hour x cores bounds an idle machine's rate
        "cpu_s": cpu,
        "cases_per_cpu_hour (incl. compile)": rep.cases_computed / cpu * 3600.0 if rep.cases_computed else None,
        "peak_rss_MiB": peak_kb / 1024.0,
        "failed_cases": int(((ds["status"].values != 0) & (ds["status"].values != Status.NOT_COMPUTED)).sum()),
        "store_size_MiB": sum(p.stat().st_size for p in pathlib.Path(store).rglob("*") if p.is_file()) / 2**20,
        "extrapolated": rep.cases_computed < spec.n_cases,
        "load_average_end": os.getloadavg(),
        "machine": info,
    }
    if out["extrapolated"] and steady == steady:
        out["estimated_wall_s_for_the_whole_sweep"] = (walls[0] if walls else 0.0) + (spec.n_cases - cases[0]) / steady * 3600.0
    print()
    print(f"# railgear_jax sweep benchmark ({spec.n_cases} cases{', EXTRAPOLATED from a subset' if out['extrapolated'] else ''})")
    for k, v in out.items():
        print(f"{k}: {v}")
    if args.json:
        args.json.write_text(json.dumps(out, indent=1, default=str))
    if tmp is not None:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
