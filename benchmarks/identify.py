"""Cost of the spall identification on this machine.

    python benchmarks/identify.py [--batch 16] [--duration 1.0] [--skip-batch]
    python benchmarks/identify.py --phase-study
    python benchmarks/identify.py --indicator-study
    python benchmarks/identify.py --drift-study [--windows 16]
    python benchmarks/identify.py --many [--records 16] [--duration 1.0] [--workers 2] [--baseline 16]
    python benchmarks/identify.py --drives [--duration 1.0] [--healthy 0]
    python benchmarks/identify.py --traction [--duration 2] [--start-kmh 50] [--length-mm 10] [--track fra6] [--seed 3]
    python benchmarks/identify.py --field [--kinds a,b] [--per-kind N] [--out DIR] [--vehicle-nuisance NAMES]   (_field_bench.py)

Measures (f64, the identification's defaults: step 2e-5 s, 64 points per mesh, 8-revolution
model windows, 10 Levenberg-Marquardt iterations, one start, DEFAULT_NUISANCE; the drive given,
wheelset=1, unless said):
  * one identification of a 1 s record at 60 km/h, wall time including compilation, and a
    second call (compiled); the same with the model in float32 (`dtype=jnp.float32`);
  * a batch of `--batch` records (lengths 4-20 mm, 40-70 km/h) as one vmapped program;
  * the cost of one loss + forward-mode Jacobian evaluation against one forward run of
    the same window (same run, same machine), and the same for a reverse-mode gradient;
  * peak resident memory of the process.
The records are made by the simulator (dt 1e-5 s, 128 points per mesh, 10 % noise);
their simulation time is reported separately and not counted.

`--phase-study`: why the eccentricity's phase is not estimated by default. On one record
(51.5 km/h, 10 mm) at the true parameters, for steps of the length, the phase and the TE
amplitude: how far the step moves the model's features when every window is settled from
a quiet start (what the data can see), against the error of the continued start state
y_a + T_a (theta - theta_a) the fit uses, both in units of the record's TSA noise (rms).

`--indicator-study`: the paper's indicators as inversion features (the README's table):
`indicator_information` on one 1 s record (60 km/h, 10 mm, smooth, seed 52), each
indicator's equivalent length error from the record's noise and from the nuisance priors.

`--drives`: the cost of the drive unknown (`wheelset="auto"`, the four drives as one vmapped
batch) against the drive given (`wheelset=2`), both on the same record (60 km/h, 12 mm on drive 2,
smooth), each a first call (compilation included) and a second; with `--healthy N`, the false
alarms over N healthy records (smooth, 45-70 km/h, one batch): records with any drive detected.
`--traction`: the varying-speed fit on a simulated traction run against a constant-speed record
of the same length at its mean speed (benchmarks/_traction.py).

`--drift-study`: how far the model's continued state moves the features by itself (the
other drives' cross-talk beating against the spalled pinion; `identify(model_drift=True)`).
On the smooth-track test's three records (45 km/h 5 mm, 60 km/h 12 mm, 70 km/h 19 mm), at
fixed parameters (the true length, the nuisance at the priors' means), `--windows`
successive model windows from the cold start: the loss of each window (the features'
residuals only), and each feature's standard deviation over the windows in units of the
record's TSA noise (the largest, and the rms over all features).
"""

from __future__ import annotations

import argparse
import math
import resource
import sys
import time
from pathlib import Path

from _machine import cpu_name

