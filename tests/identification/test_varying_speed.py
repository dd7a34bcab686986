"""Records at varying speed: the tracked pinion angle, the speed bands, their refusals and the
joint fit.

Fast tests use synthetic records whose pinion angle is known by construction: pinion-locked
tones sum_k A_k cos(k theta + phi_k) (k = 22 the mesh) on a speed ramp, the wheels creeping
0.5-0.9 % faster than the speed channel says, in white noise. The slow tests use a simulated
traction run (full traction from 50 km/h on a smooth track, step 1e-5 s and 128 points per mesh
as the identification never runs, nuisance off its defaults, 10 % noise).
"""

import math

import numpy as np
import pytest

import railgear_jax as rg
from railgear_jax import KMH
from railgear_jax.identification import RecordError, build_problem, identify, record_from_arrays

from _shared import VEHICLE

FS = 10_000.0
ORDERS = {3: 0.4, 7: 0.6, 10: 0.5, 22: 1.0, 44: 0.3}  # pinion order -> amplitude, m/s^2


def _ramp(v0_kmh, v1_kmh, duration, *, creep=(0.005, 0.002), noise=1.0, seed=0):
    """(time, signal, speed channel, true pinion angle): a synthetic record on a linear speed ramp."""
    t = np.arange(int(duration * FS)) / FS
    v = (v0_kmh + (v1_kmh - v0_kmh) * t / duration) * KMH
    rolling = v * (1.0 + creep[0] + creep[1] * t)
    theta = VEHICLE.ratio / float(VEHICLE.wheel_radius) * np.concatenate([[0.0], np.cumsum(0.5 * (rolling[1:] + rolling[:-1])) / FS])
    rng = np.random.default_rng(seed)
    x = sum(a * np.cos(k * theta + 0.7 * k) for k, a in ORDERS.items()) + noise * rng.standard_normal(t.size)
    return t, x, v, theta


def _record(v0_kmh, v1_kmh, duration, **kw):
    t, x, v, _ = _ramp(v0_kmh, v1_kmh, duration, **kw)
    return record_from_arrays(t, x, v, acc_x=x[::-1].copy())


def test_tracked_angle_follows_the_pinion_through_a_speed_ramp():
    from railgear_jax.identification import track_angle

    t, x, v, theta = _ramp(45.0, 60.0, 2.0)
    err = track_angle(t, x, v, VEHICLE) - theta
    err -= err.mean()
    assert np.abs(err).max() < 0.005 * 2 * math.pi  # 1/200 revolution over ~70 revolutions
    # the speed channel alone misses the creep: a quarter of a revolution over the record
    speed_only = VEHICLE.ratio / float(VEHICLE.wheel_radius) * np.cumsum(v) / FS - theta
    assert np.ptp(speed_only) > 0.2 * 2 * math.pi


def test_bands_span_their_width_and_hold_their_revolutions():
    from railgear_jax.identification import BAND_REVOLUTIONS, BAND_WIDTH, MAX_BANDS, cut_bands, track_angle

    # full traction (~1 m/s^2) over 33 % and 11 % of speed
    for v1, duration, n_expected in ((60.0, 4.0, MAX_BANDS), (50.0, 1.5, 2)):
        t, x, v, theta = _ramp(45.0, v1, duration)
        bands = cut_bands(t, track_angle(t, x, v, VEHICLE))
        assert len(bands) == n_expected
        for b, c in zip(bands, bands[1:]):
            assert b.stop <= c.start  # disjoint, in time order on a rising speed
        for b in bands:
            rate = np.diff(theta[b]) * FS
            assert np.ptp(rate) / np.mean(rate) <= BAND_WIDTH * 1.02
            assert (theta[b.stop - 1] - theta[b.start]) / (2 * math.pi) >= BAND_REVOLUTIONS


def test_band_features_of_a_constant_speed_record_match_the_whole_record():
    """A constant-speed record cut in two halves, each fitted on its tracked angle, reads the
    whole record's TSA amplitudes (from its mesh line) within the halves' noise."""
    from railgear_jax.identification import track_angle

    t, x, v, _ = _ramp(55.0, 55.0, 1.0, creep=(0.004, 0.0), noise=2.0)
    rec = record_from_arrays(t, x, v)
    whole = build_problem(rec, VEHICLE)
    angle = track_angle(t, x, v, VEHICLE)
    n = t.size // 2
    for b in (slice(0, n), slice(n, t.size)):
        a = angle[b] - angle[b.start]
        half = build_problem(rec.isel(time=b), VEHICLE, tracking=(a[-1] / (2 * math.pi * (t[b][-1] - t[b][0])), a))
        assert abs(float(half.shaft) / float(whole.shaft) - 1.0) < 1e-4
        z = (half.measured - whole.measured) / half.sigma
        assert np.max(np.abs(z)) < 4.5 and np.sqrt(np.mean(z**2)) < 1.5
        tones = [i for i, name in enumerate(whole.feature_names) if int(name.split()[-1]) in ORDERS]
        assert len(tones) == len(ORDERS) and np.all(np.abs(z[tones]) < 3.0)  # not smeared by the tracking


