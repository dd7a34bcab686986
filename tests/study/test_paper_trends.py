"""The paper's trends that are physics rather than tuning (Section 4.2), at fixed speeds.

1. On a smooth track the crest factor of the first gearbox housing's vertical acceleration
   rises monotonically with spall length (Fig. 8), here at 40 and 70 km/h. The CF is a
   maximum: over a record of only 0.3 s (7 pinion revolutions at 40 km/h) the regular
   vibration's peak need not fall on a spalled-tooth mesh, and the 4 mm spall then left
   the CF unchanged (-0.004 %); records of 0.7 s (17 revolutions) avoid that.
2. The high-pass (350 Hz) filtered RMS is less sensitive to speed than the raw one
   (Fig. 14 vs the raw signal): the filter removes the track-induced vibration, which grows
   with speed. What remains is the gear's own speed dependence (the mesh frequency passing
   housing modes), as large as on a smooth track: the filtered RMS is not speed-independent.

Every run here is one batch of 6 cases (ConstantSpeed, 1.0 s, 10 kHz output, the last
0.7 s analysed) with the same batched leaves (speeds, spalls, one track profile per case: the
smooth track is a profile of zeros), so all runs share one compiled program. Speeds of
30-70 km/h (the traction phase of the paper's run) keep the mesh fundamental (>= 420 Hz)
above the 350 Hz cut-off, so the filter removes the track's part, not the gear's own
vibration.
"""

import functools

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from railgear_jax import ButterworthFilter, ConstantSpeed, Spall, TrackProfile, sample_track, simulate

FS = 10_000.0
DURATION = 1.0  # s
RECORD = 0.7  # s: the last RECORD seconds are analysed
N = 6
LENGTHS_MM = np.array([0.0, 4.0, 8.0, 12.0, 16.0, 20.0])
SPEEDS_KMH = np.array([30.0, 38.0, 46.0, 54.0, 62.0, 70.0])
from _shared import VEHICLE as VEH


@functools.lru_cache(maxsize=None)
def _profile(name: str) -> TrackProfile:
    """One profile for every case, batched (N, nodes); "none" gives the level rail (zeros)."""
    reach = 8.0 + float(jnp.max(jnp.abs(VEH.wheelset_positions)))
    length = SPEEDS_KMH.max() / 3.6 * DURATION + 2 * reach + 200.0
    prof = sample_track(name, jax.random.PRNGKey(0), length, start=-reach - 100.0)
    return jax.tree.map(lambda a: jnp.broadcast_to(a, (N,) + a.shape), prof)


@functools.lru_cache(maxsize=None)
def _run(track: str, speeds_kmh: tuple, lengths_mm: tuple) -> np.ndarray:
    """Vertical acceleration of gearbox housing 1 over the last RECORD s, (N, samples), m/s^2."""
    sp = Spall(
        length=jnp.asarray(np.asarray(lengths_mm) * 1e-3),
        width=jnp.full(N, 4e-3),
        depth=jnp.full(N, 4e-3),
    )
    sc = ConstantSpeed(speed=jnp.asarray(np.asarray(speeds_kmh) / 3.6), duration=DURATION)
    ds = simulate(VEH, sc, sp, track=_profile(track), sample_rate=FS, chunk_time=DURATION, progress=False)
    assert np.all(ds.status.values == 0)
    z = ds.gearbox_acc_z.isel(wheelset=0).values
    return z[:, -int(round(RECORD * FS)) :]


def _crest_factor(x):
    return np.max(np.abs(x), axis=-1) / np.sqrt(np.mean(x**2, axis=-1))


def _rms(x):
    return np.sqrt(np.mean(x**2, axis=-1))


def _highpass(x):
    """The paper's 350 Hz high-pass (zero phase, the package filter) of a record, along its last axis."""
    return np.asarray(ButterworthFilter.paper_highpass(FS)(jnp.asarray(x)))


