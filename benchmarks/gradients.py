"""Cost and memory of gradients of a gearbox indicator w.r.t. the spall's three sizes.

    python benchmarks/gradients.py [--window 1.0] [--batch 16] [--repeat 2]

Indicator: RMS of gearbox_acc_z (wheelset 1, mean removed) over a window of `--window`
simulated seconds at 60 km/h, f64, default step and output rate, spall 16 x 4 x 4 mm.
Reports, in one run on this machine:
  * one case: wall time of the forward run, of the reverse-mode gradient (diffrax
    RecursiveCheckpointAdjoint, `default_checkpoints` = ceil(sqrt(n)) states) and of the
    forward-mode Jacobian (jax.jacfwd, diffrax.ForwardMode), best of --repeat, and their ratio
    to the forward run (compile time excluded);
  * a batch of --batch cases (spall lengths 4..20 mm, vmapped): the peak resident memory
    (VmHWM, /proc/self/status) of a fresh process per configuration, so each number is that
    configuration's own peak, including JAX and the compiled program (getrusage's maxrss
    would carry the parent's peak across fork and exec).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

from _machine import cpu_name


def setup(window: float):
    import jax
    import jax.numpy as jnp

    jax.config.update("jax_enable_x64", True)
    from railgear_jax import ConstantSpeed, Vehicle
    from railgear_jax.simulation import DEFAULT_SAMPLE_RATE, DEFAULT_STEP
    from railgear_jax import KMH
    from railgear_jax.gear import Spall
    from railgear_jax.simulation import build_case, integrate
    from railgear_jax.simulation import as_array
    from railgear_jax.simulation import effective_step
    from railgear_jax.vehicle import equilibrium

    veh = jax.tree.map(as_array, Vehicle())
    sc = jax.tree.map(as_array, ConstantSpeed(speed=60 * KMH, duration=window))
    n_sub, dt = effective_step(DEFAULT_SAMPLE_RATE, DEFAULT_STEP)
    n = int(round(window * DEFAULT_SAMPLE_RATE))

    def indicator(x, adjoint=None):
        case = build_case(veh, sc, Spall(length=x[0], width=x[1], depth=x[2]))
        y0 = equilibrium(case).y0
        sig, _, _ = integrate(case, y0, n_samples=n, n_sub=n_sub, dt=dt, adjoint=adjoint)
        a = sig["gearbox_acc_z"][:, 0]
        a = a - jnp.mean(a)
        return jnp.sqrt(jnp.mean(a * a))

    return jax, jnp, indicator


def functions(jax, indicator):
    import diffrax

    return {
        "forward": lambda x: indicator(x),
        "reverse_checkpointed": jax.grad(lambda x: indicator(x)),
        "forward_mode_jacfwd": jax.jacfwd(lambda x: indicator(x, diffrax.ForwardMode())),
    }


def child(config: str, window: float, batch: int) -> None:
    jax, jnp, indicator = setup(window)
    f = functions(jax, indicator)[config]
    xs = jnp.stack([jnp.linspace(4e-3, 20e-3, batch), jnp.full(batch, 4e-3), jnp.full(batch, 4e-3)], axis=1)
    g = jax.jit(jax.vmap(f))
    t = time.perf_counter()
    out = jax.block_until_ready(g(xs))
    wall = time.perf_counter() - t
    # VmHWM: this process's own peak (ru_maxrss would include the parent's peak, kept across exec)
    hwm_kb = next(int(l.split()[1]) for l in open("/proc/self/status") if l.startswith("VmHWM:"))
    rss_gb = hwm_kb / 1024**2
    print(json.dumps(dict(config=config, batch=batch, window_s=window, maxrss_gb=rss_gb, wall_incl_compile_s=wall,
                          finite=bool(jnp.all(jnp.isfinite(out))))))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--window", type=float, default=1.0)
    ap.add_argument("--batch", type=int, default=16)
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--child", default=None, help=argparse.SUPPRESS)
    ap.add_argument("--skip-memory", action="store_true")
    ap.add_argument("--memory-only", action="store_true")
    args = ap.parse_args()
    if args.child:
        child(args.child, args.window, args.batch)
        return
    cpu = cpu_name()
    print(f"# gradients benchmark: {cpu}, {os.cpu_count()} cores, window {args.window} s", flush=True)
    if not args.memory_only:
        timings(args)
    if not args.skip_memory:
        memory(args)


def timings(args) -> None:
    jax, jnp, indicator = setup(args.window)
    x0 = jnp.array([16e-3, 4e-3, 4e-3])
    fs = {k: jax.jit(v) for k, v in functions(jax, indicator).items()}
    best = {}
    for k, f in fs.items():
        t = time.perf_counter()
        jax.block_until_ready(f(x0))
        print(f"{k}: first call (compile + run) {time.perf_counter() - t:.1f} s", flush=True)
        best[k] = float("inf")
    for _ in range(args.repeat):  # interleaved: the machine is shared
        for k, f in fs.items():
            t = time.perf_counter()
            jax.block_until_ready(f(x0))
            best[k] = min(best[k], time.perf_counter() - t)
    for k, v in best.items():
        print(f"one case {k}: {v:.2f} s, {v / best['forward']:.2f}x forward", flush=True)
    print("gradient:", {k: [float(u) for u in fs[k](x0)] for k in ("reverse_checkpointed", "forward_mode_jacfwd")}, flush=True)


def memory(args) -> None:
    for k in ("forward", "reverse_checkpointed", "forward_mode_jacfwd"):
        r = subprocess.run(
            [sys.executable, __file__, "--child", k, "--window", str(args.window), "--batch", str(args.batch)],
            capture_output=True, text=True, env=os.environ,
        )
        line = r.stdout.strip().splitlines()[-1] if r.returncode == 0 else f"failed: {r.stderr[-400:]}"
        print(f"batch {args.batch} peak memory {k}: {line}", flush=True)


if __name__ == "__main__":
    main()
