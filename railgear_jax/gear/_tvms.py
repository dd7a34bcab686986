"""Time-varying mesh stiffness (TVMS) of a spur gear pair: the mesh and its pairs in contact.

The pair compliances come from the potential energy method (`._pem`, eqs. 26-29). Pairs in
contact act in parallel:

    K_m = sum_pairs 1 / (1/k_h + sum_{gears} (1/k_b + 1/k_s + 1/k_a + 1/k_f)).

Two facts make K_m cheap to evaluate for many spalls. The healthy stiffness depends on the
pinion angle only through the phase within the mesh period, and it does not depend on the
spall: under `jax.vmap` over spalls it is computed once. And a spall changes one tooth pair
only, while its tooth is in contact (max_pairs mesh periods out of each revolution of its
member): only that pair at those angles is recomputed per spall. `stiffness_table` and
`mesh_stiffness` share this structure; with one spall both cost about the same per spall.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, ArrayLike, Float

from .._precision import require_x64
from .._defaults import DEFAULT_POINTS_PER_MESH
from .._defaults import MIN_POINTS_PER_MESH as MIN_POINTS_PER_MESH
from ._geometry import GearPair, _concrete, array_namespace
from ._pem import (
    PEMQuadrature as PEMQuadrature,
    _healthy_pair_compliance,
    _lift,
    _member_spalls,
    _spall_pair_change,
    hertz_compliance as hertz_compliance,
    spall_compliance_change as spall_compliance_change,
    tooth_compliance as tooth_compliance,
)
from ._spall import Spall, as_spall_tuple, checked_spalls, validate_spalls as validate_spalls
from ._table import MeshStiffnessTable

# Window margin, in mesh cycles, around the spalled tooth's contact: far above the 1e-9
# tolerance of `mesh_state` and the round-off of the phase, far below one sample spacing.
_WINDOW_MARGIN = 1e-6
# The per-spall window is rounded up to a multiple of this, so that angle sets of one size
# share their compiled function more often.
_WINDOW_QUANTUM = 8


class MeshState(eqx.Module):
    """Where the mesh is at a set of pinion angles (shape (...) -> (..., J) per pair slot).

    Pinion tooth 0 enters contact (at A, the gear's tip circle on the line of action) at
    pinion angle 0; tooth k enters k mesh periods (2 pi / z_p each) later. The gear tooth
    that meets pinion tooth entry number m is m mod z_g. Slot j holds the pair that entered
    j periods before the current one.
    """

    s: Float[Array, "... J"]  # contact position from T1 along the line of action, m (clipped to [s_A, s_E])
    active: Array  # (..., J) bool
    pinion_tooth: Array  # (..., J) int
    gear_tooth: Array  # (..., J) int


def mesh_state(pair: GearPair, pinion_angle: ArrayLike, max_pairs: int = 2) -> MeshState:
    xp = array_namespace(pair, pinion_angle)
    theta = xp.asarray(pinion_angle, dtype=float)
    xi = theta * (pair.pinion_teeth / (2.0 * math.pi))
    # A hair of tolerance puts samples at exact multiples of the mesh period (as a table's
    # are, up to round-off) on the side where the new pair has just entered.
    n = xp.floor(xi + 1e-9)
    f = xi - n
    j = xp.arange(max_pairs)
    j = _lift(j, f.ndim + 1)
    s = pair.contact_start + (f[..., None] + j) * pair.base_pitch
    active = s <= pair.contact_end
    entry = n.astype(int)[..., None] - j
    return MeshState(
        s=xp.minimum(s, pair.contact_end),
        active=active,
        pinion_tooth=xp.mod(entry, pair.pinion_teeth),
        gear_tooth=xp.mod(entry, pair.gear_teeth),
    )


def _check_pairs(pair: GearPair, quadrature: PEMQuadrature) -> None:
    eps = pair.contact_ratio
    if _concrete(eps) and bool(np.any(eps > quadrature.max_pairs)):
        raise ValueError(
            f"contact ratio {float(np.max(eps)):.4f} exceeds PEMQuadrature.max_pairs={quadrature.max_pairs}; "
            f"raise max_pairs"
        )


def mesh_stiffness(
    pair: GearPair,
    pinion_angle: ArrayLike,
    spalls: Spall | Sequence[Spall] | None = None,
    quadrature: PEMQuadrature = PEMQuadrature(),
) -> Float[Array, "..."]:
    """The mesh stiffness K_m (N/m) at the given pinion angles (rad, any shape).

    K_m = sum over pairs in contact of 1/(1/k_h + sum_{p,g} (1/k_b + 1/k_s + 1/k_a + 1/k_f))
    (eqs. 26-29). Pinion tooth 0 enters the mesh at pinion angle 0 (see `MeshState`), so a
    spall on pinion tooth k shows at angles in [2 pi k / z_p, 2 pi (k + eps) / z_p) modulo
    one revolution, and a spall on gear tooth k once per gear revolution.

    With one spall, the healthy pairs are computed without the spall (shared by a `vmap`
    over spalls) and the spalled pair only at the angles where its tooth is in contact:
    when `pinion_angle` is concrete, their number is bounded before compiling, so the cost
    per spall is that of its contact window, not of all angles (with traced angles every
    angle is a candidate: the same numbers, more work).

    Args:
        pair: the gear pair.
        pinion_angle: rad, any shape (...). A NaN or infinite angle gives NaN.
        spalls: a `Spall`, a sequence of them, or None (healthy). Invalid spalls raise a
            ValueError before compiling when their values are concrete; traced values are
            checked when the compiled function runs (`checked_spalls`; under `vmap` the
            error is raised if any member of the batch is invalid).
        quadrature: numerical options.
    Returns:
        K_m of shape (...), N/m.
    """
    spalls = as_spall_tuple(spalls)
    theta = jnp.asarray(pinion_angle, dtype=float)
    if _concrete(theta, *jax.tree_util.tree_leaves((pair, spalls))):
        require_x64("mesh_stiffness")
    validate_spalls(pair, spalls)
    _check_pairs(pair, quadrature)
    # The window is sized from the angles as given: inside a trace, converting even a
    # constant array gives a tracer.
    window = _window_size(pair, pinion_angle, spalls, quadrature.max_pairs)
    return _mesh_stiffness(pair, theta, spalls, quadrature, window)


def _window_size(pair: GearPair, theta, spalls: tuple[Spall, ...], max_pairs: int) -> int | None:
    """The most angles of `theta` that one spall's contact window can hold (static), or None.

    The spall's tooth k on a member with z teeth is in contact for mesh-entry numbers
    m = k (mod z) .. k + max_pairs - 1, at phases xi mod z in [k, k + eps] with
    xi = theta z_p / (2 pi) and eps the contact ratio (max_pairs when the pair is traced). None selects the general path (several spalls, or a batch of
    spalls not split by vmap).
    """
    if len(spalls) != 1 or any(jnp.ndim(v) for v in jax.tree_util.tree_leaves(spalls[0])):
        return None
    n = int(np.prod(np.shape(theta)))
    if n == 0:
        return None
    if isinstance(theta, jax.core.Tracer):
        return n
    z = getattr(pair, spalls[0].on).teeth
    with np.errstate(invalid="ignore"):  # non-finite angles are counted apart
        key = np.mod(np.asarray(theta, dtype=np.float64).ravel() * (pair.pinion_teeth / (2.0 * np.pi)), z)
    finite = np.isfinite(key)
    keys = np.sort(key[finite])
    keys = np.concatenate([keys, keys + z])
    # The tooth is in contact for eps (the contact ratio) of those max_pairs mesh cycles.
    eps = pair.contact_ratio
    span = float(min(float(np.max(eps)), max_pairs)) if _concrete(eps) else float(max_pairs)
    start = np.mod(np.arange(z) - 2 * _WINDOW_MARGIN, z)
    count = np.searchsorted(keys, start + span + 4 * _WINDOW_MARGIN) - np.searchsorted(keys, start)
    # Non-finite angles sort to the end and may fall inside any window.
    c = int(count.max()) + int(np.count_nonzero(~finite))
    return min(n, -(-c // _WINDOW_QUANTUM) * _WINDOW_QUANTUM)


@eqx.filter_jit
def _mesh_stiffness(pair, pinion_angle, spalls, quadrature, window):
    # Compiled once per shape and configuration: the checks above run eagerly, this does not.
    spalls = checked_spalls(pair, spalls)
    if window is None:
        k = _mesh_stiffness_general(pair, pinion_angle, spalls, quadrature)
    else:
        k = _mesh_stiffness_one(pair, pinion_angle.ravel(), spalls[0], quadrature, window).reshape(pinion_angle.shape)
    return jnp.where(jnp.isfinite(pinion_angle), k, jnp.nan)


def _mesh_stiffness_general(pair, pinion_angle, spalls, quadrature):
    st = mesh_state(pair, pinion_angle, quadrature.max_pairs)
    compliance = _healthy_pair_compliance(pair, st.s, quadrature)
    for which, tooth in (("pinion", st.pinion_tooth), ("gear", st.gear_tooth)):
        ms = _member_spalls(pair, spalls, which)
        if ms is not None:
            on_tooth = tooth[..., None] == _lift(ms.tooth, tooth.ndim + 1)
            compliance = compliance + _spall_pair_change(pair, st.s, which, ms, on_tooth, quadrature)
    return jnp.sum(jnp.where(st.active, 1.0 / compliance, 0.0), axis=-1)


def _mesh_stiffness_one(pair, theta, spall: Spall, quadrature, window: int):
    """K_m at the angles theta (N,) with one spall: healthy pairs + the spalled pair's change.

    The angles are sorted once by their phase within the spalled member's revolution
    (independent of the spall); the spall's contact window is then the `window` angles
    from the first one at or after its tooth's entry, cyclically.
    """
    which = spall.on
    n = theta.shape[0]
    J = quadrature.max_pairs
    z = getattr(pair, which).teeth
    # -- independent of the spall: computed once under vmap --------------------------------
    st = mesh_state(pair, theta, J)
    c_h = _healthy_pair_compliance(pair, st.s, quadrature)  # (N, J)
    k_h = jnp.sum(jnp.where(st.active, 1.0 / c_h, 0.0), axis=-1)
    key = jnp.mod(theta * (pair.pinion_teeth / (2.0 * jnp.pi)), z)
    key = jnp.where(jnp.isfinite(key), key, 2.0 * z)
    order = jnp.argsort(key)
    rank = jnp.zeros(n, dtype=order.dtype).at[order].set(jnp.arange(n, dtype=order.dtype))
    member_tooth = (st.pinion_tooth if which == "pinion" else st.gear_tooth)[:, 0]  # entry n mod z
    # -- per spall: its window only ----------------------------------------------------------
    tooth = jnp.mod(jnp.asarray(spall.tooth), z)
    start = jnp.searchsorted(key[order], jnp.mod(tooth - _WINDOW_MARGIN, z))
    idx = order[jnp.mod(start + jnp.arange(window), n)]  # (W,)
    slot = jnp.mod(member_tooth[idx] - tooth, z)  # the slot that holds the spalled tooth
    j = jnp.minimum(slot, J - 1)
    s = jnp.take_along_axis(st.s[idx], j[:, None], axis=1)[:, 0]
    active = jnp.take_along_axis(st.active[idx], j[:, None], axis=1)[:, 0] & (slot < J)
    c = jnp.take_along_axis(c_h[idx], j[:, None], axis=1)[:, 0]
    ms = _member_spalls(pair, (spall,), which)
    change = _spall_pair_change(pair, s, which, ms, jnp.ones((window, 1), dtype=bool), quadrature)
    delta = jnp.where(active, 1.0 / (c + change) - 1.0 / c, 0.0)  # (W,)
    # Back to the angles' order: the window's values rotated into place in sorted order,
    # then one permutation shared by every spall (on a CPU both are far cheaper under vmap
    # than a gather or scatter with per-spall indices).
    in_sorted = jnp.roll(jnp.concatenate([delta, jnp.zeros(n - window)]), start)
    return k_h + in_sorted[rank]


def table_period_cycles(pair: GearPair, spalls: Sequence[Spall]) -> int:
    """Mesh cycles in one period of the stiffness pattern (static).

    One pinion revolution (z_p cycles) unless the gear carries a spall: then one gear
    revolution (z_g), or the least common multiple when both do.
    """
    members = {s.on for s in spalls}
    n = pair.pinion_teeth
    if "gear" in members:
        n = pair.gear_teeth if members == {"gear"} else math.lcm(pair.pinion_teeth, pair.gear_teeth)
    return n


def stiffness_table(
    pair: GearPair,
    spalls: Spall | Sequence[Spall] | None = None,
    points_per_mesh: int = DEFAULT_POINTS_PER_MESH,
    quadrature: PEMQuadrature = PEMQuadrature(),
    on_invalid: str = "raise",
) -> MeshStiffnessTable:
    """The mesh stiffness tabulated over one period of pinion angle, for the vehicle ODE.

    The period is one pinion revolution (healthy or pinion spalls), one gear revolution
    (gear spalls), or their least common multiple; `points_per_mesh` samples per mesh
    period (2 pi / z_p), at least `MIN_POINTS_PER_MESH`. Only the mesh cycles in which a
    spalled tooth is in contact differ from the healthy pattern: with one spall only those
    are recomputed (the table is the same function as `mesh_stiffness` at every sample, at
    a fraction of the cost).

    Spalls are checked as in `mesh_stiffness` (eagerly when concrete, at run time when
    traced; `on_invalid`: what a traced invalid spall does, `checked_spalls`).

    Returns:
        A `MeshStiffnessTable` (values differentiable with respect to the spalls).
    """
    spalls = as_spall_tuple(spalls)
    if isinstance(points_per_mesh, bool) or not isinstance(points_per_mesh, numbers.Integral):
        raise TypeError(
            f"points_per_mesh must be an integer >= {MIN_POINTS_PER_MESH}, got {type(points_per_mesh).__name__} "
            f"{points_per_mesh!r}"
        )
    if points_per_mesh < MIN_POINTS_PER_MESH:
        raise ValueError(
            f"points_per_mesh must be >= {MIN_POINTS_PER_MESH}, got {points_per_mesh}: the table's linear "
            "interpolant must resolve the switches between double and single tooth contact in each mesh period"
        )
    if _concrete(*jax.tree_util.tree_leaves((pair, spalls))):
        require_x64("stiffness_table")
    validate_spalls(pair, spalls)
    _check_pairs(pair, quadrature)
    return _stiffness_table(pair, spalls, int(points_per_mesh), quadrature, on_invalid)


def _healthy_mesh_period(pair: GearPair, angles, quadrature: PEMQuadrature):
    """The healthy pattern over one mesh period at pinion `angles` (rad, shape (n,) within
    [0, 2 pi / z_p)): (MeshState, pair compliances (n, J), pair stiffnesses (n, J), 0 where
    the slot's pair is out of contact)."""
    st = mesh_state(pair, angles, quadrature.max_pairs)
    c_h = _healthy_pair_compliance(pair, st.s, quadrature)
    return st, c_h, array_namespace(c_h).where(st.active, 1.0 / c_h, 0.0)


def healthy_stiffness_peak(
    pair: GearPair, points_per_mesh: int = DEFAULT_POINTS_PER_MESH, quadrature: PEMQuadrature = PEMQuadrature()
) -> float:
    """The largest value of the healthy `stiffness_table(pair, None, points_per_mesh)`, N/m.

    The healthy stiffness repeats every mesh period (the pinion angle enters only through
    its phase), so one period's `points_per_mesh` samples hold the table's largest value.
    They are evaluated eagerly by the table's own formulas (`_healthy_mesh_period`, NumPy
    for a concrete pair, `array_namespace`): nothing is compiled, so a check before a run
    (the step's stability limit) costs milliseconds. `pair`: one concrete pair.
    """
    step = 2.0 * math.pi / pair.pinion_teeth
    angles = np.arange(points_per_mesh) / points_per_mesh * step
    _, _, k_h = _healthy_mesh_period(pair, angles, quadrature)
    return float(np.max(np.sum(k_h, axis=-1)))


@eqx.filter_jit
def _stiffness_table(pair, spalls, points_per_mesh, quadrature, on_invalid):
    spalls = checked_spalls(pair, spalls, on_invalid)
    cycles = table_period_cycles(pair, spalls)
    period = 2.0 * math.pi * cycles / pair.pinion_teeth
    frac = np.arange(points_per_mesh) / points_per_mesh
    step = 2.0 * np.pi / pair.pinion_teeth
    if len(spalls) != 1:
        # Several spalls may share mesh cycles; evaluate everything (exact, slower).
        angles = (np.arange(cycles)[:, None] + frac) * step
        values = _mesh_stiffness_general(pair, jnp.asarray(angles.ravel()), spalls, quadrature)
        return MeshStiffnessTable(values=values, period=float(period))
    (sp,) = spalls
    st, c_h, k_h = _healthy_mesh_period(pair, jnp.asarray(frac * step), quadrature)
    # The spalled tooth enters at cycle `tooth` and is in slot j of the j-th cycle after.
    # There, only that pair's compliance changes: K = K_h - k_pair + 1 / (1/k_pair + change).
    ms = _member_spalls(pair, spalls, sp.on)
    on = jnp.ones(st.s.shape + (1,), dtype=bool)
    change = _spall_pair_change(pair, st.s, sp.on, ms, on, quadrature)  # (ppm, J)
    k_s = jnp.where(st.active, 1.0 / (c_h + change), 0.0)
    window = jnp.sum(k_h, axis=-1)[None, :] + (k_s - k_h).T  # (J, ppm): slot j in cycle j
    # With one spalled member the period is that member's revolution (cycles == z): the
    # pattern is the window followed by healthy cycles, rotated to the spalled tooth's
    # entry. A rotation (two slices) is far cheaper on a CPU than a scatter under vmap.
    J = quadrature.max_pairs
    base = jnp.concatenate([window.ravel(), jnp.tile(jnp.sum(k_h, axis=-1), cycles - J)])
    shift = jnp.mod(jnp.asarray(sp.tooth), cycles) * points_per_mesh
    table = jnp.roll(base, shift)
    return MeshStiffnessTable(values=table, period=float(period))
