"""The railway vehicle of paper Section 2.1: 27 rigid bodies, 81 degrees of freedom.

Bodies (index ranges of the (27, 3) coordinate array, from the table `BODY_GROUPS`; each
body has x, z, beta):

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

All forces of eqs. (1)-(10) are built from `ElementSet` (railgear_jax.vehicle._elements), one
entry of `LINEAR_ELEMENTS` per element type, with lever
arms from the nominal geometry (heights above rail, Table 1's longitudinal distances), so
that action equals reaction and moments come from geometry (docs/design.md sec. 5).
"""

from __future__ import annotations

import dataclasses
import difflib
import math
from collections.abc import Callable, Mapping
from typing import Any, NamedTuple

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


class BodyGroup(NamedTuple):
    """A group of identical bodies: name, how many, the Vehicle fields of their mass (kg)
    and pitch inertia (kg m^2), and the physical bodies each stands for (2: left and right)."""

    name: str
    count: int
    mass: str
    inertia: str
    multiplicity: float = 1.0


#: The bodies, in the order of the (N_BODIES, 3) coordinate array. Adding a body is one
#: entry here (its elements go in `LINEAR_ELEMENTS`, its forces in `NONLINEAR_FORCES`).
BODY_GROUPS: tuple[BodyGroup, ...] = (
    BodyGroup("car_body", 1, "car_mass", "car_inertia"),
    BodyGroup("bogie", 2, "bogie_mass", "bogie_inertia"),
    BodyGroup("axlebox", N_WHEELSETS, "axlebox_mass", "axlebox_inertia", 2.0),
    BodyGroup("wheelset", N_WHEELSETS, "wheelset_mass", "wheelset_inertia"),
    BodyGroup("pinion", N_WHEELSETS, "pinion_mass", "pinion_inertia"),
    BodyGroup("gearbox", N_WHEELSETS, "gearbox_mass", "gearbox_inertia"),
    BodyGroup("rotor", N_WHEELSETS, "rotor_mass", "rotor_inertia"),
    BodyGroup("motor", N_WHEELSETS, "motor_mass", "motor_inertia"),
)


def body_index(name: str) -> np.ndarray:
    """Indices of the bodies of group `name` in the coordinate array."""
    start = 0
    for g in BODY_GROUPS:
        if g.name == name:
            return np.arange(start, start + g.count)
        start += g.count
    raise ValueError(f"unknown body group {name!r}; known: {[g.name for g in BODY_GROUPS]}")


