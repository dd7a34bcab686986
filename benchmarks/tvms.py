"""Benchmark: full-revolution TVMS tables for a batch of spall geometries, against scipy quad,
and `mesh_stiffness` at arbitrary angles against the table.

    python benchmarks/tvms.py [--batch 1000] [--points-per-mesh 64] [--quad-points 8] [--repeats 7]

Prints the machine (CPU model), the compile time, the time for the whole batch (best of
the repeats, after compilation), the time per stiffness point, and, measured in the same
run, the time per point of the same formulas evaluated with scipy.integrate.quad
(benchmarks/quad_reference.py), with their ratio and the largest relative difference
between the two at the quad points. Targets: the batch of 1,000 tables in under 5 s on the
2-core CPU; >= 10,000x per point.

Then `mesh_stiffness` vmapped over the same spalls at as many arbitrary angles (random,
unsorted, over one revolution) as a table has points, timed interleaved with the table
(best of the repeats: the machine is shared), with their ratio, the time of the general
path (every pair at every angle: the method before the one-spall window) and the largest
relative difference between `mesh_stiffness` and the table at the table's points.
Target: 1,000 spalls x 1,408 angles in <= 0.1 s.
"""

from __future__ import annotations

import argparse
import os
import pathlib
import platform
import resource
import sys
import time

from _machine import cpu_name

import jax
import jax.numpy as jnp
import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).parent))
import quad_reference  # noqa: E402

jax.config.update("jax_enable_x64", True)
import railgear_jax as rg  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--batch", type=int, default=1000)
    ap.add_argument("--points-per-mesh", type=int, default=64)
    ap.add_argument("--quad-points", type=int, default=8)
    ap.add_argument("--repeats", type=int, default=7)
    args = ap.parse_args()

    print(f"machine: {cpu_name()}, {platform.machine()}, {os.cpu_count()} cores, "
          f"python {platform.python_version()}, jax {jax.__version__}, devices {jax.devices()}")
    pair = rg.GearPair()
    rng = np.random.default_rng(1)
    n = args.batch
    lengths = rng.uniform(1e-3, 20e-3, n)
    widths = rng.uniform(1e-3, 5e-3, n)
    depths = rng.uniform(0.5e-3, 4e-3, n)
    teeth = rng.integers(0, pair.pinion_teeth, n)
    batch = rg.Spall(jnp.asarray(lengths), jnp.asarray(widths), jnp.asarray(depths), tooth=jnp.asarray(teeth))
    ppm = args.points_per_mesh

    @jax.jit
    def tables(b):
        return jax.vmap(lambda s: rg.stiffness_table(pair, s, ppm).values)(b)

    t0 = time.perf_counter()
    out = tables(batch).block_until_ready()
    t_first = time.perf_counter() - t0
    runs = []
    for _ in range(3):
        t0 = time.perf_counter()
        out = tables(batch).block_until_ready()
        runs.append(time.perf_counter() - t0)
    t_batch = min(runs)
    points = out.size
    per_point = t_batch / points
    print(f"batch: {n} spalls x {out.shape[1]} points ({ppm} per mesh period, one revolution) = {points:,} stiffness points")
    print(f"compile + first run: {t_first:.2f} s; batch after compilation: {t_batch:.3f} s (best of 3: "
          f"{', '.join(f'{r:.3f}' for r in runs)}) -> {per_point * 1e9:.1f} ns per point "
          f"[target: < 5 s for 1,000 spalls]")
    print(f"peak resident memory: {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MiB")

    # Baseline: the same formulas with scipy.integrate.quad, at points where spall 0's tooth meshes.
    sp0 = (lengths[0] * 1e3, widths[0] * 1e3, depths[0] * 1e3)
    angles = np.linspace(0.05, 1.6, args.quad_points) * 2 * np.pi / pair.pinion_teeth
    t0 = time.perf_counter()
    ref = [quad_reference.mesh_stiffness_point(a, sp0) for a in angles]
    t_quad = (time.perf_counter() - t0) / len(angles)
    jx = np.asarray(rg.mesh_stiffness(pair, angles, rg.Spall(*(v * 1e-3 for v in sp0))))
    err = np.max(np.abs(jx / np.asarray(ref) - 1))
    print(f"scipy quad baseline: {t_quad * 1e3:.2f} ms per point ({len(angles)} points); "
          f"max relative difference to railgear_jax: {err:.2e}")
    print(f"speed-up per stiffness point: {t_quad / per_point:,.0f}x [target: >= 10,000x]")
    _arbitrary_angles(pair, batch, tables, ppm, args.repeats)


def _arbitrary_angles(pair, batch, tables, ppm, repeats) -> None:
    from railgear_jax.gear import _tvms

    n_angles = pair.pinion_teeth * ppm
    angles = jnp.asarray(np.random.default_rng(2).uniform(0.0, 2 * np.pi, n_angles))
    quad = rg.gear.PEMQuadrature()

    @jax.jit
    def at_angles(b):
        return jax.vmap(lambda s: rg.mesh_stiffness(pair, angles, s))(b)

    @jax.jit
    def general(b):  # every pair at every angle, no window
        return jax.vmap(lambda s: _tvms._mesh_stiffness(pair, angles, (s,), quad, None))(b)

    runs = {"table": tables, "mesh_stiffness": at_angles, "general path": general}
    first = {}
    for name, f in runs.items():
        t0 = time.perf_counter()
        jax.block_until_ready(f(batch))
        first[name] = time.perf_counter() - t0
    times = {name: [] for name in runs}
    for _ in range(repeats):
        for name, f in runs.items():
            t0 = time.perf_counter()
            jax.block_until_ready(f(batch))
            times[name].append(time.perf_counter() - t0)
    best = {name: min(v) for name, v in times.items()}
    n = jnp.shape(batch.length)[0]
    print(f"mesh_stiffness: {n} spalls x {n_angles} arbitrary angles (vmap over spalls), best of {repeats} "
          f"interleaved runs after compilation:")
    for name in runs:
        print(f"  {name:<15} {best[name]:.4f} s (median {np.median(times[name]):.4f}; compile + first run {first[name]:.1f} s)")
    print(f"  ratio mesh_stiffness / table: {best['mesh_stiffness'] / best['table']:.2f}; "
          f"general path / mesh_stiffness: {best['general path'] / best['mesh_stiffness']:.1f}x "
          f"[target: mesh_stiffness <= 0.1 s]")
    table_angles = rg.stiffness_table(pair, None, ppm).angles
    direct = jax.jit(lambda b: jax.vmap(lambda s: rg.mesh_stiffness(pair, table_angles, s))(b))(batch)
    err = float(jnp.max(jnp.abs(direct / tables(batch) - 1)))
    print(f"  max relative difference, mesh_stiffness vs the table at the table's points: {err:.1e}")


if __name__ == "__main__":
    main()
