"""`python benchmarks/identify.py --traction`: the varying-speed fit on a simulated traction run.

A traction record (`simulate_traction_record` of tests/identification/test_varying_speed.py:
step 1e-5 s, 128 points per mesh, nuisance off the defaults, 10 % noise, full traction from
`--start-kmh` for `--duration` s, smooth track or `--track`) identified by `identify` (speed
bands, joint fit), against the baseline measured in the same run: a constant-speed record of the
same length, nuisance, spall and track, at the traction record's mean speed, identified at
constant speed. Wall times include compilation (one process, the two programs differ).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from _machine import cpu_name


def _timed(identify, record):
    """(identify(record), its wall time in s with compilation, the length's 95 % interval in mm)."""
    t = time.perf_counter()
    res = identify(record)
    return res, time.perf_counter() - t, tuple(1e3 * x for x in res.interval_95["length"])


def traction(duration: float, start_kmh: float, length_mm: float, track: str | None, seed: int) -> None:
    import jax

    jax.config.update("jax_enable_x64", True)
    import numpy as np

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "identification"))
    from test_identify import SETTLE_S, simulate_record
    from test_varying_speed import simulate_traction_record

    from railgear_jax import KMH
    from railgear_jax.identification import identify

    print(f"CPU: {cpu_name()}; {jax.device_count()} JAX device(s), jax {jax.__version__}")
    t = time.perf_counter()
    rec, truth, _ = simulate_traction_record(start_kmh, length_mm, traction_s=duration, seed=seed, track=track)
    v = rec.speed.values / KMH
    print(f"traction record: {duration:g} s of full traction, {v[0]:.1f} -> {v[-1]:.1f} km/h, {length_mm:g} mm on tooth "
          f"{truth['tooth']}, track {track or 'smooth'}; simulated in {time.perf_counter() - t:.1f} s (not counted)")
    res, wall, (lo, hi) = _timed(identify, rec)
    bands = [round(b, 1) for b in res.to_json()["speed_bands_kmh"]]
    print(f"  varying-speed fit ({len(bands)} bands at {bands} km/h): {1e3 * res.estimate['length']:.2f} mm [{lo:.2f}, {hi:.2f}] "
          f"(truth {length_mm:.2f}), {res.status}, {'detected' if res.detected else 'not detected'} "
          f"(D(0) = {res.detection_statistic:.1f}); {wall:.1f} s incl. compilation")
    # the baseline: a constant-speed record at the mean speed, same nuisance draw (same seed)
    t = time.perf_counter()
    crec, _ = simulate_record(float(np.mean(v)), length_mm, seed=seed, duration=duration, track=track)
    print(f"baseline record: constant {np.mean(v):.1f} km/h, {duration:g} s (after {SETTLE_S:g} s settling), simulated in "
          f"{time.perf_counter() - t:.1f} s (not counted)")
    cres, cwall, (clo, chi) = _timed(identify, crec)
    print(f"  constant-speed fit: {1e3 * cres.estimate['length']:.2f} mm [{clo:.2f}, {chi:.2f}] (truth {length_mm:.2f}), "
          f"{cres.status}, {'detected' if cres.detected else 'not detected'}; {cwall:.1f} s incl. compilation")
    print(f"varying-speed / constant-speed wall time: {wall / cwall:.2f}; interval width ratio {(hi - lo) / (chi - clo):.2f}")
