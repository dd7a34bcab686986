"""A batch of cases spread over the local devices: one shard of the cases per device.

A batched RK4 step is some forty small kernels (the force laws on (B, 4) arrays, the
block products of `vehicle._dynamics.linear_part`). On a CPU, one device runs them on a
thread pool of all cores, and each kernel split over the pool pays its synchronisation,
which for kernels this small can cost more than the pool saves. N CPU devices
(`jax.config.update("jax_num_cpu_devices", N)` before JAX's backend starts, as the CLI
does) run N programs side by side, each on its own share of the batch (`benchmarks/simulate.py`
times both layouts; docs/design.md sec. 4).

`split_batch(fn, in_axes, n_devices)` is `eqx.filter_vmap(fn, in_axes)` inside
`jax.shard_map` over a one-axis mesh of the first `n_devices` local devices: the batched
leaves (in_axes 0) are split along their leading axis, padded by repeating the last item to
a multiple of the mesh, and every output comes back with the batch's length. The arithmetic
of each item is the same as unsplit (the same vmapped program on fewer items). `run`
splits its batch of cases this way.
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


def _leaf_axes(axes, tree) -> list:
    """The batch axis (0 or None) of every leaf of `tree`, in flattening order; `axes` is a
    prefix tree of `tree` (vmap's in_axes: 0, None, or a tree of them)."""
    # a sentinel: None leaves vanish from a flattened tree
    full = jax.tree.map(
        lambda a, sub: jax.tree.map(lambda _: -1 if a is None else a, sub), axes, tree, is_leaf=lambda x: x is None
    )
    return [None if a == -1 else a for a in jax.tree.leaves(full)]


def _pad(x, pad: int):
    return jnp.concatenate([x, jnp.repeat(x[-1:], pad, axis=0)], axis=0) if pad else x


def split_batch(fn, in_axes: tuple, n_devices: int):
    """A jitted version of `eqx.filter_vmap(fn, in_axes=in_axes)` whose batch is split over
    the first `n_devices` local devices (see the module docstring).

    `in_axes`: one entry per argument of `fn`, 0 (batched along the leading axis), None or
    a prefix tree of them. Every output of `fn` is per item, and comes back batch-major with
    the batch's length.
    """
    vmapped = eqx.filter_vmap(fn, in_axes=in_axes)

    def run(*args):
        leaves, treedef = jax.tree.flatten(args)
        leaf_axes = _leaf_axes(tuple(in_axes), args)
        traced = [isinstance(leaf, jax.Array) for leaf in leaves]
        n_items = next(leaf.shape[0] for leaf, ax in zip(leaves, leaf_axes) if ax == 0)
        n = min(n_devices, n_items)
        pad = (-n_items) % n
        mesh = Mesh(np.asarray(jax.local_devices()[:n]), (_AXIS,))
        arrays = [_pad(leaf, pad) if ax == 0 else leaf for leaf, ax, t in zip(leaves, leaf_axes, traced) if t]
        specs = [PartitionSpec(_AXIS) if ax == 0 else PartitionSpec() for ax, t in zip(leaf_axes, traced) if t]

        def shard(arrays):
            it = iter(arrays)
            return vmapped(*jax.tree.unflatten(treedef, [next(it) if t else leaf for leaf, t in zip(leaves, traced)]))

        # check_vma=False: diffrax's loops mix per-item (varying) and shared
        # (invariant) values in one lax.cond, which the type check would refuse; every output
        # is per item
        out = jax.shard_map(shard, mesh=mesh, in_specs=(specs,), out_specs=PartitionSpec(_AXIS), check_vma=False)(arrays)
        return jax.tree.map(lambda x: x[:n_items], out)

    return eqx.filter_jit(run)