FIELD_RESULTS = Path(__file__).resolve().parent / "results" / "field"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--batch", type=int, default=16)
    ap.add_argument("--duration", type=float, default=1.0)
    ap.add_argument("--skip-batch", action="store_true")
    ap.add_argument("--skip-single", action="store_true", help="only the batch")
    ap.add_argument("--iterations", type=int, default=None, help="Gauss-Newton iterations (default: identify's)")
    ap.add_argument("--phase-study", action="store_true", help="only the eccentricity-phase study (see above)")
    ap.add_argument("--indicator-study", action="store_true", help="only the paper's indicators as features (see above)")
    ap.add_argument("--drift-study", action="store_true", help="only the model state's own feature drift (see above)")
    ap.add_argument("--windows", type=int, default=16, help="model windows of the drift study (default 16)")
    ap.add_argument("--many", action="store_true", help="only many records in one command vs one process each (_identify_many.py)")
    ap.add_argument("--records", type=int, default=16, help="--many: records per set (default 16)")
    ap.add_argument("--workers", type=int, default=2, help="--many: Dask workers of the command (0: none, default 2)")
    ap.add_argument("--baseline", type=int, default=None,
                    help="--many: records run as separate processes (default all; 0: only the command's cold run)")
    ap.add_argument("--drives", action="store_true", help="only the cost of the drive unknown vs given (see above)")
    ap.add_argument("--healthy", type=int, default=0, help="--drives: healthy records for the false-alarm count (default 0)")
    ap.add_argument("--traction", action="store_true", help="only a traction-run record vs a constant-speed one (_traction.py)")
    ap.add_argument("--start-kmh", type=float, default=50.0, help="--traction: speed at the start of full traction")
    ap.add_argument("--length-mm", type=float, default=10.0, help="--traction: the spall's length")
    ap.add_argument("--track", default=None, help="--traction: track spectrum (default smooth)")
    ap.add_argument("--seed", type=int, default=3, help="--traction: the record's seed")
    ap.add_argument("--field", action="store_true", help="only the field-like records (_field_bench.py)")
    ap.add_argument("--kinds", default=None, help="--field: kinds, comma-separated (default all)")
    ap.add_argument("--per-kind", type=int, default=16, help="--field: records per kind (default 16)")
    ap.add_argument("--out", default=str(FIELD_RESULTS), help="--field: directory of the per-record CSV, resumed "
                    "(default benchmarks/results/field, kept in the repository so that later runs add to it)")
    ap.add_argument("--vehicle-nuisance", default="", help="--field: Vehicle entries estimated with the spall, as "
                    "railgear identify's ('leading': LEADING_VEHICLE_NUISANCE; default none)")
    args = ap.parse_args()
    if args.field:
        from _field_bench import field

        return field(args.kinds, args.per_kind, args.out, args.vehicle_nuisance)
    if args.traction:
        from _traction import traction

        return traction(args.duration, args.start_kmh, args.length_mm, args.track, args.seed)
    if args.many:
        from _identify_many import many

        return many(args.records, args.duration, args.workers, args.records if args.baseline is None else args.baseline)
    if args.drift_study:
        return drift_study(args.windows)
    if args.phase_study:
        return phase_study()
    if args.indicator_study:
        return indicator_study()

    import jax

    jax.config.update("jax_enable_x64", True)
    import jax.numpy as jnp
    import numpy as np

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "identification"))
    from test_identify import simulate_record, simulate_records  # the one place that makes synthetic records

    from railgear_jax import Vehicle
    from railgear_jax.identification import DEFAULT_NUISANCE, identify
    from railgear_jax.identification import _residuals as R
    from railgear_jax.identification import build_problem

    print(f"CPU: {cpu_name()}; {jax.device_count()} JAX device(s), jax {jax.__version__}")
    t = time.perf_counter()
    rec, truth = simulate_record(60.0, 12.0, seed=901, duration=args.duration)
    print(f"record simulated in {time.perf_counter() - t:.1f} s (not counted)")

    kw = {"wheelset": 1} if args.iterations is None else {"wheelset": 1, "iterations": args.iterations}
    if args.drives:
        return drives(args.duration, args.healthy, kw, identify, simulate_record, np)
    if args.skip_single:
        return _batch(args, kw, identify, simulate_records, np)
    t = time.perf_counter()
    r = identify(rec, **kw)
    t_first = time.perf_counter() - t
    t = time.perf_counter()
    identify(rec, **kw)
    t_second = time.perf_counter() - t
    print(f"one identification of a {args.duration:g} s record: {t_first:.1f} s incl. compilation, {t_second:.1f} s compiled")
    print(f"  {r}  (truth {1e3 * truth['length']:.2f} mm)")
    t = time.perf_counter()
    r32 = identify(rec, dtype=jnp.float32, **kw)
    t32_first = time.perf_counter() - t
    t = time.perf_counter()
    identify(rec, dtype=jnp.float32, **kw)
    t32 = time.perf_counter() - t
    print(f"the same in float32: {t32_first:.1f} s incl. compilation, {t32:.1f} s compiled "
          f"({t_second / t32:.2f}x faster than float64 compiled)\n  {r32}")

    # one loss + Jacobian vs one forward run of the same window
    veh = Vehicle()
    problem = build_problem(rec, veh, nuisance=DEFAULT_NUISANCE, iterations=10)
    cfg = problem.settings
    v = problem.shaft_rate * veh.wheel_radius / veh.ratio
    fm = R.forward_model(problem, veh)
    theta = jnp.asarray(problem.start_coordinates((8e-3,))[0])
    y0, _ = jax.jit(fm.quiet_start)(problem.physical(theta), v)
    f = R.residual_fn(problem, veh, v)
    anchor = R.Anchor.still(theta, y0)
    fwd = jax.jit(lambda th: f(th, anchor)[0][0])
    jac = jax.jit(lambda th: jax.jacfwd(lambda x: f(x, anchor), has_aux=True)(th))
    rev = jax.jit(jax.grad(lambda th: jnp.sum(f(th, anchor)[0][0] ** 2)))

    def timed(fn, n=3):
        jax.block_until_ready(fn(theta))
        best = float("inf")
        for _ in range(n):
            t = time.perf_counter()
            jax.block_until_ready(fn(theta))
            best = min(best, time.perf_counter() - t)
        return best

    tf, tj, tr = timed(fwd), timed(jac), timed(rev)
    n = theta.shape[0]
    print(f"one model window ({cfg.n_settle + cfg.n_window} samples, {n} parameters): forward {tf:.3f} s; "
          f"loss + forward-mode Jacobian {tj:.3f} s ({tj / tf:.2f}x, 1 + n = {1 + n}); "
          f"reverse-mode gradient {tr:.3f} s ({tr / tf:.2f}x)")

    if not args.skip_batch:
        _batch(args, kw, identify, simulate_records, np)
    else:
        _peak()


