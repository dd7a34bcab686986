"""Is a record's TSA noise, as the identification estimates it, the TSA's real spread on FRA 6?

    python benchmarks/tsa_noise.py [--seeds 8] [--record 1]

Healthy records of one field-benchmark truth (`fra6_10s` record `--record`, the spall removed),
`--seeds` track seeds, noise-free, step 2e-5 s and 64 points per mesh, the spalled drive's
housing, both channels, the pinion angle as `build_problem` reads it. Over the seeds, mean(a_k^2)
is the TSA coefficient's real mean square (its spread: the healthy gear has no pinion-locked
content at these orders but what the seeds share), against mean(sigma_k^2) of two estimates:
the power beside the TSA line in the whole record's spectrum (`tsa_line_statistics`, what the
fit uses) and the revolution-to-revolution scatter divided by the revolutions
(`tsa_statistics`). A ratio below 1 means the estimate overstates the noise of the mean: the fit
would take part of a measured amplitude for noise and read the spall short.
"""

from __future__ import annotations

import argparse
import copy
import sys
import time

from _field_records import FIELD_KINDS, draw_truth, simulate_truth
from _machine import cpu_name

ORDERS = tuple(range(2, 13))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=8, help="track seeds (records)")
    ap.add_argument("--record", type=int, default=1, help="the fra6_10s record whose truth is used")
    args = ap.parse_args()
    import jax

    jax.config.update("jax_enable_x64", True)
    import numpy as np

    from railgear_jax import Vehicle
    from railgear_jax.identification import record_pinion_angle, tsa_line_statistics, tsa_statistics

    base = draw_truth(FIELD_KINDS["fra6_10s"], args.record)
    base["length"] = 0.0
    drive = base["drive"]
    print(f"CPU: {cpu_name()}; fra6_10s record {args.record} healthy, {base['speed_kmh']:.1f} km/h, drive {drive}, "
          f"{args.seeds} track seeds, noise-free")
    channels = ("gearbox_acc_z", "gearbox_acc_x")
    orders = np.array(ORDERS)
    a2, line2, scatter2 = [], [], []
    t0 = time.perf_counter()
    for seed in range(args.seeds):
        truth = copy.deepcopy(base)
        truth["track_seed"] = 5000 + seed
        rec = simulate_truth(truth, noise=False, dt=2e-5, points_per_mesh=64)
        _, angle = record_pinion_angle(rec, Vehicle(), drive)
        n_revs = int(np.floor(angle[-1] / (2 * np.pi))) - 1
        x = np.stack([rec[c].sel(wheelset=drive).values for c in channels])  # (2, n), m/s^2
        a, s_line = tsa_line_statistics(x, angle, n_revs, orders)
        _, s_scatter = tsa_statistics(x, angle, n_revs, orders)
        a2.append(np.asarray(a) ** 2)
        line2.append(np.asarray(s_line) ** 2)
        scatter2.append(np.asarray(s_scatter) ** 2)
        print(f"  seed {seed}: {time.perf_counter() - t0:.0f} s", file=sys.stderr, flush=True)
    a2 = np.mean(a2, axis=0)
    for i, channel in enumerate(channels):
        for name, s2 in (("beside the line", line2), ("revolution scatter", scatter2)):
            r = a2[i] / np.mean(s2, axis=0)[i]
            print(f"{channel}, {name}: mean(a^2) / mean(sigma^2) at orders {list(ORDERS)}: {np.round(r, 2).tolist()}; "
                  f"median {np.median(r):.2f}")


if __name__ == "__main__":
    main()
