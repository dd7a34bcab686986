"""The railway vehicle of paper Section 2.1 (27 rigid bodies, 81 degrees of freedom): its
parameters, their checks and the quantities derived from them.

The bodies and coordinates are laid out in `railgear_jax.vehicle._bodies`; the linear
elements of eqs. (1)-(10) are built by `railgear_jax.vehicle._linear_elements`.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
from collections.abc import Mapping
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from .._assumptions import ASSUMPTIONS
from . import _linear_elements
from ._bodies import BODY_GROUPS, BOGIE_SIDE, N_BODIES, PINION, ROTOR, WHEELSET, WHEELSET_BOGIE, WHEELSET_SIDE
from ._elements import ElementSet, concatenate
from ._parameters import _all_paths, _check_real, _leaf_paths, _replace
from ..gear._geometry import GearPair, _concrete, array_namespace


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
                if _concrete(v) and not bool(np.all(np.asarray(v) > 0)):
                    raise ValueError(f"Vehicle.{name} must be > 0, got {v!r}")
            for name in _NON_NEGATIVE:
                v = getattr(self, name)
                if _concrete(v) and not bool(np.all(np.asarray(v) >= 0)):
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
        return array_namespace(self).asarray(self.l_epkb - self.l_epka)

    @property
    def wheelset_positions(self) -> Float[Array, " 4"]:
        """Longitudinal positions of the wheelsets from the car centre, m (front first)."""
        # the sign tables in the lengths' dtype: numpy float64 would promote a float32 vehicle
        xp = array_namespace(self)
        dtype = jnp.result_type(self.l_skc)
        bogie, side = xp.asarray(BOGIE_SIDE[WHEELSET_BOGIE], dtype), xp.asarray(WHEELSET_SIDE, dtype)
        return bogie * self.l_skc + side * self.half_wheelbase

    @property
    def drive_horizontal(self) -> Float[Array, ""]:
        """Horizontal axle-pinion distance l_pbgh + l_gbgh, m."""
        return array_namespace(self).asarray(self.l_pbgh + self.l_gbgh, dtype=float)

    @property
    def drive_rise(self) -> Float[Array, ""]:
        """Height of the pinion axis above the axle, m.

        Table 1's l_pbgh + l_gbgh (0.361 m) is shorter than the gear pair's centre distance
        (0.3875 m): the centre line rises about 21 deg from the axle to the pinion.
        """
        a = self.gear.centre_distance
        return array_namespace(self).sqrt(a * a - self.drive_horizontal**2)

    @property
    def multiplicity(self) -> Float[Array, " 27"]:
        """Physical bodies per modelled body (2 for the axleboxes, left and right)."""
        return array_namespace(self).asarray(np.concatenate([np.full(g.count, g.multiplicity) for g in BODY_GROUPS]))

    @property
    def mass_vector(self) -> Float[Array, " 81"]:
        """Diagonal of the mass matrix (body-major: m, m, I per body; axleboxes counted twice)."""
        xp = array_namespace(self)
        blocks = []
        for g in BODY_GROUPS:
            m, i = xp.asarray(getattr(self, g.mass)), xp.asarray(getattr(self, g.inertia))
            per = g.multiplicity * xp.stack([m, m, i]).astype(float)
            blocks.append(xp.broadcast_to(per, (g.count, 3)))
        return xp.concatenate(blocks, axis=0).reshape(-1)

    @property
    def total_mass(self) -> Float[Array, ""]:
        """Sum of all masses, kg (both axleboxes of each wheelset)."""
        return array_namespace(self).sum(self.mass_vector.reshape(N_BODIES, 3)[:, 0])

    @property
    def rolling_rates(self) -> Float[Array, " 81"]:
        """d(nominal angle)/ds per coordinate: 1/r_w for wheelsets, -z_g/(z_p r_w) for pinions and rotors.

        The pinion turns the other way (external mesh); the rotor is coaxial with it.
        """
        return (_WHEELSET_PITCH - self.ratio * _DRIVE_PITCH) / array_namespace(self).asarray(self.wheel_radius, dtype=float)

    @property
    def rotating_equivalent_mass(self) -> Float[Array, ""]:
        """Sum I rho^2 over the rolling parts, kg: the rotating-inertia equivalent mass."""
        i = self.mass_vector * self.rolling_rates**2
        return array_namespace(self).sum(i)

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
        xp = array_namespace(self)
        a0 = xp.asarray(self.gear.pressure_angle, dtype=float)
        side = np.asarray(WHEELSET_SIDE)
        phi = xp.arctan2(-self.drive_rise * np.ones(4), -side * self.drive_horizontal)
        nx0, nz0 = -xp.sin(a0), xp.cos(a0)
        return xp.stack([nx0 * xp.cos(phi) - nz0 * xp.sin(phi), nx0 * xp.sin(phi) + nz0 * xp.cos(phi)], axis=-1)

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

    @classmethod
    def calibrated_to_paper(cls) -> "Vehicle":
        """`Vehicle()` with the assumptions fitted to the paper's Fig. 8 / Fig. 10 sizes (a named
        alternative; the defaults stay the documented ones). The values, how they were obtained
        and the loss reached are in one table: `railgear_jax.study.findings.CALIBRATED`."""
        from .._calibrated import calibrated_vehicle

        return calibrated_vehicle(cls())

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
        # read from its module at each call, so that an entry added to the table takes effect
        return concatenate([g for build in _linear_elements.LINEAR_ELEMENTS for g in build(self)])


def _pitch_selection(bodies) -> np.ndarray:
    """(81,) 1 at the pitch coordinate of each of `bodies`, 0 elsewhere."""
    r = np.zeros((N_BODIES, 3))
    r[bodies, 2] = 1.0
    return r.reshape(-1)


_WHEELSET_PITCH = _pitch_selection(WHEELSET)
_DRIVE_PITCH = _pitch_selection(np.concatenate([np.atleast_1d(PINION), np.atleast_1d(ROTOR)]))


def mesh_frequency(vehicle: Vehicle, speed) -> float | Array:
    """Mesh frequency f_m = z_g v / (2 pi r_w), Hz, at vehicle speed `speed` (m/s)."""
    return vehicle.gear.gear_teeth * speed / (2.0 * math.pi * vehicle.wheel_radius)


def check_vehicle(vehicle: Vehicle) -> None:
    """Raise ValueError for unphysical parameters (runs the eager checks again)."""
    vehicle.__check_init__()