def drives(duration, n_healthy, kw, identify, simulate_record, np):
    """The drive unknown (four drives, one batch) against the drive given, on one record."""
    rec, truth = simulate_record(60.0, 12.0, seed=902, duration=duration, wheelset=2)
    kw = {k: v for k, v in kw.items() if k != "wheelset"}
    times = {}
    for name, wheelset in (("given", 2), ("auto", "auto")):
        t = time.perf_counter()
        r = identify(rec, wheelset=wheelset, **kw)
        first = time.perf_counter() - t
        t = time.perf_counter()
        identify(rec, wheelset=wheelset, **kw)
        times[name] = (first, time.perf_counter() - t)
        print(f"wheelset={wheelset!r}: {first:.1f} s incl. compilation, {times[name][1]:.1f} s compiled; {r}")
        print("  drives: " + "; ".join(f"{k}: D(0) = {t_.detection_statistic:.1f}{' detected' if t_.detected else ''}, "
                                      f"{1e3 * t_.estimate['length']:.2f} mm" for k, t_ in r.drives.items()))
    (gf, gs), (af, as_) = times["given"], times["auto"]
    print(f"{duration:g} s record, truth {1e3 * truth['length']:.2f} mm on drive 2: drive unknown / drive given = "
          f"{af / gf:.2f}x incl. compilation, {as_ / gs:.2f}x compiled")
    if n_healthy:
        rng = np.random.default_rng(903)
        recs = [simulate_record(float(v), 0.0, seed=int(s), duration=duration)[0]
                for v, s in zip(rng.uniform(45, 70, n_healthy), rng.integers(10**4, 10**5, n_healthy))]
        t = time.perf_counter()
        res = identify(recs, **kw)
        alarms = [r for r in res if any(t_.detected for t_ in r.drives.values())]
        print(f"{n_healthy} healthy records (one batch, {time.perf_counter() - t:.1f} s): {len(alarms)} with a drive "
              f"detected; largest D(0) per record: {[round(max(t_.detection_statistic for t_ in r.drives.values()), 2) for r in res]}")
    _peak()


