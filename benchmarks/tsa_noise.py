"""Is a record's TSA noise, as the identification estimates it, the TSA's real spread on FRA 6?

    python benchmarks/tsa_noise.py [--seeds 8] [--record 1]

Healthy records of one field-benchmark truth (`fra6_10s` record `--record`, the spall removed),
`--seeds` track seeds, noise-free, step 2e-5 s and 64 points per mesh: each record's TSA
amplitudes a_k and noise sigma_k (`build_problem`, the spalled drive's housing, both channels).
Over the seeds, mean(a_k^2) is the TSA coefficient's real mean square (its spread, the healthy
gear having no pinion-locked content at these orders but what the seeds share), against
mean(sigma_k^2), the revolution-to-revolution scatter divided by the revolutions. A ratio below 1
means the scatter overstates the noise of the mean: the fit then takes part of a measured
amplitude for noise and reads the spall short.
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
    from railgear_jax.identification import build_problem

    base = draw_truth(FIELD_KINDS["fra6_10s"], args.record)
    base["length"] = 0.0
    print(f"CPU: {cpu_name()}; fra6_10s record {args.record} healthy, {base['speed_kmh']:.1f} km/h, drive {base['drive']}, "
          f"{args.seeds} track seeds, noise-free")
    a2, s2 = [], []
    t0 = time.perf_counter()
    for seed in range(args.seeds):
        truth = copy.deepcopy(base)
        truth["track_seed"] = 5000 + seed
        rec = simulate_truth(truth, noise=False, dt=2e-5, points_per_mesh=64)
        p = build_problem(rec, Vehicle(), wheelset=truth["drive"], orders=np.array(ORDERS))
        a2.append(np.asarray(p.measured) ** 2)
        s2.append(np.asarray(p.sigma) ** 2)
        print(f"  seed {seed}: {time.perf_counter() - t0:.0f} s", file=sys.stderr, flush=True)
    ratio = np.mean(a2, axis=0) / np.mean(s2, axis=0)
    k = len(ORDERS)
    for i, channel in enumerate(("gearbox_acc_z", "gearbox_acc_x")):
        r = ratio[i * k:(i + 1) * k]
        print(f"{channel}: mean(a^2) / mean(sigma^2) at orders {list(ORDERS)}: {np.round(r, 2).tolist()}; "
              f"median {np.median(r):.2f}")


if __name__ == "__main__":
    main()