def test_band_problems_share_one_program_and_sweep_their_band():
    from railgear_jax.identification import BAND_WIDTH, _bands, _problem

    t, x, v, _ = _ramp(50.0, 57.0, 2.0)
    bands = _bands.band_problems(record_from_arrays(t, x, v, acc_x=x[::-1].copy()), VEHICLE, {"wheelset": 1})
    stacked = _problem.stack(bands.problems)  # refused unless the bands share one compiled program
    assert stacked.measured.shape[0] == len(bands.problems) == 3  # 14 % of speed: three 4 % bands
    assert np.all(np.diff(bands.speeds) > 0) and v.min() < bands.speeds.min() and bands.speeds.max() < v.max()
    # each band sweeps at most its width, rising through its mean speed
    assert np.all(bands.sweeps[:, 0] < 1.0) and np.all(bands.sweeps[:, 1] > 1.0)
    assert np.all(bands.sweeps[:, 1] - bands.sweeps[:, 0] <= BAND_WIDTH * 1.02)
    # the pinion's angular acceleration: d/dt of v (1 + 0.005 + 0.002 t) z_g / (z_p r_w) at each
    # band's mean speed (the ramp, 7 km/h in 2 s, and the creep's growth)
    tk = (bands.speeds / KMH - 50.0) / 7.0 * 2.0
    dv = 7.0 * KMH / 2.0
    expected = (dv * (1.005 + 0.002 * tk) + bands.speeds * 0.002) * VEHICLE.ratio / float(VEHICLE.wheel_radius)
    np.testing.assert_allclose(bands.accelerations, expected, rtol=0.005)


@pytest.fixture
def no_compile(monkeypatch):
    from railgear_jax.identification import _joint

    def boom(*a, **k):
        raise AssertionError("compiled for a refused record")

    monkeypatch.setattr(_joint, "joint_fit_program", boom)


PER_METRE = VEHICLE.ratio / (2 * math.pi * float(VEHICLE.wheel_radius))  # pinion revolutions per metre


def _band_revolutions(v_kmh, acc):
    """Revolutions of a BAND_WIDTH band at v (km/h) accelerating at acc (m/s^2), creep left out."""
    from railgear_jax.identification import BAND_WIDTH

    return BAND_WIDTH * (v_kmh * KMH) ** 2 / acc * PER_METRE


NUMBER = r"(\d+\.\d+)"
REFUSED = {  # record, message (numbers as groups), the numbers' expected values
    "decelerating": (lambda: _record(60.0, 50.0, 1.0), "speed falls from 60.0 to 50.0 km/h over the record: the model's windows "
                     "run at full traction torque; a decelerating \\(coasting or braking\\) record is not supported", lambda g: ()),
    "too short": (lambda: _record(50.0, 56.0, 0.25), f"the record is too short: {NUMBER} pinion revolutions in 0.25 s; a record at "
                  "varying speed needs at least 10 in each speed band", lambda g: (53.0 * KMH * 0.25 * PER_METRE,)),
    "too few revolutions per band": (lambda: _record(50.0, 62.0, 1.0), f"the speed band at {NUMBER} km/h \\(\\+-2 %\\) holds {NUMBER} "
                                     f"pinion revolutions \\(the record accelerates at {NUMBER} m/s\\^2 there\\); at least 10 are "
                                     "needed per band", lambda g: (51.0, _band_revolutions(float(g[0]), 12 * KMH), 12 * KMH)),
    "above the model's speed range": (lambda: _record(70.0, 85.0, 1.0), "speed reaches 85.0 km/h, above the model's range for a "
                                      "record at varying speed \\(up to 80 km/h", lambda g: ()),
}


@pytest.mark.parametrize("case", sorted(REFUSED))
def test_varying_record_refused_before_compiling(case, no_compile):
    import re

    make, words, expected = REFUSED[case]
    with pytest.raises(RecordError) as err:
        identify(make())
    m = re.search(words, str(err.value))
    assert m, str(err.value)
    got = [float(x) for x in m.groups()]
    # the first band's centre sits half a band above the record's lowest pinion speed, which
    # runs 0.5 % above the speed channel (the creep): 51.0 km/h for 50 km/h
    np.testing.assert_allclose(got, expected(m.groups()), rtol=0.05)