def _peak():
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"peak resident memory: {peak:.0f} MB")


def _batch(args, kw, identify, simulate_records, np):
    """A batch of records (lengths 4-20 mm, 40-70 km/h) as one vmapped identification."""
    rng = np.random.default_rng(5)
    t = time.perf_counter()
    recs = simulate_records(rng.uniform(40, 70, args.batch), rng.uniform(4, 20, args.batch), seed=950, duration=args.duration)
    print(f"{args.batch} records simulated in {time.perf_counter() - t:.1f} s (not counted)")
    t = time.perf_counter()
    res = identify([x for x, _ in recs], **kw)
    t_batch = time.perf_counter() - t
    errs = [1e3 * (r.estimate["length"] - tr_["length"]) for r, (_, tr_) in zip(res, recs)]
    cover = sum(r.interval_95["length"][0] <= tr_["length"] <= r.interval_95["length"][1] for r, (_, tr_) in zip(res, recs))
    print(f"batch of {args.batch} records: {t_batch:.1f} s incl. compilation; length errors mm "
          f"{np.round(errs, 2).tolist()} (RMS {np.sqrt(np.mean(np.square(errs))):.2f} mm, "
          f"mean {np.mean(errs):+.2f} mm, {sum(abs(e) <= 0.5 for e in errs)} within 0.5 mm); "
          f"intervals covering the truth {cover}/{args.batch}")
    # The Laplace standard deviation is the record's Cramer-Rao bound for these features: no
    # unbiased estimate from this record can be more precise.
    sd = [1e3 * math.sqrt(max(r.covariance[0, 0], 0.0)) for r in res]
    print(f"  length sd from the Fisher information (Cramer-Rao bound), mm: {np.round(sd, 2).tolist()}; "
          f"records whose bound allows +-0.5 mm at 95 % (1.96 sd <= 0.5 mm): {sum(1.96 * x <= 0.5 for x in sd)}/{args.batch}; "
          f"error / sd: {np.round(np.divide(errs, sd), 2).tolist()}")
    _peak()


def indicator_study() -> None:
    import jax

    jax.config.update("jax_enable_x64", True)
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "identification"))
    from test_identify import simulate_record

    from railgear_jax.identification import indicator_information

    print(f"CPU: {cpu_name()}")
    rec, _ = simulate_record(60.0, 10.0, seed=52, duration=1.0)
    print("indicator (signal): equivalent length error, mm: from the noise (1 sd) | from the nuisance priors' spread")
    for name, v in indicator_information(rec).items():
        print(f"  {name:22s} {1e3 * v['sd_length_m']:10.3g} | {1e3 * v['nuisance_bias_length_m']:10.4g}")


