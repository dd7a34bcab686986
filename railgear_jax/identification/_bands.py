"""Records at varying speed: the pinion angle tracked through the speed change, and speed bands.

A traction record's speed changes, so its pinion angle is not a straight line in time and no
single model window at one speed matches it. The record is therefore

1. **tracked**: the pinion angle theta_p(t) = phi(t) / z_p from the mesh phase phi(t) =
   (z_g / r_w) s(t) + c(t), s(t) the integral of the speed channel and c(t) a smooth correction
   (the wheels' creep, ~0.4 % at 60 km/h, and the speed channel's own error) read from the mesh
   line: the spalled housing's signal demodulated at phi(t), averaged over each pinion
   revolution (the pinion-order sidebands of the mesh cancel over a revolution), its unwrapped
   phase fitted by a Chebyshev series (`TRACK_DEGREE_PER_S` terms per second of record), twice;
2. **cut into speed bands**: at most `MAX_BANDS` contiguous segments, each spanning `BAND_WIDTH`
   of the pinion speed about a centre, the centres spread evenly (geometrically) over the
   record's speed range; each band must hold `BAND_REVOLUTIONS` pinion revolutions.

Each band is then a constant-speed problem (`build_problem` with the band's tracked angle and
mean pinion speed): its TSA features are taken on the tracked angle, and its model windows run
over the band's sweep (`_sweep`, `_joint`). Units SI; numpy, before anything is compiled.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .._units import KMH
from ._record import MIN_REVOLUTIONS, SPEED_TOLERANCE, RecordError, check_record
from ._spectral_line import per_revolution

BAND_WIDTH = 0.04
"""Relative pinion-speed span of a band, (max - min) / centre. A band's TSA averages the
housing's response over its speeds while its model window runs at the centre, a bias of about
(w^2 / 24) d^2A/dv^2: measured on constant-speed model records at 50 km/h +- 3 % (smooth
track, 10 mm), over the 88 default features of a 12-revolution band it is 0.013 noise units
(noise and the 1 % model-error floor) at the median, 0.11 at the 90th percentile, 0.54 at most
and 0.71 in the loss summed over the features for w = 4 % (0.23 for 3 %, 3.6 for 6 %, growing as
w^4). 3 % would leave no band under full traction below 44 km/h (`BAND_REVOLUTIONS`); 4 % reaches
38 km/h (docs/identification.md, "Records at varying speed")."""

MAX_BANDS = 4
"""Most speed bands of one record: the joint fit runs SWEEP_POINTS model windows per band per
iteration, so its cost grows with the bands; four spread over a 40-70 km/h run sample the
housing's resonances at speeds 19 % apart."""

BAND_REVOLUTIONS = MIN_REVOLUTIONS + 2
"""Fewest pinion revolutions a band must span: its TSA uses the whole revolutions but one
(`build_problem`), at least MIN_REVOLUTIONS."""

MAX_MODEL_SPEED = 80.0 * KMH
"""m/s: the top of the model's speed range for a record at varying speed, the paper's top speed
(80 km/h, the vehicle's service maximum; the track's wavelength band is chosen for it)."""

TRACK_DEGREE_PER_S = 2
"""Chebyshev terms per second of record in the tracked mesh phase's correction (at least 2, at
most `TRACK_MAX_DEGREE`): the creep follows the torque and the speed, both smooth in time."""

TRACK_MAX_DEGREE = 12


def speed_varies(rec) -> bool:
    """Whether a checked record's speed changes by more than SPEED_TOLERANCE (fitted in bands)."""
    v = rec.speed
    return bool((v.max() - v.min()) / v.mean() > SPEED_TOLERANCE)


def track_angle(time, signal, speed, vehicle) -> np.ndarray:
    """The pinion angle (n,) rad, 0 at the first sample, of a record at varying speed.

    time (n,) s, signal (n,) the spalled housing's acceleration, speed (n,) m/s the speed
    channel (within ~2 % of the wheels' rolling speed: the correction's phase is unwrapped
    revolution by revolution, 2 pi z_p per revolution times the relative error).
    """
    t = np.asarray(time, dtype=float) - float(time[0])
    v = np.asarray(speed, dtype=float)
    r_w = float(np.min(np.asarray(vehicle.wheel_radius)))
    zp, zg = vehicle.gear.pinion_teeth, vehicle.gear.gear_teeth
    s = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(t))])
    phase = zg * s / r_w
    x = np.asarray(signal, dtype=float) - np.mean(signal)
    degree = int(min(max(math.ceil(TRACK_DEGREE_PER_S * t[-1]), 2), TRACK_MAX_DEGREE))
    for _ in range(2):  # the second pass demodulates at the corrected phase
        zb, tb = per_revolution(x * np.exp(-1j * phase), t, phase, zp)
        if zb.size <= degree + 1:
            raise RecordError(f"the record holds {zb.size} pinion revolutions; at least {BAND_REVOLUTIONS} are needed")
        ph = np.unwrap(np.angle(zb))
        fit = np.polynomial.Chebyshev.fit(tb, ph, degree, w=np.abs(zb), domain=[0.0, t[-1]])
        phase = phase + fit(t)
    return (phase - phase[0]) / zp


