"""Spectral lines of a housing record: the mesh line's frequency (the shaft speed without a
tacho) and its phase revolution by revolution (the pinion angle), a line's prominence over its
neighbourhood (the units check), and the stretch of a varying record whose speed is steady
enough for a sharp line."""

from __future__ import annotations

import math

import numpy as np

LINE_PROMINENCE = 10.0
"""A spectral line's least ratio of its peak magnitude (within 4 % of its frequency) to the
median magnitude within 25 % of it: noise alone reaches about 3 (the largest of some hundred
Rayleigh-distributed bins over their median). km/h in a m/s channel below `MAX_SPEED` is told by
the mesh line: none at the mesh frequency of the speed channel, one at `KMH` times it."""

STEADY_WIDTH = 0.01
"""Relative speed band of the stretch of a varying record in which the units check looks for the
mesh line: within 1 % the line moves by less than the check's 4 % peak band."""


def steady_stretch(v, width: float = STEADY_WIDTH) -> slice:
    """The contiguous samples about the median speed of `v` (n,) whose speed is within `width`
    of it (relative): a stretch whose mesh line is sharp however the speed changes elsewhere."""
    v = np.asarray(v, dtype=float)
    mid = int(np.argmin(np.abs(v - np.median(v))))
    off = np.abs(v - v[mid]) > width * v[mid]
    before, after = np.flatnonzero(off[:mid]), np.flatnonzero(off[mid:])
    return slice(int(before[-1]) + 1 if before.size else 0, mid + int(after[0]) if after.size else v.size)


def line_prominence(x, sample_rate: float, f: float) -> float:
    """Peak magnitude within f (1 +- 4 %) over the median magnitude within f (1 +- 25 %) of the
    Hann-windowed spectrum of x (0 where the band lies above the Nyquist frequency)."""
    x = x - x.mean()
    X = np.abs(np.fft.rfft(x * np.hanning(x.size)))
    fr = np.fft.rfftfreq(x.size, 1.0 / sample_rate)
    near, wide = np.abs(fr - f) < 0.04 * f, np.abs(fr - f) < 0.25 * f
    if not near.any() or f * 1.25 > sample_rate / 2:
        return 0.0
    return float(X[near].max() / max(np.median(X[wide]), 1e-300))


def mesh_line(signal, sample_rate: float, f_guess: float, rel_band: float = 0.04) -> float:
    """The mesh frequency (Hz) of a record: its spectral peak within f_guess (1 +- rel_band).

    Hann window, zero padding x8 and a parabolic fit of the log-magnitude peak; then a
    phase-slope refinement: the record demodulated at the peak frequency, averaged over
    blocks, and a linear fit of the unwrapped block phases (accuracy ~1e-4 Hz on 1 s).
    """
    x = np.asarray(signal, dtype=float)
    x = x - x.mean()
    n = x.size
    nfft = 1 << int(math.ceil(math.log2(8 * n)))
    X = np.abs(np.fft.rfft(x * np.hanning(n), nfft))
    f = np.fft.rfftfreq(nfft, 1.0 / sample_rate)
    band = (f > f_guess * (1 - rel_band)) & (f < f_guess * (1 + rel_band))
    if not band.any():
        from ._record import RecordError   # _record checks records with this module's lines

        raise RecordError(f"no spectral bin near the expected mesh frequency {f_guess:.1f} Hz")
    i = int(np.flatnonzero(band)[np.argmax(X[band])])
    y0, y1, y2 = np.log(X[i - 1 : i + 2] + 1e-300)
    d = 0.5 * (y0 - y2) / (y0 - 2 * y1 + y2)
    fm = f[i] + d * (f[1] - f[0])
    # phase slope over blocks of ~20 mesh periods
    t = np.arange(n) / sample_rate
    zc = x * np.exp(-2j * np.pi * fm * t)
    blk = max(int(20 * sample_rate / fm), 8)
    nb = n // blk
    if nb >= 4:
        zb = zc[: nb * blk].reshape(nb, blk).mean(axis=1)
        ph = np.unwrap(np.angle(zb))
        tb = (np.arange(nb) + 0.5) * blk / sample_rate
        slope = np.polyfit(tb, ph, 1)[0]
        fm = fm + slope / (2 * np.pi)
    return float(fm)