def phase_study() -> None:
    import jax

    jax.config.update("jax_enable_x64", True)
    import jax.numpy as jnp

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "identification"))
    from test_identify import simulate_record

    from railgear_jax import Vehicle
    from railgear_jax.identification import NUISANCE
    from railgear_jax.identification import _residuals as R
    from railgear_jax.identification import to_coordinate
    from railgear_jax.identification import build_problem

    print(f"CPU: {cpu_name()}")
    rec, truth = simulate_record(51.5, 10.0, seed=7, duration=1.0)
    veh = Vehicle()
    problem = build_problem(rec, veh, nuisance=NUISANCE)
    lo, hi = jnp.asarray(problem.lo), jnp.asarray(problem.hi)
    true = {"length": truth["length"], "damping_ratio": truth["mesh_damping_ratio"],
            "eccentricity": truth["eccentricity_error"], "manufacturing": truth["manufacturing_error"],
            "eccentricity_phase": math.pi}

    idx = jnp.asarray(problem.settings.index)

    def theta_of(values):
        return to_coordinate(jnp.asarray([values[n] for n in problem.settings.free]), lo[idx], hi[idx], margin=0.0)

    th0 = theta_of(true)
    cold = jax.jit(lambda th: R.speed_and_cold_state(problem, veh, problem.physical(th)))
    v, y0 = cold(th0)
    f = R.residual_fn(problem, veh, v)
    feats = jax.jit(lambda th, anchor: f(th, anchor)[1][2])
    (_, jy), (_, y_end, A0) = jax.jit(lambda th, a: jax.jacfwd(lambda x: f(x, a), has_aux=True)(th))(
        th0, R.Anchor.still(th0, y0))
    anchor = R.Anchor(th0, y_end, jy)
    sigma = problem.sigma
    rms = lambda a: float(jnp.sqrt(jnp.mean((a / sigma) ** 2)))  # noqa: E731
    steps = {"length +2 mm": {"length": true["length"] + 2e-3}, "eccentricity +5 um": {"eccentricity": true["eccentricity"] + 5e-6},
             "phase +0.5 rad": {"eccentricity_phase": math.pi + 0.5}, "phase +1.5 rad": {"eccentricity_phase": math.pi + 1.5}}
    # the drives' wheels creep at different rates: their mesh phases drift against each other
    _, creep = jax.jit(R.forward_model(problem, veh).quiet_start)(problem.physical(th0), v)
    beat = 2 * math.pi * veh.wheel_radius / (veh.gear.gear_teeth * jnp.abs(creep[1:] - creep[0]))
    print(f"creep of the four wheelsets {[round(float(c), 4) for c in creep]} m/s: mesh beat periods against drive 1 "
          f"{[round(float(b), 2) for b in beat]} s")
    print(f"the next window at the same parameters (continued): features moved {rms(feats(th0, anchor) - A0):.2f}")
    print("step: features moved (settled windows) | error of the continued start (rms, record's TSA noise)")
    for name, change in steps.items():
        th = theta_of(dict(true, **change))
        _, yc = cold(th)
        A_settled = feats(th, R.Anchor.still(th, yc))
        print(f"  {name}: {rms(A_settled - A0):.2f} | {rms(feats(th, anchor) - A_settled):.2f}")


def drift_study(windows: int) -> None:
    import jax

    jax.config.update("jax_enable_x64", True)
    import jax.numpy as jnp
    import numpy as np

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "identification"))
    from test_identify import SMOOTH_CASES, simulate_record

    from railgear_jax import Vehicle
    from railgear_jax.identification import DEFAULT_NUISANCE
    from railgear_jax.identification import _residuals as R
    from railgear_jax.identification import build_problem

    print(f"CPU: {cpu_name()}; jax {jax.__version__}; {windows} windows per record")
    vehicle = Vehicle()
    for kmh, L, seed in SMOOTH_CASES:
        rec, _ = simulate_record(kmh, L, seed=seed)
        problem = build_problem(rec, vehicle, nuisance=DEFAULT_NUISANCE, iterations=10)
        names = problem.feature_names
        theta = jnp.asarray(problem.start_coordinates((L * 1e-3,))[0])
        v, y = R.speed_and_cold_state(problem, vehicle, problem.physical(theta))
        f = R.residual_fn(problem, vehicle, v)
        window = jax.jit(lambda th, y, f=f: f(th, R.Anchor.still(th, y))[1][:2])
        res = []
        for _ in range(windows):
            r, y = window(theta, y)
            res.append(np.asarray(r)[: len(names)])
        res = np.array(res)
        sd = res.std(axis=0, ddof=1)
        top = np.argsort(sd)[::-1][:5]
        print(f"{kmh:.0f} km/h, {L:.0f} mm: loss per window {np.round((res**2).sum(axis=1), 1).tolist()}")
        print("  drift sd, noise units: rms " + f"{np.sqrt(np.mean(sd**2)):.3f}; largest "
              + ", ".join(f"{names[i]} {sd[i]:.2f}" for i in top), flush=True)


if __name__ == "__main__":
    main()