def cut_bands(time, angle, *, width: float = BAND_WIDTH, max_bands: int = MAX_BANDS) -> list[slice]:
    """The speed bands of a tracked record: slices of its samples (see the module docstring).

    The pinion speed is the tracked angle's slope averaged over one revolution. Band j is the
    longest contiguous run of samples within centre_j (1 +- width / 2); there are
    min(max_bands, floor(range / width)) bands (at least one), range = max / min - 1.
    """
    t, a = np.asarray(time, dtype=float), np.asarray(angle, dtype=float)
    rate = np.gradient(a, t)
    per_rev = max(int(round(2 * math.pi / (np.mean(rate) * (t[1] - t[0])))), 1)
    kernel = np.ones(per_rev) / per_rev
    w = np.convolve(rate, kernel, mode="same") / np.convolve(np.ones_like(rate), kernel, mode="same")
    lo, hi = float(w.min()), float(w.max())
    n = int(min(max_bands, max(math.floor((hi / lo - 1.0) / width), 1)))
    if n == 1:
        centres = [math.sqrt(lo * hi)]
    else:
        centres = np.geomspace(lo * (1 + width / 2), hi * (1 - width / 2), n)
    bands = []
    for c in centres:
        inside = np.abs(w / c - 1.0) <= width / 2
        edges = np.flatnonzero(np.diff(np.concatenate([[0], inside.astype(int), [0]])))
        starts, stops = edges[::2], edges[1::2]
        k = int(np.argmax(stops - starts))
        bands.append(slice(int(starts[k]), int(stops[k])))
    return bands


class Bands(NamedTuple):
    """A record's speed bands: one `Problem` each (its features on the tracked angle, its mean
    pinion speed); speeds (K,) their mean vehicle speeds, m/s; accelerations (K,) their pinions'
    angular accelerations, rad/s^2; sweeps (K, 2) the pinion speed at each band's start and end
    over its mean."""

    problems: list
    speeds: np.ndarray
    accelerations: np.ndarray
    sweeps: np.ndarray


def band_problems(record, vehicle, build: dict) -> Bands:
    """The `Bands` of a record at varying
    speed; `build`: `build_problem`'s keyword arguments. RecordError (before compiling) for a
    decelerating record, a speed above MAX_MODEL_SPEED, a record or band with fewer than
    BAND_REVOLUTIONS pinion revolutions."""
    from ._problem import build_problem

    wheelset = build["wheelset"]
    rec = check_record(record, vehicle, wheelset, varying=True)
    t, v = rec.time, rec.speed
    if v.max() > MAX_MODEL_SPEED:
        raise RecordError(
            f"speed reaches {v.max() / KMH:.1f} km/h, above the model's range for a record at varying speed "
            f"(up to {MAX_MODEL_SPEED / KMH:.0f} km/h, the vehicle's top speed)"
        )
    r_w = float(np.min(np.asarray(vehicle.wheel_radius)))
    revs = float(np.trapezoid(v, t)) * vehicle.ratio / (2 * math.pi * r_w)
    if revs < BAND_REVOLUTIONS:
        raise RecordError(
            f"the record is too short: {revs:.1f} pinion revolutions in {t[-1] - t[0]:.3g} s; a record at varying speed "
            f"needs at least {BAND_REVOLUTIONS} in each speed band"
        )
    angle = track_angle(t, rec.acc[:, list(rec.wheelsets).index(wheelset)], v, vehicle)
    problems, speeds, accelerations, sweeps = [], [], [], []
    for b in cut_bands(t, angle):
        span = float(angle[b.stop - 1] - angle[b.start]) / (2 * math.pi)
        vb = float(np.mean(v[b]))
        if span < BAND_REVOLUTIONS:
            acc = float(np.polyfit(t[b], v[b], 1)[0]) if b.stop - b.start > 1 else float("nan")
            raise RecordError(
                f"the speed band at {vb / KMH:.1f} km/h (+-{50 * BAND_WIDTH:g} %) holds {span:.1f} pinion revolutions "
                f"(the record accelerates at {acc:.2f} m/s^2 there); at least {BAND_REVOLUTIONS} are needed per band"
            )
        dur = float(t[b.stop - 1] - t[b.start])
        tracking = (span / dur, angle[b] - angle[b.start])
        problems.append(build_problem(record.isel(time=b), vehicle, **build, tracking=tracking))
        speeds.append(vb)
        c2, c1, _ = np.polyfit(t[b] - t[b.start], angle[b], 2)
        accelerations.append(2.0 * c2)
        sweeps.append((c1 / tracking[0] / (2 * math.pi), (c1 + 2.0 * c2 * dur) / tracking[0] / (2 * math.pi)))
    # the bands' sample rates differ in rounding only: one model step serves them all (one program)
    problems = [p.replace(dt=problems[0].settings.dt) for p in problems]
    return Bands(problems, np.array(speeds), np.array(accelerations), np.array(sweeps))
