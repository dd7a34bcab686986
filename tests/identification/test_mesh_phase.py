"""The pinion angle of a constant-speed record follows its mesh phase revolution by revolution.

A track makes the pinion wander about its mean rotation; the TSA on the straight line of the mean
speed smears order k by about exp(-k^2 s^2 / 2). The fast test uses a synthetic record whose
pinion angle wanders by construction; the slow one the simulator on FRA 6 against the same spall
on a smooth track.
"""

import math

import numpy as np
import pytest

from railgear_jax import KMH
from railgear_jax.identification import WANDER_FLOOR, build_problem, follow_mesh_phase, record_from_arrays

from _shared import VEHICLE

FS = 10_000.0
ORDERS = {3: 0.4, 7: 0.6, 10: 0.5, 22: 1.0, 44: 0.3, 66: 0.2}  # pinion order -> amplitude, m/s^2


def _wandering(speed_kmh, duration, wander, *, noise=0.2, seed=3):
    """(record, mean angle, signal, true angle): pinion-locked tones on an angle that wanders by
    `wander` rad RMS (1.5 and 4 Hz) about the constant rotation of `speed_kmh`, in white noise."""
    t = np.arange(int(duration * FS)) / FS
    v = np.full(t.size, speed_kmh * KMH)
    mean_angle = VEHICLE.ratio / float(VEHICLE.wheel_radius) * v * t
    theta = mean_angle + wander * (np.sin(2 * math.pi * 1.5 * t) + np.sin(2 * math.pi * 4.0 * t + 1.0))
    rng = np.random.default_rng(seed)
    x = sum(a * np.cos(k * theta + 0.7 * k) for k, a in ORDERS.items()) + noise * rng.standard_normal(t.size)
    return record_from_arrays(t, x, v), mean_angle, x, theta


def _straight_line_amplitude(x, angle, k):
    """|order k| of x on `angle` over its whole revolutions: the DFT of a constant-speed record."""
    n = int(np.searchsorted(angle, 2 * math.pi * np.floor(angle[-1] / (2 * math.pi))))
    return float(np.abs(2.0 / n * np.sum(x[:n] * np.exp(-1j * k * angle[:n]))))


def test_features_of_a_wandering_pinion_read_as_of_a_steady_one():
    """The record of a pinion wandering by 0.015 rad RMS (1.5-3 times FRA 6's) reads the TSA amplitudes of
    the same record without the wander within 1 % (both through the same angular resampling,
    whose linear interpolation attenuates the high orders alike); on the straight line of the mean
    speed the wander smears the mesh harmonics 44 and 66 by more than 15 %."""
    orders = np.array(sorted(ORDERS))
    (steady, angle0, x0, _), (wandering, angle, x, _) = (_wandering(55.0, 2.0, w) for w in (0.0, 0.015))
    a0 = np.asarray(build_problem(steady, VEHICLE, orders=orders).measured)
    a = np.asarray(build_problem(wandering, VEHICLE, orders=orders).measured)
    np.testing.assert_allclose(a, a0, rtol=0.01)
    for k in (44, 66):
        assert _straight_line_amplitude(x, angle, k) < 0.85 * _straight_line_amplitude(x0, angle0, k)


def test_the_followed_angle_recovers_the_wander_and_a_steady_pinion_keeps_the_straight_line():
    zp = VEHICLE.gear.pinion_teeth
    rec, mean_angle, x, theta = _wandering(55.0, 2.0, 0.015)
    t = rec.time.values
    inner = slice(t.size // 10, -t.size // 10)  # the correction is held over the end revolutions
    err = (follow_mesh_phase(t, x, mean_angle, zp) - theta)[inner]
    wander = (theta - mean_angle)[inner]
    assert np.std(err - err.mean()) < 0.1 * np.std(wander)  # wander 0.015 rad RMS
    rec, mean_angle, x, _ = _wandering(55.0, 2.0, 0.3 * WANDER_FLOOR)
    np.testing.assert_allclose(follow_mesh_phase(t, x, mean_angle, zp), mean_angle - mean_angle[0], rtol=0, atol=1e-12)


@pytest.mark.slow
def test_fra6_mesh_harmonics_read_as_on_a_smooth_track():
    """The same drive, spall and nuisance on FRA 6 and on a smooth track, noise-free: the vertical
    channel's mesh harmonics agree within 2 % (on the straight line of the mean speed FRA 6 reads
    them 1, 4 and 10 % low), though the track adds its own response at the other orders."""
    import railgear_jax as rg
    from railgear_jax.vehicle import ConstantSpeed

    out = {}
    for track in ("fra6", None):
        ds = rg.simulate(VEHICLE, ConstantSpeed(62.0 * KMH, duration=2.5), rg.Spall(12e-3, 4e-3, 4e-3), sample_rate=FS,
                         spall_wheelset=2, track=track, seed=4321, progress=False)
        ds = ds.sel(time=slice(0.5 - 1e-9, None))
        ds = ds.assign_coords(time=("time", ds.time.values - ds.time.values[0], {"units": "s"}))
        out[track] = build_problem(ds, VEHICLE, wheelset=2, orders=np.array([22, 44, 66]),
                                    channels=("gearbox_acc_z",))
    np.testing.assert_allclose(out["fra6"].measured, out[None].measured, rtol=0.02)
