"""Throughput of the vehicle simulation: simulated seconds x cases per wall second.

    python benchmarks/simulate.py [--devices 2] [--sim-time 1.0] [--batch-time 0.2] [--full]

Measures, f64 at the default step (DEFAULT_STEP, output 10 kHz), on this machine:
  * one case (diffrax RK4 and the hand-written lax.scan RK4), compile time separately;
  * vmapped batches of 16 and 64 cases (spall lengths), compile time separately;
  * the baseline: scipy.integrate.solve_ivp (RK45, default tolerances) calling the same
    jitted vector field, and the ratio;
  * where the time goes: the cost of one vector-field evaluation (4 per RK4 step) against
    the whole step (solver overhead = the rest);
  * with --full: one case of the paper's full 25 s traction run.
With --devices N the batch is sharded over N host CPU devices
(--xla_force_host_platform_device_count, set before jax is imported).
"""

from __future__ import annotations

import argparse
import os
import sys
import time


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--devices", type=int, default=1)
    ap.add_argument("--sim-time", type=float, default=1.0, help="simulated seconds of the one-case run")
    ap.add_argument("--batch-time", type=float, default=0.2, help="simulated seconds of the batch runs")
    ap.add_argument("--batches", default="16,64")
    ap.add_argument("--full", action="store_true", help="also run the paper's 25 s traction run")
    args = ap.parse_args()
    if args.devices > 1:
        os.environ["XLA_FLAGS"] = os.environ.get("XLA_FLAGS", "") + f" --xla_force_host_platform_device_count={args.devices}"

    import jax
    import jax.numpy as jnp
    import numpy as np
    import scipy.integrate

    jax.config.update("jax_enable_x64", True)
    from railgear_jax import ConstantSpeed, TractionRun, Vehicle
    from railgear_jax.vehicle._dynamics import vector_field
    from railgear_jax.simulation import DEFAULT_STEP, prepare, run
    from railgear_jax.gear._spall import Spall

    veh = Vehicle()
    v = 60 / 3.6
    out = {}

    def timed(f):
        t = time.perf_counter()
        r = f()
        jax.block_until_ready(r)
        return r, time.perf_counter() - t

    print(f"devices: {jax.devices()}", file=sys.stderr)
    # ---- one case -------------------------------------------------------------------------
    sc = ConstantSpeed(speed=v, duration=args.sim_time)
    spall = Spall(length=16e-3, width=4e-3, depth=4e-3)
    p = prepare(veh, sc, spall)
    for solver in ("diffrax", "scan"):
        _, t_first = timed(lambda: run(p, solver=solver, progress=False))
        _, t_run = timed(lambda: run(p, solver=solver, progress=False))
        out[f"one_case_{solver}"] = dict(
            compile_s=t_first - t_run, wall_s=t_run, throughput=args.sim_time / t_run,
            est_25s_run_wall_s=25.0 * t_run / args.sim_time, us_per_step=t_run / (args.sim_time / p.dt) * 1e6,
        )
        print(solver, out[f"one_case_{solver}"], file=sys.stderr)

    # ---- where the time goes: vector field alone -------------------------------------------
    n_eval = 40_000

    @jax.jit
    def fields(y0, case):
        def body(y, _):
            dy = vector_field(0.0, y, case)
            return y + 1e-12 * dy, None

        return jax.lax.scan(body, y0, None, length=n_eval)[0]

    timed(lambda: fields(p.y0, p.case))
    _, t_f = timed(lambda: fields(p.y0, p.case))
    us_eval = t_f / n_eval * 1e6
    out["vector_field_us_per_eval"] = us_eval
    for solver in ("diffrax", "scan"):
        step = out[f"one_case_{solver}"]["us_per_step"]
        out[f"one_case_{solver}"]["vector_field_fraction"] = 4 * us_eval / step
    print("vector field", us_eval, "us/eval", file=sys.stderr)

    # ---- batches ------------------------------------------------------------------------------
    sc_b = ConstantSpeed(speed=v, duration=args.batch_time)
    for B in [int(b) for b in args.batches.split(",")]:
        lengths = jnp.linspace(0.0, 20e-3, B)
        pb = prepare(veh, sc_b, Spall(length=lengths, width=4e-3, depth=4e-3))
        if args.devices > 1:
            from jax.sharding import Mesh, NamedSharding, PartitionSpec

            mesh = Mesh(np.array(jax.devices()[: args.devices]), ("case",))
            shard = NamedSharding(mesh, PartitionSpec("case"))
            # shard the batched leaves (leading axis B; B is not 4 or 81 here), replicate the rest
            pb = jax.tree.map(
                lambda a: jax.device_put(a, shard) if isinstance(a, jax.Array) and a.ndim > 0 and a.shape[0] == B else a, pb
            )
        for solver in ("diffrax", "scan"):
            _, t_first = timed(lambda: run(pb, solver=solver, progress=False))
            (_, _, status), t_run = timed(lambda: run(pb, solver=solver, progress=False))
            out[f"batch{B}_{solver}"] = dict(
                compile_s=t_first - t_run, wall_s=t_run, throughput=B * args.batch_time / t_run,
                failed=int(np.sum(np.asarray(status) != 0)),
            )
            print(B, solver, out[f"batch{B}_{solver}"], file=sys.stderr)

    # ---- scipy baseline -------------------------------------------------------------------------
    t_ivp = 0.02
    f = jax.jit(lambda t, y: vector_field(t, y, p.case))
    f(0.0, p.y0)
    t = time.perf_counter()
    sol = scipy.integrate.solve_ivp(lambda t, y: np.asarray(f(t, y)), (0.0, t_ivp), np.asarray(p.y0), method="RK45")
    wall = time.perf_counter() - t
    out["scipy_rk45"] = dict(wall_s=wall, sim_s=t_ivp, throughput=t_ivp / wall, nfev=int(sol.nfev), status=int(sol.status))
    best = max(out[k]["throughput"] for k in out if k.startswith("batch"))
    out["ratio_one_case_vs_scipy"] = out["one_case_diffrax"]["throughput"] / out["scipy_rk45"]["throughput"]
    out["ratio_best_batch_vs_scipy"] = best / out["scipy_rk45"]["throughput"]
    print("scipy", out["scipy_rk45"], file=sys.stderr)

    if args.full:
        pf = prepare(veh, TractionRun(), None)
        (_, sig, status), t_first = timed(lambda: run(pf, progress=True))
        out["paper_run_25s"] = dict(wall_s_incl_compile=t_first, status=int(status), final_speed_kmh=float(sig["speed"][-1]) * 3.6)

    print()
    print(f"# railgear_jax simulate benchmark ({args.devices} host device(s), f64, dt = {DEFAULT_STEP:g} s)")
    for k, val in out.items():
        print(f"{k}: {val}")


if __name__ == "__main__":
    main()
