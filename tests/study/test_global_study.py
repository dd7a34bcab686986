"""The global study: the Latin hypercube, its sweep spec, the analysis and a tiny real run.

The analysis is checked on a synthetic dataset of open_sweep's layout whose findings are
known functions of the design (the deciding variables must come out first); the real run is
the smallest the sweep tests use (0.05 s at 70 km/h, 2 design points x 2 lengths).
"""

from __future__ import annotations

import jax
import numpy as np
import pytest
import xarray as xr

from railgear_jax import (
    ASSUMPTIONS,
    Vehicle,
    load_sweep_spec,
    open_sweep,
    run_sweep,
    with_assumption,
)
from railgear_jax.study.findings import (
    FINDINGS,
    LEADING,
    SPAN_CASES,
    SPAN_FORM,
    SPAN_LENGTHS_MM,
    SPAN_SPEEDS_KMH,
    analyse_global,
    case_keys,
    decisive,
    design_points,
    design_spec,
    global_study,
    latin_hypercube,
    rank_significance,
)

CHANNELS = ["gearbox_acc_z", "gearbox_acc_x"]


@pytest.mark.parametrize("n, k, seed", [(2, 1, 0), (17, 6, 3), (64, 6, 0)])
def test_latin_hypercube_one_point_per_stratum(n, k, seed):
    u = latin_hypercube(n, k, seed)
    assert u.shape == (n, k)
    assert np.all((u >= 0) & (u < 1))
    strata = np.floor(u * n).astype(int)
    for j in range(k):
        assert sorted(strata[:, j]) == list(range(n))


def test_design_points_within_ranges_and_stratified():
    x = design_points(LEADING, 12, seed=5)
    lo = np.array([ASSUMPTIONS[m].low for m in LEADING])
    hi = np.array([ASSUMPTIONS[m].high for m in LEADING])
    assert np.all((x >= lo) & (x <= hi))
    strata = np.floor((x - lo) / (hi - lo) * 12).astype(int)
    assert all(sorted(strata[:, j]) == list(range(12)) for j in range(len(LEADING)))


def test_refusals():
    with pytest.raises(ValueError, match=r"n must be an int >= 2.*got n=1"):
        latin_hypercube(1, 3)
    with pytest.raises(ValueError, match=r"'adhesion_d' cannot be swept: it is tied"):
        case_keys("adhesion_d")
    with pytest.raises(ValueError, match=r"'spall_edge_width' cannot be swept.*PEMQuadrature.edge_width"):
        case_keys("spall_edge_width")
    with pytest.raises(ValueError, match=r"points must be \(n, 6\)"):
        design_spec(LEADING, points=np.zeros((3, 2)))


