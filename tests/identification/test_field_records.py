"""The field-like benchmark records (benchmarks/_field_records.py): drawn from their seed alone,
20 dB on every housing, the vehicle drawn inside its ranges, the spall where the truth says.

The records here are tiny (0.1 s after 0.02 s of settling): these tests check the generator,
not the benchmark's records."""

import dataclasses
import inspect
import math
import pathlib
import sys

import numpy as np
import pytest

sys.path.insert(0, str(pathlib.Path(__file__).parents[2] / "benchmarks"))
import _field_records as FR

TINY = {"settle_s": 0.02}
SPEC = FR.FieldRecordSpec("tiny", "fra6", 0.1, speed_kmh=(55.0, 65.0), length_mm=(12.0, 16.0), drives=(3,), seed=11)
CHANNELS = ("gearbox_acc_z", "gearbox_acc_x")


@pytest.fixture(scope="module")
def spalled():
    """A tiny FRA 6 record of SPEC (index 0) and its truth, noisy and noiseless."""
    truth = FR.draw_truth(SPEC, 0)
    return truth, FR.simulate_truth(truth, **TINY), FR.simulate_truth(truth, noise=False, **TINY)


def test_a_record_is_made_from_its_seed_alone(spalled):
    truth, noisy, _ = spalled
    [(again, truth_again)] = FR.make_records(SPEC, 1, **TINY)
    assert truth_again == truth
    for c in CHANNELS:
        np.testing.assert_array_equal(again[c].values, noisy[c].values)
    other = dataclasses.replace(SPEC, seed=SPEC.seed + 1)
    t_other = FR.draw_truth(other, 0)
    assert t_other["track_seed"] != truth["track_seed"] and t_other["speed_kmh"] != truth["speed_kmh"]
    rec_other = FR.simulate_truth(t_other, **TINY)
    assert not np.allclose(rec_other["gearbox_acc_z"].values, noisy["gearbox_acc_z"].values)


def test_every_housing_channel_has_white_noise_at_20_dB(spalled):
    _, noisy, clean = spalled
    n = clean.sizes["time"]
    for c in CHANNELS:
        e = noisy[c].values - clean[c].values
        s = clean[c].values
        assert e.shape[1] == 4  # all four housings recorded
        ratio = np.sqrt(np.mean(e**2, axis=0)) / np.sqrt(np.mean(s**2, axis=0))
        # the RMS of n Gaussian samples has a relative sd of 1 / sqrt(2 n)
        np.testing.assert_allclose(ratio, FR.NOISE_FRACTION, rtol=4 / math.sqrt(2 * n))
        # white: lag-1 autocorrelation within 4 sd of 0 (the signal's own is near 1)
        r1 = np.sum(e[1:] * e[:-1], axis=0) / np.sum(e**2, axis=0)
        assert np.all(np.abs(r1) < 4 / math.sqrt(n)), r1


def test_spall_sits_on_the_drawn_drive(spalled):
    """The spall's signature (spalled minus healthy, same track and nuisance) is far larger in
    the drawn drive's housing than in any other."""
    truth, _, clean = spalled
    assert truth["drive"] == 3 and 0 <= truth["tooth"] < FR.TEETH
    assert int(clean.attrs["spall_wheelset"]) == truth["drive"]
    healthy = FR.simulate_truth(dict(truth, length=0.0), noise=False, **TINY)
    d = np.sqrt(np.mean((clean["gearbox_acc_z"].values - healthy["gearbox_acc_z"].values) ** 2, axis=0))
    others = np.delete(d, truth["drive"] - 1)
    assert d[truth["drive"] - 1] > 5 * others.max(), d


def test_drives_and_teeth_drawn_as_the_kind_says():
    spec = FR.FIELD_KINDS["smooth_2s_drive23"]
    draws = [FR.draw_truth(spec, k) for k in range(200)]
    assert {t["drive"] for t in draws} == {2, 3}
    assert {t["tooth"] for t in draws} == set(range(1, FR.TEETH))
    lo, hi = spec.length_mm
    assert all(lo <= 1e3 * t["length"] <= hi for t in draws)


def test_drawn_vehicle_lies_in_its_ranges_and_off_the_defaults():
    import railgear_jax as rg

    spec = FR.FIELD_KINDS["smooth_2s_vehicle"]
    names = FR.drawn_assumptions()
    assert {"primary_vertical_stiffness", "coupling_torsional_stiffness", "gearbox_suspender_longitudinal_stiffness",
            "gearbox_suspender_damping", "bogie_cg_height"} <= set(names)
    draws = [FR.draw_truth(spec, k) for k in range(200)]
    for t in draws:
        assert set(t["vehicle"]) == set(names)
        for n, a in names.items():
            assert a.low <= t["vehicle"][n] <= a.high and t["vehicle"][n] != a.value, (n, t["vehicle"][n])
    v = FR.true_vehicle(draws[0])
    for n, a in names.items():
        for p in a.paths:  # the model holds the drawn value, not the default
            obj = v
            for f in p.split(".")[1:]:
                obj = getattr(obj, f)
            assert float(obj) == pytest.approx(draws[0]["vehicle"][n], rel=1e-12), p
    assert float(v.mesh_damping_ratio) == draws[0]["nuisance"]["mesh_damping_ratio"]
    # a range over a decade is drawn log-uniform: its median is the geometric mean of the bounds
    a = rg.ASSUMPTIONS["coupling_torsional_stiffness"]
    med = np.median([t["vehicle"]["coupling_torsional_stiffness"] for t in draws])
    assert abs(math.log(med / math.sqrt(a.low * a.high))) < 0.25 * math.log(a.high / a.low), med
    b = rg.ASSUMPTIONS["primary_vertical_stiffness"]  # under a decade: uniform, median mid-range
    med = np.median([t["vehicle"]["primary_vertical_stiffness"] for t in draws])
    assert abs(med - 0.5 * (b.low + b.high)) < 0.15 * (b.high - b.low), med


def test_benchmark_resolution_is_finer_than_the_identifications():
    from railgear_jax.identification import build_problem

    defaults = inspect.signature(build_problem).parameters
    assert FR.FIELD_STEP < defaults["dt"].default
    assert FR.FIELD_POINTS_PER_MESH > defaults["points_per_mesh"].default
