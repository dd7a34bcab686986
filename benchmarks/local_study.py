"""The local study: every short-form finding against every physical Vehicle assumption.

    python benchmarks/local_study.py [--names leading|all] [--out FILE.csv]

Runs stage 1 of `railgear robustness` (`compute_sensitivities`) with the full form's
assumptions (`vehicle_assumptions()`, or the quick form's six leading ones): for each short
form (the paper form: #3, #4, #6's gap; the span form: #2, #5, #8, #10) the forward-mode
derivatives of its findings with respect to every assumption (one tangent per assumption,
batched), scaled by the ranges, and the findings with each assumption at each end of its
range, one at a time.

Reports the CPU, the load, the wall time (compilation included) against the 30-minute target
as a ratio, and per finding the three assumptions that move it most (first order and one at
a time), and writes the rows (sensitivities.csv's columns) to --out.
"""

from __future__ import annotations

import argparse
import csv
import os
import time

from _machine import cpu_name

BUDGET_S = 30 * 60.0


def main() -> None:
    import jax

    jax.config.update("jax_enable_x64", True)
    from railgear_jax.study.robustness import FULL, QUICK, SENSITIVITY_COLUMNS, compute_sensitivities

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--names", choices=("leading", "all"), default="all")
    p.add_argument("--out", default=None)
    a = p.parse_args()
    config = FULL if a.names == "all" else QUICK
    names = config.assumption_names
    print(f"CPU: {cpu_name()} ({os.cpu_count()} cores), load average {os.getloadavg()[0]:.2f}")
    t0 = time.perf_counter()
    rows = compute_sensitivities(config, progress=True)
    wall = time.perf_counter() - t0
    findings = list(dict.fromkeys(r["finding"] for r in rows))
    print(f"local study: {len(findings)} findings x {len(names)} assumptions in {wall:.1f} s "
          f"= {wall / BUDGET_S:.2f} x the 30 min target; load average after {os.getloadavg()[0]:.2f}")
    for key in findings:
        mine = [r for r in rows if r["finding"] == key]
        print(f"\n{key}: short-form value {mine[0]['short_form_value']:.4g}")
        for r in mine[:3]:
            print(f"  {r['assumption']}: (high - low) dF/dtheta {r['scaled_sensitivity']:+.4g}; "
                  f"at low {r['value_at_low']:.4g}, at high {r['value_at_high']:.4g}")
        ends = sorted(mine, key=lambda r: -abs(r["value_at_high"] - r["value_at_low"]))[:3]
        print("  one at a time, largest moves: " + "; ".join(
            f"{r['assumption']} {r['value_at_low']:.4g} .. {r['value_at_high']:.4g}" for r in ends))
    if a.out:
        with open(a.out, "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=SENSITIVITY_COLUMNS)
            w.writeheader()
            w.writerows(rows)


if __name__ == "__main__":
    main()
