"""The vehicle's linear spring-damper elements of eqs. (1)-(10), one builder per element type.

Every builder returns `ElementSet` groups (railgear_jax.vehicle._elements) with lever arms
from the nominal geometry (heights above rail, Table 1's longitudinal distances), so that
action equals reaction and moments come from geometry (docs/design.md sec. 5).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from jaxtyping import Array

from ._bodies import AXLEBOX, BOGIE, BOGIE_SIDE, CAR, GEARBOX, MOTOR, PINION, ROTOR, WHEELSET, WHEELSET_BOGIE, WHEELSET_SIDE
from ._elements import ElementSet, group, torsion_row, translation_row

if TYPE_CHECKING:
    from ._vehicle import Vehicle


class _Geometry(NamedTuple):
    """Nominal heights (m above rail) and lever arms shared by the element builders."""

    t: Array  # (4,) wheelset side of its bogie, +1 front
    s: Array  # (2,) bogie side of the car
    bog: np.ndarray  # (4,) body index of each wheelset's bogie
    h_c: Array
    h_b: Array
    r_w: Array
    h_p: Array  # pinion, rotor and motor housing axis
    h_gh: Array  # gearbox housing centre on the centre line
    l_w: Array  # half wheelbase
    L: Array  # horizontal axle-pinion distance


def _geometry(v: "Vehicle") -> _Geometry:
    L, rise = v.drive_horizontal, v.drive_rise
    return _Geometry(
        t=np.asarray(WHEELSET_SIDE),
        s=np.asarray(BOGIE_SIDE),
        bog=BOGIE[WHEELSET_BOGIE],
        h_c=v.car_cg_height,
        h_b=v.bogie_cg_height,
        r_w=v.wheel_radius,
        h_p=v.wheel_radius + rise,
        h_gh=v.wheel_radius + rise * v.l_gbgh / L,
        l_w=v.half_wheelbase,
        L=L,
    )


# Lever arms (l_x forward, l_z downward, from each body's centre of mass) follow from the
# nominal geometry: x-springs act at their own heights on each body (the paper's H_*),
# z-springs at their longitudinal offsets (the paper's l_*).
def _secondary_and_traction_rods(v: "Vehicle") -> list[ElementSet]:
    """Secondary suspension (eq. 2) and traction rods (eq. 3), car (a) - bogie (b), two per bogie."""
    g, out = _geometry(v), []
    for d in ("x", "z"):
        k, c = (v.kxs, v.cxs) if d == "x" else (v.kzs, v.czs)
        ra = translation_row(d, g.s * v.l_skc, (g.h_c - v.secondary_top_height) * np.ones(2))
        rb = translation_row(d, np.zeros(2), (g.h_b - v.secondary_bottom_height) * np.ones(2))
        out.append(group(f"secondary_{d}", [CAR, CAR], BOGIE, ra, rb, k, c, 2))
    ra = translation_row("x", g.s * v.l_skc, (g.h_c - v.traction_rod_height) * np.ones(2))
    rb = translation_row("x", np.zeros(2), (g.h_b - v.traction_rod_height) * np.ones(2))
    out.append(group("traction_rod", [CAR, CAR], BOGIE, ra, rb, v.ktr, v.ctr, 2))
    return out


def _primary(v: "Vehicle") -> list[ElementSet]:
    """Primary suspension (eq. 1), bogie (a) - axlebox (b), outer and inner, left and right."""
    g, out = _geometry(v), []
    for which, lb, la in (("outer", v.l_epkb, v.l_epka), ("inner", v.l_ipkb, -v.l_ipka)):
        for d in ("x", "z"):
            k, c = (v.kxp, v.cxp) if d == "x" else (v.kzp, v.czp)
            ra = translation_row(d, g.t * lb, (g.h_b - v.primary_top_height) * np.ones(4))
            rb = translation_row(d, g.t * la, (g.r_w - v.primary_bottom_height) * np.ones(4))
            out.append(group(f"primary_{which}_{d}", g.bog, AXLEBOX, ra, rb, k, c, 2))
    return out


def _bearings_and_coupling(v: "Vehicle") -> list[ElementSet]:
    """Axlebox (eq. 4), pinion-side (eq. 5), gear-side (eq. 6), motor (eq. 7) bearings and the
    radial motor-pinion coupling (eq. 8a-b)."""
    g, out = _geometry(v), []
    zero4 = np.zeros(4)
    for d in ("x", "z"):
        r0 = translation_row(d, zero4, zero4)
        out.append(group(f"axlebox_bearing_{d}", AXLEBOX, WHEELSET, r0, r0, v.kb, v.cb, 2))
        rb = translation_row(d, -g.t * v.l_pbgh, (g.h_gh - g.h_p) * np.ones(4))
        out.append(group(f"pinion_bearing_{d}", PINION, GEARBOX, r0, rb, v.kb, v.cb, 2))
        # eq. 6a: beta, not beta_dot
        rb = translation_row(d, g.t * v.l_gbgh, (g.h_gh - g.r_w) * np.ones(4))
        out.append(group(f"gear_bearing_{d}", WHEELSET, GEARBOX, r0, rb, v.kb, v.cb, 2))
        out.append(group(f"motor_bearing_{d}", ROTOR, MOTOR, r0, r0, v.kb, v.cb, 2))
        out.append(group(f"coupling_{d}", ROTOR, PINION, r0, r0, v.kmp, v.cmp, 1))
    return out


def _suspenders(v: "Vehicle") -> list[ElementSet]:
    """Gearbox suspender (eq. 9) and motor suspenders (eq. 10 a-d, upper and lower), to the bogie."""
    g, out = _geometry(v), []
    for d in ("x", "z"):
        # the gearbox suspender: a link at the pinion end
        k, c = (v.kxgh, v.cxgh) if d == "x" else (v.kzgh, v.czgh)
        ra = translation_row(d, -g.t * v.gearbox_suspender_lever, -v.gearbox_suspender_bottom_offset * np.ones(4))
        rb = translation_row(
            d,
            g.t * (g.l_w - v.l_gbgh - v.gearbox_suspender_lever),
            (g.h_b - v.gearbox_suspender_top_height) * np.ones(4),
        )
        out.append(group(f"gearbox_suspender_{d}", GEARBOX, g.bog, ra, rb, k, c, 1))
        # motor mounts of zero length at l_mhmh from the motor axis towards the bogie centre
        k, c = (v.kxmh, v.cxmh) if d == "x" else (v.kzmh, v.czmh)
        for which, sign in (("upper", -1.0), ("lower", 1.0)):
            h_mount = g.h_p - sign * v.motor_suspender_half_spacing
            ra = translation_row(d, -g.t * v.l_mhmh, (g.h_p - h_mount) * np.ones(4))
            rb = translation_row(d, g.t * (g.l_w - g.L - v.l_mhmh), (g.h_b - h_mount) * np.ones(4))
            out.append(group(f"motor_suspender_{which}_{d}", MOTOR, g.bog, ra, rb, k, c, 2))
    return out


def _coupling_torsion(v: "Vehicle") -> list[ElementSet]:
    """Motor-pinion coupling, torsion (eq. 8c): T_mp = K_c (beta_mr - beta_p)."""
    return [group("coupling_torsion", ROTOR, PINION, torsion_row((4,)), torsion_row((4,)), v.kc, v.cc, 1)]


#: The linear elements, one builder (Vehicle -> list of ElementSet) per element type, in the
#: order of `Vehicle.elements`. Adding an element type is one entry here.
LINEAR_ELEMENTS: list[Callable[["Vehicle"], list[ElementSet]]] = [
    _secondary_and_traction_rods,
    _primary,
    _bearings_and_coupling,
    _suspenders,
    _coupling_torsion,
]
