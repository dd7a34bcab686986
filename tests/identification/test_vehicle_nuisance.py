"""Vehicle parameters estimated as nuisance (`identify(nuisance=(..., "coupling_torsional_stiffness"))`):
the names allowed, the prior over the plausible range, and the model they set."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from _shared import VEHICLE, record

import railgear_jax as rg
from railgear_jax.identification import LEADING_VEHICLE_NUISANCE, build_problem, forward_model, to_coordinate

NAME = "coupling_torsional_stiffness"


@pytest.mark.parametrize("bad", ["stiffness", "spall_edge_width", "face_width_typo"])
def test_a_name_that_is_no_vehicle_assumption_is_refused_with_what_is_allowed(bad):
    with pytest.raises(ValueError, match=rf"nuisance: '{bad}' is not one of damping_ratio, .* nor a physical assumption"):
        build_problem(None, VEHICLE, nuisance=("damping_ratio", bad))


def test_a_repeated_name_is_refused():
    with pytest.raises(ValueError, match="nuisance has repeated names"):
        build_problem(None, VEHICLE, nuisance=(NAME, NAME))


def test_the_command_passes_vehicle_nuisance_and_refuses_a_bad_name(tmp_path, capsys, monkeypatch):
    """`railgear identify --vehicle-nuisance NAMES`: identify's nuisance is DEFAULT_NUISANCE and
    the names; an unknown name is refused with the library's message before anything runs."""
    from railgear_jax import cli
    from railgear_jax.identification import DEFAULT_NUISANCE, _identify
    from test_drives import _fake

    path = tmp_path / "r.nc"
    record(duration=0.4).to_netcdf(path)
    asked = []

    def fake(rec, vehicle, *, nuisance, **kw):
        asked.append(nuisance)
        return _fake({1: 40.0}, given=True)

    monkeypatch.setattr(_identify, "identify", fake)
    argv = ["identify", str(path), "--wheelset", "1", "--out", str(tmp_path / "a.json")]
    assert cli.main(argv + ["--vehicle-nuisance", f"{NAME}, wheel_radius"]) == 0
    assert asked == [DEFAULT_NUISANCE + (NAME, "wheel_radius")]
    assert cli.main(argv + ["--vehicle-nuisance", "leading"]) == 0
    assert asked[-1] == DEFAULT_NUISANCE + LEADING_VEHICLE_NUISANCE
    assert cli.main(argv + ["--vehicle-nuisance", "stiffness"]) == 2
    assert "nuisance: 'stiffness' is not one of" in capsys.readouterr().err and len(asked) == 2


@pytest.fixture(scope="module")
def problems():
    rec = record(duration=0.5)
    return (build_problem(rec, VEHICLE, nuisance=("damping_ratio",)),
            build_problem(rec, VEHICLE, nuisance=("damping_ratio", NAME)))


def test_the_prior_is_the_vehicles_value_over_its_plausible_range(problems):
    _, p = problems
    a = rg.ASSUMPTIONS[NAME]
    s = p.settings
    assert s.free == ("length", "damping_ratio", NAME) and s.names[-1] == NAME
    i = s.names.index(NAME)
    assert (p.lo[i], p.hi[i]) == (a.low, a.high)
    assert p.fixed[i] == p.prior_mean[i] == float(VEHICLE.kc) == a.value
    assert p.prior_sd[i] == pytest.approx((a.high - a.low) / 4)


def test_the_estimated_value_sets_the_model_as_with_assumption_does(problems):
    """The model at a vehicle-nuisance value x is the model of `with_assumption(vehicle, name, x)`."""
    plain, est = problems
    a = rg.ASSUMPTIONS[NAME]
    x = 1.3 * a.value
    i = est.settings.names.index(NAME)
    theta = jnp.array([to_coordinate(8e-3, est.lo[0], est.hi[0]), 0.1, to_coordinate(x, est.lo[i], est.hi[i])])
    p = est.physical(theta)
    assert float(p[i]) == pytest.approx(x, rel=1e-12)
    v = 60.0 * rg.KMH
    got = forward_model(est, VEHICLE).case(p, v)
    want = forward_model(plain, rg.with_assumption(VEHICLE, NAME, x)).case(p[:i], v)
    assert float(got.vehicle.kc) == pytest.approx(x, rel=1e-12)
    leaves = jax.tree.leaves(jax.tree.map(lambda g, w: bool(np.allclose(g, w, rtol=1e-13, atol=0)), got, want))
    assert all(leaves)
    # and the derivative reaches the model: the case's coupling stiffness moves with theta
    d = jax.jacfwd(lambda th: forward_model(est, VEHICLE).case(est.physical(th), v).vehicle.kc)(theta)
    assert float(d[-1]) > 0 and float(d[0]) == 0.0


