"""Every parameter the paper does not give, in one place, with its source or rationale.

The paper (Tables 1 and 2) gives masses, inertias, most stiffnesses and the gear's
tooth numbers, module, pressure angle and material. Everything else used by default is
listed here. Values are SI. Other modules take their defaults from `ASSUMPTIONS`, so that
this table is the single source of truth; `railgear_jax.assumptions_table()` prints it.

Each entry is of one kind (`KINDS`): a physical unknown, with the plausible range
`low` .. `high` (same unit as the value) and where that range comes from; a convention
(a filter order, a sampling choice, a controller of the simulated scenario, an
identification setting), which has no range and is not studied; or tied to another
entry, which moves with it. `paths` name the model fields an entry sets
(`railgear_jax.with_assumption`).
"""

from __future__ import annotations

import dataclasses

#: The kinds of entry: name -> meaning.
KINDS: dict[str, str] = {
    "physical": "a physical unknown, with a plausible range",
    "convention": "a choice of method (filter, sampling, scenario control, identification), not a physical unknown",
    "tied": "fixed by another entry and moved with it (no range of its own)",
}


@dataclasses.dataclass(frozen=True)
class Assumption:
    """One documented default that the paper does not give.

    Attributes:
        value: the value in SI units.
        unit: the SI unit of `value` (and of `low`, `high`).
        rationale: where it comes from, or why it is reasonable.
        low, high: the plausible range (physical entries; None otherwise).
        range_rationale: the source of the range.
        kind: one of `KINDS`.
        paths: the model fields it sets, "Class.dotted.path" ("Vehicle.gear.face_width").
    """

    value: float
    unit: str
    rationale: str
    low: float | None = None
    high: float | None = None
    range_rationale: str = ""
    kind: str = "physical"
    paths: tuple[str, ...] = ()

    @property
    def is_physical(self) -> bool:
        return self.kind == "physical"


def _conv(value, unit: str, rationale: str) -> Assumption:
    return Assumption(value, unit, rationale, kind="convention")


def _v(*fields: str) -> tuple[str, ...]:
    """Vehicle field paths."""
    return tuple("Vehicle." + f for f in fields)


def _g(field: str) -> tuple[str, ...]:
    """A GearPair field, reached from the Vehicle or on its own."""
    return ("Vehicle.gear." + field, "GearPair." + field)


def _hertz_worn(r_w: float) -> float:
    """Zhai's Hertz constant of a worn-profile tread, m/N^(2/3), r_w in m."""
    return 3.86e-8 * r_w**-0.115


def _hertz_conical(r_w: float) -> float:
    """Zhai's Hertz constant of a conical tread, m/N^(2/3), r_w in m."""
    return 4.57e-8 * r_w**-0.149


_WORN_WHEEL = 0.385  # m: the 770 mm wheel at the end of a metro wheel's turning life

