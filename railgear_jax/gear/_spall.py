"""A tooth spall: a rectangular pit in the drive flank (paper Section 3, eq. 27).

Geometry (metres), following DESIGN.md sec. 3:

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
from jaxtyping import Array, Float, Int

from ._geometry import GearPair, _concrete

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
        sizes = [jnp.asarray(v, dtype=float) for v in (length, width, depth)]
        shape = jnp.broadcast_shapes(*(s.shape for s in sizes))
        self.length, self.width, self.depth = (jnp.broadcast_to(s, shape) for s in sizes)
        self.position = None if position is None else jnp.broadcast_to(jnp.asarray(position, dtype=float), shape)
        tooth_arr = jnp.asarray(tooth)
        self.tooth = jnp.broadcast_to(tooth_arr, shape) if jnp.issubdtype(tooth_arr.dtype, jnp.integer) else tooth_arr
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
                a = jnp.asarray(v)
                bad = (a <= 0) if strict else (a < 0)
                if bool(jnp.any(bad | ~jnp.isfinite(a))):
                    rel = "> 0" if strict else ">= 0"
                    raise ValueError(
                        f"Spall.{name} must be finite and {rel} m, got {_show(a)} m "
                        f"(sizes are in metres: 4 mm is 4e-3)"
                    )
        if self.position is not None and _concrete(self.position):
            if bool(jnp.any(~(jnp.asarray(self.position) > 0))):
                raise ValueError(f"Spall.position is a radius and must be > 0 m, got {_show(self.position)}")
        if _concrete(self.tooth):
            t = jnp.asarray(self.tooth)
            if not jnp.issubdtype(t.dtype, jnp.integer) or bool(jnp.any(t < 0)):
                raise ValueError(f"Spall.tooth must be a non-negative integer, got {_show(t)}")


def _show(a) -> str:
    a = jnp.asarray(a)
    return f"{float(a):.6g}" if a.ndim == 0 else f"array of shape {a.shape} (min {float(jnp.min(a)):.6g})"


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
    g = getattr(pair, spall.on)
    if spall.position is None:
        return jnp.broadcast_to(g.pitch_radius, jnp.shape(spall.length))
    return jnp.asarray(spall.position, dtype=float)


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


def _validate(pair: GearPair, spalls: tuple[Spall, ...]) -> None:
    for i, sp in enumerate(spalls):
        g = getattr(pair, sp.on)
        tag = f"spall {i} (on the {sp.on})"
        tooth = jnp.asarray(sp.tooth)
        if bool(jnp.any(tooth >= g.teeth)):
            raise ValueError(f"{tag}: tooth {_show(tooth)} does not exist; allowed 0..{g.teeth - 1}")
        L = jnp.asarray(pair.face_width)
        if bool(jnp.any(jnp.asarray(sp.length) >= L)):
            raise ValueError(
                f"{tag}: length {_show(sp.length)} m must be smaller than the face width {float(L):.6g} m"
            )
        pos = spall_position(pair, sp)
        lo = pos - 0.5 * jnp.asarray(sp.width)
        hi = pos + 0.5 * jnp.asarray(sp.width)
        sap = pair.start_of_active_profile(sp.on)
        if bool(jnp.any(lo < sap)) or bool(jnp.any(hi > g.tip_radius)):
            raise ValueError(
                f"{tag}: it covers radii {_show(lo)}..{_show(hi)} m, which must lie on the active flank "
                f"{float(sap):.6g}..{float(g.tip_radius):.6g} m (centre {_show(pos)} m, width {_show(sp.width)} m)"
            )
        thick = g.thickness(hi)
        if bool(jnp.any(jnp.asarray(sp.depth) >= thick)):
            raise ValueError(
                f"{tag}: depth {_show(sp.depth)} m is too deep: the tooth is only {_show(thick)} m thick "
                f"at the spall's outer edge (radius {_show(hi)} m)"
            )
    for i, a in enumerate(spalls):
        for j in range(i + 1, len(spalls)):
            b = spalls[j]
            if a.on != b.on:
                continue
            pa, pb = spall_position(pair, a), spall_position(pair, b)
            same = jnp.asarray(a.tooth) == jnp.asarray(b.tooth)
            overlap = jnp.abs(pa - pb) < 0.5 * (jnp.asarray(a.width) + jnp.asarray(b.width))
            if bool(jnp.any(same & overlap)):
                raise ValueError(f"spalls {i} and {j} overlap on the same {a.on} tooth; merge them into one")
