"""A tooth spall: a rectangular pit in the drive flank (paper Section 3, eq. 27).

Geometry (metres), following docs/design.md sec. 5:

* length a_s runs along the face width: it shortens the Hertzian contact line L by a_s
  while the contact point lies in the spall (eq. 27a);
* width b_s runs along the tooth profile: the spall covers the flank between the radii
  position - b_s/2 and position + b_s/2 (the interval u - r .. u + r of eq. 27, measured
  along the radius: it maps exactly to the beam sections between the corresponding
  axial positions y, see `ToothGeometry.point`);
* depth c_s runs into the tooth, across its thickness: every beam section within the
  spall loses the area Delta A = a_s c_s (27b) and the moment of inertia
  Delta I = a_s c_s^3 / 12 + A Delta A (h - c_s/2)^2 / (A - Delta A) (27c), which is
  the exact second moment of the remaining rectangle about its shifted centroid.
"""

from __future__ import annotations

from collections.abc import Sequence

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float, Int

from .._defaults import DEFAULT_SPALL_SIZE as DEFAULT_SPALL_SIZE
from .._units import MM
from ._geometry import GearPair, _concrete, array_namespace

_MEMBERS = ("pinion", "gear")


class Spall(eqx.Module):
    """A spall on one tooth of the pinion or of the gear.

    Sizes are array leaves: a `Spall` whose leaves have a leading batch axis is a batch of
    spalls to `jax.vmap` over (all on the same member, `on` being static).

    Attributes:
        length: a_s, along the face width, m (0 means no spall: the healthy stiffness).
        width: b_s, along the profile (radial extent on the flank), m.
        depth: c_s, into the tooth, m.
        position: radius of the spall's centre on the flank, m; None = the pitch circle.
        tooth: index of the spalled tooth (0 is the tooth that enters the mesh at pinion
            angle 0; see `mesh_stiffness`).
        on: "pinion" or "gear" (static).
    """

    length: Float[Array, "*batch"]
    width: Float[Array, "*batch"]
    depth: Float[Array, "*batch"]
    position: Float[Array, "*batch"] | None
    tooth: Int[Array, "*batch"]
    on: str = eqx.field(static=True)

    def __init__(self, length, width, depth, position=None, tooth=0, on: str = "pinion"):
        # Every leaf gets the common batch shape, so that a batch of spalls vmaps with the
        # default in_axes=0 (a scalar tooth index or position is shared by the batch).
        sizes = [_float_leaf(name, v) for name, v in (("length", length), ("width", width), ("depth", depth))]
        try:
            shape = jnp.broadcast_shapes(*(s.shape for s in sizes))
        except ValueError:
            raise ValueError(
                "Spall.length, width and depth must be scalars or arrays of one batch shape, got shapes "
                f"length {sizes[0].shape}, width {sizes[1].shape}, depth {sizes[2].shape}"
            ) from None
        self.length, self.width, self.depth = (jnp.broadcast_to(s, shape) for s in sizes)
        self.position = None if position is None else _broadcast("position", _float_leaf("position", position), shape)
        tooth_arr = _number_leaf("tooth", tooth)
        integer = jnp.issubdtype(tooth_arr.dtype, jnp.integer)
        self.tooth = _broadcast("tooth", tooth_arr, shape) if integer else tooth_arr
        if not isinstance(on, str):
            raise TypeError(f"Spall.on must be the string 'pinion' or 'gear', got {type(on).__name__} {on!r}")
        self.on = on

    def __check_init__(self):
        # Checks run on concrete values only, eagerly even while a function is being traced.
        with jax.ensure_compile_time_eval():
            self._check()

    def _check(self):
        if self.on not in _MEMBERS:
            raise ValueError(f"Spall.on must be 'pinion' or 'gear', got {self.on!r}")
        for name, strict in (("length", False), ("width", True), ("depth", True)):
            v = getattr(self, name)
            if _concrete(v):
                a = np.asarray(v)
                bad = (a <= 0) if strict else (a < 0)
                if bool(np.any(bad | ~np.isfinite(a))):
                    rel = "> 0" if strict else ">= 0"
                    raise ValueError(
                        f"Spall.{name} must be finite and {rel} m, got {_show(a)} m "
                        f"(sizes are in metres: {DEFAULT_SPALL_SIZE / MM:g} mm is {DEFAULT_SPALL_SIZE:g})"
                    )
        if self.position is not None and _concrete(self.position):
            p = np.asarray(self.position)
            if bool(np.any(~(p > 0) | ~np.isfinite(p))):
                raise ValueError(f"Spall.position is a radius and must be finite and > 0 m, got {_show(p)}")
        if _concrete(self.tooth):
            t = np.asarray(self.tooth)
            if not np.issubdtype(t.dtype, np.integer) or bool(np.any(t < 0)):
                raise ValueError(f"Spall.tooth must be a non-negative integer, got {_show(t)}")