def test_design_spec_round_trip_on_the_vehicle_leaves(tmp_path):
    # adhesion_c sets two leaves (c and d): both must carry the value
    names = (*LEADING, "adhesion_c")
    path = tmp_path / "design.toml"
    design_spec(names, 3, seed=2, path=path)
    spec = load_sweep_spec(path)
    x = design_points(names, 3, seed=2)
    assert spec.mode == "list" and spec.n_cases == 6
    si = spec.cases()
    np.testing.assert_array_equal(si["spall_length"], [0.0, 0.02] * 3)
    np.testing.assert_allclose(si["speed"], 70.0 / 3.6, rtol=1e-15)
    per_case = spec.case_values()
    vkeys = [k for k in spec.swept_keys if k.startswith("vehicle.")]
    assert "vehicle.adhesion_d" in vkeys
    base = Vehicle()
    for c in range(spec.n_cases):
        swept = base.replace({k[len("vehicle."):]: float(per_case[k][c]) for k in vkeys})
        expected = base
        for j, name in enumerate(names):
            expected = with_assumption(expected, name, float(x[c // 2, j]))
        for a, b in zip(jax.tree.leaves(swept), jax.tree.leaves(expected), strict=True):
            np.testing.assert_array_equal(np.asarray(a), np.asarray(b))


def test_rank_correlation_against_scipy_and_its_significance_level():
    import scipy.stats

    rng = np.random.default_rng(0)
    x, y = rng.random((50, 3)), rng.random(50)
    rho, _, _ = decisive(x, y + x[:, 0])
    np.testing.assert_allclose(rho, [scipy.stats.spearmanr(x[:, j], y + x[:, 0]).statistic for j in range(3)], rtol=1e-12)
    # independent draws: |rho| beyond the 5 % level about 5 % of the time (binomial sd 0.5 %)
    n, trials = 64, 2000
    rhos = np.array([decisive(rng.random((n, 1)), rng.random(n))[0][0] for _ in range(trials)])
    assert np.mean(np.abs(rhos) > rank_significance(n)) == pytest.approx(0.05, abs=0.02)


# ---- the analysis on a synthetic store ----------------------------------------------------------


def _scaled(x, name):
    a = ASSUMPTIONS[name]
    return (x - a.low) / (a.high - a.low) - 0.5


def _synthetic(n=40, seed=7, perm_seed=None):
    """open_sweep's layout for a design of n points at 0 and 20 mm; the CF change at 20 mm is
    8 + 6 s(lever) - 3 s(wheel radius) % (s: the value scaled to [-0.5, 0.5] over its range),
    the longitudinal one 2.5 points below it, the others +0.5 %."""
    x = design_points(LEADING, n, seed=seed)
    i_lever, i_wheel = LEADING.index("gearbox_suspender_lever"), LEADING.index("wheel_radius")
    y = 8.0 + 6.0 * _scaled(x[:, i_lever], LEADING[i_lever]) - 3.0 * _scaled(x[:, i_wheel], LEADING[i_wheel])
    healthy = {"crest_factor": 2.0, "rms": 3.0, "kurtosis": 3.5, "variance": 9.0}
    data = {}
    for k, h in healthy.items():
        v = np.full((n, 2, 2, 1), h)  # (point, length, channel, wheelset)
        if k == "crest_factor":
            v[:, 1, 0, 0] *= 1 + y / 100
            v[:, 1, 1, 0] *= 1 + (y - 2.5) / 100
        else:
            v[:, 1] *= 1.005
        data[k] = v.reshape(2 * n, 2, 1)
    order = np.arange(2 * n) if perm_seed is None else np.random.default_rng(perm_seed).permutation(2 * n)
    coords = {"case": np.arange(2 * n), "channel": CHANNELS, "wheelset": [1],
              "spall_length_mm": ("case", np.tile([0.0, 20.0], n)[order])}
    for j, m in enumerate(LEADING):
        coords[case_keys(m)[0]] = ("case", np.repeat(x[:, j], 2)[order])
    ds = xr.Dataset({k: (("case", "channel", "wheelset"), v[order]) for k, v in data.items()}, coords=coords)
    ds["status"] = ("case", np.zeros(2 * n, dtype=np.int64))
    ds.attrs.update({"fixed.speed_kmh": 70.0, "window_s": 0.2})
    return ds, x, y


def _rows(design, x):
    """The row of `design` holding each point of x."""
    return [int(np.flatnonzero(np.all(design == p, axis=1))[0]) for p in x]


def test_analysis_recovers_a_known_dependence():
    ds, x, y = _synthetic()
    g = analyse_global(ds)
    assert g.names == LEADING
    rows = _rows(g.design, x)
    np.testing.assert_allclose(g.values["cf_change_20mm"][rows], y, rtol=1e-12)
    np.testing.assert_allclose(g.values["longitudinal_gap"], 2.5, rtol=1e-9)
    np.testing.assert_allclose(g.values["others_below_1pct"], 0.5, rtol=1e-9)
    # the paper's "about +8 %": 6 to 10 %
    frac, m = g.fraction("cf_change_20mm")
    assert m == 40 and frac == pytest.approx(np.mean(np.abs(y - 8.0) <= 2.0))
    assert g.positive("cf_change_20mm") == np.mean(y > 0)
    assert g.fraction("others_below_1pct") == (1.0, 40) and g.fraction("longitudinal_gap") == (1.0, 40)
    ranked = g.ranking("cf_change_20mm")
    assert [r[0] for r in ranked[:2]] == ["gearbox_suspender_lever", "wheel_radius"]
    assert ranked[0][1] > 0 > ranked[1][1]
    # exactly linear: the SRCs are the coefficients times sd(x_j) / sd(y), none on the others
    src = {r[0]: r[2] for r in ranked}
    for name, b in (("gearbox_suspender_lever", 6.0), ("wheel_radius", -3.0)):
        a = ASSUMPTIONS[name]
        expected = b / (a.high - a.low) * x[:, LEADING.index(name)].std() / y.std()
        assert src[name] == pytest.approx(expected, rel=1e-9)
    assert all(abs(src[n]) < 1e-9 for n in LEADING if n not in ("gearbox_suspender_lever", "wheel_radius"))
    assert g.r2("cf_change_20mm") == pytest.approx(1.0, abs=1e-9)
    hi = g.extremes("cf_change_20mm")["max"]
    assert hi[0] == pytest.approx(y.max()) and hi[1]["gearbox_suspender_lever"] == x[np.argmax(y), 1]


def test_analysis_pairs_cases_by_design_point_not_order():
    ds, x, y = _synthetic(n=12, perm_seed=1)
    g = analyse_global(ds)
    np.testing.assert_allclose(g.values["cf_change_20mm"][_rows(g.design, x)], y, rtol=1e-12)


def test_analysis_failed_case_not_measured_and_missing_case_refused():
    ds, _, _ = _synthetic(n=10)
    ds["status"][3] = 1
    g = analyse_global(ds)
    assert np.isnan(g.values["cf_change_20mm"]).sum() == 1 and g.fraction("cf_change_20mm")[1] == 9
    with pytest.raises(ValueError, match=r"exactly one case at each of its \(speed km/h, spall length mm\) \[\(70.0, 0.0\), \(70.0, 20.0\)\]"):
        analyse_global(ds.isel(case=slice(1, None)))


def _synthetic_span(n=24, seed=3):
    """open_sweep's layout for a span-form design of n points: the healthy vertical CF is
    2 v^b (v in km/h) with b = 0.4 s(lever), the longitudinal one 3 v^(2b); the vertical CF
    change is 0.3 points per mm of spall, the other indicators rise 0.1 % per mm."""
    x = design_points(LEADING, n, seed=seed)
    b = 0.4 * _scaled(x[:, LEADING.index("gearbox_suspender_lever")], "gearbox_suspender_lever")
    speed, length = (np.array(c) for c in zip(*SPAN_CASES))
    cf_z = 2.0 * speed[None, :] ** b[:, None] * (1 + 0.003 * length[None, :])  # (point, case)
    cf_x = 3.0 * speed[None, :] ** (2 * b[:, None]) * (1 + 0.001 * length[None, :])
    other = np.broadcast_to(1 + 0.001 * length, cf_z.shape)
    m = len(SPAN_CASES)
    data = {"crest_factor": np.stack([cf_z, cf_x], axis=-1)}
    data.update({k: np.stack([h * other, h * other], axis=-1) for k, h in (("rms", 3.0), ("kurtosis", 3.5), ("variance", 9.0))})
    coords = {"case": np.arange(n * m), "channel": CHANNELS, "wheelset": [1],
              "speed_kmh": ("case", np.tile(speed, n)), "spall_length_mm": ("case", np.tile(length, n))}
    for j, name in enumerate(LEADING):
        coords[case_keys(name)[0]] = ("case", np.repeat(x[:, j], m))
    ds = xr.Dataset({k: (("case", "channel", "wheelset"), v.reshape(n * m, 2, 1)) for k, v in data.items()}, coords=coords)
    ds["status"] = ("case", np.zeros(n * m, dtype=np.int64))
    ds.attrs.update({"window_s": 0.25})
    return ds, x, b


def test_span_analysis_recovers_power_laws_and_a_line():
    ds, x, b = _synthetic_span()
    g = analyse_global(ds, form=SPAN_FORM)
    rows = _rows(g.design, x)
    np.testing.assert_allclose(g.values["cf_speed_slope"][rows], b, atol=1e-12)
    assert g.speeds_kmh == SPAN_SPEEDS_KMH
    # spread of c v^b over the speeds, longitudinal (2b) over vertical (b)
    v = np.asarray(SPAN_SPEEDS_KMH)
    def sp(e):
        y = v[None, :] ** e[:, None]
        return np.ptp(y, axis=1) / y.mean(axis=1)
    np.testing.assert_allclose(g.values["longitudinal_cf_oscillates_more"][rows], sp(2 * b) / sp(b), rtol=1e-9)
    np.testing.assert_allclose(g.values["cf_linear_in_length"], 1.0, atol=1e-12)
    # the smallest rise: 0.1 % per mm of the other indicators over the 4 mm steps
    np.testing.assert_allclose(g.values["indicators_monotonic"], 0.1 * np.diff(SPAN_LENGTHS_MM).min(), rtol=1e-9)
    assert g.fraction("cf_speed_slope") == (pytest.approx(np.mean(b > 0)), 24)
    assert g.ranking("cf_speed_slope")[0][0] == "gearbox_suspender_lever"
    with pytest.raises(ValueError, match=r"span form needs exactly one case.*1 case\(s\) outside them"):
        analyse_global(ds.assign_coords(speed_kmh=ds.speed_kmh.where(ds.case != 0, 15.0)), form=SPAN_FORM)


def test_the_registry_predicate_decides():
    ds, _, _ = _synthetic(n=16)
    g = analyse_global(ds)
    f = FINDINGS["cf_change_20mm"]
    np.testing.assert_array_equal(g.holds["cf_change_20mm"], [float(f.holds(v)) for v in g.values["cf_change_20mm"]])


# ---- a tiny real run -------------------------------------------------------------------------------


@pytest.mark.slow  # 40 to 65 s on the shared 2-core machine, nearly all of it compiling the simulator
def test_tiny_design_runs_through_the_sweep_engine_and_resumes(tmp_path):
    spec = design_spec(LEADING, 2, seed=0, duration_s=0.05, window_s=0.04, chunk_size=2)
    store = tmp_path / "store"
    g = global_study(spec, store, progress=False)
    again = run_sweep(spec, store, progress=False)
    assert again.computed == [] and again.cases_computed == 0 and len(again.skipped) == 2
    ds = open_sweep(store)
    assert (ds["status"].values == 0).all()
    cf = ds["crest_factor"].sel(channel="gearbox_acc_z").isel(wheelset=0).values.reshape(2, 2)
    direct = 100.0 * (cf[:, 1] / cf[:, 0] - 1.0)
    rows = _rows(g.design, design_points(LEADING, 2, seed=0))
    np.testing.assert_allclose(g.values["cf_change_20mm"][rows], direct, rtol=1e-12)
    assert g.speeds_kmh == (70.0,) and g.window_s == pytest.approx(0.04)