ASSUMPTIONS: dict[str, Assumption] = {
    # ---- gear pair (TVMS) -------------------------------------------------------------
    "face_width": Assumption(
        0.070, "m", "Not in the paper; typical metro traction gear (docs/design.md sec. 9).",
        0.050, 0.100, "Face width 10 to 20 modules (m = 5 mm), the usual b/m of spur traction gears.",
        paths=_g("face_width"),
    ),
    "pinion_bore_radius": Assumption(
        0.035, "m", "Bore diameter 70 mm (docs/design.md sec. 9); enters Sainsot's fillet-foundation term.",
        0.025, 0.040, "Pinion shaft seat 50-80 mm; the pinion's root radius (48.75 mm) leaves a rim of at least 8.75 mm.",
        paths=_g("pinion_bore_radius"),
    ),
    "gear_bore_radius": Assumption(
        0.100, "m", "Bore diameter 200 mm (docs/design.md sec. 9); enters Sainsot's fillet-foundation term.",
        0.090, 0.115, "Axle gear seat 180-230 mm of metro axles.",
        paths=_g("gear_bore_radius"),
    ),
    "addendum_coefficient": Assumption(
        1.0, "-", "Standard basic rack, ISO 53 profile A: addendum 1 m.",
        0.90, 1.05, "Tip shortening by 10 % to a 5 % long addendum; longer reaches below the pinion's form circle.",
        paths=_g("addendum_coefficient"),
    ),
    "dedendum_coefficient": Assumption(
        1.25, "-", "Standard basic rack, ISO 53 profile A: dedendum 1.25 m.",
        1.25, 1.40, "ISO 53 profiles A-C (1.25 m) to D (1.40 m); less would not fit the 0.38 m tip radius.",
        paths=_g("dedendum_coefficient"),
    ),
    "rack_tip_radius_coefficient": Assumption(
        0.38, "-", "Standard basic rack, ISO 53 profile A: tip radius 0.38 m; fixes the form circle.",
        0.25, 0.38, "ISO 53 profiles C (0.25 m) to A (0.38 m), the largest radius a 0.25 m clearance admits.",
        paths=_g("rack_tip_radius_coefficient"),
    ),
    "spall_edge_width": Assumption(
        2.0e-4,
        "m",
        "Width of the smooth step over which the Hertzian contact-length loss switches on "
        "at a spall edge. Of the order of the Hertz half-width under the rated load "
        "(about 0.2 mm for 900 N m on the 22-tooth pinion), so the contact line really "
        "does leave the spall over this distance; it keeps d(TVMS)/d(size, position) non-zero.",
        1.0e-4, 4.0e-4, "The Hertz half-width (proportional to the square root of the load) from a quarter to four times the rated load.",
        paths=("PEMQuadrature.edge_width",),
    ),
}


