"""A batch of cases spread over the local devices: one shard of the cases per device.

A batched RK4 step is some forty small kernels (the force laws on (B, 4) arrays, the
block products of `vehicle._dynamics.linear_part`). On a CPU, one device runs them on a
thread pool of all cores, and each kernel split over the pool pays its synchronisation:
at 64 cases on 2 cores that is slower than one core alone. N CPU devices
(`jax.config.update("jax_num_cpu_devices", N)` before JAX's backend starts, as the CLI
does) run N programs side by side, each on its own share of the batch: `benchmarks/simulate.py`
measures both layouts in one run.

`shard_cases(run_one, axes, n_devices)` wraps a per-case function of (y0, t0, case) in
`jax.shard_map` over a one-axis mesh of the first `n_devices` local devices: the batched
leaves of the case (`axes`: vmap's in_axes of the case, 0 or a prefix tree of 0 / None) and y0 are split along their leading axis,
padded by repeating the last case to a multiple of the mesh, and every output comes back
with the batch's length. The arithmetic of each case is the same as unsharded (the same
vmapped program on fewer cases).
"""

from __future__ import annotations

import os

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import Mesh, PartitionSpec

_AXIS = "case"


def usable_cores() -> int:
    """The CPU cores this process may run on (its affinity mask where the OS has one)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


def available_devices() -> int:
    """The number of local devices of JAX's default backend."""
    return jax.local_device_count()


def check_devices(devices) -> int | None:
    """`devices` as given to `run`: None (all local devices) or a positive int not above
    them; else ValueError naming the value."""
    if devices is None:
        return None
    n = available_devices()
    if isinstance(devices, bool) or not isinstance(devices, (int, np.integer)) or not 1 <= devices <= n:
        raise ValueError(
            f"devices must be None (all {n} local devices) or an integer from 1 to {n}, got {devices!r}; "
            'more CPU devices: jax.config.update("jax_num_cpu_devices", N) before JAX starts'
        )
    return int(devices)


def _leaf_axes(axes, case) -> list:
    """The batch axis (0 or None) of every leaf of `case`, in flattening order; `axes` is
    a prefix tree of `case` (`_batching.case_axes`)."""
    # a sentinel: None leaves vanish from a flattened tree
    full = jax.tree.map(
        lambda a, sub: jax.tree.map(lambda _: -1 if a is None else a, sub), axes, case, is_leaf=lambda x: x is None
    )
    return [None if a == -1 else a for a in jax.tree.leaves(full)]


def _pad(x, pad: int):
    return jnp.concatenate([x, jnp.repeat(x[-1:], pad, axis=0)], axis=0) if pad else x


def shard_cases(run_one, axes, n_devices: int):
    """A jitted (y0 (B, 165), t0, case) -> run_one's outputs for every case, batch-major,
    with the cases split over `n_devices` devices (see the module docstring)."""
    vmapped = eqx.filter_vmap(run_one, in_axes=(0, None, axes))

    def run(y0, t0, case):
        leaves, treedef = jax.tree.flatten(case)
        leaf_axes = _leaf_axes(axes, case)
        traced = [isinstance(leaf, jax.Array) for leaf in leaves]
        n_cases = y0.shape[0]
        n = min(n_devices, n_cases)
        pad = (-n_cases) % n
        mesh = Mesh(np.asarray(jax.local_devices()[:n]), (_AXIS,))
        arrays = [_pad(leaf, pad) if ax == 0 else leaf for leaf, ax, t in zip(leaves, leaf_axes, traced) if t]
        specs = [PartitionSpec(_AXIS) if ax == 0 else PartitionSpec() for ax, t in zip(leaf_axes, traced) if t]

        def shard(y0, t0, arrays):
            it = iter(arrays)
            rebuilt = jax.tree.unflatten(treedef, [next(it) if t else leaf for leaf, t in zip(leaves, traced)])
            return vmapped(y0, t0, rebuilt)

        # check_vma=False: diffrax's loops mix per-case (varying) and shared (invariant)
        # values in one lax.cond, which the type check would refuse; every output is per case
        out = jax.shard_map(
            shard, mesh=mesh, in_specs=(PartitionSpec(_AXIS), PartitionSpec(), specs), out_specs=PartitionSpec(_AXIS),
            check_vma=False,
        )(_pad(y0, pad), t0, arrays)
        return jax.tree.map(lambda x: x[:n_cases], out)

    return eqx.filter_jit(run)


__all__ = ["usable_cores", "available_devices", "check_devices", "shard_cases"]
