"""Involute spur gear geometry: the gear pair, its teeth, and the line of action.

Standard basic rack (ISO 53 profile A: addendum 1 m, dedendum 1.25 m, tip radius 0.38 m),
no profile shift, standard centre distance. All lengths in metres, angles in radians.

Two facts about the teeth decide how the potential-energy method integrates them
(paper Section 3, eqs. 28-29):

* scenario I: the root circle lies below the base circle (z <= 41 for 20 deg full-depth
  teeth; the paper's 22-tooth pinion). Between the root and base circles the flank is not
  an involute; it is modelled as a straight flank of constant half-thickness R_b sin(alpha2)
  (the usual simplification of the PEM literature, e.g. Chen & Shao 2011).
* scenario II: the root circle lies above the base circle (z >= 42; the 133-tooth gear).
  The involute is cut at the root circle and the beam starts there.

The two cases are not two code paths: the straight part has length max(y_base - y_root, 0)
and the involute starts at roll parameter t_lo = sqrt(max((r_f / r_b)^2 - 1, 0)), so one
traced formula covers both, and a batch may mix them.
"""

from __future__ import annotations

import dataclasses
import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, ArrayLike, Float

from .._assumptions import ASSUMPTIONS


def array_namespace(*xs):
    """The array module the model's formulas run on for these inputs (pytrees): NumPy when
    every leaf is a Python or NumPy number, else jax.numpy (a JAX array, traced or not:
    inside a trace even a concrete one's arithmetic is staged into the program).

    Each formula of the gear, the mesh, the motor and the linear elements is written once
    over this namespace. On JAX arrays it is JAX code (traced, differentiated, compiled
    with its caller); on plain numbers, as the checks before a run see them, the same
    formula runs in NumPy in microseconds, where JAX would compile a one-operation program
    for each new operation it meets.
    """
    return jnp if any(isinstance(x, jax.Array) for x in jax.tree_util.tree_leaves(xs)) else np


def involute(angle: ArrayLike) -> Float[Array, "..."]:
    """inv(a) = tan(a) - a."""
    xp = array_namespace(angle)
    angle = xp.asarray(angle)
    return xp.tan(angle) - angle


def _concrete(*xs) -> bool:
    """True when every value is a concrete number (not a tracer): checks run only then."""
    return not any(isinstance(x, jax.core.Tracer) for x in xs)