def _number_leaf(name: str, value) -> Array:
    """`value` as an array of real numbers, or a TypeError naming the field `Spall.<name>`."""
    if isinstance(value, (str, bytes)):
        raise TypeError(f"Spall.{name} must be a number or an array of numbers, got the string {value!r}")
    try:
        a = jnp.asarray(value)
    except (TypeError, ValueError):
        raise TypeError(f"Spall.{name} must be a number or an array of numbers, got {type(value).__name__} {value!r}") from None
    if a.dtype == bool or not (jnp.issubdtype(a.dtype, jnp.integer) or jnp.issubdtype(a.dtype, jnp.floating)):
        raise TypeError(f"Spall.{name} must be real numbers, got an array of dtype {a.dtype}")
    return a


def _float_leaf(name: str, value) -> Array:
    return _number_leaf(name, value).astype(float)


def _broadcast(name: str, a: Array, shape: tuple[int, ...]) -> Array:
    try:
        return jnp.broadcast_to(a, shape)
    except ValueError:
        raise ValueError(
            f"Spall.{name} has shape {a.shape}, which does not broadcast to the sizes' batch shape {shape}"
        ) from None


def as_spall_tuple(spalls: Spall | Sequence[Spall] | None) -> tuple[Spall, ...]:
    """Normalise `spalls` (a Spall, a sequence of them, or None) to a tuple."""
    if spalls is None:
        return ()
    if isinstance(spalls, Spall):
        return (spalls,)
    out = tuple(spalls)
    for s in out:
        if not isinstance(s, Spall):
            raise TypeError(f"spalls must be Spall objects, got {type(s).__name__}")
    return out


def spall_position(pair: GearPair, spall: Spall) -> Float[Array, "*batch"]:
    """The spall's centre radius, m: its `position`, or the member's pitch radius if None."""
    xp = array_namespace(pair, spall)
    g = getattr(pair, spall.on)
    if spall.position is None:
        return xp.broadcast_to(g.pitch_radius, xp.shape(spall.length))
    return xp.asarray(spall.position, dtype=float)


def validate_spalls(pair: GearPair, spalls: Sequence[Spall]) -> None:
    """Raise a ValueError if a spall does not fit its tooth. Checks concrete values only.

    The spall must lie on the active flank (between the start of active profile and the tip
    circle), be shorter than the face width, leave material under it (depth below the
    tooth's thickness at the spall's outer edge) and sit on an existing tooth; two spalls on
    the same tooth may not overlap.
    """
    spalls = tuple(spalls)
    leaves = jax.tree_util.tree_leaves((pair, spalls))
    if not _concrete(*leaves):
        return
    with jax.ensure_compile_time_eval():
        _validate(pair, spalls)


def _show(a) -> str:
    """A size for a message: the number, or a batch's shape and smallest value."""
    a = np.asarray(a, dtype=float)
    return f"{float(a):.6g}" if a.ndim == 0 else f"array of shape {a.shape} (min {float(np.min(a)):.6g})"