def test_varying_record_in_a_batch_refused(no_compile):
    from _shared import record

    with pytest.raises(RecordError, match="record 1 of the batch changes speed"):
        identify([record(), _record(50.0, 58.0, 1.0)])


STABLE_S, RAMP_S, SETTLE_S = 0.2, 0.1, 0.5


def simulate_traction_record(start_kmh, length_mm, *, traction_s, seed, track=None, noise=0.10):
    """A traction-run record: `traction_s` s of full traction after STABLE_S s at `start_kmh`, a
    torque ramp of RAMP_S s and SETTLE_S s (the ramp's transient) that are cut off; step 1e-5 s,
    128 points per mesh, nuisance drawn off the identification's defaults, the spall on a random
    tooth of drive 1, `noise` times each channel's RMS of white noise. Returns (record, truth, the
    simulation's Dataset over the record's time)."""
    from railgear_jax.vehicle import TractionRun

    rng = np.random.default_rng(seed)
    truth = dict(mesh_damping_ratio=rng.uniform(0.05, 0.10), eccentricity_error=rng.uniform(5e-6, 15e-6),
                 manufacturing_error=rng.uniform(2e-6, 8e-6))
    tooth = int(rng.integers(0, 22))
    ds = rg.simulate(rg.Vehicle(**truth), TractionRun(start_speed=start_kmh * KMH, stable_time=STABLE_S, ramp_time=RAMP_S,
                                                      traction_time=RAMP_S + SETTLE_S + traction_s),
                     rg.Spall(length_mm * 1e-3, 4e-3, 4e-3, tooth=tooth), dt=1e-5, points_per_mesh=128, sample_rate=FS,
                     spall_wheelset=1, track=track, seed=int(rng.integers(1000, 10**6)), progress=False)
    cut = STABLE_S + RAMP_S + SETTLE_S
    ds = ds.sel(time=slice(cut - 1e-9, None))
    ds = ds.assign_coords(time=("time", ds.time.values - ds.time.values[0], {"units": "s"}))
    rec = ds[["gearbox_acc_z", "gearbox_acc_x", "speed"]].copy(deep=True)
    for c in ("gearbox_acc_z", "gearbox_acc_x"):
        a = rec[c].values
        rec[c].values = a + noise * np.sqrt(np.mean(a**2, axis=0)) * rng.standard_normal(a.shape)
    truth.update(length=length_mm * 1e-3, tooth=tooth)
    return rec, truth, ds


@pytest.fixture(scope="module")
def traction():
    """1.5 s of full traction from 52 to 57 km/h, 10 mm (smooth track)."""
    return simulate_traction_record(50.0, 10.0, traction_s=1.5, seed=3)


@pytest.mark.slow
def test_tracked_angle_is_the_simulated_pinion_angle(traction):
    """The simulator's pinion angle, read off its spalled drive's mesh stiffness (lowest once per
    revolution, where the spalled tooth meshes), against the angle tracked from the record."""
    from railgear_jax.identification import track_angle

    rec, _, ds = traction
    t = rec.time.values
    angle = track_angle(t, rec.gearbox_acc_z.sel(wheelset=1).values, rec.speed.values, VEHICLE)
    k_m = ds.mesh_stiffness.sel(wheelset=1).values
    rev = np.floor(angle / (2 * math.pi)).astype(int)
    n = int(rev.max())
    dips = np.array([np.flatnonzero(rev == r)[np.argmin(k_m[rev == r])] for r in range(1, n)])
    # the same tooth every revolution: revolution r's dip at a fixed angle + 2 pi r
    offset = (angle[dips] - 2 * math.pi * np.arange(1, n)) / (2 * math.pi)
    assert n > 50 and np.ptp(offset) < 0.01  # 1/100 revolution (a sample is 1/300)
    speed_only = np.cumsum(rec.speed.values) / FS * PER_METRE
    assert np.ptp(speed_only[dips] - np.arange(1, n)) > 0.1  # the creep, which the tracking removes


@pytest.mark.slow
def test_varying_speed_fit_recovers_the_truth(traction):
    rec, truth, _ = traction
    res = identify(rec)
    lo, hi = res.interval_95["length"]
    half = 0.5 * (hi - lo)
    L = truth["length"]
    out = res.to_json()
    bands = out["speed_bands_kmh"]
    v = rec.speed.values / KMH
    assert len(bands) == 2 and all(v.min() < b < v.max() for b in bands)  # 11 % of speed: two 4 % bands
    assert res.status == "converged" and res.detected
    assert lo <= L <= hi
    assert half < 2.0e-3  # a fifth of the spall's length
    assert abs(res.estimate["length"] - L) < 3 * half
