"""The findings registry: each predicate where the paper's claim must hold and where it must
fail, and the measures on hand-made summaries whose answers are known by construction."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest

from railgear_jax.study.findings import (
    ABOUT,
    FINDINGS,
    MIN_SPEED_SPAN,
    evaluate,
    findings_table,
)

#: key -> (a value where the claim holds, one where it fails), by the criterion each states
CASES = {
    "tvms_shape": ([6.2, 0.05, 1.7, 0.5], [6.2, 0.15, 1.7, 0.5]),  # the extent widens by 15 %
    "indicators_monotonic": (0.03, -0.01),
    "cf_change_20mm": (8.0 * (1 - 0.9 * ABOUT), 3.25),  # the quick form's +3.25 % is not "about +8 %"
    "others_below_1pct": (0.33, 1.2),
    "cf_linear_in_length": (0.985, 0.964),  # the full run's R^2 at two steps
    "longitudinal_order": ([0.05, 2.0, 0.9], [0.05, -0.1, 0.9]),  # another indicator beats the CF
    "longitudinal_gap": (3.5, 4.6),
    "smooth_cf_orders_windows": (1.0, 5 / 12),
    "cf_speed_slope": (0.1, -0.32),  # the full run's slope: the opposite direction
    "irregular_cf_disordered": (0.4, 0.8),
    "longitudinal_cf_oscillates_more": (1.2, 0.94 / 1.33),  # the full run's spreads
    "no_sidebands": (1.27, 6.0),
    "highpass_matches_smooth": (0.01, 0.3),
    "highpass_rms_orders": (0.04, -0.02),
    "highpass_loses_speed_dependence": (0.19 / 1.63, 0.29 / 0.33),  # FRA 4 vs FRA 6 (the trend tests)
}


def test_every_finding_has_a_case_and_a_row_of_the_comparison():
    assert set(CASES) == set(FINDINGS)
    assert sorted({f.row for f in FINDINGS.values()}) == list(range(1, 15))


@pytest.mark.parametrize("key", list(CASES))
def test_the_predicate_holds_on_its_good_case_and_fails_on_its_bad_one(key):
    good, bad = CASES[key]
    f = FINDINGS[key]
    assert f.holds(good) is True
    assert f.holds(bad) is False
    assert f.holds(np.full(np.shape(good), np.nan)) is None


def test_about_is_read_as_within_a_quarter():
    f = FINDINGS["cf_change_20mm"]
    assert f.holds(8.0 * (1 + ABOUT) - 1e-9) and f.holds(8.0 * (1 - ABOUT) + 1e-9)
    assert not f.holds(8.0 * (1 + ABOUT) + 1e-6) and not f.holds(8.0 * (1 - ABOUT) - 1e-6)


# ---- hand-made summaries -------------------------------------------------------------------

LENGTHS = [0.0, 4.0, 8.0, 12.0, 16.0, 20.0]
SPEEDS = [10.0, 20.0, 40.0, 70.0]  # km/h, window means


def _record(cf, others):
    changes = {"crest_factor": cf, **{k: others for k in ("rms", "kurtosis", "variance")}}
    return {"relative_change_percent": changes, "linearity_r2": {"crest_factor": _r2(LENGTHS[1:], cf[1:])}}


def _r2(x, y):
    x, y = np.asarray(x), np.asarray(y)
    p = np.polyfit(x, y, 1)
    res = y - np.polyval(p, x)
    return float(1 - res @ res / ((y - y.mean()) @ (y - y.mean())))


def _win(values, healthy_cf=None, ordered=1.0, slope=0.2, spread=0.3):
    return {"values": values, "ordered_fraction": ordered, "healthy_loglog_speed_slope": slope, "healthy_spread": spread}


def paper_like() -> dict:
    """A summary in which every claim of the paper holds, by construction."""
    cf_z = [0.0, 1.6, 3.2, 4.8, 6.4, 8.0]  # linear, +8 % at 20 mm
    cf_x = [c - 3.0 * c / 8.0 for c in cf_z]  # 3 points below at 20 mm
    small = [0.0, 0.1, 0.2, 0.3, 0.4, 0.5]
    rms_hp = [[1.0, 1.0, 1.0, 1.0], [1.001, 1.001, 1.001, 1.001]] + [[1.0 + 0.001 * (i + 2)] * 4 for i in range(4)]
    tvms = [{"study": "fig4_length", "length_mm": L, "depth_mm": 4.0, "max_loss_percent": 0.2 * L, "loss_extent_deg": 21.0} for L in LENGTHS[1:]]
    tvms += [{"study": "fig5_width", "length_mm": 10.0, "depth_mm": 4.0, "max_loss_percent": 1.5, "loss_extent_deg": 15.0 + 3 * w} for w in range(5)]
    tvms += [{"study": "fig6_depth", "length_mm": 10.0, "depth_mm": d, "max_loss_percent": 1.3 + 0.1 * d, "loss_extent_deg": 21.0} for d in range(1, 6)]
    return {
        "spall_length_mm": LENGTHS,
        "tvms": tvms,
        "last_record": {"vertical": {"smooth": _record(cf_z, small)}, "longitudinal": {"smooth": _record(cf_x, small)}},
        "windows": {"mean_speed_kmh": SPEEDS, "mesh_above_cutoff": [False, True, True, True]},
        "per_window": {
            "raw": {
                "vertical": {"smooth": {"crest_factor": _win(None, spread=0.3)}, "irregular": {"crest_factor": _win(None, ordered=0.25)}},
                "longitudinal": {"smooth": {"crest_factor": _win(None, spread=0.6)}},
            },
            "highpass": {"vertical": {"irregular": {"rms": _win(rms_hp)}}},
        },
        "spectrogram": {"order_spectrum_last_record": {"smooth": {"sideband_to_mesh": [0.010, 0.012]}}},
        "time_histories": {"rms_ratio_highpass_irregular_to_raw_smooth": [0.2, 0.95, 1.02, 0.99]},
        "filtered_indicators": {"rms": {"highpass_spread_mesh_above_cutoff": 0.1, "raw_spread_mesh_above_cutoff": 0.5}},
    }


def test_a_summary_built_to_agree_with_the_paper_reproduces_every_finding():
    s = paper_like()
    v = evaluate(s)
    assert {k: x.holds for k, x in v.items()} == {k: True for k in FINDINGS}
    assert v["cf_change_20mm"].value == pytest.approx(8.0)
    assert v["cf_linear_in_length"].value == pytest.approx(1.0)
    assert v["longitudinal_gap"].value == pytest.approx(3.0)
    assert v["longitudinal_cf_oscillates_more"].value == pytest.approx(2.0)
    assert v["no_sidebands"].value == pytest.approx(10 * math.log10(1.2))
    # the first window (mesh below the cut-off, ratio 0.2) does not count
    assert v["highpass_matches_smooth"].value == pytest.approx(0.05)
    # smallest rise of the high-passed RMS: 0.1 % (healthy -> 4 mm)
    assert v["highpass_rms_orders"].value == pytest.approx(0.1)
    np.testing.assert_allclose(v["tvms_shape"].value, [5.0, 0.0, 27.0 / 15.0, 0.1 / 0.2])
    table = findings_table(s)
    assert table.count("| reproduced |") == len(FINDINGS)


def test_a_bent_summary_fails_exactly_the_findings_it_bends():
    s = copy.deepcopy(paper_like())
    s["last_record"]["vertical"]["smooth"]["relative_change_percent"]["crest_factor"] = [0.0, 0.3, 0.8, 1.5, 2.3, 3.25]
    s["per_window"]["raw"]["vertical"]["smooth"]["crest_factor"]["healthy_loglog_speed_slope"] = -0.32
    s["per_window"]["highpass"]["vertical"]["irregular"]["rms"]["values"][3][2] = 0.999  # misorders one window
    held = {k: x.holds for k, x in evaluate(s).items()}
    # the vertical CF change (+3.25 %) now lies below the longitudinal one (+5 %): the gap and
    # the "below the vertical" part of the longitudinal finding fail with it
    bent = {"cf_change_20mm", "cf_speed_slope", "highpass_rms_orders", "longitudinal_gap", "longitudinal_order"}
    assert {k for k, h in held.items() if h is False} == bent
    # the linearity is read from the record's R^2, which this edit leaves as it was
    assert held["cf_linear_in_length"] is True


def test_speed_trends_and_the_papers_sizes_are_not_measurable_on_a_narrow_study():
    s = copy.deepcopy(paper_like())
    s["windows"]["mean_speed_kmh"] = [69.0, 70.0, 71.0, 69.0 * MIN_SPEED_SPAN * 0.99]
    s["spall_length_mm"] = [0.0, 4.0, 8.0, 12.0, 16.0, 18.0]
    held = {k: x.holds for k, x in evaluate(s).items()}
    unmeasured = {"cf_speed_slope", "longitudinal_cf_oscillates_more", "highpass_loses_speed_dependence",
                  "cf_change_20mm", "others_below_1pct", "longitudinal_gap"}
    assert {k for k, h in held.items() if h is None} == unmeasured
    assert "not measurable here" in findings_table(s)


# ---- local sensitivities through the whole chain (forward mode vs central differences) -----

def _vehicle_at(names, theta):
    """The default Vehicle with assumptions `names` set to `theta` (traceable: differentiate through it)."""
    import railgear_jax as rg

    v = rg.Vehicle()
    for i, name in enumerate(names):
        v = rg.with_assumption(v, name, theta[i])
    return v


SENSITIVITY_NAMES = (
    "coupling_torsional_stiffness",
    "mesh_damping_ratio",
    "manufacturing_error",
    "face_width",
    "gearbox_suspender_longitudinal_stiffness",
)
# Not "primary_vertical_stiffness": the short form wiggles in it on a scale of 1e-4 of its
# value (docs/robustness.md), so central differences converge to the forward-mode
# derivative only for steps below 1e-6 of it.


@pytest.fixture(scope="module")
def forward_sensitivities():
    from railgear_jax.study.findings import local_sensitivities, short_cf_change

    value, scaled = local_sensitivities(short_cf_change, SENSITIVITY_NAMES)
    return float(value), np.asarray(scaled)


@pytest.mark.slow
def test_forward_sensitivities_equal_central_differences(forward_sensitivities):
    """(high - low) dF/dtheta of the short form of #3 (eq. 30 of the smooth CF, 20 mm vs
    healthy, 70 km/h) by jax.jacfwd through stiffness table, vehicle, steady state and RK4,
    against central differences of the same function (step 1e-4 of each value), to 1e-4
    relative (measured: 3e-5 at most)."""
    import jax

    import railgear_jax as rg
    from railgear_jax.study.findings import short_cf_change

    value, scaled = forward_sensitivities

    def at(theta):
        return short_cf_change(_vehicle_at(SENSITIVITY_NAMES, theta))

    f = jax.jit(at)
    theta0 = np.array([rg.ASSUMPTIONS[n].value for n in SENSITIVITY_NAMES])
    # the same value from another compiled program (the vmapped primal of jacfwd): round-off,
    # amplified by the window's sensitivity (measured 5e-10)
    assert float(f(theta0)) == pytest.approx(value, rel=1e-8)
    for i, name in enumerate(SENSITIVITY_NAMES):
        a = rg.ASSUMPTIONS[name]
        e = np.zeros(len(SENSITIVITY_NAMES))
        e[i] = h = 1e-4 * a.value
        fd = (float(f(theta0 + e)) - float(f(theta0 - e))) / (2 * h) * (a.high - a.low)
        assert abs(scaled[i] - fd) <= 1e-4 * abs(fd), (name, scaled[i], fd)


# ---- the span form: the statistics it shares with the analysis, its derivatives -----------------


def test_the_traceable_statistics_equal_numpys_least_squares():
    """The slope and R^2 in closed form (cov/var, corr^2) against np.polyfit's fit and residuals."""
    from railgear_jax.study.reproduce import linearity_r2, loglog_slope, spread

    rng = np.random.default_rng(4)
    speeds, values = rng.uniform(10, 70, 7), rng.uniform(1, 3, 7)
    assert float(loglog_slope(values, speeds)) == pytest.approx(np.polyfit(np.log(speeds), np.log(values), 1)[0], rel=1e-12)
    lengths = np.array([0.0, 4.0, 8.0, 12.0, 16.0, 20.0])
    y = rng.normal(size=6)
    m = lengths > 0
    res = y[m] - np.polyval(np.polyfit(lengths[m], y[m], 1), lengths[m])
    assert float(linearity_r2(lengths, y)) == pytest.approx(1 - res @ res / np.sum((y[m] - y[m].mean()) ** 2), rel=1e-12)
    assert float(spread(values)) == pytest.approx(np.ptp(values) / values.mean(), rel=1e-12)
    # too few points, constant values: not measurable
    assert np.isnan(loglog_slope(values[:2], speeds[:2])) and np.isnan(linearity_r2(lengths[:3], y[:3]))
    assert np.isnan(linearity_r2(lengths, np.ones(6)))


