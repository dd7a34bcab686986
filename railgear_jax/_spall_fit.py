"""Whether a spall fits its tooth: the conditions in plain NumPy, importable without JAX.

`gear.validate_spalls` checks concrete spalls with `spall_misfit` (on the pair's geometry
as numbers), and the command line checks its spall flags with it before JAX is imported (on
`GearPair()`'s geometry, `_defaults.DEFAULT_GEAR_GEOMETRY`), so that the conditions and their
messages are written once. `spall_bounds` states the same limits as differentiable ranges.
"""

from __future__ import annotations

import numpy as np


def involute_thickness(radius, base_radius, half_base_angle, xp=np):
    """Circular tooth thickness on the involute at a radius r >= R_b, m:
    s(r) = 2 r (alpha2 - inv(alpha_r)), cos(alpha_r) = R_b / r, inv(a) = tan(a) - a.

    `xp`: the array module (numpy here, jax.numpy in `ToothGeometry.thickness`).
    """
    a_r = xp.arccos(xp.clip(base_radius / radius, -1.0, 1.0))
    return 2.0 * radius * (half_base_angle - (xp.tan(a_r) - a_r))


def show(a) -> str:
    """A size for a message: the number, or a batch's shape and smallest value."""
    a = np.asarray(a, dtype=float)
    return f"{float(a):.6g}" if a.ndim == 0 else f"array of shape {a.shape} (min {float(np.min(a)):.6g})"


def spall_misfit(
    tag: str, *, tooth, teeth: int, length, width, depth, position, face_width, start_of_active_profile,
    tip_radius, base_radius, half_base_angle,
) -> str | None:
    """The first condition a spall (or a batch of spalls, arrays broadcast) breaks, as a
    message starting with `tag`, or None when it fits. SI units.

    It must sit on an existing tooth (0 .. teeth - 1), be shorter than the face width,
    cover only the active flank (radii position -+ width/2 between the start of active
    profile and the tip circle) and leave material under it (depth below the tooth's
    thickness at its outer edge, where the tooth is thinnest).
    """
    tooth = np.asarray(tooth)
    if np.any(tooth >= teeth):
        return f"{tag}: tooth {show(tooth)} does not exist; allowed 0..{teeth - 1}"
    if np.any(np.asarray(length) >= face_width):
        return f"{tag}: length {show(length)} m must be smaller than the face width {float(face_width):.6g} m"
    pos = np.asarray(position, dtype=float)
    lo, hi = pos - 0.5 * np.asarray(width), pos + 0.5 * np.asarray(width)
    if np.any(lo < start_of_active_profile) or np.any(hi > tip_radius):
        return (
            f"{tag}: it covers radii {show(lo)}..{show(hi)} m, which must lie on the active flank "
            f"{float(start_of_active_profile):.6g}..{float(tip_radius):.6g} m (centre {show(pos)} m, width {show(width)} m)"
        )
    thick = involute_thickness(hi, base_radius, half_base_angle)
    if np.any(np.asarray(depth) >= thick):
        return (
            f"{tag}: depth {show(depth)} m is too deep: the tooth is only {show(thick)} m thick "
            f"at the spall's outer edge (radius {show(hi)} m)"
        )
    return None