N_BODIES = sum(g.count for g in BODY_GROUPS)
N_DOF = 3 * N_BODIES
CAR = int(body_index("car_body")[0])
BOGIE = body_index("bogie")
AXLEBOX = body_index("axlebox")
WHEELSET = body_index("wheelset")
PINION = body_index("pinion")
GEARBOX = body_index("gearbox")
ROTOR = body_index("rotor")
MOTOR = body_index("motor")
BODY_NAMES = [g.name if g.count == 1 else f"{g.name}_{i + 1}" for g in BODY_GROUPS for i in range(g.count)]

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

    # built per instance: a default instance at import would start JAX's backend, after which
    # jax_num_cpu_devices can no longer be set
    gear: GearPair = eqx.field(default_factory=GearPair)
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
        if not isinstance(self.gear, GearPair):
            raise TypeError(f"Vehicle.gear must be a railgear_jax.GearPair, got {type(self.gear).__name__}")
        with jax.ensure_compile_time_eval():
            for f in dataclasses.fields(self):
                if f.name != "gear":
                    _check_real(f"Vehicle.{f.name}", getattr(self, f.name))
            for name in _POSITIVE:
                v = getattr(self, name)
                if _concrete(v) and not bool(jnp.all(jnp.asarray(v) > 0)):
                    raise ValueError(f"Vehicle.{name} must be > 0, got {v!r}")
            for name in _NON_NEGATIVE:
                v = getattr(self, name)
                if _concrete(v) and not bool(jnp.all(jnp.asarray(v) >= 0)):
                    raise ValueError(f"Vehicle.{name} must be >= 0, got {v!r}")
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
        return jnp.asarray(self.l_epkb - self.l_epka)

    @property
    def wheelset_positions(self) -> Float[Array, " 4"]:
        """Longitudinal positions of the wheelsets from the car centre, m (front first)."""
        # the sign tables in the lengths' dtype: numpy float64 would promote a float32 vehicle
        dtype = jnp.result_type(self.l_skc)
        bogie, side = jnp.asarray(BOGIE_SIDE[WHEELSET_BOGIE], dtype), jnp.asarray(WHEELSET_SIDE, dtype)
        return bogie * self.l_skc + side * self.half_wheelbase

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
        return jnp.asarray(np.concatenate([np.full(g.count, g.multiplicity) for g in BODY_GROUPS]))

    @property
    def mass_vector(self) -> Float[Array, " 81"]:
        """Diagonal of the mass matrix (body-major: m, m, I per body; axleboxes counted twice)."""
        blocks = []
        for g in BODY_GROUPS:
            m, i = jnp.asarray(getattr(self, g.mass)), jnp.asarray(getattr(self, g.inertia))
            per = g.multiplicity * jnp.stack([m, m, i]).astype(float)
            blocks.append(jnp.broadcast_to(per, (g.count, 3)))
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

    # ---- parameters by dotted path ---------------------------------------------------------
    def leaf_paths(self) -> tuple[str, ...]:
        """The dotted path of every float parameter ("kzp", "gear.face_width", ...)."""
        return tuple(_leaf_paths(self, ""))

    def replace(self, mapping: Mapping[str, Any]) -> "Vehicle":
        """A copy with the parameters at the dotted paths of `mapping` replaced (validated again).

        Example: ``vehicle.replace({"kzp": 1.2e6, "gear.face_width": 0.06})``. Values are
        floats or arrays (a leading batch axis makes a batch); static fields such as
        "gear.pinion_teeth" can be replaced too.

        Raises:
            TypeError: `mapping` is not a mapping of str paths.
            ValueError: an unknown path (the message lists the closest known ones), or a
                value the checks of `Vehicle` / `GearPair` refuse.
        """
        if not isinstance(mapping, Mapping):
            raise TypeError(f"Vehicle.replace takes a mapping {{dotted path: value}}, got {type(mapping).__name__}")
        known = set(_all_paths(self, ""))
        for path in mapping:
            if not isinstance(path, str) or path not in known:
                close = difflib.get_close_matches(str(path), sorted(known), n=5, cutoff=0.5)
                hint = f"; did you mean {close}?" if close else "; known paths: Vehicle.leaf_paths()"
                raise ValueError(f"Vehicle.replace: unknown parameter path {path!r}{hint}")
        return _replace(self, {tuple(k.split(".")): v for k, v in mapping.items()})

    # ---- elements -------------------------------------------------------------------------
    def elements(self) -> ElementSet:
        """All linear spring-damper elements of eqs. (1)-(10): one group per entry of
        `LINEAR_ELEMENTS` (90 elements for the paper's vehicle)."""
        return concatenate([g for build in LINEAR_ELEMENTS for g in build(self)])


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
        t=jnp.asarray(WHEELSET_SIDE),
        s=jnp.asarray(BOGIE_SIDE),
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
        ra = translation_row(d, g.s * v.l_skc, (g.h_c - v.secondary_top_height) * jnp.ones(2))
        rb = translation_row(d, jnp.zeros(2), (g.h_b - v.secondary_bottom_height) * jnp.ones(2))
        out.append(group(f"secondary_{d}", [CAR, CAR], BOGIE, ra, rb, k, c, 2))
    ra = translation_row("x", g.s * v.l_skc, (g.h_c - v.traction_rod_height) * jnp.ones(2))
    rb = translation_row("x", jnp.zeros(2), (g.h_b - v.traction_rod_height) * jnp.ones(2))
    out.append(group("traction_rod", [CAR, CAR], BOGIE, ra, rb, v.ktr, v.ctr, 2))
    return out


def _primary(v: "Vehicle") -> list[ElementSet]:
    """Primary suspension (eq. 1), bogie (a) - axlebox (b), outer and inner, left and right."""
    g, out = _geometry(v), []
    for which, lb, la in (("outer", v.l_epkb, v.l_epka), ("inner", v.l_ipkb, -v.l_ipka)):
        for d in ("x", "z"):
            k, c = (v.kxp, v.cxp) if d == "x" else (v.kzp, v.czp)
            ra = translation_row(d, g.t * lb, (g.h_b - v.primary_top_height) * jnp.ones(4))
            rb = translation_row(d, g.t * la, (g.r_w - v.primary_bottom_height) * jnp.ones(4))
            out.append(group(f"primary_{which}_{d}", g.bog, AXLEBOX, ra, rb, k, c, 2))
    return out