class ToothGeometry(eqx.Module):
    """The geometry of one gear's teeth, as the potential-energy method needs it.

    Tooth coordinates: the tooth's axis of symmetry along +y from the gear centre, the
    drive flank at +h. A point of the involute flank with roll parameter t (t = tan of the
    pressure angle at that point; the string length is R_b t) lies at

        alpha = alpha2 - t,
        h(t) = R_b [sin(alpha) + t cos(alpha)]        (half tooth thickness),
        y(t) = R_b [cos(alpha) - t sin(alpha)]        (distance along the tooth axis),
        dy/dt = R_b t cos(alpha),

    the Yang-Lin parametrisation of the paper's eqs. 28-29 (their phi is our alpha, their
    phi_1 = t_contact - alpha2 is the load angle at the contact point).

    Attributes:
        teeth: number of teeth z (static).
        base_radius, pitch_radius, tip_radius, root_radius, form_radius, bore_radius: m.
        half_base_angle: alpha2 = pi/(2z) + inv(alpha0), the half angular tooth thickness
            on the base circle, rad.
        root_half_angle: theta_f, the half angle of the generated tooth at the root circle
            (where the rack-generated fillet meets the root circle), rad. This is the root
            thickness S_f = 2 r_f theta_f of Sainsot et al. (2004), whose formula was fitted
            to finite-element models of real generated teeth.
    """

    teeth: int = eqx.field(static=True)
    base_radius: Float[Array, ""]
    pitch_radius: Float[Array, ""]
    tip_radius: Float[Array, ""]
    root_radius: Float[Array, ""]
    form_radius: Float[Array, ""]
    bore_radius: Float[Array, ""]
    half_base_angle: Float[Array, ""]
    root_half_angle: Float[Array, ""]

    def point(self, t: ArrayLike) -> tuple[Float[Array, "..."], Float[Array, "..."]]:
        """(h, y) of the flank point with roll parameter t: half thickness and axial position, m."""
        xp = array_namespace(self, t)
        t = xp.asarray(t)
        a = self.half_base_angle - t
        h = self.base_radius * (xp.sin(a) + t * xp.cos(a))
        y = self.base_radius * (xp.cos(a) - t * xp.sin(a))
        return h, y

    def dy_dt(self, t: ArrayLike) -> Float[Array, "..."]:
        """dy/dt = R_b t cos(alpha2 - t), m."""
        xp = array_namespace(self, t)
        t = xp.asarray(t)
        return self.base_radius * t * xp.cos(self.half_base_angle - t)

    def roll(self, radius: ArrayLike) -> Float[Array, "..."]:
        """Roll parameter t = sqrt((r/R_b)^2 - 1) of the flank point at a radius (>= R_b)."""
        xp = array_namespace(self, radius)
        ratio = xp.asarray(radius) / self.base_radius
        return xp.sqrt(xp.maximum(ratio * ratio - 1.0, 0.0))

    @property
    def root_below_base(self) -> Float[Array, ""]:
        """True in the paper's scenario I (root circle below the base circle)."""
        return self.root_radius < self.base_radius

    @property
    def involute_start_roll(self) -> Float[Array, ""]:
        """Roll parameter where the beam's involute part starts: 0 (scenario I) or at the root circle (II)."""
        return self.roll(array_namespace(self).maximum(self.root_radius, self.base_radius))

    @property
    def straight_half_thickness(self) -> Float[Array, ""]:
        """Half thickness R_b sin(alpha2) of the straight flank between root and base circle (scenario I)."""
        return self.base_radius * array_namespace(self).sin(self.half_base_angle)

    @property
    def root_axial_position(self) -> Float[Array, ""]:
        """y of the beam's root section, m.

        Scenario I: where the straight flank meets the root circle; scenario II: the
        involute's point on the root circle.
        """
        xp = array_namespace(self)
        _, y_inv = self.point(self.involute_start_roll)
        h_s = self.straight_half_thickness
        y_straight = xp.sqrt(xp.maximum(self.root_radius**2 - h_s**2, 0.0))
        return xp.where(self.root_below_base, y_straight, y_inv)

    def thickness(self, radius: ArrayLike) -> Float[Array, "..."]:
        """Circular tooth thickness on the involute at a radius r >= R_b, m:
        s(r) = 2 r (alpha2 - inv(alpha_r)), cos(alpha_r) = R_b / r."""
        xp = array_namespace(self, radius)
        r = xp.asarray(radius)
        a_r = xp.arccos(xp.clip(self.base_radius / r, -1.0, 1.0))
        return 2.0 * r * (self.half_base_angle - involute(a_r))