def spall_misfit(pair: GearPair, spall: Spall, tag: str) -> str | None:
    """The first condition a concrete spall (or batch of spalls) breaks on `pair`, as a
    message starting with `tag`, or None when it fits. SI units.

    It must sit on an existing tooth (0 .. teeth - 1), be shorter than the face width,
    cover only the active flank (radii position -+ width/2 between the start of active
    profile and the tip circle) and leave material under it (depth below the tooth's
    thickness `ToothGeometry.thickness` at its outer edge, where the tooth is thinnest).
    """
    g = getattr(pair, spall.on)
    tooth = np.asarray(spall.tooth)
    if np.any(tooth >= g.teeth):
        return f"{tag}: tooth {_show(tooth)} does not exist; allowed 0..{g.teeth - 1}"
    face_width = np.asarray(pair.face_width, dtype=float)
    if np.any(np.asarray(spall.length) >= face_width):
        return f"{tag}: length {_show(spall.length)} m must be smaller than the face width {float(face_width):.6g} m"
    pos, width = np.asarray(spall_position(pair, spall), dtype=float), np.asarray(spall.width, dtype=float)
    lo, hi = pos - 0.5 * width, pos + 0.5 * width
    sap = np.asarray(pair.start_of_active_profile(spall.on), dtype=float)
    tip = np.asarray(g.tip_radius, dtype=float)
    if np.any(lo < sap) or np.any(hi > tip):
        return (
            f"{tag}: it covers radii {_show(lo)}..{_show(hi)} m, which must lie on the active flank "
            f"{float(sap):.6g}..{float(tip):.6g} m (centre {_show(pos)} m, width {_show(width)} m)"
        )
    thick = np.asarray(g.thickness(hi), dtype=float)
    if np.any(np.asarray(spall.depth) >= thick):
        return (
            f"{tag}: depth {_show(spall.depth)} m is too deep: the tooth is only {_show(thick)} m thick "
            f"at the spall's outer edge (radius {_show(hi)} m)"
        )
    return None


def _validate(pair: GearPair, spalls: tuple[Spall, ...]) -> None:
    for i, sp in enumerate(spalls):
        problem = spall_misfit(pair, sp, f"spall {i} (on the {sp.on})")
        if problem is not None:
            raise ValueError(problem)
    for i, a in enumerate(spalls):
        for j in range(i + 1, len(spalls)):
            b = spalls[j]
            if a.on != b.on:
                continue
            pa, pb = spall_position(pair, a), spall_position(pair, b)
            same = np.asarray(a.tooth) == np.asarray(b.tooth)
            overlap = np.abs(pa - pb) < 0.5 * (np.asarray(a.width) + np.asarray(b.width))
            if bool(np.any(same & overlap)):
                raise ValueError(f"spalls {i} and {j} overlap on the same {a.on} tooth; merge them into one")


def spall_bounds(pair: GearPair, spall: Spall) -> dict[str, tuple[Array, Array]]:
    """The allowed range of each size of `spall` at its location: name -> (low, high), SI.

    The ranges are the conditions `validate_spalls` checks (and, for traced values, the
    run-time checks of `mesh_stiffness` and `stiffness_table`):

    * "length" (m): [0, L) with L the face width; 0 is the healthy tooth.
    * "width" (m): (0, 2 min(u - r_sap, r_tip - u)], u the spall's centre radius: the spall
      must stay on the active flank, between the start of active profile r_sap and the tip.
    * "depth" (m): (0, s(u + b/2)), s the circular tooth thickness at the spall's outer edge
      (the tooth is thinnest there): material must remain under the spall.
    * "position" (m, the centre radius u): [r_sap + b/2, r_tip - b/2].

    Each range holds with the other sizes at the spall's own values (the depth's bound falls
    as the spall widens or moves towards the tip). For an optimiser, a smooth bounded
    reparametrisation such as x = low + (high - low) sigmoid(p) keeps every iterate valid;
    the open ends (depth < s, length < L) need a margin, e.g. high (1 - 1e-6).

    Args:
        pair: the gear pair.
        spall: one spall or a batch (leaves of shape (*batch)).
    Returns:
        dict with keys "length", "width", "depth", "position"; each value a pair of arrays of
        the spall's batch shape, in metres. Pure JAX: traceable and differentiable.
    """
    g = getattr(pair, spall.on)
    shape = jnp.shape(spall.length)
    pos = spall_position(pair, spall)
    half = 0.5 * jnp.asarray(spall.width)
    sap = pair.start_of_active_profile(spall.on)
    zero = jnp.zeros(shape)

    def full(v):
        return jnp.broadcast_to(jnp.asarray(v, dtype=float), shape)

    return {
        "length": (zero, full(pair.face_width)),
        "width": (zero, full(2.0 * jnp.minimum(pos - sap, g.tip_radius - pos))),
        "depth": (zero, full(g.thickness(pos + half))),
        "position": (full(sap + half), full(g.tip_radius - half)),
    }