#: The span form is smooth in the coupling stiffness at the scale of a difference quotient;
#: in the suspender lever and the wheel radius it is not (the quotient of #10 moves from
#: -0.179 to -0.128 to -0.138 for steps of 1e-4, 3e-5, 1e-5 of the lever, the forward mode
#: -0.129; docs/robustness.md), so its derivatives there are local slopes only.
SPAN_NAMES = ("coupling_torsional_stiffness",)


@pytest.mark.slow
def test_span_form_sensitivities_equal_central_differences():
    """(high - low) dF/dtheta of the span form's four findings (#2, #5, #8, #10: traction
    windows at 10-70 km/h and the paper's lengths at 70 km/h, CF_64) by jax.jacfwd against
    central differences, to 1e-4 relative (4 pairs). The step is 3e-5 of the value: the form wiggles on a scale near 1e-4 of the coupling stiffness, where #10's
    difference quotient reads 1.322 against 1.334 at steps of 3e-5, 1e-5 and 3e-6 (and the
    forward-mode 1.334); at 1e-5 round-off (1e-10 points) shows in #2's small difference."""
    import jax

    import railgear_jax as rg
    from railgear_jax.study.findings import local_sensitivities, span_form

    value, scaled = local_sensitivities(span_form, SPAN_NAMES)
    scaled = np.asarray(scaled)

    def at(theta):
        return span_form(_vehicle_at(SPAN_NAMES, theta))

    f = jax.jit(at)
    theta0 = np.array([rg.ASSUMPTIONS[n].value for n in SPAN_NAMES])
    # the same values from another compiled program (the vmapped primal of jacfwd): round-off;
    # #2's smallest rise (0.008 points) is a difference of eq. (30) values of 1-3 %, so its
    # round-off is absolute, about 1e-10 points (measured 8e-11)
    np.testing.assert_allclose(np.asarray(f(theta0)), np.asarray(value), rtol=1e-8, atol=1e-9)
    for i, name in enumerate(SPAN_NAMES):
        a = rg.ASSUMPTIONS[name]
        e = np.zeros(len(SPAN_NAMES))
        e[i] = h = 3e-5 * a.value
        fd = (np.asarray(f(theta0 + e)) - np.asarray(f(theta0 - e))) / (2 * h) * (a.high - a.low)
        np.testing.assert_allclose(scaled[:, i], fd, rtol=1e-4, err_msg=name)