FOLLOW_PASSES = 2
"""Passes of `follow_mesh_phase`, each demodulating at the last one's phase. On a noise-free 10 s
FRA 6 record at 62 km/h (the track makes the pinion wander about its mean rotation) the passes
correct 6.4e-3, 7.4e-4 and 1.9e-4 rad RMS of pinion angle (about their linear trends); the mesh
harmonics 22, 44 and 66 read 0.05, 0.17 and 0.37 % below the smooth record's after one pass,
0.03, 0.15 and 0.32 % after two, and no closer after three."""


WANDER_FLOOR = 1.0e-3
"""rad RMS: the pinion wander below which `follow_mesh_phase` keeps the straight line. It smears the
highest mesh harmonic of the features (order 44) by under 0.1 %, a tenth of the model-error floor;
a smooth track's wander is under 1e-4 rad, FRA 6's 5e-3 to 1e-2 rad (the field benchmark's records
at 46-61 km/h). Without it, a record whose mesh line is weak would have its angle follow the
noise of its revolution phases."""


def per_revolution(z, t, phase, zp):
    """Mean of z and of t over each whole pinion revolution of `phase` (mesh phase, rad; the
    pinion has zp teeth): ((R,) complex, (R,) s), the last, partial revolution left out."""
    rev = np.floor((phase - phase[0]) / (2 * math.pi * zp)).astype(int)
    n = rev[-1]
    keep = rev < n
    cnt = np.bincount(rev[keep], minlength=n)
    zb = (np.bincount(rev[keep], z.real[keep], n) + 1j * np.bincount(rev[keep], z.imag[keep], n)) / cnt
    return zb, np.bincount(rev[keep], t[keep], n) / cnt


def follow_mesh_phase(time, signal, angle, pinion_teeth: int, passes: int = FOLLOW_PASSES) -> np.ndarray:
    """The pinion angle (n,) rad, 0 at the first sample: `angle` (n,) rad refined revolution by
    revolution by the phase of the mesh line of `signal` (n,), the spalled housing's acceleration.

    The signal demodulated at the mesh phase z_p theta(t) and averaged over each pinion revolution
    (the pinion-order sidebands of the mesh cancel over a revolution) has the phase error of that
    revolution; its unwrapped phases, linearly interpolated in time (held beyond the first and the
    last revolution's mid-times: the record's first half and last one and a half revolutions),
    correct theta. A track makes the pinion wander about its mean rotation by some 0.007 rad: on
    the straight line of a constant speed the TSA smears order k by about exp(-k^2 s^2 / 2) (the
    mesh harmonics 22, 44, 66 by 1, 4 and 10 %), which the fit would read as another mesh damping
    and transmission error. Wander faster than half the revolution rate is not followed. Where the
    first pass's wander (`_wander_rms`) is below `WANDER_FLOOR`, `angle` is returned as it is
    (from 0).
    """
    t = np.asarray(time, dtype=float) - float(time[0])
    x = np.asarray(signal, dtype=float)
    x = x - x.mean()
    phase = pinion_teeth * np.asarray(angle, dtype=float)
    for i in range(passes):
        zb, tb = per_revolution(x * np.exp(-1j * phase), t, phase, pinion_teeth)
        correction = np.unwrap(np.angle(zb))
        if i == 0 and _wander_rms(tb, correction) / pinion_teeth < WANDER_FLOOR:
            break
        phase = phase + np.interp(t, tb, correction)
    return (phase - phase[0]) / pinion_teeth


def _wander_rms(t, phase) -> float:
    """RMS (rad) of the revolution phases `phase` (R,) at times t (R,) about their least-squares line,
    less their own noise: white from revolution to revolution, its variance is half that of the
    first differences, which a wander slower than the revolutions barely moves."""
    if phase.size < 3:
        return 0.0
    r = phase - np.polyval(np.polyfit(t, phase, 1), t)
    return math.sqrt(max(float(np.var(r)) - 0.5 * float(np.var(np.diff(phase))), 0.0))
