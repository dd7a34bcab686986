"""Start-up cost of the command line and of the package, and cold vs warm compilation of
`railgear simulate` through JAX's persistent compilation cache.

    python benchmarks/startup.py [--repeat 3] [--duration-s 0.2]

Measures, each as the best of --repeat fresh processes (`sys.executable`):
  * `railgear --help` and one argparse usage error (`railgear simulate --speed-kmh -5`), s
    (no JAX imported), and bad values refused by the library's validators on the default
    vehicle (spall geometry, sample rate, step, track name, a missing record), s (JAX and the
    package imported, none of the package's programs compiled), each also as the excess over
    `import jax` alone measured in the same run;
  * `import railgear_jax` against `import jax` alone, s;
  * `railgear simulate --speed-kmh 60 --duration-s D --out ...` three ways: without a
    cache, with an empty cache directory (cold: it compiles and writes the cache), and again
    with that directory (warm: it reads the compiled programs). The cache is JAX's own,
    chosen by the environment (JAX_COMPILATION_CACHE_DIR; every compilation is cached:
    JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS=0).
"""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _machine import cpu_name


def _run(args, env=None, expect=0) -> float:
    t = time.perf_counter()
    p = subprocess.run(args, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t
    if p.returncode != expect:
        raise SystemExit(f"{' '.join(args)} exited {p.returncode}, expected {expect}:\n{p.stderr[-2000:]}")
    return wall


def _best(n, args, env=None, expect=0) -> float:
    return min(_run(args, env, expect) for _ in range(n))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--duration-s", type=float, default=0.2)
    args = ap.parse_args()
    py = sys.executable
    cli = [py, "-m", "railgear_jax.cli"]
    print(f"# startup benchmark: {cpu_name()}, {os.cpu_count()} cores, python {platform.python_version()}")

    t_help = _best(args.repeat, cli + ["--help"])
    t_err = _best(args.repeat, cli + ["simulate", "--speed-kmh", "-5", "--out", "x.nc"], expect=2)
    # bad values, refused by the library's validators on the default vehicle, each its own process
    model_errors = {
        "spall deeper than the tooth": ["simulate", "--speed-kmh", "60", "--spall-length-mm", "5", "--spall-depth-mm", "9", "--out", "x.nc"],
        "sample rate below the mesh's Nyquist rate": ["simulate", "--speed-kmh", "60", "--sample-rate-hz", "1500", "--out", "x.nc"],
        "step past RK4's stability limit": ["simulate", "--speed-kmh", "60", "--dt-s", "1e-4", "--out", "x.nc"],
        "traction run's sample rate": ["simulate", "--traction", "--sample-rate-hz", "2000", "--out", "x.nc"],
        "held torque above the motor curve": ["simulate", "--speed-kmh", "150", "--motor-torque-nm", "800", "--out", "x.nc"],
        "unknown track": ["simulate", "--speed-kmh", "60", "--track", "nosuch", "--out", "x.nc"],
        "tvms: spall off the flank": ["tvms", "--spall-length-mm", "5", "--spall-position-mm", "59", "--json", "x.json"],
        "identify: missing record": ["identify", "missing.nc", "--out", "r.json"],
        "sweep: negative speed": ["sweep", "--set", "duration_s=0.1", "--grid", "speed_kmh=40,-40", "--out", "store"],
        "sweep: unknown Vehicle leaf": ["sweep", "--set", "duration_s=0.1", "--grid", "vehicle.kzpp=1e6,2e6", "--out", "store"],
        "sweep: traction window past the record": [
            "sweep", "--set", "scenario=traction", "--set", "duration_s=9", "--set", "window_s=9", "--set", "traction_time_s=2",
            "--set", "traction_stable_s=1", "--grid", "spall_length_mm=0,4", "--out", "store",
        ],
    }
    t_model = {k: _best(args.repeat, cli + a, expect=2) for k, a in model_errors.items()}
    t_jax = _best(args.repeat, [py, "-c", "import jax"])
    t_pkg = _best(args.repeat, [py, "-c", "import jax, railgear_jax"])
    print(f"railgear --help: {t_help:.3f} s; a usage error: {t_err:.3f} s (no JAX imported)")
    for k, t in t_model.items():
        print(f"  bad value, {k}: {t:.3f} s (target <= 3 s; {t - t_jax:+.3f} s over import jax)")
    print(f"import jax: {t_jax:.3f} s; import jax, railgear_jax: {t_pkg:.3f} s "
          f"({t_pkg - t_jax:+.3f} s; target <= 0.5 s more)")

    with tempfile.TemporaryDirectory() as d:
        run = cli + ["simulate", "--speed-kmh", "60", "--duration-s", str(args.duration_s), "--out", str(Path(d) / "run.nc")]
        base = {k: v for k, v in os.environ.items() if not k.startswith("JAX_COMPILATION_CACHE")}
        cached = dict(base, JAX_COMPILATION_CACHE_DIR=str(Path(d) / "cache"), JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS="0",
                      JAX_PERSISTENT_CACHE_MIN_ENTRY_SIZE_BYTES="0")
        t_none = _best(args.repeat, run, base)
        t_cold = _run(run, cached)
        t_warm = _best(args.repeat, run, cached)
        n_files = sum(1 for _ in (Path(d) / "cache").rglob("*") if _.is_file())
    print(f"railgear simulate, {args.duration_s:g} s at 60 km/h: no cache {t_none:.1f} s; cold cache {t_cold:.1f} s "
          f"(wrote {n_files} entries); warm cache {t_warm:.1f} s ({t_none / t_warm:.2f}x faster than no cache)")


if __name__ == "__main__":
    main()
