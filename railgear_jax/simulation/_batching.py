"""Batches of cases: which leaves of the inputs carry a leading case axis, and the vmap axes
of a `Case` (only what depends on a batched input is batched)."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from ..vehicle._dynamics import Case


def _leaf_batched(obj, reference) -> object:
    """Pytree of bools: which array leaves of obj carry an extra leading (batch) axis vs reference."""
    return jax.tree.map(lambda a, r: jnp.ndim(a) > jnp.ndim(r), obj, reference)


def _flags_and_sizes(obj, reference, sizes: set) -> object:
    """Batch flags of obj's leaves (None when nothing is batched); adds the batch sizes to `sizes`."""
    flags = _leaf_batched(obj, reference)
    for leaf, b in zip(jax.tree.leaves(obj), jax.tree.leaves(flags)):
        if b:
            sizes.add(int(jnp.shape(leaf)[0]))
    return flags if any(jax.tree.leaves(flags)) else None


def batch_info(vehicle, scenario, spalls, track):
    """({"vehicle", "scenario", "spalls", "track"}: batch flags or None, batch size or None).

    A leaf is batched when it has one more dimension than a single case's leaf (scalars for
    vehicle, scenario and spall leaves; (n,) for a track profile's values).

    Raises:
        ValueError: batched inputs with different batch sizes, or a leaf with more than one
            batch axis (e.g. a 2-D array of speeds).
    """
    sizes: set[int] = set()
    flags = {
        "vehicle": _flags_and_sizes(vehicle, reference_vehicle(vehicle), sizes),
        "scenario": _flags_and_sizes(scenario, _scalars(scenario), sizes),
        "spalls": None if spalls is None else _flags_and_sizes(spalls, _scalars(spalls), sizes),
        "track": None,
    }
    if track is not None and jnp.ndim(track.values) > 1:
        flags["track"] = True
        sizes.add(int(track.values.shape[0]))
    if len(sizes) > 1:
        raise ValueError(
            f"batched inputs (leaves of vehicle, scenario, spalls or track with a leading case axis) "
            f"have different batch sizes: {sorted(sizes)}; give every batched leaf the same length"
        )
    return flags, (sizes.pop() if sizes else None)


def check_batch_rank(name: str, obj) -> None:
    """Refuse leaves with more than one batch axis, naming the leaf (before anything compiles)."""
    leaves = jax.tree_util.tree_leaves_with_path(obj)
    for path, leaf in leaves:
        if jnp.ndim(leaf) > 1:
            where = f"{name}{jax.tree_util.keystr(path)}"
            raise ValueError(
                f"{where} has shape {tuple(jnp.shape(leaf))}: a parameter is a scalar or a 1-D batch "
                "of cases (one value per case); flatten a grid first"
            )


def _scalars(obj):
    return jax.tree.map(lambda a: jnp.zeros(()), obj)


def reference_vehicle(vehicle):
    """The vehicle with scalar leaves: the shapes a single case has, same static structure
    (tooth counts and every other static field taken from `vehicle` itself)."""
    return jax.tree.map(lambda a: jnp.zeros(()) if jnp.ndim(a) > 0 else a, vehicle)


def as_array(x):
    """Python numbers as arrays: they would be baked into the compiled program otherwise."""
    if isinstance(x, bool) or not isinstance(x, (int, float, np.number)):
        return x
    return jnp.asarray(x, dtype=float if isinstance(x, float) else None)


def axes(flag):
    """in_axes for a pytree given its batch flags (None: not batched)."""
    if flag is None:
        return None
    if flag is True:
        return 0
    return jax.tree.map(lambda b: 0 if b else None, flag)


class Axes:
    """A hashable in_axes pytree for a Case (None: no batch), for the compile caches."""

    def __init__(self, axes):
        self.axes = axes
        leaves, treedef = jax.tree.flatten(axes, is_leaf=lambda x: x is None)
        self.key = (treedef, tuple(leaves))

    def __hash__(self):
        return hash(self.key)

    def __eq__(self, other):
        return isinstance(other, Axes) and self.key == other.key


def case_axes(flags) -> Case:
    """in_axes of a Case: only what depends on a batched input carries the batch axis.

    Keeping the vehicle's assembled matrices unbatched when only spalls, speeds or tracks
    vary turns the batched mat-vec into one matrix product (and keeps it in cache).
    """
    vb = flags["vehicle"] is not None
    tb = vb or flags["spalls"] is not None
    sb = flags["scenario"] is not None
    return Case(
        vehicle=axes(flags["vehicle"]),
        structure=0 if vb else None,
        tables=0 if tb else None,
        mesh_damping=0 if tb else None,
        scenario=axes(flags["scenario"]),
        track=0 if flags["track"] else None,
        load=0 if (vb or sb) else None,
    )
