"""Spectral lines of a housing record: the mesh line's frequency (the shaft speed without a
tacho), a line's prominence over its neighbourhood (the units check), and the stretch of a
varying record whose speed is steady enough for a sharp line."""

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