ON_INVALID = ("raise", "nan")
"""What `checked_spalls` does at run time with a traced spall outside its bounds: "raise" an
error (through a host callback), or make its sizes "nan" (no callback: the compiled program
can be kept in the persistent compilation cache, which does not store programs holding
host callbacks, and exported with `jax.export`)."""


def checked_spalls(pair: GearPair, spalls: Sequence[Spall], on_invalid: str = "raise") -> tuple[Spall, ...]:
    """The spalls, their sizes guarded by run-time checks (`equinox.error_if`).

    `validate_spalls` checks concrete values before anything is compiled; under `jit`,
    `grad` or `vmap` the sizes are tracers and only these checks see them: a spall outside
    `spall_bounds` (or with a NaN size, or on a tooth that does not exist) raises an
    error when the compiled function runs (`on_invalid="raise"`), or has its length, width
    and depth replaced by NaN (`on_invalid="nan"`; `ON_INVALID`). Under `vmap` the error is
    raised (or the NaN given to every member) if any member of the batch is invalid. Valid
    sizes pass through unchanged, so values and gradients are unaffected.
    """
    if on_invalid not in ON_INVALID:
        raise ValueError(f"on_invalid must be one of {', '.join(map(repr, ON_INVALID))}, got {on_invalid!r}")
    out = []
    for i, sp in enumerate(spalls):
        g = getattr(pair, sp.on)
        b = spall_bounds(pair, sp)
        length, width, depth = (jnp.asarray(v) for v in (sp.length, sp.width, sp.depth))
        pos = spall_position(pair, sp)
        tooth = jnp.asarray(sp.tooth)
        # Written as "not inside" so that NaN is caught by every check.
        bad = [
            ~((length >= b["length"][0]) & (length < b["length"][1])),
            ~((width > 0) & jnp.isfinite(width)),
            ~((pos >= b["position"][0]) & (pos <= b["position"][1])),
            ~((depth > 0) & (depth < b["depth"][1])),
            ~((tooth >= 0) & (tooth < g.teeth)),
        ]
        tag = f"spall {i} (on the {sp.on}): "
        msgs = [
            tag + "length must be finite, >= 0 and smaller than the face width",
            tag + "width must be finite and > 0",
            tag + "it must lie on the active flank (position +- width/2 within the start of active profile and the tip)",
            tag + "depth must be finite, > 0 and smaller than the tooth thickness at the spall's outer edge",
            tag + f"tooth must be an index 0..{g.teeth - 1}",
        ]
        flags = jnp.stack([jnp.any(f) for f in bad])
        checked = eqx.branched_error_if(
            (length, width, depth), jnp.any(flags), jnp.argmax(flags), [m + " (see railgear_jax.gear.spall_bounds)" for m in msgs],
            on_error=on_invalid,
        )
        out.append(eqx.tree_at(lambda s: (s.length, s.width, s.depth), sp, checked))
    return tuple(out)
