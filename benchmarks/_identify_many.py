"""`python benchmarks/identify.py --many`: many records through one `railgear identify ... --out DIR`
against separate `railgear identify` processes, and a second run over new records of the same
shape with the compilation cache warm.

    python benchmarks/identify.py --many [--records 16] [--duration 1.0] [--workers 2] [--baseline 16]
    python benchmarks/identify.py --many --records 16 --duration 10 --baseline 0   (the cold run alone)

Records: `--records` synthetic records (the test suite's `simulate_records`: 61-70 km/h, one speed band, lengths
4-20 mm, 10 % noise), twice (set A and set B, other seeds), written as .nc; their simulation is
not counted. Measured, each a fresh process as a user runs it:
  * `--baseline` of set A's records, each by its own `railgear identify REC --out R.json`
    (no compilation cache): seconds per record;
  * `railgear identify A/ --out OUT_A --workers W --jax-cache CACHE` with CACHE empty (cold);
  * `railgear identify B/ --out OUT_B --workers W --jax-cache CACHE`, the same cache (warm);
and reported per record, as ratios to the baseline of the same run, with the load average.
"""

from __future__ import annotations

import csv
import os
import pathlib
import subprocess
import sys
import tempfile
import time

from _machine import cpu_name


def _railgear(argv, env, show: bool = False) -> float:
    t = time.perf_counter()
    p = subprocess.run([sys.executable, "-m", "railgear_jax.cli", "identify", *argv], env=env, capture_output=True, text=True, check=False)
    wall = time.perf_counter() - t
    if p.returncode not in (0, 1):
        raise SystemExit(f"railgear {' '.join(argv)} failed ({p.returncode}):\n{p.stderr[-2000:]}")
    if show:
        print(f"$ railgear identify {' '.join(argv)}   # exit status {p.returncode}\n{p.stderr}{p.stdout}", end="")
    return wall


def _write(records, d: pathlib.Path):
    d.mkdir(parents=True)
    for k, (ds, _) in enumerate(records):
        ds.to_netcdf(d / f"rec{k:02d}.nc")
    return sorted(d.glob("*.nc"))


def _errors(out: pathlib.Path, truths) -> str:
    with open(out / "summary.csv") as f:
        rows = list(csv.DictReader(f))
    err = [float(r["length_mm"]) - 1e3 * t["length"] for r, t in zip(rows, truths) if r["length_mm"]]
    rms = (sum(e * e for e in err) / len(err)) ** 0.5 if err else float("nan")
    statuses = sorted({r["status"] for r in rows})
    return f"{len(err)}/{len(rows)} identified ({', '.join(statuses)}), length error RMS {rms:.2f} mm"


def many(n: int, duration: float, workers: int, n_baseline: int) -> None:
    import jax
    import numpy as np

    jax.config.update("jax_enable_x64", True)

    sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / "tests" / "identification"))
    from test_identify import (
        simulate_records,  # the one place that makes synthetic records
    )

    print(f"CPU: {cpu_name()}; load average before {os.getloadavg()[0]:.2f}")
    rng = np.random.default_rng(23)
    t = time.perf_counter()
    sets = []
    for seed in (231, 232)[: 2 if n_baseline else 1]:
        speeds, lengths = rng.uniform(61.0, 70.0, n), rng.uniform(4.0, 20.0, n)
        sets.append(simulate_records(speeds, lengths, seed=seed, duration=duration))
    print(f"{len(sets) * n} records of {duration:g} s simulated in {time.perf_counter() - t:.1f} s (not counted)")
    env = {k: v for k, v in os.environ.items() if not k.startswith("JAX_")}
    root = pathlib.Path(__file__).resolve().parents[1]
    env["PYTHONPATH"] = os.pathsep.join([str(root), env.get("PYTHONPATH", "")])
    with tempfile.TemporaryDirectory(prefix="railgear-many-") as tmp:
        tmp = pathlib.Path(tmp)
        a = _write(sets[0], tmp / "A")
        if n_baseline:
            _write(sets[1], tmp / "B")
        base = [_railgear([str(p), "--out", str(tmp / f"single{k}.json")], env) for k, p in enumerate(a[:n_baseline])]
        per_base = sum(base) / len(base) if base else float("nan")
        if base:
            print(f"separate processes: {len(base)} records, {per_base:.1f} s per record ({', '.join(f'{x:.1f}' for x in base)}); "
                  f"load average {os.getloadavg()[0]:.2f}")
        flags = ["--workers", str(workers)] if workers else []
        cache = tmp / "cache"
        cold = _railgear([str(tmp / "A"), "--out", str(tmp / "OA"), *flags, "--jax-cache", str(cache), "--plot"], env, show=True)
        print((tmp / "OA" / "summary.csv").read_text(), end="")
        if os.environ.get("RAILGEAR_MANY_FIGURE"):  # keep the fleet figure for the docs
            import shutil

            shutil.copy(tmp / "OA" / "summary.png", os.environ["RAILGEAR_MANY_FIGURE"])
        print(f"one command, {n} records{f', --workers {workers}' if workers else ''}, cold cache: {cold:.1f} s, "
              f"{cold / n:.1f} s per record{f' ({per_base / (cold / n):.2f}x faster per record than separate processes)' if base else ''}; "
              f"{_errors(tmp / 'OA', [t for _, t in sets[0]])}; load average {os.getloadavg()[0]:.2f}")
        if not base:
            return  # --baseline 0: the cold run alone
        warm = _railgear([str(tmp / "B"), "--out", str(tmp / "OB"), *flags, "--jax-cache", str(cache), "--quiet"], env)
        print(f"the same command over {n} new records, warm cache: {warm:.1f} s, {warm / n:.1f} s per record "
              f"({cold / warm:.2f}x faster than cold, {per_base / (warm / n):.2f}x faster per record than separate processes); "
              f"{_errors(tmp / 'OB', [t for _, t in sets[1]])}; load average {os.getloadavg()[0]:.2f}")