def _spread(values):
    """How much a quantity changes over the speed range: (max - min) / mean."""
    return float((values.max() - values.min()) / values.mean())


@pytest.mark.parametrize("speed_kmh", [40.0, 70.0])
def test_crest_factor_rises_monotonically_with_spall_length_on_smooth_track(speed_kmh):
    """70 km/h is the speed of the paper's Fig. 8 record (the last 2 s of the run: 68-73 km/h here)."""
    cf = _crest_factor(_run("none", (speed_kmh,) * N, tuple(LENGTHS_MM)))
    # every spall raises the peak (the once-per-revolution stiffness drop) more than the RMS
    assert np.all(np.diff(cf) > 0), f"CF {cf} at {speed_kmh} km/h"
    # and by a resolvable amount: at least 0.5 % at 20 mm
    assert (cf[-1] - cf[0]) / cf[0] > 0.005


def test_highpass_rms_less_speed_sensitive_than_raw():
    """The paper's statement on the default track (the Shanghai stand-in, FRA class 6), 30-70 km/h.

    It holds, but by a small margin (spread 0.29 filtered vs 0.30 raw with these records):
    the filter takes out the track's share, which grows with speed (next test), but the
    gear's own speed dependence (the mesh frequency passing housing modes; the same spread,
    0.29, on a smooth track) stays. The paper's "no longer sensitive to speed" is not what
    this model gives; see docs/paper_comparison.md.
    """
    rough = _run("fra6", tuple(SPEEDS_KMH), (0.0,) * N)
    raw, hp = _rms(rough), _rms(_highpass(rough))
    assert _spread(hp) < _spread(raw), f"raw RMS {raw}, high-passed {hp}"
    # raw, the RMS trends up with speed (the track's share); high-passed its trend is lower
    slope_raw = np.polyfit(np.log(SPEEDS_KMH), np.log(raw), 1)[0]
    slope_hp = np.polyfit(np.log(SPEEDS_KMH), np.log(hp), 1)[0]
    assert slope_raw > 0
    assert slope_hp < slope_raw


def test_highpass_removes_the_speed_dependent_track_part_of_the_rms():
    """The mechanism of the paper's Fig. 14: the track's share of the RMS grows with speed; the filter removes it."""
    healthy = (0.0,) * N
    smooth = _run("none", tuple(SPEEDS_KMH), healthy)
    rough = _run("fra6", tuple(SPEEDS_KMH), healthy)
    raw_track = np.sqrt(np.maximum(_rms(rough) ** 2 - _rms(smooth) ** 2, 0.0))
    # the track-induced part of the raw RMS grows with speed (power-law exponent well above 1)
    slope = np.polyfit(np.log(SPEEDS_KMH), np.log(np.maximum(raw_track, 1e-9)), 1)[0]
    assert slope > 1.0, f"track part of the raw RMS {raw_track} m/s^2"
    assert raw_track[-1] > 3 * raw_track[0]
    # after the high-pass the irregular-track RMS equals the smooth-track one within 2 %
    # at every speed (the track's part is gone), while raw they differ by up to tens of %
    ratio_hp = _rms(_highpass(rough)) / _rms(_highpass(smooth))
    assert np.all(np.abs(ratio_hp - 1) < 0.02), f"high-passed RMS irregular/smooth {ratio_hp}"
    assert np.max(_rms(rough) / _rms(smooth)) > 1.2


def test_highpass_rms_much_less_speed_sensitive_on_a_strong_irregularity():
    """The paper's setting, a strong-noise track (FRA class 4): the raw RMS quadruples, the filtered one hardly moves."""
    rough = _run("fra4", tuple(SPEEDS_KMH), (0.0,) * N)
    raw, hp = _rms(rough), _rms(_highpass(rough))
    assert _spread(hp) < 0.5 * _spread(raw), f"raw RMS {raw}, high-passed {hp}"
