"""The plausible ranges of the assumptions (`ASSUMPTIONS`: low, high, kind) and
`with_assumption`, the one map from an entry to the model's fields.

Every check can fail on a wrong range: an inverted or empty range, a stiffness range that
reaches zero, a height range that turns the suspension upside down, an adhesion range
outside the measured curves its rationale cites, a gear range that interferes, a stiffness
that puts the default step past RK4's stability limit.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from _shared import VEHICLE

import railgear_jax as rg
from railgear_jax.gear import PEMQuadrature
from railgear_jax.simulation import DEFAULT_STEP

PHYSICAL = {n: a for n, a in rg.ASSUMPTIONS.items() if a.kind == "physical"}
OTHER = {n: a for n, a in rg.ASSUMPTIONS.items() if a.kind != "physical"}
ON_VEHICLE = [n for n, a in PHYSICAL.items() if any(p.startswith("Vehicle.") for p in a.paths)]
ENDS = [(n, end) for n in ON_VEHICLE for end in ("low", "high")]


def test_every_entry_has_a_known_kind_and_the_physical_ones_most_of_the_registry():
    kinds = {"physical", "convention", "tied"}
    assert {a.kind for a in rg.ASSUMPTIONS.values()} <= kinds
    # the study's inputs: every vehicle and gear unknown; the conventions are the few method choices
    assert len(PHYSICAL) == 42 and len(OTHER) == 12


@pytest.mark.parametrize("name", list(PHYSICAL))
def test_a_physical_range_holds_its_default_and_says_where_it_comes_from(name):
    a = PHYSICAL[name]
    assert a.low is not None and a.high is not None
    assert a.low < a.high, (a.low, a.high)
    assert a.low <= a.value <= a.high, (a.low, a.value, a.high)
    assert len(a.range_rationale.strip()) > 10
    # every physical entry but the track class (a spectrum name) sets a model field
    assert a.paths or name == "track_fra_class"


@pytest.mark.parametrize("name", list(OTHER))
def test_conventions_and_tied_entries_have_no_range(name):
    a = OTHER[name]
    assert (a.low, a.high, a.range_rationale, a.paths) == (None, None, "", ())


def test_the_table_shows_each_range_and_leaves_conventions_blank():
    rows = {r.split(" | ")[0].lstrip("| "): r.split(" | ") for r in rg.assumptions_table().splitlines()[2:]}
    assert set(rows) == set(rg.ASSUMPTIONS)
    for name, a in rg.ASSUMPTIONS.items():
        _, value, low, high, unit, kind, *_ = rows[name]
        assert (float(value), unit, kind) == (pytest.approx(a.value, rel=1e-5), a.unit, a.kind)
        if a.kind == "physical":
            assert (float(low), float(high)) == (pytest.approx(a.low, rel=1e-5), pytest.approx(a.high, rel=1e-5))
        else:
            assert low == high == ""


def test_stiffness_ranges_are_positive_and_damping_ranges_not_negative():
    stiff = [a for a in PHYSICAL.values() if a.unit in ("N/m", "N m/rad")]
    damp = [a for a in PHYSICAL.values() if a.unit in ("N s/m", "N m s/rad")]
    assert len(stiff) == 6 and len(damp) == 5
    assert all(a.low > 0 for a in stiff)
    assert all(a.low >= 0 for a in damp)
    # lengths and heights are positive; amplitudes of the transmission error too
    assert all(a.low > 0 for a in PHYSICAL.values() if a.unit == "m")


@pytest.mark.parametrize(("name", "end"), ENDS)
def test_the_vehicle_at_each_end_of_a_range_is_valid_and_only_that_entry_moves(name, end):
    a = PHYSICAL[name]
    x = getattr(a, end)
    v = rg.with_assumption(VEHICLE, name, x)  # the Vehicle's checks run (GearPair's too)
    moved = {p for p, p0, p1 in zip(VEHICLE.leaf_paths(), jax.tree.leaves(VEHICLE), jax.tree.leaves(v)) if not np.array_equal(p0, p1)}
    fields = {p.split(".", 1)[1] for p in a.paths if p.startswith("Vehicle.")}
    assert moved == (fields if x != a.value else set())
    assert all(float(_field(v, f)) == x for f in fields)
    # the heights stay in order: axle < axlebox seat < frame seat, bogie seat < air-spring
    # top < car body's centre, gearbox eye on the housing below the eye on the frame
    assert v.wheel_radius < v.primary_bottom_height < v.primary_top_height
    assert v.secondary_bottom_height < v.secondary_top_height < v.car_cg_height
    h_gh = v.wheel_radius + v.drive_rise * v.l_gbgh / v.drive_horizontal
    assert h_gh + v.gearbox_suspender_bottom_offset < v.gearbox_suspender_top_height
    assert v.mesh_damping_ratio < 1.0


def _field(obj, dotted):
    for part in dotted.split("."):
        obj = getattr(obj, part)
    return obj


#: Entries that change a stiffness, a mass's support or the gear's mesh stiffness: the ones
#: that can raise the highest natural frequency (the heights, dampers, loads cannot).
STIFFENING = [n for n in ON_VEHICLE if PHYSICAL[n].unit in ("N/m", "N m/rad", "m/N^(2/3)") or PHYSICAL[n].paths[0].startswith("Vehicle.gear.")]


@pytest.mark.parametrize("name", STIFFENING)
def test_the_default_step_stays_inside_rk4s_stability_limit_across_each_stiffness_range(name):
    for x in (PHYSICAL[name].low, PHYSICAL[name].high):
        assert rg.max_stable_step(rg.with_assumption(VEHICLE, name, x)) > DEFAULT_STEP


def _adhesion_peak(v):
    s = jnp.linspace(1e-4, 3.0, 30001)  # slip velocity, m/s
    mu = v.adhesion_c * jnp.exp(-v.adhesion_a * s) - v.adhesion_d * jnp.exp(-v.adhesion_b * s)
    i = int(jnp.argmax(mu))
    return float(mu[i]), float(s[i] / rg.KMH)


@pytest.mark.parametrize("name", ["adhesion_a", "adhesion_b", "adhesion_c"])
def test_the_adhesion_curve_stays_a_measured_one_across_each_range(name):
    """Peak mu between wet (0.15) and dry (0.40) rail, at 1-3 km/h slip, mu(0) = 0."""
    for x in (PHYSICAL[name].low, PHYSICAL[name].high):
        v = rg.with_assumption(VEHICLE, name, x)
        mu, slip_kmh = _adhesion_peak(v)
        assert 0.15 <= mu <= 0.40 and 1.0 <= slip_kmh <= 3.0, (x, mu, slip_kmh)
        assert float(v.adhesion_c - v.adhesion_d) == 0.0


def test_gear_and_quadrature_entries_set_their_own_models():
    assert float(rg.with_assumption(rg.GearPair(), "face_width", 0.05).face_width) == 0.05
    assert float(rg.with_assumption(PEMQuadrature(), "spall_edge_width", 4e-4).edge_width) == 4e-4
    # the upper end of the addendum range is the last one free of interference
    with pytest.raises(ValueError, match="interference"):
        rg.with_assumption(rg.GearPair(), "addendum_coefficient", 1.1 * PHYSICAL["addendum_coefficient"].high)


@pytest.mark.parametrize(
    ("model", "name", "message"),
    [
        (VEHICLE, "highpass_order", "'highpass_order' is convention"),
        (VEHICLE, "adhesion_d", "'adhesion_d' is tied"),
        (VEHICLE, "spall_edge_width", "sets PEMQuadrature.edge_width; got a Vehicle"),
        (VEHICLE, "track_fra_class", "sets no model field"),
        (VEHICLE, "face_widht", r"unknown assumption 'face_widht'; did you mean \['face_width'"),
    ],
)
def test_with_assumption_refuses_what_it_cannot_set(model, name, message):
    with pytest.raises(ValueError, match=message):
        rg.with_assumption(model, name, 1.0)


def test_an_assumption_is_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        rg.ASSUMPTIONS["face_width"].low = 0.0
