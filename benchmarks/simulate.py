"""Throughput of the vehicle simulation: simulated seconds x cases per wall second, against
the code this branch started from, in one run on this machine.

    python benchmarks/simulate.py [--baseline COMMIT] [--batches 1,4,16,64,256]
                                  [--sim-time 0.1] [--batch-time 0.02] [--repeat 3]
                                  [--devices N] [--extra scan,f32,1dev]
    python benchmarks/simulate.py --breakdown [--baseline COMMIT]
                                  (where the time of one step goes, and the one-case floor)

Measures, at the default step (DEFAULT_STEP) and output rate, constant 60 km/h, spall
lengths 4..20 mm across a batch:
  * the XLA f64 GEMM peak of this machine (1024 x 1024 matmul, best of --repeat);
  * per configuration (integrator, dtype, batch B = 1 is one case, unbatched), best of
    --repeat after a first (compiling) call, the configurations interleaved because the
    machine is shared: throughput (sim-s x cases / wall-s), microseconds per RK4 step, and
    the fraction of the GEMM peak, counting 4 evaluations of 2 * 81 * (162 + F) flops per
    step (the dense linear mat-vec plus the F nonlinear force rows);
  * "base": the default integrator of COMMIT (the package extracted with `git archive` and
    imported as railgear_jax_base in this process), the same inputs.

The process has --devices CPU devices (default: one per usable core; `jax_num_cpu_devices`),
so that `run` splits a batch over them (`railgear_jax.simulation._sharding`); "1dev" is the
same code on one device of this process. The baseline, which knows nothing of devices, runs on
the first; `--devices 1` gives every configuration the single-device process the baseline
commit was measured in.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time

from _machine import cpu_name

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def extract_baseline(commit: str) -> str:
    d = tempfile.mkdtemp(prefix="railgear_base_")
    archive = subprocess.run(["git", "-C", ROOT, "archive", commit, "railgear_jax"], check=True, capture_output=True).stdout
    subprocess.run(["tar", "-x", "-C", d], input=archive, check=True)
    os.rename(os.path.join(d, "railgear_jax"), os.path.join(d, "railgear_jax_base"))
    return d


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--baseline", default="c7de86c", help="commit whose default integrator is the baseline (default: where the speed work started)")
    ap.add_argument("--batches", default="1,4,16,64,256")
    ap.add_argument("--sim-time", type=float, default=0.1, help="simulated seconds, one case")
    ap.add_argument("--batch-time", type=float, default=0.02, help="simulated seconds, batches")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--extra", default="scan,f32,1dev", help="also: scan (new lax.scan), f32 (new default in float32), 1dev (new default on one device)")
    ap.add_argument("--devices", type=int, default=None, help="CPU devices of this process (default: usable cores)")
    ap.add_argument("--breakdown", action="store_true", help="only where the time of one step goes (see breakdown)")
    args = ap.parse_args()
    if args.breakdown:
        return breakdown(args.repeat, args.baseline)
    sys.path.insert(0, extract_baseline(args.baseline))

    import jax
    import jax.numpy as jnp

    jax.config.update("jax_enable_x64", True)
    from railgear_jax.simulation import usable_cores

    args.devices = usable_cores() if args.devices is None else args.devices
    jax.config.update("jax_num_cpu_devices", args.devices)
    # the baseline through its public API, which every commit since the flat layout exports
    from railgear_jax_base import ConstantSpeed as BaseConstantSpeed
    from railgear_jax_base import Spall as BaseSpall
    from railgear_jax_base import Vehicle as BaseVehicle
    from railgear_jax_base import prepare as base_prepare
    from railgear_jax_base import run as base_run

    from railgear_jax import ConstantSpeed, Vehicle
    from railgear_jax.gear import DEFAULT_SPALL_SIZE
    from railgear_jax import KMH
    from railgear_jax.gear import Spall
    from railgear_jax.simulation import Integrator, prepare, run
    from railgear_jax.vehicle import NONLINEAR_FORCES

    cpu = cpu_name()
    print(
        f"# simulate benchmark: {cpu}, {os.cpu_count()} cores, jax {jax.__version__}, baseline {args.baseline}, "
        f"{jax.local_device_count()} CPU devices",
        flush=True,
    )
    F = sum(int(f.rows(Vehicle()).shape[0]) for f in NONLINEAR_FORCES)
    flops_step = 4 * 2 * 81 * (162 + F)

    def timed(f):
        t = time.perf_counter()
        jax.block_until_ready(f())
        return time.perf_counter() - t

    x = jnp.ones((1024, 1024))
    mm = jax.jit(lambda a: a @ a)
    timed(lambda: mm(x))
    peak = max(2 * 1024**3 / timed(lambda: mm(x)) for _ in range(args.repeat)) / 1e9
    print(f"f64 GEMM peak (1024^2): {peak:.1f} GFLOP/s", flush=True)

    v = 60 * KMH
    configs = {}
    batches = [int(b) for b in args.batches.split(",")]
    extra = set(args.extra.split(",")) if args.extra else set()
    for B in batches:
        T = args.sim_time if B == 1 else args.batch_time
        L = 16e-3 if B == 1 else jnp.linspace(4e-3, 20e-3, B)
        # speed and duration positionally: older commits name the duration `time`
        pb = base_prepare(BaseVehicle(), BaseConstantSpeed(v, T), BaseSpall(length=L, width=DEFAULT_SPALL_SIZE, depth=DEFAULT_SPALL_SIZE))
        configs[("base", B)] = (T, pb, lambda p=pb: base_run(p, progress=False))
        pn = prepare(Vehicle(), ConstantSpeed(speed=v, duration=T), Spall(length=L, width=DEFAULT_SPALL_SIZE, depth=DEFAULT_SPALL_SIZE))
        configs[("diffrax", B)] = (T, pn, lambda p=pn: run(p, solver=Integrator.DIFFRAX, progress=False))
        if "1dev" in extra and B > 1 and args.devices > 1:
            configs[("1dev", B)] = (T, pn, lambda p=pn: run(p, devices=1, progress=False))
        if "scan" in extra and B in (1, 64):
            configs[("scan", B)] = (T, pn, lambda p=pn: run(p, solver=Integrator.SCAN, progress=False))
        if "f32" in extra and B in (1, 64, 256):
            p32 = prepare(Vehicle(), ConstantSpeed(speed=v, duration=T), Spall(length=L, width=DEFAULT_SPALL_SIZE, depth=DEFAULT_SPALL_SIZE), dtype=jnp.float32)
            configs[("diffrax_f32", B)] = (T, p32, lambda p=p32: run(p, progress=False))
    compile_s = {}
    for k, (T, p, f) in configs.items():
        compile_s[k] = timed(f)
    best = {k: float("inf") for k in configs}
    for _ in range(args.repeat):
        for k, (T, p, f) in configs.items():
            best[k] = min(best[k], timed(f))
    print(f"{'config':>12} {'B':>4} {'sim-s*cases/s':>14} {'us/step':>9} {'GEMM peak %':>11} {'vs base':>8} {'first call s':>12}")
    for (name, B), t in best.items():
        T, p, _ = configs[(name, B)]
        steps = T / p.dt
        thr = B * T / t
        base_thr = B * T / best[("base", B)]
        frac = 100 * flops_step * B * steps / t / 1e9 / peak
        print(f"{name:>12} {B:>4} {thr:14.3f} {t / steps * 1e6:9.2f} {frac:11.1f} {thr / base_thr:8.2f} {compile_s[(name, B)]:12.1f}", flush=True)


def breakdown(repeat: int, baseline: str) -> None:
    """Where the time of one RK4 step goes: microseconds per case of one vector-field
    evaluation, of its nonlinear force laws alone and of its linear block product alone (each
    `n` times in a fori_loop, best of `repeat`), against a whole RK4 step of the default
    integrator (a 0.02 s run), for one case and a vmapped batch of 64.

    For one case it also prints the floor that these two parts set: an RK4 step evaluates
    them four times, so 4 x (force laws + linear block product) is what a step costs with
    everything else (the stiffness-table lookup, the RK4 combinations, the output, the
    loop) free; against it, half the step of `baseline`'s default integrator (a 0.1 s run,
    the same process), which is what twice its one-case throughput needs."""
    sys.path.insert(0, extract_baseline(baseline))
    import jax
    import jax.numpy as jnp

    jax.config.update("jax_enable_x64", True)
    from railgear_jax_base import ConstantSpeed as BaseConstantSpeed
    from railgear_jax_base import Spall as BaseSpall
    from railgear_jax_base import Vehicle as BaseVehicle
    from railgear_jax_base import prepare as base_prepare
    from railgear_jax_base import run as base_run

    from railgear_jax import ConstantSpeed, Vehicle
    from railgear_jax.gear import DEFAULT_SPALL_SIZE
    from railgear_jax import KMH
    from railgear_jax.gear import Spall
    from railgear_jax.simulation import prepare, run
    from railgear_jax.vehicle import _dynamics as D
    from railgear_jax.vehicle import Kinematics, evaluate_forces

    cpu = cpu_name()
    print(f"# step breakdown: {cpu}, {os.cpu_count()} cores, jax {jax.__version__}", flush=True)

    def forces(t, y, c):
        f, _ = evaluate_forces(Kinematics(t, y[0], y[1], y[2], y[D.IQ], y[D.IQD], c))
        return jnp.zeros_like(y).at[3 : 3 + f.shape[0]].set(f)

    def linear(t, y, c):
        out, s_dd = D.linear_part(jnp.concatenate([y[3:], y[3 : 3 + c.structure.scatter.shape[0]]]), c.structure)
        return jnp.concatenate([y[:83], s_dd[None], out])

    def best_of(f):
        jax.block_until_ready(f())
        best = float("inf")
        for _ in range(repeat):
            t = time.perf_counter()
            jax.block_until_ready(f())
            best = min(best, time.perf_counter() - t)
        return best

    parts = {"vector field": D.vector_field, "force laws": forces, "linear block product": linear}
    for B in (1, 64):
        L = 16e-3 if B == 1 else jnp.linspace(4e-3, 20e-3, B)
        p = prepare(Vehicle(), ConstantSpeed(speed=60 * KMH, duration=0.02), Spall(length=L, width=DEFAULT_SPALL_SIZE, depth=DEFAULT_SPALL_SIZE))
        n = 2000 if B == 1 else 200
        us = {}
        for name, f in parts.items():
            g = f if B == 1 else jax.vmap(f, in_axes=(None, 0, p.axes.axes))
            loop = jax.jit(lambda y, c, g=g, n=n: jax.lax.fori_loop(0, n, lambda i, y: y + 1e-9 * g(i * 1e-6, y, c), y))
            us[name] = best_of(lambda loop=loop, p=p: loop(p.y0, p.case)) / n / B * 1e6
        step = best_of(lambda p=p: run(p, progress=False)) / (0.02 / p.dt) / B * 1e6
        row = "; ".join(f"{k} {v:.2f}" for k, v in us.items())
        print(f"batch {B}: us per case: {row}; whole RK4 step (4 evaluations) {step:.2f}", flush=True)
        if B == 1:
            T = 0.1
            pb = base_prepare(BaseVehicle(), BaseConstantSpeed(60 * KMH, T), BaseSpall(length=16e-3, width=DEFAULT_SPALL_SIZE, depth=DEFAULT_SPALL_SIZE))
            base_step = best_of(lambda pb=pb: base_run(pb, progress=False)) / (T / pb.dt) * 1e6
            floor = 4 * (us["force laws"] + us["linear block product"])
            print(f"batch 1 floor: 4 x (force laws + linear block product) {floor:.2f} us per step; "
                  f"{baseline}'s whole step {base_step:.2f}, half of it {base_step / 2:.2f}; "
                  f"floor / half = {floor / (base_step / 2):.2f}", flush=True)


if __name__ == "__main__":
    main()
