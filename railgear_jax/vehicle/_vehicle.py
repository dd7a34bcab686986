"""The railway vehicle of paper Section 2.1: 27 rigid bodies, 81 degrees of freedom.

Bodies (index ranges of the (27, 3) coordinate array; each body has x, z, beta):

    0       car body
    1-2     bogie frames (front, rear)
    3-6     axleboxes (one per wheelset; each stands for the left and right box: mass x 2)
    7-10    wheelsets (with the gear wheel)
    11-14   pinions
    15-18   gearbox housings
    19-22   motor rotors
    23-26   motor housings

Wheelset i (0..3) sits on bogie i // 2, in front of the bogie centre when i is even. Every
gearbox has its pinion and motor towards the bogie centre, so neighbouring drives are
mirrored (the paper's (-1)^i factors in eqs. 1, 5, 6, 9, 10, 14c-16c).

All forces of eqs. (1)-(10) are built from `ElementSet` (railgear_jax._elements), with lever
arms from the nominal geometry (heights above rail, Table 1's longitudinal distances), so
that action equals reaction and moments come from geometry (DESIGN.md sec. 5).
"""

from __future__ import annotations

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from .._assumptions import ASSUMPTIONS
from ._elements import ElementSet, concatenate, group, torsion_row, translation_row
from ..gear._geometry import GearPair, _concrete

GRAVITY = 9.81
N_WHEELSETS = 4
N_BODIES = 27
N_DOF = 3 * N_BODIES

CAR = 0
BOGIE = np.array([1, 2])
AXLEBOX = np.arange(3, 7)
WHEELSET = np.arange(7, 11)
PINION = np.arange(11, 15)
GEARBOX = np.arange(15, 19)
ROTOR = np.arange(19, 23)
MOTOR = np.arange(23, 27)
BODY_NAMES = (
    ["car_body", "bogie_1", "bogie_2"]
    + [f"{kind}_{i + 1}" for kind in ("axlebox", "wheelset", "pinion", "gearbox", "rotor", "motor") for i in range(4)]
)

# Wheelset -> its bogie, and its side of the bogie (+1 front, -1 rear).
WHEELSET_BOGIE = np.array([0, 0, 1, 1])
WHEELSET_SIDE = np.array([1.0, -1.0, 1.0, -1.0])
BOGIE_SIDE = np.array([1.0, -1.0])


def _a(name: str) -> float:
    return ASSUMPTIONS[name].value


_POSITIVE = (
    "car_mass car_inertia bogie_mass bogie_inertia axlebox_mass axlebox_inertia wheelset_mass "
    "wheelset_inertia pinion_mass pinion_inertia gearbox_mass gearbox_inertia rotor_mass rotor_inertia "
    "motor_mass motor_inertia kxp kzp kxs kzs ktr kb kxgh kzgh kxmh kzmh kmp kc wheel_radius hertz_constant "
    "l_skc l_epkb l_ipkb l_epka l_ipka l_pbgh l_gbgh l_mhmh motor_max_torque motor_max_power"
).split()
_NON_NEGATIVE = (
    "cxp czp cxs czs ctr cb cxgh czgh cxmh czmh cmp cc mesh_damping_ratio eccentricity_error "
    "manufacturing_error adhesion_a adhesion_b adhesion_c adhesion_d davis_a davis_b davis_c"
).split()


