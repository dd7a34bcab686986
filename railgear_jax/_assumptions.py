"""Every parameter the paper does not give, in one place, with its source or rationale.

The paper (Tables 1 and 2) gives masses, inertias, most stiffnesses and the gear's
tooth numbers, module, pressure angle and material. Everything else used by default is
listed here. Values are SI. Other modules take their defaults from `ASSUMPTIONS`, so that
this table is the single source of truth; `railgear_jax.assumptions_table()` prints it.
"""

from __future__ import annotations

import dataclasses


@dataclasses.dataclass(frozen=True)
class Assumption:
    """One documented default that the paper does not give.

    Attributes:
        value: the value in SI units.
        unit: the SI unit of `value`.
        rationale: where it comes from, or why it is reasonable.
    """

    value: float
    unit: str
    rationale: str


ASSUMPTIONS: dict[str, Assumption] = {
    # ---- gear pair (TVMS) -------------------------------------------------------------
    "face_width": Assumption(
        0.070, "m", "Not in the paper; typical metro traction gear (docs/design.md sec. 9)."
    ),
    "pinion_bore_radius": Assumption(
        0.035, "m", "Bore diameter 70 mm (docs/design.md sec. 9); enters Sainsot's fillet-foundation term."
    ),
    "gear_bore_radius": Assumption(
        0.100, "m", "Bore diameter 200 mm (docs/design.md sec. 9); enters Sainsot's fillet-foundation term."
    ),
    "addendum_coefficient": Assumption(
        1.0, "-", "Standard basic rack, ISO 53 profile A: addendum 1 m."
    ),
    "dedendum_coefficient": Assumption(
        1.25, "-", "Standard basic rack, ISO 53 profile A: dedendum 1.25 m."
    ),
    "rack_tip_radius_coefficient": Assumption(
        0.38, "-", "Standard basic rack, ISO 53 profile A: tip radius 0.38 m; fixes the form circle."
    ),
    "spall_edge_width": Assumption(
        2.0e-4,
        "m",
        "Width of the smooth step over which the Hertzian contact-length loss switches on "
        "at a spall edge. Of the order of the Hertz half-width under the rated load "
        "(about 0.2 mm for 900 N m on the 22-tooth pinion), so the contact line really "
        "does leave the spall over this distance; it keeps d(TVMS)/d(size, position) non-zero.",
    ),
}


def assumptions_table() -> str:
    """The assumptions as a Markdown table (name, value, unit, rationale)."""
    rows = ["| name | value | unit | rationale |", "| --- | --- | --- | --- |"]
    for name, a in ASSUMPTIONS.items():
        rows.append(f"| {name} | {a.value:g} | {a.unit} | {a.rationale} |")
    return "\n".join(rows)