# ---- vehicle (railgear_jax.vehicle._vehicle) -------------------------------------------
# Appended with ASSUMPTIONS.update so the entries above stay untouched. Heights are above
# the top of the rail for the nominal (static, undeformed) geometry; the lever arms H_* of
# eqs. (1)-(18) follow from them (railgear_jax.vehicle._linear_elements).
_METRO = "the spread of metro motor cars"
ASSUMPTIONS.update(
    {
        "wheel_radius": Assumption(
            0.42, "m", "r_w: 840 mm new metro wheel (docs/design.md sec. 9).",
            _WORN_WHEEL, 0.42, "New (840 mm) to fully turned (770 mm) metro wheel.", paths=_v("wheel_radius"),
        ),
        "hertz_constant": Assumption(
            _hertz_worn(0.42),
            "m/N^(2/3)",
            "G of eq. (19) for a worn-profile tread, G = 3.86e-8 r_w^-0.115 (Zhai); gives a static "
            "deflection of about 0.066 mm and about 1.4e9 N/m contact stiffness per wheel.",
            0.9 * _hertz_worn(0.42), _hertz_conical(_WORN_WHEEL),
            "From 10 % below the worn-tread value (rail-head and tread variation) to Zhai's conical tread "
            "4.57e-8 r_w^-0.149 at the 770 mm wheel.",
            paths=_v("hertz_constant"),
        ),
        "primary_vertical_stiffness": Assumption(
            1.2e6, "N/m", "K_zp per spring (outer and inner each); metro motor-car range (docs/design.md sec. 9). "
            "Bogie bounce about 8.7 Hz, static deflection about 21 mm.",
            0.8e6, 2.0e6, f"Per spring, {_METRO}: static deflection about 32 to 13 mm.", paths=_v("kzp"),
        ),
        "primary_longitudinal_stiffness": Assumption(
            1.0e7, "N/m", "K_xp per spring; metro motor-car range (docs/design.md sec. 9).",
            5.0e6, 2.0e7, f"Per spring, {_METRO} (rubber-metal chevron and rotary-arm joints).", paths=_v("kxp"),
        ),
        "traction_rod_stiffness": Assumption(
            1.0e7, "N/m", "K_tr of eq. (3), per rod, two rods per bogie as in (11a).",
            5.0e6, 2.0e7, f"Rubber-bushed traction rods, {_METRO}.", paths=_v("ktr"),
        ),
        "traction_rod_damping": Assumption(
            0.0, "N s/m", "Eq. (3) has no damping term; kept at zero.",
            0.0, 1.0e4, "None (eq. 3) to the bush damping of a rubber-bushed rod (about 1 % of critical of the car on it).",
            paths=_v("ctr"),
        ),
        "gearbox_suspender_longitudinal_stiffness": Assumption(
            1.0e6, "N/m", "K_xgh: a vertical link with rubber bushes is soft along x (Table 1 gives K_zgh only).",
            2.0e5, 5.0e6, "A pendulum link's bushes: from a fifth of to Table 1's vertical K_zgh (5e6 N/m).", paths=_v("kxgh"),
        ),
        "gearbox_suspender_damping": Assumption(
            1.0e3, "N s/m", "C_xgh and C_zgh: Table 1 lists C_zmh twice; the first entry is read as C_zgh.",
            2.0e2, 5.0e3, "A fifth to five times the value read from Table 1 (rubber-bush damping).", paths=_v("cxgh", "czgh"),
        ),
        "coupling_radial_stiffness": Assumption(
            1.0e8, "N/m", "K_mp of eq. (8a-b), gear coupling (docs/design.md sec. 9).",
            3.0e7, 3.0e8, "Gear couplings of traction drives, a factor 3 either way.", paths=_v("kmp"),
        ),
        "coupling_radial_damping": Assumption(
            1.0e3, "N s/m", "C_mp, same order as the bearing damping C_b.",
            2.0e2, 5.0e3, "A fifth to five times the bearing damping C_b of Table 1.", paths=_v("cmp"),
        ),
        "coupling_torsional_stiffness": Assumption(
            1.0e6, "N m/rad", "K_c of eq. (8c) (docs/design.md sec. 9).",
            3.0e5, 3.0e6, "Torsionally stiff gear couplings, a factor 3 either way (rubber couplings are softer still).",
            paths=_v("kc"),
        ),
        "coupling_torsional_damping": Assumption(
            10.0, "N m s/rad", "C_c: about 6% of critical for the pinion twisting on the coupling.",
            3.0, 30.0, "About 2 % to 20 % of critical for the pinion twisting on the coupling.", paths=_v("cc"),
        ),
        "car_body_cg_height": Assumption(
            1.75, "m", "Car body centre of mass above rail, metro car.",
            1.50, 2.00, "Metro car bodies, floor at about 1.1 m, loaded to empty.", paths=_v("car_cg_height"),
        ),
        "secondary_top_height": Assumption(
            1.00, "m", "Air spring top (car side): H_skc = 0.75 m below the car's centre.",
            0.92, 1.10, "Air springs of 0.12-0.30 m height over the seat.", paths=_v("secondary_top_height"),
        ),
        "secondary_bottom_height": Assumption(
            0.80, "m", "Air spring seat on the bogie: H_skb = 0.15 m above its centre.",
            0.72, 0.88, "Seat 0.07-0.23 m above the bogie's centre of mass.", paths=_v("secondary_bottom_height"),
        ),
        "bogie_cg_height": Assumption(
            0.65, "m", "Bogie frame centre of mass above rail.",
            0.58, 0.72, "Frames of metro bogies, 840 mm wheels.", paths=_v("bogie_cg_height"),
        ),
        "traction_rod_height": Assumption(
            0.55, "m", "Traction rod (both ends): H_trc = 1.2 m, H_trb = 0.1 m below the centres.",
            0.45, 0.62, "Low traction rods, below the bogie's centre of mass.", paths=_v("traction_rod_height"),
        ),
        "primary_top_height": Assumption(
            0.72, "m", "Primary spring seat on the frame (H_epkb = H_ipkb = 0.07 m above its centre).",
            0.68, 0.78, "Seat on the frame at spring heights of 0.16-0.26 m.", paths=_v("primary_top_height"),
        ),
        "primary_bottom_height": Assumption(
            0.52, "m", "Primary spring seat on the axlebox (H_epka = H_ipka = 0.10 m above the axle).",
            0.47, 0.56, "Seat 0.05-0.14 m above the axle.", paths=_v("primary_bottom_height"),
        ),
        "gearbox_suspender_lever": Assumption(
            0.30, "m", "l_ghgh: suspender from the gearbox centre towards the pinion end (not in Table 1).",
            0.20, 0.40, "Housings of 0.6-0.9 m length: the eye near the pinion end.", paths=_v("gearbox_suspender_lever"),
        ),
        "gearbox_suspender_bottom_offset": Assumption(
            0.10, "m", "Suspender eye on the housing, above the housing's centre of mass.",
            0.05, 0.18, "Eye on the housing's top, 0.05-0.18 m above its centre of mass.",
            paths=_v("gearbox_suspender_bottom_offset"),
        ),
        "gearbox_suspender_top_height": Assumption(
            0.75, "m", "Suspender eye on the bogie frame above rail.",
            0.68, 0.85, "Eye on the frame's cross-beam.", paths=_v("gearbox_suspender_top_height"),
        ),
        "motor_suspender_half_spacing": Assumption(
            0.15, "m", "H_mhmh: the upper and lower motor mounts sit this far above/below the motor axis.",
            0.10, 0.22, "Mounts on motor frames of 0.5-0.6 m diameter.", paths=_v("motor_suspender_half_spacing"),
        ),
        "mesh_damping_ratio": Assumption(
            0.07, "-", "zeta of c_m = 2 zeta sqrt(k_mean m_e), m_e the mesh's equivalent mass (docs/design.md sec. 9).",
            0.03, 0.17, "The range of mesh damping ratios used in gear-dynamics models (0.03-0.17).",
            paths=_v("mesh_damping_ratio"),
        ),
        "eccentricity_error": Assumption(
            10.0e-6, "m", "A_l of eq. (25), at pinion shaft order (docs/design.md sec. 9; the typo of sec. 6).",
            5.0e-6, 25.0e-6, "Half the radial runout F_r of ISO 1328-2 grades 5-8 at m = 5 mm, d = 110 mm (about 9 to "
            "25 um), down to 5 um for a pinion better than grade 5.",
            paths=_v("eccentricity_error"),
        ),
        "manufacturing_error": Assumption(
            5.0e-6, "m", "A_s of eq. (25), at mesh order (docs/design.md sec. 9).",
            2.0e-6, 14.0e-6, "Single-pitch tolerance f_pt of ISO 1328-1 at m = 5 mm, d = 110 mm: about 5 um (grade 4) "
            "to 13.5 um (grade 7) for ground traction gears, down to 2 um for errors within the tolerance.",
            paths=_v("manufacturing_error"),
        ),
        "adhesion_a": Assumption(
            0.46, "s/m", "a_mu of eq. (21), v_slip in m/s: with b = 10 a and c = d the peak is mu = 0.29 at 2 km/h slip.",
            0.30, 0.70, "Peak mu 0.32 to 0.25 at 2.3 to 1.7 km/h slip (the fall of mu beyond the peak, dry to wet).",
            paths=_v("adhesion_a"),
        ),
        "adhesion_b": Assumption(
            4.6, "s/m", "b_mu of eq. (21), v_slip in m/s.",
            3.0, 7.0, "Peak slip 2.7 to 1.5 km/h (peak mu 0.25 to 0.32): the 1-3 km/h of measured adhesion curves.",
            paths=_v("adhesion_b"),
        ),
        "adhesion_c": Assumption(
            0.416, "-", "c_mu of eq. (21); d_mu = c_mu so that mu(0) = 0 (docs/design.md sec. 9).",
            0.25, 0.55, "With d_mu: peak mu 0.17 (wet rail) to 0.38 (dry rail).", paths=_v("adhesion_c", "adhesion_d"),
        ),
        "adhesion_d": Assumption(0.416, "-", "d_mu of eq. (21); equal to adhesion_c, with which it moves.", kind="tied"),
        "motor_max_torque": Assumption(
            900.0, "N m", "Fig. 7 shape: constant torque to the base speed (docs/design.md sec. 9).",
            800.0, 1000.0, "+-11 % about the reading of Fig. 7.", paths=_v("motor_max_torque"),
        ),
        "motor_max_power": Assumption(
            190.0e3, "W", "Fig. 7: constant power above the base speed, 211 rad/s (about 53 km/h).",
            170.0e3, 210.0e3, "+-11 % about the reading of Fig. 7 (base speed 47-58 km/h at 900 N m).",
            paths=_v("motor_max_power"),
        ),
        "davis_a": Assumption(
            1.0e3, "N", "Running resistance A + B v + C v^2 on the car body; metro order of magnitude.",
            0.5e3, 2.0e3, "Half to twice: rolling resistance of a 40-50 t car.", paths=_v("davis_a"),
        ),
        "davis_b": Assumption(
            30.0, "N s/m", "Running resistance, linear term.", 10.0, 60.0, "A third to twice.", paths=_v("davis_b"),
        ),
        "davis_c": Assumption(
            5.0, "N s^2/m^2", "Running resistance, aerodynamic term.",
            3.0, 8.0, "Single metro cars, 8-10 m^2 frontal area.", paths=_v("davis_c"),
        ),
        "speed_controller_kp": _conv(
            900.0, "N m s/m", "Motor torque per m/s of speed error: about 1 s closed-loop time constant."
        ),
        "speed_controller_ki": _conv(450.0, "N m/m", "Integral gain: integral time 2 s."),
        "torque_ramp_time": _conv(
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
            4, 6, "FRA classes 4-6: the track quality of urban lines; it enters through the track name, not a model field.",
        ),
        "track_min_wavelength": _conv(
            0.1,
            "m",
            "Shortest sampled wavelength: 220 Hz at 80 km/h covers the wheelset-on-track resonance, "
            "stays above the contact length (10-15 mm) and below corrugation.",
        ),
        "track_max_wavelength": _conv(
            100.0, "m", "Longest sampled wavelength: 0.22 Hz at 80 km/h, below the car-body bounce (0.8 Hz)."
        ),
        "track_points_per_min_wavelength": _conv(
            4, "-", "Profile grid spacing lambda_min / 4: at most 1.6 % interpolation error on the shortest waves."
        ),
        "highpass_order": _conv(
            4,
            "-",
            "Order of the paper's 350 Hz Butterworth high-pass (Sec. 4.2 gives the cut-off only); applied "
            "forward and backward (zero phase), so the magnitude response is that of order 8.",
        ),
        "highpass_cutoff": _conv(350.0, "Hz", "The paper's pass frequency (Sec. 4.2, Fig. 13)."),
    }
)