def _bearings_and_coupling(v: "Vehicle") -> list[ElementSet]:
    """Axlebox (eq. 4), pinion-side (eq. 5), gear-side (eq. 6), motor (eq. 7) bearings and the
    radial motor-pinion coupling (eq. 8a-b)."""
    g, out = _geometry(v), []
    zero4 = jnp.zeros(4)
    for d in ("x", "z"):
        r0 = translation_row(d, zero4, zero4)
        out.append(group(f"axlebox_bearing_{d}", AXLEBOX, WHEELSET, r0, r0, v.kb, v.cb, 2))
        rb = translation_row(d, -g.t * v.l_pbgh, (g.h_gh - g.h_p) * jnp.ones(4))
        out.append(group(f"pinion_bearing_{d}", PINION, GEARBOX, r0, rb, v.kb, v.cb, 2))
        # eq. 6a: beta, not beta_dot
        rb = translation_row(d, g.t * v.l_gbgh, (g.h_gh - g.r_w) * jnp.ones(4))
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
        ra = translation_row(d, -g.t * v.gearbox_suspender_lever, -v.gearbox_suspender_bottom_offset * jnp.ones(4))
        rb = translation_row(
            d,
            g.t * (g.l_w - v.l_gbgh - v.gearbox_suspender_lever),
            (g.h_b - v.gearbox_suspender_top_height) * jnp.ones(4),
        )
        out.append(group(f"gearbox_suspender_{d}", GEARBOX, g.bog, ra, rb, k, c, 1))
        # motor mounts of zero length at l_mhmh from the motor axis towards the bogie centre
        k, c = (v.kxmh, v.cxmh) if d == "x" else (v.kzmh, v.czmh)
        for which, sign in (("upper", -1.0), ("lower", 1.0)):
            h_mount = g.h_p - sign * v.motor_suspender_half_spacing
            ra = translation_row(d, -g.t * v.l_mhmh, (g.h_p - h_mount) * jnp.ones(4))
            rb = translation_row(d, g.t * (g.l_w - g.L - v.l_mhmh), (g.h_b - h_mount) * jnp.ones(4))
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


def _is_module(x) -> bool:
    return isinstance(x, eqx.Module)


def _all_paths(obj, prefix: str):
    """Dotted paths of every dataclass field (static ones included), recursing into Modules."""
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        path = prefix + f.name
        if _is_module(value):
            yield from _all_paths(value, path + ".")
        else:
            yield path


def _leaf_paths(obj, prefix: str):
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        if _is_module(value):
            yield from _leaf_paths(value, prefix + f.name + ".")
        elif not f.metadata.get("static", False):
            yield prefix + f.name


def _replace(obj, updates: dict[tuple[str, ...], Any]):
    here = {k[0]: v for k, v in updates.items() if len(k) == 1}
    for name in {k[0] for k in updates if len(k) > 1}:
        sub = {k[1:]: v for k, v in updates.items() if len(k) > 1 and k[0] == name}
        here[name] = _replace(getattr(obj, name), sub)
    return dataclasses.replace(obj, **here)


def _check_real(name: str, v) -> None:
    """A real number or array of them, finite where concrete (heights and phases included)."""
    if isinstance(v, (bool, str, bytes)) or v is None:
        raise TypeError(f"{name} must be a float or an array of floats, got {v!r} ({type(v).__name__})")
    if not isinstance(v, jax.core.Tracer):
        kind = np.asarray(v).dtype.kind if not isinstance(v, jax.Array) else np.dtype(v.dtype).kind
        if kind not in "iuf":
            raise TypeError(f"{name} must be a float or an array of floats, got {v!r}")
        if not bool(jnp.all(jnp.isfinite(jnp.asarray(v)))):
            raise ValueError(f"{name} must be finite, got {v!r}")


def mesh_frequency(vehicle: Vehicle, speed) -> float | Array:
    """Mesh frequency f_m = z_g v / (2 pi r_w), Hz, at vehicle speed `speed` (m/s)."""
    return vehicle.gear.gear_teeth * speed / (2.0 * math.pi * vehicle.wheel_radius)


def check_vehicle(vehicle: Vehicle) -> None:
    """Raise ValueError for unphysical parameters (runs the eager checks again)."""
    vehicle.__check_init__()


__all__ = ["Vehicle", "GRAVITY", "N_DOF", "N_BODIES", "BODY_NAMES", "BODY_GROUPS", "BodyGroup", "LINEAR_ELEMENTS", "mesh_frequency", "body_index"]
