"""Cost of the spall identification on this machine.

    python benchmarks/identify.py [--batch 16] [--duration 1.0] [--skip-batch]

Measures (f64, the identification's defaults: step 2e-5 s, 64 points per mesh, 8-revolution
model windows, 10 Levenberg-Marquardt iterations, 2 starts):
  * one identification of a 1 s record at 60 km/h, wall time including compilation, and a
    second call (compiled); the same with the model in float32 (`dtype=jnp.float32`);
  * a batch of `--batch` records (lengths 4-20 mm, 40-70 km/h) as one vmapped program;
  * the cost of one loss + forward-mode Jacobian evaluation against one forward run of
    the same window (same run, same machine), and the same for a reverse-mode gradient;
  * peak resident memory of the process.
The records are made by the simulator (dt 1e-5 s, 128 points per mesh, 10 % noise);
their simulation time is reported separately and not counted.
"""

from __future__ import annotations

import argparse
import resource
import sys
import time
from pathlib import Path

from _machine import cpu_name


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--batch", type=int, default=16)
    ap.add_argument("--duration", type=float, default=1.0)
    ap.add_argument("--skip-batch", action="store_true")
    ap.add_argument("--skip-single", action="store_true", help="only the batch")
    ap.add_argument("--iterations", type=int, default=None, help="Gauss-Newton iterations (default: identify's)")
    args = ap.parse_args()

    import jax

    jax.config.update("jax_enable_x64", True)
    import jax.numpy as jnp
    import numpy as np

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
    from test_identify import simulate_record, simulate_records  # the one place that makes synthetic records

    from railgear_jax import Vehicle
    from railgear_jax.identification import _identify as I
    from railgear_jax.identification import identify

    print(f"CPU: {cpu_name()}; {jax.device_count()} JAX device(s), jax {jax.__version__}")
    t = time.perf_counter()
    rec, truth = simulate_record(60.0, 12.0, seed=901, duration=args.duration)
    print(f"record simulated in {time.perf_counter() - t:.1f} s (not counted)")

    kw = {} if args.iterations is None else {"iterations": args.iterations}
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
    r32 = identify(rec, dtype=jnp.float32)
    t32_first = time.perf_counter() - t
    t = time.perf_counter()
    identify(rec, dtype=jnp.float32)
    t32 = time.perf_counter() - t
    print(f"the same in float32: {t32_first:.1f} s incl. compilation, {t32:.1f} s compiled "
          f"({t_second / t32:.2f}x faster than float64 compiled)\n  {r32}")

    # one loss + Jacobian vs one forward run of the same window
    cfg, data, _ = I._prepare(rec, Vehicle(), 1, ("length",), I.NUISANCE, None, None, None, None, 10, 2e-5, 64)
    data = {k: jnp.asarray(v) for k, v in data.items()}
    veh = Vehicle()
    v = data["shaft_rate"] * veh.wheel_radius / veh.ratio
    fm = I._model(cfg, veh)
    theta = jnp.asarray(I._start_thetas(cfg, data, (8e-3,))[0])
    y0, _ = jax.jit(fm.quiet_start)(I._physical(cfg, theta, data), v)
    f = I._residual_fn(cfg, veh, dict(data, speed=v))
    anchor = (theta, y0, jnp.zeros((y0.shape[0], theta.shape[0])))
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
          f"{sum(abs(e) <= 0.5 for e in errs)} within 0.5 mm); intervals covering the truth {cover}/{args.batch}")
    _peak()


if __name__ == "__main__":
    main()