class Vehicle(eqx.Module):
    """Parameters of the planar vehicle with its traction drives (paper Table 1, Table 2).

    `Vehicle()` is the paper's vehicle with the documented assumptions of
    `railgear_jax.ASSUMPTIONS` for everything Table 1 omits. Every number is an array leaf
    (sweep it with vmap, differentiate with grad); SI units throughout. Stiffness and
    damping values are per element (per spring, per bearing); the planar model counts the
    left and right elements (`Vehicle.elements`).

    Attributes (Table 1 symbol in brackets):
        car_mass, car_inertia [M_c, I_c], bogie_* [M_b, I_b], axlebox_* [M_a, I_a] (one box),
        wheelset_* [M_w, I_w], pinion_* [M_p, I_p], gearbox_* [M_gh, I_gh], rotor_* [M_mr, I_mr],
        motor_* [M_mh, I_mh]: kg, kg m^2.
        kxp, kzp, cxp, czp: primary suspension, per spring (outer and inner alike).
        kxs, kzs, cxs, czs: secondary suspension, per spring.
        ktr, ctr: traction rod (eq. 3).
        kb, cb: all bearings (axlebox, pinion side, gear side, motor) [K_b, C_b].
        kxgh, kzgh, cxgh, czgh: gearbox suspender (eq. 9).
        kxmh, kzmh, cxmh, czmh: motor suspenders, upper and lower alike (eq. 10).
        kmp, cmp, kc, cc: motor-pinion coupling, radial and torsional (eq. 8).
        l_*: Table 1's longitudinal distances, m. Heights (*_height): above rail, m.
        wheel_radius [r_w], hertz_constant [G, eq. 19].
        adhesion_a..d: eq. (21) with v_slip in m/s.
        gear: the `GearPair` (tooth counts, base radii, pressure angle).
        mesh_damping_ratio: zeta, c_m = 2 zeta sqrt(k_mean m_e) (eq. 23).
        eccentricity_error, manufacturing_error, eccentricity_phase, manufacturing_phase:
            A_l, A_s (m), phi_s, phi_m (rad) of eq. (25).
        motor_max_torque, motor_max_power: the torque-speed curve (Fig. 7), per motor.
        davis_a, davis_b, davis_c: running resistance on the car body, N, N s/m, N s^2/m^2.
    """

    car_mass: float | Array = 35400.0
    car_inertia: float | Array = 1970300.0
    bogie_mass: float | Array = 3188.0
    bogie_inertia: float | Array = 2710.0
    axlebox_mass: float | Array = 85.0
    axlebox_inertia: float | Array = 2.45
    wheelset_mass: float | Array = 1024.0
    wheelset_inertia: float | Array = 78.0
    pinion_mass: float | Array = 5.15
    pinion_inertia: float | Array = 0.007
    gearbox_mass: float | Array = 149.75
    gearbox_inertia: float | Array = 10.45
    rotor_mass: float | Array = 178.36
    rotor_inertia: float | Array = 1.9
    motor_mass: float | Array = 422.82
    motor_inertia: float | Array = 24.7

    kxp: float | Array = _a("primary_longitudinal_stiffness")
    kzp: float | Array = _a("primary_vertical_stiffness")
    cxp: float | Array = 1.25e3
    czp: float | Array = 2.0e3
    kxs: float | Array = 4.41e5
    kzs: float | Array = 2.06e5
    cxs: float | Array = 2.5e3
    czs: float | Array = 6.0e4
    ktr: float | Array = _a("traction_rod_stiffness")
    ctr: float | Array = _a("traction_rod_damping")
    kb: float | Array = 1.0e8
    cb: float | Array = 1.0e3
    kxgh: float | Array = _a("gearbox_suspender_longitudinal_stiffness")
    kzgh: float | Array = 5.0e6
    cxgh: float | Array = _a("gearbox_suspender_damping")
    czgh: float | Array = _a("gearbox_suspender_damping")
    kxmh: float | Array = 1.0e9
    kzmh: float | Array = 1.0e9
    cxmh: float | Array = 1.0e3
    czmh: float | Array = 1.0e3
    kmp: float | Array = _a("coupling_radial_stiffness")
    cmp: float | Array = _a("coupling_radial_damping")
    kc: float | Array = _a("coupling_torsional_stiffness")
    cc: float | Array = _a("coupling_torsional_damping")

    l_skc: float | Array = 6.3
    l_epkb: float | Array = 1.375
    l_ipkb: float | Array = 0.825
    l_epka: float | Array = 0.275
    l_ipka: float | Array = 0.275
    l_pbgh: float | Array = 0.178
    l_gbgh: float | Array = 0.183
    l_mhmh: float | Array = 0.329
    car_cg_height: float | Array = _a("car_body_cg_height")
    secondary_top_height: float | Array = _a("secondary_top_height")
    secondary_bottom_height: float | Array = _a("secondary_bottom_height")
    bogie_cg_height: float | Array = _a("bogie_cg_height")
    traction_rod_height: float | Array = _a("traction_rod_height")
    primary_top_height: float | Array = _a("primary_top_height")
    primary_bottom_height: float | Array = _a("primary_bottom_height")
    gearbox_suspender_lever: float | Array = _a("gearbox_suspender_lever")
    gearbox_suspender_bottom_offset: float | Array = _a("gearbox_suspender_bottom_offset")
    gearbox_suspender_top_height: float | Array = _a("gearbox_suspender_top_height")
    motor_suspender_half_spacing: float | Array = _a("motor_suspender_half_spacing")

    wheel_radius: float | Array = _a("wheel_radius")
    hertz_constant: float | Array = _a("hertz_constant")
    adhesion_a: float | Array = _a("adhesion_a")
    adhesion_b: float | Array = _a("adhesion_b")
    adhesion_c: float | Array = _a("adhesion_c")
    adhesion_d: float | Array = _a("adhesion_d")

    gear: GearPair = GearPair()
    mesh_damping_ratio: float | Array = _a("mesh_damping_ratio")
    eccentricity_error: float | Array = _a("eccentricity_error")
    manufacturing_error: float | Array = _a("manufacturing_error")
    eccentricity_phase: float | Array = 0.0
    manufacturing_phase: float | Array = 0.0

    motor_max_torque: float | Array = _a("motor_max_torque")
    motor_max_power: float | Array = _a("motor_max_power")
    davis_a: float | Array = _a("davis_a")
    davis_b: float | Array = _a("davis_b")
    davis_c: float | Array = _a("davis_c")

    def __check_init__(self):
        with jax.ensure_compile_time_eval():
            for name in _POSITIVE:
                v = getattr(self, name)
                if _concrete(v) and not bool(jnp.all(jnp.asarray(v) > 0)):
                    raise ValueError(f"Vehicle.{name} must be > 0, got {v!r}")
            for name in _NON_NEGATIVE:
                v = getattr(self, name)
                if _concrete(v) and not bool(jnp.all(jnp.asarray(v) >= 0)):
                    raise ValueError(f"Vehicle.{name} must be >= 0, got {v!r}")
            for name in _POSITIVE + _NON_NEGATIVE:
                v = getattr(self, name)
                if _concrete(v) and not bool(jnp.all(jnp.isfinite(jnp.asarray(v)))):
                    raise ValueError(f"Vehicle.{name} must be finite, got {v!r}")
            if _concrete(self.l_pbgh, self.l_gbgh) and float(self.l_pbgh + self.l_gbgh) >= float(
                self.gear.centre_distance
            ):
                raise ValueError(
                    "l_pbgh + l_gbgh (horizontal pinion-axle distance) must be shorter than the gear "
                    f"pair's centre distance {float(self.gear.centre_distance):.4f} m"
                )

    # ---- derived quantities -------------------------------------------------------------
    @property
    def ratio(self) -> float:
        """z_g / z_p: pinion (and rotor) turns per wheel turn."""
        return self.gear.gear_teeth / self.gear.pinion_teeth

    @property
    def half_wheelbase(self) -> Float[Array, ""]:
        """Axle to bogie centre, m: l_epkb - l_epka (= l_ipkb + l_ipka = 1.1 m by Table 1)."""
        return jnp.asarray(self.l_epkb - self.l_epka, dtype=float)

    @property
    def wheelset_positions(self) -> Float[Array, " 4"]:
        """Longitudinal positions of the wheelsets from the car centre, m (front first)."""
        return BOGIE_SIDE[WHEELSET_BOGIE] * self.l_skc + WHEELSET_SIDE * self.half_wheelbase

    @property
    def drive_horizontal(self) -> Float[Array, ""]:
        """Horizontal axle-pinion distance l_pbgh + l_gbgh, m."""
        return jnp.asarray(self.l_pbgh + self.l_gbgh, dtype=float)

    @property
    def drive_rise(self) -> Float[Array, ""]:
        """Height of the pinion axis above the axle, m.

        Table 1's l_pbgh + l_gbgh (0.361 m) is shorter than the gear pair's centre distance
        (0.3875 m): the centre line rises about 21 deg from the axle to the pinion.
        """
        a = self.gear.centre_distance
        return jnp.sqrt(a * a - self.drive_horizontal**2)

    @property
    def multiplicity(self) -> Float[Array, " 27"]:
        """Physical bodies per modelled body (2 for the axleboxes, left and right)."""
        m = np.ones(N_BODIES)
        m[AXLEBOX] = 2.0
        return jnp.asarray(m)

    @property
    def mass_vector(self) -> Float[Array, " 81"]:
        """Diagonal of the mass matrix (body-major: m, m, I per body; axleboxes counted twice)."""
        per = lambda m, i: jnp.stack([m, m, i]).astype(float)  # noqa: E731
        blocks = [per(jnp.asarray(self.car_mass), jnp.asarray(self.car_inertia))[None]]
        blocks.append(jnp.broadcast_to(per(jnp.asarray(self.bogie_mass), jnp.asarray(self.bogie_inertia)), (2, 3)))
        for m, i, mult in (
            (self.axlebox_mass, self.axlebox_inertia, 2.0),
            (self.wheelset_mass, self.wheelset_inertia, 1.0),
            (self.pinion_mass, self.pinion_inertia, 1.0),
            (self.gearbox_mass, self.gearbox_inertia, 1.0),
            (self.rotor_mass, self.rotor_inertia, 1.0),
            (self.motor_mass, self.motor_inertia, 1.0),
        ):
            blocks.append(jnp.broadcast_to(mult * per(jnp.asarray(m), jnp.asarray(i)), (4, 3)))
        return jnp.concatenate(blocks, axis=0).reshape(-1)

    @property
    def total_mass(self) -> Float[Array, ""]:
        """Sum of all masses, kg (both axleboxes of each wheelset)."""
        return jnp.sum(self.mass_vector.reshape(N_BODIES, 3)[:, 0])

    @property
    def rolling_rates(self) -> Float[Array, " 81"]:
        """d(nominal angle)/ds per coordinate: 1/r_w for wheelsets, -z_g/(z_p r_w) for pinions and rotors.

        The pinion turns the other way (external mesh); the rotor is coaxial with it.
        """
        r = jnp.zeros((N_BODIES, 3))
        r = r.at[WHEELSET, 2].set(1.0 / self.wheel_radius)
        r = r.at[PINION, 2].set(-self.ratio / self.wheel_radius)
        r = r.at[ROTOR, 2].set(-self.ratio / self.wheel_radius)
        return r.reshape(-1)

    @property
    def rotating_equivalent_mass(self) -> Float[Array, ""]:
        """Sum I rho^2 over the rolling parts, kg: the rotating-inertia equivalent mass."""
        i = self.mass_vector * self.rolling_rates**2
        return jnp.sum(i)

    @property
    def mesh_normals(self) -> Float[Array, "4 2"]:
        """(x, z) unit vector of the mesh force on the gear wheel, per wheelset.

        Consistent derivation (replaces the (-1)^i of eq. 24a): with the pinion centre at
        angle phi from the gear centre, d = a (cos phi, sin phi) in (x, z), and the pinion
        driving the wheel forwards, the loaded line of action is n = R(phi) (-sin a0, cos a0),
        R the rotation of the module docstring of _elements. The rotation terms of the DTE
        are then the same for every wheelset (-r_bp beta_p - r_bg beta_w): neighbouring
        gearboxes are mirror images, so their tooth forces point differently.
        """
        a0 = jnp.asarray(self.gear.pressure_angle, dtype=float)
        side = jnp.asarray(WHEELSET_SIDE)
        phi = jnp.arctan2(-self.drive_rise * jnp.ones(4), -side * self.drive_horizontal)
        nx0, nz0 = -jnp.sin(a0), jnp.cos(a0)
        return jnp.stack([nx0 * jnp.cos(phi) - nz0 * jnp.sin(phi), nx0 * jnp.sin(phi) + nz0 * jnp.cos(phi)], axis=-1)

    def mesh_equivalent_mass(self) -> Float[Array, ""]:
        """m_e of the mesh: 1/m_e = 1/m_p + r_bp^2/I_p + 1/M_w + r_bg^2/I_w, kg."""
        rbp, rbg = self.gear.pinion.base_radius, self.gear.gear.base_radius
        return 1.0 / (1.0 / self.pinion_mass + rbp**2 / self.pinion_inertia + 1.0 / self.wheelset_mass + rbg**2 / self.wheelset_inertia)

    def without_damping(self) -> "Vehicle":
        """The same vehicle with every damper (and the mesh damping) set to zero."""
        names = "cxp czp cxs czs ctr cb cxgh czgh cxmh czmh cmp cc mesh_damping_ratio".split()
        return eqx.tree_at(lambda v: [getattr(v, n) for n in names], self, [0.0] * len(names))

    def without_adhesion(self) -> "Vehicle":
        """mu = 0: the wheels roll without longitudinal contact force."""
        return eqx.tree_at(lambda v: (v.adhesion_c, v.adhesion_d), self, (0.0, 0.0))

    def without_transmission_error(self) -> "Vehicle":
        return eqx.tree_at(lambda v: (v.eccentricity_error, v.manufacturing_error), self, (0.0, 0.0))

    def without_resistance(self) -> "Vehicle":
        return eqx.tree_at(lambda v: (v.davis_a, v.davis_b, v.davis_c), self, (0.0, 0.0, 0.0))

    # ---- elements -------------------------------------------------------------------------
    def elements(self) -> ElementSet:
        """All linear spring-damper elements of eqs. (1)-(10), 90 of them.

        Lever arms (l_x forward, l_z downward, from each body's centre of mass) follow from
        the nominal geometry: x-springs act at their own heights on each body (the paper's
        H_*), z-springs at their longitudinal offsets (the paper's l_*).
        """
        w = np.arange(4)
        bog = 1 + WHEELSET_BOGIE
        t = jnp.asarray(WHEELSET_SIDE)
        s = jnp.asarray(BOGIE_SIDE)
        h_c, h_b, r_w = self.car_cg_height, self.bogie_cg_height, self.wheel_radius
        L, rise = self.drive_horizontal, self.drive_rise
        h_p = r_w + rise  # pinion, rotor and motor housing axis
        h_gh = r_w + rise * self.l_gbgh / L  # gearbox housing centre on the centre line
        l_w = self.half_wheelbase
        g = []
        # secondary suspension (eq. 2), car (a) - bogie (b), two per bogie
        for d in ("x", "z"):
            k, c = (self.kxs, self.cxs) if d == "x" else (self.kzs, self.czs)
            ra = translation_row(d, s * self.l_skc, (h_c - self.secondary_top_height) * jnp.ones(2))
            rb = translation_row(d, jnp.zeros(2), (h_b - self.secondary_bottom_height) * jnp.ones(2))
            g.append(group(f"secondary_{d}", [CAR, CAR], [1, 2], ra, rb, k, c, 2))
        # traction rods (eq. 3): x only, two per bogie
        ra = translation_row("x", s * self.l_skc, (h_c - self.traction_rod_height) * jnp.ones(2))
        rb = translation_row("x", jnp.zeros(2), (h_b - self.traction_rod_height) * jnp.ones(2))
        g.append(group("traction_rod", [CAR, CAR], [1, 2], ra, rb, self.ktr, self.ctr, 2))
        # primary suspension (eq. 1), bogie (a) - axlebox (b), outer and inner, left and right
        for which, lb, la in (("outer", self.l_epkb, self.l_epka), ("inner", self.l_ipkb, -self.l_ipka)):
            for d in ("x", "z"):
                k, c = (self.kxp, self.cxp) if d == "x" else (self.kzp, self.czp)
                ra = translation_row(d, t * lb, (h_b - self.primary_top_height) * jnp.ones(4))
                rb = translation_row(d, t * la, (r_w - self.primary_bottom_height) * jnp.ones(4))
                g.append(group(f"primary_{which}_{d}", bog, AXLEBOX, ra, rb, k, c, 2))
        zero4 = jnp.zeros(4)
        for d in ("x", "z"):
            # axlebox bearings (eq. 4), axlebox - wheelset, left and right
            r0 = translation_row(d, zero4, zero4)
            g.append(group(f"axlebox_bearing_{d}", AXLEBOX, WHEELSET, r0, r0, self.kb, self.cb, 2))
            # pinion-side bearings (eq. 5), pinion - housing
            rb = translation_row(d, -t * self.l_pbgh, (h_gh - h_p) * jnp.ones(4))
            g.append(group(f"pinion_bearing_{d}", PINION, GEARBOX, r0, rb, self.kb, self.cb, 2))
            # gear-side bearings (eq. 6), wheelset - housing (eq. 6a: beta, not beta_dot)
            rb = translation_row(d, t * self.l_gbgh, (h_gh - r_w) * jnp.ones(4))
            g.append(group(f"gear_bearing_{d}", WHEELSET, GEARBOX, r0, rb, self.kb, self.cb, 2))
            # motor bearings (eq. 7), rotor - motor housing (coaxial)
            g.append(group(f"motor_bearing_{d}", ROTOR, MOTOR, r0, r0, self.kb, self.cb, 2))
            # motor-pinion coupling, radial (eq. 8a-b), rotor - pinion (coaxial)
            g.append(group(f"coupling_{d}", ROTOR, PINION, r0, r0, self.kmp, self.cmp, 1))
            # gearbox suspender (eq. 9), housing - bogie: a link at the pinion end
            k, c = (self.kxgh, self.cxgh) if d == "x" else (self.kzgh, self.czgh)
            ra = translation_row(d, -t * self.gearbox_suspender_lever, -self.gearbox_suspender_bottom_offset * jnp.ones(4))
            rb = translation_row(
                d,
                t * (l_w - self.l_gbgh - self.gearbox_suspender_lever),
                (h_b - self.gearbox_suspender_top_height) * jnp.ones(4),
            )
            g.append(group(f"gearbox_suspender_{d}", GEARBOX, bog, ra, rb, k, c, 1))
            # motor suspenders (eq. 10 a-d, upper and lower), motor housing - bogie, mounts
            # of zero length at l_mhmh from the motor axis towards the bogie centre
            k, c = (self.kxmh, self.cxmh) if d == "x" else (self.kzmh, self.czmh)
            for which, sign in (("upper", -1.0), ("lower", 1.0)):
                h_mount = h_p - sign * self.motor_suspender_half_spacing
                ra = translation_row(d, -t * self.l_mhmh, (h_p - h_mount) * jnp.ones(4))
                rb = translation_row(d, t * (l_w - L - self.l_mhmh), (h_b - h_mount) * jnp.ones(4))
                g.append(group(f"motor_suspender_{which}_{d}", MOTOR, bog, ra, rb, k, c, 2))
        # motor-pinion coupling, torsion (eq. 8c): T_mp = K_c (beta_mr - beta_p)
        g.append(group("coupling_torsion", ROTOR, PINION, torsion_row((4,)), torsion_row((4,)), self.kc, self.cc, 1))
        del w
        return concatenate(g)


def check_vehicle(vehicle: Vehicle) -> None:
    """Raise ValueError for unphysical parameters (runs the eager checks again)."""
    vehicle.__check_init__()


__all__ = ["Vehicle", "GRAVITY", "N_DOF", "N_BODIES", "BODY_NAMES"]
_ = math
