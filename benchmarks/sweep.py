"""Throughput and memory of a sweep: >= 1,000 short cases at fixed speeds.

    python benchmarks/sweep.py [--store DIR] [--chunk-size 16] [--duration 0.15] [--window 0.1]
                               [--max-chunks K] [--track fra6|none]

The sweep (a grid, 1,000 cases by default): spall length 0..18 mm (10 values) x spall
depth 2..5 mm (4) x speed 30..70 km/h (5) x track seed 0..4 (5 samples of the track
spectrum), width 4 mm, each case `--duration` s of simulated time from the steady state,
indicators (RMS, kurtosis, crest factor, variance of the first gearbox housing's vertical
and longitudinal acceleration) over the last `--window` s. It runs through `run_sweep`
exactly as `railgear sweep` does (chunked vmapped simulate calls, one netCDF file per chunk,
manifest), so the figures include the store's I/O.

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

    cpu = ""
    try:
        for line in pathlib.Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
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
    args = ap.parse_args()

    import jax

    jax.config.update("jax_enable_x64", True)
    from railgear_jax import SweepSpec, open_sweep, run_sweep
    from railgear_jax import Status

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
    m = json.loads((store / "manifest.json").read_text())
    walls = [m["chunks"][str(c)]["wall_s"] for c in rep.computed]
    cases = [m["chunks"][str(c)]["n"] for c in rep.computed]
    steady = (sum(cases[1:]) / sum(walls[1:]) * 3600.0) if len(walls) > 1 else float("nan")
    ds = open_sweep(store)
    peak_kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss  # KiB on Linux
    out = {
        "n_cases_sweep": spec.n_cases,
        "n_chunks": n_chunks,
        "chunk_size": args.chunk_size,
        "simulated_s_per_case": args.duration,
        "window_s": args.window,
        "track": args.track,
        "solver": spec.s["solver"],
        "dt_s": spec.s["dt_s"],
        "sample_rate_hz": spec.s["sample_rate_hz"],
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