# ---- vehicle (railgear_jax.vehicle._vehicle) -------------------------------------------
# Appended with ASSUMPTIONS.update so the entries above stay untouched. Heights are above
# the top of the rail for the nominal (static, undeformed) geometry; the lever arms H_* of
# eqs. (1)-(18) follow from them (railgear_jax.vehicle._linear_elements).
ASSUMPTIONS.update(
    {
        "wheel_radius": Assumption(0.42, "m", "r_w: 840 mm new metro wheel (docs/design.md sec. 9)."),
        "hertz_constant": Assumption(
            3.86e-8 * 0.42**-0.115,
            "m/N^(2/3)",
            "G of eq. (19) for a worn-profile tread, G = 3.86e-8 r_w^-0.115 (Zhai); gives a static "
            "deflection of about 0.066 mm and about 1.4e9 N/m contact stiffness per wheel.",
        ),
        "primary_vertical_stiffness": Assumption(
            1.2e6, "N/m", "K_zp per spring (outer and inner each); metro motor-car range (docs/design.md sec. 9). "
            "Bogie bounce about 8.7 Hz, static deflection about 21 mm."
        ),
        "primary_longitudinal_stiffness": Assumption(
            1.0e7, "N/m", "K_xp per spring; metro motor-car range (docs/design.md sec. 9)."
        ),
        "traction_rod_stiffness": Assumption(1.0e7, "N/m", "K_tr of eq. (3), per rod, two rods per bogie as in (11a)."),
        "traction_rod_damping": Assumption(0.0, "N s/m", "Eq. (3) has no damping term; kept at zero."),
        "gearbox_suspender_longitudinal_stiffness": Assumption(
            1.0e6, "N/m", "K_xgh: a vertical link with rubber bushes is soft along x (Table 1 gives K_zgh only)."
        ),
        "gearbox_suspender_damping": Assumption(
            1.0e3, "N s/m", "C_xgh and C_zgh: Table 1 lists C_zmh twice; the first entry is read as C_zgh."
        ),
        "coupling_radial_stiffness": Assumption(1.0e8, "N/m", "K_mp of eq. (8a-b), gear coupling (docs/design.md sec. 9)."),
        "coupling_radial_damping": Assumption(1.0e3, "N s/m", "C_mp, same order as the bearing damping C_b."),
        "coupling_torsional_stiffness": Assumption(1.0e6, "N m/rad", "K_c of eq. (8c) (docs/design.md sec. 9)."),
        "coupling_torsional_damping": Assumption(
            10.0, "N m s/rad", "C_c: about 6% of critical for the pinion twisting on the coupling."
        ),
        "car_body_cg_height": Assumption(1.75, "m", "Car body centre of mass above rail, metro car."),
        "secondary_top_height": Assumption(1.00, "m", "Air spring top (car side): H_skc = 0.75 m below the car's centre."),
        "secondary_bottom_height": Assumption(0.80, "m", "Air spring seat on the bogie: H_skb = 0.15 m above its centre."),
        "bogie_cg_height": Assumption(0.65, "m", "Bogie frame centre of mass above rail."),
        "traction_rod_height": Assumption(0.55, "m", "Traction rod (both ends): H_trc = 1.2 m, H_trb = 0.1 m below the centres."),
        "primary_top_height": Assumption(0.72, "m", "Primary spring seat on the frame (H_epkb = H_ipkb = 0.07 m above its centre)."),
        "primary_bottom_height": Assumption(0.52, "m", "Primary spring seat on the axlebox (H_epka = H_ipka = 0.10 m above the axle)."),
        "gearbox_suspender_lever": Assumption(
            0.30, "m", "l_ghgh: suspender from the gearbox centre towards the pinion end (not in Table 1)."
        ),
        "gearbox_suspender_bottom_offset": Assumption(
            0.10, "m", "Suspender eye on the housing, above the housing's centre of mass."
        ),
        "gearbox_suspender_top_height": Assumption(0.75, "m", "Suspender eye on the bogie frame above rail."),
        "motor_suspender_half_spacing": Assumption(
            0.15, "m", "H_mhmh: the upper and lower motor mounts sit this far above/below the motor axis."
        ),
        "mesh_damping_ratio": Assumption(
            0.07, "-", "zeta of c_m = 2 zeta sqrt(k_mean m_e), m_e the mesh's equivalent mass (docs/design.md sec. 9)."
        ),
        "eccentricity_error": Assumption(
            10.0e-6, "m", "A_l of eq. (25), at pinion shaft order (docs/design.md sec. 9; the typo of sec. 6)."
        ),
        "manufacturing_error": Assumption(5.0e-6, "m", "A_s of eq. (25), at mesh order (docs/design.md sec. 9)."),
        "adhesion_a": Assumption(
            0.46, "s/m", "a_mu of eq. (21), v_slip in m/s: with b = 10 a and c = d the peak is mu = 0.29 at 2 km/h slip."
        ),
        "adhesion_b": Assumption(4.6, "s/m", "b_mu of eq. (21), v_slip in m/s."),
        "adhesion_c": Assumption(0.416, "-", "c_mu of eq. (21); d_mu = c_mu so that mu(0) = 0 (docs/design.md sec. 9)."),
        "adhesion_d": Assumption(0.416, "-", "d_mu of eq. (21)."),
        "motor_max_torque": Assumption(900.0, "N m", "Fig. 7 shape: constant torque to the base speed (docs/design.md sec. 9)."),
        "motor_max_power": Assumption(
            190.0e3, "W", "Fig. 7: constant power above the base speed, 211 rad/s (about 53 km/h)."
        ),
        "davis_a": Assumption(1.0e3, "N", "Running resistance A + B v + C v^2 on the car body; metro order of magnitude."),
        "davis_b": Assumption(30.0, "N s/m", "Running resistance, linear term."),
        "davis_c": Assumption(5.0, "N s^2/m^2", "Running resistance, aerodynamic term."),
        "speed_controller_kp": Assumption(
            900.0, "N m s/m", "Motor torque per m/s of speed error: about 1 s closed-loop time constant."
        ),
        "speed_controller_ki": Assumption(450.0, "N m/m", "Integral gain: integral time 2 s."),
        "torque_ramp_time": Assumption(
            0.2, "s", "Full traction is applied as a linear ramp over this time after the stable period."
        ),
    }
)

# ---- track irregularity and signal processing ------------------------------------------------
ASSUMPTIONS.update(
    {
        "track_fra_class": Assumption(
            6,
            "-",
            "Default track: US FRA class 6 vertical profile as the stand-in for the paper's Shanghai "
            "metro spectrum (coefficients not available). rms 1.4 mm over the 3-25 m band, the level of "
            "well-maintained urban track (class 5: 3.5 mm); see railgear_jax.track.DEFAULT_TRACK.",
        ),
        "track_min_wavelength": Assumption(
            0.1,
            "m",
            "Shortest sampled wavelength: 220 Hz at 80 km/h covers the wheelset-on-track resonance, "
            "stays above the contact length (10-15 mm) and below corrugation.",
        ),
        "track_max_wavelength": Assumption(
            100.0, "m", "Longest sampled wavelength: 0.22 Hz at 80 km/h, below the car-body bounce (0.8 Hz)."
        ),
        "track_points_per_min_wavelength": Assumption(
            4, "-", "Profile grid spacing lambda_min / 4: at most 1.6 % interpolation error on the shortest waves."
        ),
        "highpass_order": Assumption(
            4,
            "-",
            "Order of the paper's 350 Hz Butterworth high-pass (Sec. 4.2 gives the cut-off only); applied "
            "forward and backward (zero phase), so the magnitude response is that of order 8.",
        ),
        "highpass_cutoff": Assumption(350.0, "Hz", "The paper's pass frequency (Sec. 4.2, Fig. 13)."),
    }
)

# ---- identification: the weak priors of the nuisance parameters (docs/design.md sec. 8) ----
# Their means are the vehicle's defaults above; the spreads span the plausible range of a
# traction gearbox, so that the data decide within it.
ASSUMPTIONS.update(
    {
        "prior_sd_mesh_damping_ratio": Assumption(
            0.04, "-", "Prior spread of the mesh damping ratio in identification: 0.07 +- 0.04 covers 0.03-0.11."
        ),
        "prior_sd_eccentricity_error": Assumption(
            10.0e-6, "m", "Prior spread of the eccentricity amplitude in identification: 10 +- 10 um (new to worn)."
        ),
        "prior_sd_manufacturing_error": Assumption(
            5.0e-6, "m", "Prior spread of the mesh-order transmission error in identification: 5 +- 5 um (ISO grades 5-8)."
        ),
    }
)