class GearPair(eqx.Module):
    """A pair of external involute spur gears: the driving pinion and the driven gear.

    `GearPair()` is the paper's pair (Table 2: 22/133 teeth, module 5 mm, 20 deg,
    E = 206 GPa, nu = 0.3) with the documented assumptions for what Table 2 omits (face
    width 70 mm, bores 70/200 mm, ISO 53 rack: see `railgear_jax.ASSUMPTIONS`).

    Tooth numbers are static (they fix array shapes); every other field is an array leaf,
    so a batch of pairs can be vmapped and differentiated.

    Attributes:
        pinion_teeth, gear_teeth: z_p, z_g (static ints).
        module: m, metres.
        pressure_angle: alpha0, rad.
        face_width: L, m.
        youngs_modulus: E, Pa (both gears).
        poisson_ratio: nu (both gears).
        pinion_bore_radius, gear_bore_radius: m (Sainsot's r_int).
        addendum_coefficient, dedendum_coefficient, rack_tip_radius_coefficient: the basic
            rack in units of the module.
    """

    pinion_teeth: int = eqx.field(static=True, default=22)
    gear_teeth: int = eqx.field(static=True, default=133)
    module: float | Array = 5.0e-3
    pressure_angle: float | Array = math.radians(20.0)
    face_width: float | Array = ASSUMPTIONS["face_width"].value
    youngs_modulus: float | Array = 206.0e9
    poisson_ratio: float | Array = 0.3
    pinion_bore_radius: float | Array = ASSUMPTIONS["pinion_bore_radius"].value
    gear_bore_radius: float | Array = ASSUMPTIONS["gear_bore_radius"].value
    addendum_coefficient: float | Array = ASSUMPTIONS["addendum_coefficient"].value
    dedendum_coefficient: float | Array = ASSUMPTIONS["dedendum_coefficient"].value
    rack_tip_radius_coefficient: float | Array = ASSUMPTIONS["rack_tip_radius_coefficient"].value

    def __check_init__(self):
        # Checks run on concrete values only, eagerly even while a function is being traced.
        with jax.ensure_compile_time_eval():
            self._check()

    def _check(self):
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if f.metadata.get("static", False):
                continue
            if isinstance(v, (str, bytes, bool)) or v is None or (isinstance(v, np.ndarray) and v.dtype.kind not in "iuf"):
                raise TypeError(f"GearPair.{f.name} must be a number (float or array of floats), got {v!r}")
        for name in ("pinion_teeth", "gear_teeth"):
            z = getattr(self, name)
            if not isinstance(z, int) or z < 12:
                raise ValueError(f"{name} must be an integer >= 12, got {z!r}")
        positive = (
            "module",
            "face_width",
            "youngs_modulus",
            "pinion_bore_radius",
            "gear_bore_radius",
            "addendum_coefficient",
            "dedendum_coefficient",
        )
        for name in positive:
            v = getattr(self, name)
            if _concrete(v) and not bool(np.all(np.asarray(v) > 0)):
                raise ValueError(f"{name} must be > 0, got {v!r}")
        checks = (
            ("pressure_angle", self.pressure_angle, 0.0, math.pi / 3, "rad"),
            ("poisson_ratio", self.poisson_ratio, 0.0, 0.5, ""),
            ("rack_tip_radius_coefficient", self.rack_tip_radius_coefficient, -1e-300, 0.6, "module"),
        )
        for name, v, lo, hi, unit in checks:
            if _concrete(v):
                a = np.asarray(v)
                if not bool(np.all((a > lo) & (a < hi))):
                    raise ValueError(f"{name} must lie in ({lo:g}, {hi:g}) {unit}, got {v!r}")
        if not _concrete(*jax.tree_util.tree_leaves(self)):
            return
        for which in ("pinion", "gear"):
            g = getattr(self, which)
            if bool(np.any(g.bore_radius >= g.root_radius)):
                raise ValueError(
                    f"{which}_bore_radius ({float(np.max(g.bore_radius)):.4g} m) must be smaller than "
                    f"the {which}'s root radius ({float(np.min(g.root_radius)):.4g} m)"
                )
            if bool(np.any(g.form_radius <= g.base_radius * (1 + 1e-12))):
                raise ValueError(
                    f"the {which} with {g.teeth} teeth is undercut by the basic rack (its involute "
                    f"would start at the base circle); use more teeth or a smaller dedendum"
                )
        for which in ("pinion", "gear"):
            g = getattr(self, which)
            sap = self.start_of_active_profile(which)
            if bool(np.any(sap < g.form_radius)):
                raise ValueError(
                    f"interference: the mesh reaches the {which} flank at radius {float(np.min(sap)):.5g} m, "
                    f"below its form circle {float(np.max(g.form_radius)):.5g} m"
                )
        eps = self.contact_ratio
        if bool(np.any(eps < 1.0)):
            raise ValueError(f"contact ratio {float(np.min(eps)):.4f} < 1: the pair cannot mesh continuously")

    # ---- the two gears -----------------------------------------------------------------
    def _tooth(self, z: int, bore) -> ToothGeometry:
        xp = array_namespace(self)
        m = xp.asarray(self.module, dtype=float)
        a0 = xp.asarray(self.pressure_angle, dtype=float)
        r_p = 0.5 * m * z
        r_b = r_p * xp.cos(a0)
        # The rack's straight flank ends h_l below the pitch line; the gear's involute starts
        # (form circle) where that point of the rack meets the line of action.
        rho = self.rack_tip_radius_coefficient * m
        h_l = self.dedendum_coefficient * m - rho * (1.0 - xp.sin(a0))
        lever = r_p * xp.sin(a0) - h_l / xp.sin(a0)
        r_form = xp.sqrt(r_b**2 + xp.maximum(lever, 0.0) ** 2)
        # The rack's flat tip (between its two tip roundings) generates the root circle. Its
        # half length is u; rolling on the pitch circle, it covers the half angle u / r_p
        # of the space, so the tooth meets the root circle at pi/z - u/r_p. The rounding
        # takes rho tan(pi/4 - alpha0/2) off each end of the tip line.
        tip_width = 0.5 * math.pi * m - 2.0 * self.dedendum_coefficient * m * xp.tan(a0)
        flat = xp.maximum(tip_width - 2.0 * rho * xp.tan(0.25 * math.pi - 0.5 * a0), 0.0)
        theta_f = math.pi / z - 0.5 * flat / r_p
        return ToothGeometry(
            teeth=z,
            base_radius=r_b,
            pitch_radius=r_p,
            tip_radius=r_p + self.addendum_coefficient * m,
            root_radius=r_p - self.dedendum_coefficient * m,
            form_radius=r_form,
            bore_radius=xp.asarray(bore, dtype=float),
            half_base_angle=math.pi / (2 * z) + involute(a0),
            root_half_angle=theta_f,
        )

    @property
    def pinion(self) -> ToothGeometry:
        return self._tooth(self.pinion_teeth, self.pinion_bore_radius)

    @property
    def gear(self) -> ToothGeometry:
        return self._tooth(self.gear_teeth, self.gear_bore_radius)

    @property
    def ratio(self) -> float:
        """Gear ratio z_g / z_p."""
        return self.gear_teeth / self.pinion_teeth

    @property
    def centre_distance(self) -> Float[Array, ""]:
        return self.pinion.pitch_radius + self.gear.pitch_radius

    @property
    def base_pitch(self) -> Float[Array, ""]:
        """p_b = 2 pi R_b1 / z_1, m: the distance along the line of action per mesh cycle."""
        return 2 * math.pi * self.pinion.base_radius / self.pinion_teeth

    # ---- line of action ----------------------------------------------------------------
    # Distances s are measured along the line of action from T1, the tangent point on the
    # pinion's base circle. The contact enters at A (gear tip circle) and leaves at E
    # (pinion tip circle); the pinion drives, so a pinion tooth meets its partner near its
    # own root and leaves at its tip.
    @property
    def line_of_action_length(self) -> Float[Array, ""]:
        """|T1 T2| = a sin(alpha0), m."""
        xp = array_namespace(self)
        return self.centre_distance * xp.sin(xp.asarray(self.pressure_angle, dtype=float))

    @property
    def contact_start(self) -> Float[Array, ""]:
        """s_A = |T1 T2| - sqrt(r_a2^2 - r_b2^2), m."""
        g = self.gear
        return self.line_of_action_length - array_namespace(self).sqrt(g.tip_radius**2 - g.base_radius**2)

    @property
    def contact_end(self) -> Float[Array, ""]:
        """s_E = sqrt(r_a1^2 - r_b1^2), m."""
        p = self.pinion
        return array_namespace(self).sqrt(p.tip_radius**2 - p.base_radius**2)

    @property
    def contact_ratio(self) -> Float[Array, ""]:
        """epsilon_alpha = (s_E - s_A) / p_b."""
        return contact_ratio(self)

    def start_of_active_profile(self, which: str) -> Float[Array, ""]:
        """The lowest radius of `which` ("pinion" or "gear") flank that the mesh touches, m."""
        xp = array_namespace(self)
        if which == "pinion":
            return xp.sqrt(self.pinion.base_radius**2 + self.contact_start**2)
        if which == "gear":
            s2 = self.line_of_action_length - self.contact_end
            return xp.sqrt(self.gear.base_radius**2 + s2**2)
        raise ValueError(f"which must be 'pinion' or 'gear', got {which!r}")

    def contact_radius(self, s: ArrayLike, which: str) -> Float[Array, "..."]:
        """Radius on `which` gear of the contact point at distance s from T1, m."""
        xp = array_namespace(self, s)
        s = xp.asarray(s)
        if which == "pinion":
            return xp.sqrt(self.pinion.base_radius**2 + s**2)
        if which == "gear":
            return xp.sqrt(self.gear.base_radius**2 + (self.line_of_action_length - s) ** 2)
        raise ValueError(f"which must be 'pinion' or 'gear', got {which!r}")

    def single_contact_zone(self) -> tuple[Float[Array, ""], Float[Array, ""]]:
        """Pinion angles (rad, within one mesh period from the entry of a tooth) of single contact.

        With the convention of `mesh_stiffness` (pinion tooth 0 enters contact at
        theta_p = 0), a mesh period lasts 2 pi / z_p; two pairs are in contact for
        theta in [0, (eps - 1) p_b / R_b1) and one pair for the rest of the period.
        """
        p = self.pinion
        start = (self.contact_ratio - 1.0) * self.base_pitch / p.base_radius
        return start, array_namespace(self).asarray(2 * math.pi / self.pinion_teeth)


def contact_ratio(pair: GearPair) -> Float[Array, ""]:
    """Transverse contact ratio epsilon_alpha = (s_E - s_A) / p_b of a gear pair.

    epsilon_alpha = [sqrt(r_a1^2 - r_b1^2) + sqrt(r_a2^2 - r_b2^2) - a sin(alpha0)] / (pi m cos(alpha0)).
    """
    return (pair.contact_end - pair.contact_start) / pair.base_pitch
