"""Spectra of vibration signals: amplitude and power spectra, STFT, mesh sideband energy.

Every function takes signals of shape (..., n), transforms over the last axis (time, or
pinion angle for order-resampled signals) and broadcasts over the leading axes (cases,
channels, windows). Lengths, frame sizes and harmonic counts fix shapes and are static
Python ints; signals and frequencies are arrays, so everything is jit/vmap/grad-safe.

The same code serves the time and the order domain: pass the sample rate in Hz and
frequencies in Hz for a time signal, or samples per revolution and orders (cycles per
revolution) for a signal resampled onto uniform angle (see `_order_tracking`).

Normalisation (for a record x_0..x_{n-1} with DFT X_k = sum_j x_j exp(-2 pi i jk/n)):

- amplitude spectrum  A_k = c_k |X_k| / sum(w),  c_k = 2 except c_0 = c_{n/2} = 1, so that
  a sine of amplitude A on a bin reads A (with any window w, the coherent-gain normalisation);
- power spectrum      P_k = c_k |X_k|^2 / n^2  (rectangular window), so that
  sum_k P_k = mean(x^2) (Parseval) and a sine of amplitude A on a bin reads A^2 / 2.

"Energy" in a band means its share of the mean square, sum of P_k over the band's bins: the
signal's energy over the record divided by the record's duration, in (m/s^2)^2 for an
acceleration. It is the mean square of the band-limited component of the signal.
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, ArrayLike, Complex, Float


# ---- small shape helpers ------------------------------------------------------------------


def _prepend_ones(a: Array, ndim: int) -> Array:
    """`a` reshaped to rank `ndim` by leading unit axes (explicit, since rank promotion raises)."""
    extra = ndim - a.ndim
    if extra < 0:
        raise ValueError(f"cannot broadcast an array of rank {a.ndim} to rank {ndim}")
    return a.reshape((1,) * extra + a.shape)


def _onesided_weights(n: int) -> np.ndarray:
    """c_k of the one-sided spectrum: 2 for bins that have a negative-frequency twin, else 1."""
    c = np.full(n // 2 + 1, 2.0)
    c[0] = 1.0
    if n % 2 == 0:
        c[-1] = 1.0
    return c


def _frame_starts(n: int, length: int, hop: int, from_end: bool = False) -> np.ndarray:
    """Start indices of the frames of `length` samples every `hop` samples in n samples.

    Frames start at sample 0 (so a trailing remainder shorter than a hop is left out), or,
    with `from_end`, are placed so that the last frame ends on the last sample (the leading
    remainder is left out). Static: numpy ints from Python ints.
    """
    if length < 1 or hop < 1:
        raise ValueError(f"frame length ({length}) and hop ({hop}) must be at least 1 sample")
    if n < length:
        raise ValueError(f"the signal ({n} samples) is shorter than one frame ({length} samples)")
    count = 1 + (n - length) // hop
    starts = np.arange(count) * hop
    if from_end:
        starts = starts + (n - length - starts[-1])
    return starts


def _frames(x: Array, length: int, hop: int, from_end: bool = False) -> Array:
    """(..., n) -> (..., n_frames, length), by a static gather (a reshape when frames tile)."""
    n = x.shape[-1]
    starts = _frame_starts(n, length, hop, from_end)
    if hop == length:
        # Tiling frames: a slice and a reshape, cheaper than a gather and its scatter-add.
        first = int(starts[0])
        used = x[..., first : first + starts.size * length]
        return used.reshape(x.shape[:-1] + (starts.size, length))
    idx = starts[:, None] + np.arange(length)[None, :]
    return x[..., idx]


def _bin_frequencies(n: int, sample_rate: ArrayLike) -> Float[Array, " m"]:
    """Frequencies of the one-sided bins, k * fs / n, in the units of `sample_rate`."""
    return jnp.arange(n // 2 + 1) * (jnp.asarray(sample_rate, dtype=float) / n)


# ---- spectra ------------------------------------------------------------------------------


def hann_window(n: int) -> np.ndarray:
    """The periodic Hann window w_j = 0.5 - 0.5 cos(2 pi j / n), shape (n,).

    Periodic (not symmetric), as for spectral analysis: it is scipy's `get_window("hann", n)`
    and the window of scipy.signal.stft.
    """
    j = np.arange(n)
    return 0.5 - 0.5 * np.cos(2.0 * np.pi * j / n)


def amplitude_spectrum(
    x: Float[ArrayLike, "... n"],
    sample_rate: float | ArrayLike,
    window: Float[ArrayLike, " n"] | None = None,
) -> tuple[Float[Array, " m"], Float[Array, "... m"]]:
    """Single-sided amplitude spectrum over the last axis.

    A_k = c_k |DFT(w x)_k| / sum(w), c_k = 2 except at DC and (n even) Nyquist, where c_k = 1.
    A sine of amplitude A exactly on bin k reads A_k = A, for any window (coherent gain);
    the default window is rectangular (w = 1, sum(w) = n). Off a bin the peak is lower by
    the window's scalloping loss (up to 36% rectangular, 15% Hann).

    Args:
        x: (..., n) signal, e.g. m/s^2.
        sample_rate: Hz (or samples per revolution in the order domain).
        window: optional (n,) window, e.g. `hann_window(n)`.

    Returns:
        (freqs, amplitude): freqs (m,) with m = n // 2 + 1, in Hz (or orders); amplitude
        (..., m) in the units of x. Note |X| has an unbounded gradient where X = 0.
    """
    x = jnp.asarray(x)
    n = x.shape[-1]
    if window is None:
        spec = jnp.fft.rfft(x, axis=-1)
        gain = float(n)
    else:
        w = jnp.asarray(window, dtype=x.dtype)
        if w.shape != (n,):
            raise ValueError(f"window has shape {w.shape}, expected ({n},)")
        spec = jnp.fft.rfft(x * _prepend_ones(w, x.ndim), axis=-1)
        gain = jnp.sum(w)
    c = _prepend_ones(jnp.asarray(_onesided_weights(n)), x.ndim)
    return _bin_frequencies(n, sample_rate), c * jnp.abs(spec) / gain


def power_spectrum(
    x: Float[ArrayLike, "... n"], sample_rate: float | ArrayLike
) -> tuple[Float[Array, " m"], Float[Array, "... m"]]:
    """Single-sided power (mean-square) spectrum, rectangular window.

    P_k = c_k |X_k|^2 / n^2 (c_k as in `amplitude_spectrum`), so sum_k P_k = mean(x^2)
    exactly (Parseval) and a sine of amplitude A on a bin gives A^2 / 2 there.
    Smooth in x (|X|^2 = Re^2 + Im^2), unlike the amplitude spectrum.

    Returns:
        (freqs, P): freqs (m,), m = n // 2 + 1; P (..., m) in units of x squared.
    """
    x = jnp.asarray(x)
    n = x.shape[-1]
    spec = jnp.fft.rfft(x, axis=-1)
    c = _prepend_ones(jnp.asarray(_onesided_weights(n)), x.ndim)
    power = c * (jnp.real(spec) ** 2 + jnp.imag(spec) ** 2) / float(n) ** 2
    return _bin_frequencies(n, sample_rate), power


def stft(
    x: Float[ArrayLike, "... n"],
    sample_rate: float,
    window_s: float,
    hop_s: float | None = None,
) -> tuple[np.ndarray, Float[Array, " m"], Complex[Array, "... frames m"]]:
    """Short-time Fourier transform with a periodic Hann window, amplitude-normalised.

    Frames of L = round(window_s * fs) samples every H = round(hop_s * fs) samples (default
    hop: L / 4), starting at sample 0 without padding; frame j covers samples jH .. jH+L-1.
    Z[j, k] = c_k DFT(w x_frame_j)_k / sum(w), so |Z| of a steady sine of amplitude A on a bin
    reads A (as `amplitude_spectrum` with the Hann window). This is scipy.signal.stft(x, fs,
    "hann", L, L - H, boundary=None, padded=False, scaling="spectrum") times c_k, transposed.

    Args:
        x: (..., n) signal.
        sample_rate: Hz (a Python float: it fixes the frame length).
        window_s, hop_s: frame length and hop, s (rounded to whole samples).

    Returns:
        (times, freqs, Z): times (frames,) numpy, s, the frame centres (jH + L/2) / fs;
        freqs (m,) Hz, m = L // 2 + 1; Z (..., frames, m) complex.
    """
    x = jnp.asarray(x)
    length = int(round(window_s * sample_rate))
    hop = max(1, length // 4) if hop_s is None else int(round(hop_s * sample_rate))
    frames = _frames(x, length, hop)
    w = hann_window(length)
    spec = jnp.fft.rfft(frames * _prepend_ones(jnp.asarray(w), frames.ndim), axis=-1)
    c = _prepend_ones(jnp.asarray(_onesided_weights(length) / w.sum()), spec.ndim)
    starts = _frame_starts(x.shape[-1], length, hop)
    times = (starts + length / 2.0) / sample_rate
    return times, _bin_frequencies(length, sample_rate), c * spec


def spectrogram(
    x: Float[ArrayLike, "... n"],
    sample_rate: float,
    window_s: float,
    hop_s: float | None = None,
) -> tuple[np.ndarray, Float[Array, " m"], Float[Array, "... frames m"]]:
    """Amplitude spectrogram |Z| of `stft` (same arguments, frames and normalisation)."""
    times, freqs, z = stft(x, sample_rate, window_s, hop_s)
    return times, freqs, jnp.abs(z)


# ---- where the regular gear-mesh components sit --------------------------------------------


def _as_float_array(value):
    """Leaves as float arrays (so that Python numbers vmap and trace alike); None stays None."""
    return None if value is None else jnp.asarray(value, dtype=float)


class MeshComponents(eqx.Module):
    """The regular components of a gear-mesh signal: mesh harmonics, sidebands, shaft orders.

    For a gear of Z teeth on a shaft turning at f_s, the mesh frequency is f_m = Z f_s.
    The regular components are the mesh harmonics k f_m (k = 1..n_harmonics), their
    sidebands k f_m + n f_s (n = +-1..+-n_sidebands) and the low shaft harmonics j f_s
    (j = 1..n_shaft_harmonics). Each component owns the spectral bins within `half_width`
    of its frequency (|f_bin - f_c| <= half_width); with `half_width=None`, half a bin
    (fs / 2n), i.e. the nearest bin. Bands that overlap share bins; components beyond
    Nyquist own none.

    The frequencies may be given in Hz (time signals; sample rate in Hz) or in orders,
    cycles per revolution of the reference shaft (order-resampled signals; sample rate in
    samples per revolution): then `shaft = 1` and `mesh = Z`. In the order domain, over a
    whole number of revolutions, every component sits exactly on a bin and the nearest-bin
    bands are exact; in the time domain a line off a bin leaks into its neighbours (the
    rectangular window's 1/k^2 tails), so use a half-width of a few bins there.

    Attributes:
        mesh: mesh frequency f_m, Hz or order. Scalar, or broadcastable to the signal's
            leading shape (e.g. (cases, 1) for x of shape (cases, channels, n)).
        shaft: shaft frequency f_s, Hz or order (same shape rules).
        half_width: band half-width, in the units of `mesh`, or None (half a bin).
        n_harmonics: number of mesh harmonics K (static).
        n_sidebands: sideband orders N about each harmonic (static; 1 for FM4).
        n_shaft_harmonics: low shaft harmonics J removed with the regular signal (static).
    """

    mesh: Float[Array, "..."] = eqx.field(converter=_as_float_array)
    shaft: Float[Array, "..."] = eqx.field(converter=_as_float_array)
    half_width: Float[Array, "..."] | None = eqx.field(converter=_as_float_array, default=None)
    n_harmonics: int = eqx.field(static=True, default=3)
    n_sidebands: int = eqx.field(static=True, default=1)
    n_shaft_harmonics: int = eqx.field(static=True, default=3)

    def __check_init__(self):
        if self.n_harmonics < 1 or self.n_sidebands < 0 or self.n_shaft_harmonics < 0:
            raise ValueError("need n_harmonics >= 1, n_sidebands >= 0, n_shaft_harmonics >= 0")

    @classmethod
    def from_teeth(
        cls,
        n_teeth: int,
        shaft: float | ArrayLike = 1.0,
        half_width: float | ArrayLike | None = None,
        n_harmonics: int = 3,
        n_sidebands: int = 1,
        n_shaft_harmonics: int = 3,
    ) -> "MeshComponents":
        """Components of a gear of `n_teeth` on a shaft at `shaft` (Hz; default 1: orders)."""
        shaft = jnp.asarray(shaft, dtype=float)
        return cls(
            mesh=n_teeth * shaft,
            shaft=shaft,
            half_width=half_width,
            n_harmonics=n_harmonics,
            n_sidebands=n_sidebands,
            n_shaft_harmonics=n_shaft_harmonics,
        )

    # All centre arrays have shape (*lead, count) with lead the broadcast shape of the leaves.

    def harmonic_frequencies(self) -> Float[Array, "... K"]:
        """k f_m for k = 1..K, shape (*lead, K)."""
        fm = jnp.asarray(self.mesh, dtype=float)[..., None]
        k = jnp.arange(1, self.n_harmonics + 1, dtype=float)
        return fm * _prepend_ones(k, fm.ndim)

    def sideband_frequencies(self) -> Float[Array, "... K S"]:
        """k f_m + n f_s for k = 1..K, n = -N..N (n = 0 is the harmonic), shape (*lead, K, 2N+1)."""
        fm = jnp.asarray(self.mesh, dtype=float)[..., None, None]
        fs = jnp.asarray(self.shaft, dtype=float)[..., None, None]
        rank = max(fm.ndim, fs.ndim)
        fm, fs = _prepend_ones(fm, rank), _prepend_ones(fs, rank)
        k = jnp.arange(1, self.n_harmonics + 1, dtype=float)[:, None]
        n = jnp.arange(-self.n_sidebands, self.n_sidebands + 1, dtype=float)[None, :]
        return fm * _prepend_ones(k, rank) + fs * _prepend_ones(n, rank)

    def shaft_frequencies(self) -> Float[Array, "... J"]:
        """j f_s for j = 1..J, shape (*lead, J)."""
        fs = jnp.asarray(self.shaft, dtype=float)[..., None]
        j = jnp.arange(1, self.n_shaft_harmonics + 1, dtype=float)
        return fs * _prepend_ones(j, fs.ndim)

    def band_masks(self, centres: Array, n: int, sample_rate: ArrayLike) -> Array:
        """0/1 masks, shape (*centres.shape, m), of the bins within the half-width of each centre.

        `centres` has shape (*lead, ...) with lead the leaves' shape. The masks are constants
        for autodiff (a bin is in or out), so gradients flow through the signal only.
        """
        freqs = _bin_frequencies(n, sample_rate)
        hw = 0.5 * freqs[1] if self.half_width is None else jnp.asarray(self.half_width)
        hw = jnp.reshape(hw, jnp.shape(hw) + (1,) * (centres.ndim - jnp.ndim(hw)))
        dist = jnp.abs(_prepend_ones(freqs, centres.ndim + 1) - centres[..., None])
        return (dist <= hw[..., None]).astype(float)

    def removal_mask(self, n: int, sample_rate: ArrayLike, sidebands: bool) -> Array:
        """0/1 mask (*lead, m) of the bins of the regular signal.

        The regular signal is the shaft harmonics 1..J and mesh harmonics 1..K, plus, with
        `sidebands`, the sidebands n = +-1..+-N about each mesh harmonic (Zakrajsek 1993).
        """
        if sidebands:
            mesh_c = self.sideband_frequencies()
            mesh_c = mesh_c.reshape(mesh_c.shape[:-2] + (-1,))
        else:
            mesh_c = self.harmonic_frequencies()
        shaft_c = self.shaft_frequencies()
        lead = jnp.broadcast_shapes(mesh_c.shape[:-1], shaft_c.shape[:-1])
        centres = jnp.concatenate(
            [
                jnp.broadcast_to(mesh_c, lead + mesh_c.shape[-1:]),
                jnp.broadcast_to(shaft_c, lead + shaft_c.shape[-1:]),
            ],
            axis=-1,
        )
        masks = self.band_masks(centres, n, sample_rate)
        return jnp.max(masks, axis=-2)


def _match_rank(mask: Array, batch_ndim: int, trailing: int) -> Array:
    """Bring a (*lead, *trailing_axes) mask to rank batch_ndim + trailing by leading ones."""
    return _prepend_ones(mask, batch_ndim + trailing)


def sideband_energy(
    x: Float[ArrayLike, "... n"], sample_rate: float | ArrayLike, components: MeshComponents
) -> Float[Array, "... K S"]:
    """Mean-square energy in the bands about k f_m + n f_s, k = 1..K, n = -N..N.

    E[..., k-1, n+N] = sum over bins with |f - (k f_m + n f_s)| <= half_width of P_f, with P
    the power spectrum (`power_spectrum`: sum of all P_f = mean(x^2)). Column n = 0 is the
    energy at the mesh harmonics themselves. For x = A (1 + m cos 2 pi f_s t) cos 2 pi f_m t
    the carrier gives A^2/2 and each first sideband (amplitude m A / 2) gives (m A)^2 / 8.

    Args:
        x: (..., n) signal (e.g. m/s^2; or an order-resampled signal).
        sample_rate: Hz (or samples per revolution).
        components: where the mesh harmonics and sidebands sit (its leaves broadcast
            against x.shape[:-1]).

    Returns:
        (..., K, 2N+1) energies in units of x squared.
    """
    x = jnp.asarray(x)
    n = x.shape[-1]
    _, power = power_spectrum(x, sample_rate)
    centres = components.sideband_frequencies()
    masks = components.band_masks(centres, n, sample_rate)
    masks = _match_rank(masks, x.ndim - 1, 3)
    return jnp.sum(power[..., None, None, :] * masks, axis=-1)


def mesh_harmonic_energy(
    x: Float[ArrayLike, "... n"], sample_rate: float | ArrayLike, components: MeshComponents
) -> Float[Array, "... K"]:
    """Mean-square energy in the band about each mesh harmonic k f_m, shape (..., K)."""
    x = jnp.asarray(x)
    n = x.shape[-1]
    _, power = power_spectrum(x, sample_rate)
    masks = components.band_masks(components.harmonic_frequencies(), n, sample_rate)
    masks = _match_rank(masks, x.ndim - 1, 2)
    return jnp.sum(power[..., None, :] * masks, axis=-1)