@pytest.mark.slow
def test_sensitivity_matches_central_differences_of_the_model_features():
    """`vehicle_sensitivity`'s shift (forward mode through the model window) against central
    differences of the same window's TSA amplitudes, the vehicle rebuilt by `with_assumption`."""
    from railgear_jax.identification import DEFAULT_NUISANCE, PRIORS, vehicle_sensitivity
    from railgear_jax.identification import _features as F
    from railgear_jax.identification import _problem, _residuals

    rec = record(duration=0.5)
    (got,) = vehicle_sensitivity(rec, names=(NAME,))
    problem = build_problem(rec, VEHICLE, nuisance=DEFAULT_NUISANCE)
    p0 = jnp.asarray(problem.fixed).at[0].set(10e-3)
    for i, n in enumerate(DEFAULT_NUISANCE):
        p0 = p0.at[3 + i].set(PRIORS[n][0])
    orders = np.asarray(problem.settings.orders)

    @jax.jit
    def amplitudes(veh):
        v, y = _residuals.speed_and_cold_state(problem, VEHICLE, p0)  # the start state at the default, as the sensitivity's
        out, angle, _ = forward_model(problem, veh)(p0, v, y)
        return F.tsa_statistics(out.T, angle, _problem.MODEL_REVS, orders)[0].reshape(-1)

    a = rg.ASSUMPTIONS[NAME]
    h = 1e-3 * a.value
    d = (amplitudes(rg.with_assumption(VEHICLE, NAME, a.value + h)) - amplitudes(rg.with_assumption(VEHICLE, NAME, a.value - h))) / (2 * h)
    shift = float(np.linalg.norm(np.asarray(d) / problem.sigma)) * got.sd
    assert got.sd == pytest.approx((a.high - a.low) / 4)
    assert got.shift == pytest.approx(shift, rel=1e-3)


OFF_DEFAULTS = {"primary_vertical_stiffness": 1.15, "gearbox_suspender_longitudinal_stiffness": 0.80,
                "coupling_torsional_stiffness": 1.25}
"""A vehicle whose assumed parameters are not the model's: three stiffnesses moved by +15 %, -20 %
and +25 % (a fit holding them at the defaults read 10 mm as about 15 mm [0, 21], not detected)."""


@pytest.mark.slow
def test_a_vehicle_off_the_defaults_is_identified_with_the_leading_parameters_estimated():
    """2 s, smooth, 60 km/h, 10 mm on drive 1, the vehicle of OFF_DEFAULTS: with
    LEADING_VEHICLE_NUISANCE estimated (one of the three moved is among them) the interval holds
    the truth, the spall is detected, and the coupling's torsional stiffness is recovered."""
    from test_identify import simulate_record

    from railgear_jax.identification import DEFAULT_NUISANCE

    moved = {n: f * rg.ASSUMPTIONS[n].value for n, f in OFF_DEFAULTS.items()}
    rec, truth = simulate_record(60.0, 10.0, seed=3, duration=2.0, assumptions=moved)
    r = rg.identify(rec, wheelset=1, nuisance=DEFAULT_NUISANCE + LEADING_VEHICLE_NUISANCE)
    print(r, {n: r.estimate[n] for n in LEADING_VEHICLE_NUISANCE})
    lo, hi = r.interval_95["length"]
    assert r.detected and lo <= truth["length"] <= hi and hi - lo < 4e-3, r
    k = rg.ASSUMPTIONS[NAME]
    assert abs(r.estimate[NAME] - moved[NAME]) < 0.1 * (k.high - k.low), r.estimate[NAME]


@pytest.mark.parametrize("rho", [0.0, 0.5, 0.9, 0.97])
def test_vehicle_widening_is_one_over_sqrt_one_minus_rho_squared_and_sets_the_status(rho):
    """Two features, the length's and a vehicle entry's Jacobian columns at correlation rho (and
    a third, independent nuisance): the length's sd widens by 1 / sqrt(1 - rho^2) when the
    vehicle entry is estimated (the Gaussian conditional variance), and the status becomes
    vehicle_confounded exactly when that exceeds VEHICLE_CONFOUNDING_LIMIT."""
    from railgear_jax.identification import VEHICLE_CONFOUNDING_LIMIT, vehicle_widening
    from railgear_jax.identification import _laplace

    rng = np.random.default_rng(3)
    q, _ = np.linalg.qr(rng.standard_normal((40, 3)))
    J = 30.0 * np.stack([q[:, 0], rho * q[:, 0] + np.sqrt(1 - rho**2) * q[:, 1], q[:, 2]], axis=1)
    vehicle = np.array([False, True, False])
    expect = 1.0 / np.sqrt(1.0 - rho**2)
    assert vehicle_widening(J.T @ J, vehicle) == pytest.approx(expect, rel=1e-9)
    assert vehicle_widening(J.T @ J, np.zeros(3, bool)) == 1.0
    lo, hi = np.array([0.0, 0.0, 0.0]), np.array([1.0, 1.0, 1.0])
    lap = _laplace.laplace(np.zeros(3), J, lo, hi, n_features=40, n_unknowns=1, vehicle=vehicle)
    assert lap.vehicle_widening == pytest.approx(expect, rel=1e-9)
    assert _laplace.status(True, lap, 1) == ("vehicle_confounded" if expect > VEHICLE_CONFOUNDING_LIMIT else "converged")


def test_only_vehicle_entries_widen_the_length():
    """The columns `identify` hands to `vehicle_widening`: neither the spall's sizes nor the
    fit's own nuisance count as vehicle entries (the length's own column among them would
    make the widening meaningless)."""
    from railgear_jax.identification import NUISANCE, UNKNOWNS
    from railgear_jax.identification import _priors

    assert not any(_priors.is_vehicle_nuisance(n) for n in UNKNOWNS + NUISANCE)
    assert all(_priors.is_vehicle_nuisance(n) for n in LEADING_VEHICLE_NUISANCE)