# ---- identification: the weak priors of the nuisance parameters (docs/design.md sec. 8) ----
# Their means are the vehicle's defaults above; the spreads span the plausible range of a
# traction gearbox, so that the data decide within it.
ASSUMPTIONS.update(
    {
        "prior_sd_mesh_damping_ratio": _conv(
            0.04, "-", "Prior spread of the mesh damping ratio in identification: 0.07 +- 0.04 covers 0.03-0.11."
        ),
        "prior_sd_eccentricity_error": _conv(
            10.0e-6, "m", "Prior spread of the eccentricity amplitude in identification: 10 +- 10 um (new to worn)."
        ),
        "prior_sd_manufacturing_error": _conv(
            5.0e-6, "m", "Prior spread of the mesh-order transmission error in identification: 5 +- 5 um (ISO grades 5-8)."
        ),
    }
)


def physical_assumptions() -> tuple[str, ...]:
    """The names of the physical unknowns (those with a range), in registry order."""
    return tuple(n for n, a in ASSUMPTIONS.items() if a.is_physical)


def _num(x) -> str:
    return "" if x is None else f"{x:g}"


def assumptions_table() -> str:
    """The assumptions as a Markdown table: name, value, plausible range (low, high, SI, with
    its source), unit, kind (`KINDS`) and rationale."""
    rows = [
        "| name | value | low | high | unit | kind | rationale | range from |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for name, a in ASSUMPTIONS.items():
        rows.append(
            f"| {name} | {a.value:g} | {_num(a.low)} | {_num(a.high)} | {a.unit} | {a.kind} | {a.rationale} | {a.range_rationale} |"
        )
    return "\n".join(rows)
