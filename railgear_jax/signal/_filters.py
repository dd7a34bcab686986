"""Zero-phase Butterworth filtering in JAX, matching scipy.signal.sosfiltfilt.

The paper (sec. 4.2, Fig. 13-14) high-passes the housing acceleration to suppress the
low-frequency response to track irregularity before computing indicators. It gives the
cut-off but not the filter's order; `ButterworthFilter.paper_highpass` takes both from
`ASSUMPTIONS` ("highpass_cutoff", "highpass_order": the order is an assumption).

The filter's design (Butterworth poles -> second-order sections, scipy.signal.butter) is
done once, in numpy, at construction; only its application is traced. Application is
exactly scipy's sosfiltfilt algorithm, so results agree to round-off:

1. extend the record at both ends by `padlen` samples (odd extension by default:
   2 x_0 - x_{k}, reflected about the end point, so the extension continues the slope);
2. run the cascade of sections forward (transposed direct form II, as scipy's sosfilt),
   starting from the steady-state section states `sosfilt_zi` times the first sample, so a
   step or offset at the start does not ring;
3. run it backward over the result, starting from the same states times its last sample;
4. drop the padding.

Steps 2-3 are a `jax.lax.scan` over time whose carry holds the (sections, 2, *batch)
states, so all leading axes are filtered together and the sections run in cascade within
one step. The map x -> y is linear, so its gradient is the adjoint filter; reverse-mode
autodiff through the scan gives it exactly.
"""

from __future__ import annotations

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, ArrayLike, Float

from .._assumptions import ASSUMPTIONS


_PADTYPES = ("odd", "even", "constant", None)


def _cascade_scan(sos: Array, x: Array, z0: Array) -> tuple[Array, Array]:
    """Filter x (n, *batch) by the sections sos (S, 6) from states z0 (S, 2, *batch).

    Transposed direct form II per section, in scipy's order of operations (a0 = 1):
        y = b0 x + z0;  z0' = b1 x - a1 y + z1;  z1' = b2 x - a2 y.
    Returns (y (n, *batch), final states (S, 2, *batch)).
    """
    n_sections = sos.shape[0]
    coeffs = [tuple(sos[s, k] for k in range(6)) for s in range(n_sections)]

    def step(z, xn):
        states = []
        for s, (b0, b1, b2, _, a1, a2) in enumerate(coeffs):
            yn = b0 * xn + z[s, 0]
            states.append(jnp.stack([b1 * xn - a1 * yn + z[s, 1], b2 * xn - a2 * yn]))
            xn = yn
        return jnp.stack(states), xn

    # No unrolling: an unrolled scan compiles and runs slower on a CPU (docs/design.md sec. 4).
    zf, y = jax.lax.scan(step, z0, x)
    return y, zf


def _states(zi: Array, scale: Array) -> Array:
    """Section states zi (S, 2) times a per-signal scale (*batch): (S, 2, *batch)."""
    zi = zi.reshape(zi.shape + (1,) * scale.ndim)
    return zi * scale.reshape((1, 1) + scale.shape)


def _extend(x: Array, padlen: int, padtype: str | None) -> Array:
    """scipy's odd_ext / even_ext / const_ext of x (..., n) by padlen samples at each end."""
    if padtype is None or padlen == 0:
        return x
    first, last = x[..., :1], x[..., -1:]
    left = x[..., padlen:0:-1]  # x_padlen .. x_1
    right = x[..., -2 : -padlen - 2 : -1]  # x_{n-2} .. x_{n-1-padlen}
    if padtype == "odd":
        left, right = 2.0 * first - left, 2.0 * last - right
    elif padtype == "constant":
        left = jnp.broadcast_to(first, left.shape)
        right = jnp.broadcast_to(last, right.shape)
    return jnp.concatenate([left, x, right], axis=-1)


def sosfilt(
    sos: Float[ArrayLike, "S 6"], x: Float[ArrayLike, "... n"], zi: Float[ArrayLike, "S 2 ..."] | None = None
) -> Float[Array, "... n"]:
    """Causal filtering by second-order sections along the last axis (scipy.signal.sosfilt).

    Args:
        sos: (S, 6) sections [b0, b1, b2, 1, a1, a2] (a0 = 1, as scipy.signal.butter gives).
        x: (..., n) signal.
        zi: optional (S, 2, ...) initial states (scipy's zi has the 2 last; here it comes
            second so that the batch axes trail); zeros by default.

    Returns:
        (..., n) filtered signal.
    """
    sos = jnp.asarray(sos, dtype=float)
    x = jnp.asarray(x, dtype=float)
    if zi is None:
        zi = jnp.zeros((sos.shape[0], 2) + x.shape[:-1], dtype=x.dtype)
    y, _ = _cascade_scan(sos, jnp.moveaxis(x, -1, 0), jnp.asarray(zi, dtype=x.dtype))
    return jnp.moveaxis(y, 0, -1)


def sosfiltfilt(
    sos: Float[ArrayLike, "S 6"],
    x: Float[ArrayLike, "... n"],
    zi: Float[ArrayLike, "S 2"] | None = None,
    padlen: int | None = None,
    padtype: str | None = "odd",
) -> Float[Array, "... n"]:
    """Zero-phase forward-backward filtering along the last axis, as scipy.signal.sosfiltfilt.

    Args:
        sos: (S, 6) second-order sections.
        x: (..., n) signal, n > padlen.
        zi: (S, 2) steady-state states, scipy.signal.sosfilt_zi(sos) (computed here in
            numpy if not given; pass it to keep sos traced).
        padlen: samples of extension at each end; default scipy's
            3 * (2 S + 1 - min(#(b2 = 0), #(a2 = 0))).
        padtype: "odd" (scipy's default), "even", "constant" or None (static).

    Returns:
        (..., n) filtered signal; the squared magnitude response of the single pass.
    """
    if padtype not in _PADTYPES:
        raise ValueError(f"padtype must be one of {_PADTYPES}, got {padtype!r}")
    if zi is None or padlen is None:
        sos_np = np.asarray(sos, dtype=float)
        if zi is None:
            import scipy.signal  # the filter design is numpy-side; imported when used

            zi = scipy.signal.sosfilt_zi(sos_np)
        if padlen is None:
            padlen = _default_padlen(sos_np)
    if padtype is None:
        padlen = 0
    sos = jnp.asarray(sos, dtype=float)
    zi = jnp.asarray(zi, dtype=float)
    x = jnp.asarray(x, dtype=float)
    n = x.shape[-1]
    if n <= padlen:
        raise ValueError(f"the signal ({n} samples) must be longer than padlen ({padlen})")
    ext = jnp.moveaxis(_extend(x, padlen, padtype), -1, 0)  # (n_ext, *batch): scan over time
    y, _ = _cascade_scan(sos, ext, _states(zi, ext[0]))
    y, _ = _cascade_scan(sos, y[::-1], _states(zi, y[-1]))
    y = y[::-1]
    if padlen > 0:
        y = y[padlen:-padlen]
    return jnp.moveaxis(y, 0, -1)


def _default_padlen(sos: np.ndarray) -> int:
    """scipy's default sosfiltfilt padlen: 3 * ntaps, ntaps = 2 S + 1 - trailing zero taps."""
    ntaps = 2 * sos.shape[0] + 1
    ntaps -= min(int((sos[:, 2] == 0).sum()), int((sos[:, 5] == 0).sum()))
    return 3 * ntaps


class ButterworthFilter(eqx.Module):
    """A zero-phase (forward-backward) Butterworth filter, applied in JAX.

    The single pass (digital Butterworth by the bilinear transform, cut-off pre-warped) has
    |H(f)|^2 = 1 / (1 + (tan(pi f_c / fs) / tan(pi f / fs))^(2 order)) for the high-pass
    (the ratio inverted for the low-pass); applied forward and backward the phase cancels
    and the magnitude is squared: the zero-phase gain is |H|^2, 1/2 (-6.02 dB) at the cut-off.
    `__call__` agrees with scipy.signal.sosfiltfilt(sos, x, padtype, padlen) to round-off.

    Construction designs the sections in numpy (scipy.signal.butter, output="sos", with
    the cut-off in Hz at the given sample rate) and stores them as arrays; they are leaves
    of the Module but constants of the design (not differentiable w.r.t. the cut-off).

    Attributes:
        sos: (S, 6) second-order sections [b0, b1, b2, 1, a1, a2].
        zi: (S, 2) steady-state section states for a unit step (scipy.signal.sosfilt_zi).
        order: filter order (static).
        cutoff_hz: cut-off, Hz; a (low, high) pair for "bandpass"/"bandstop" (static).
        sample_rate_hz: sample rate, Hz (static).
        btype: "highpass", "lowpass", "bandpass" or "bandstop" (static; used only at design).
        padtype: end extension, "odd" (default), "even", "constant" or None (static).
        padlen: extension length at each end, samples (static; default scipy's 3 * ntaps).
    """

    sos: Float[Array, "S 6"]
    zi: Float[Array, "S 2"]
    order: int = eqx.field(static=True)
    cutoff_hz: float | tuple[float, float] = eqx.field(static=True)
    sample_rate_hz: float = eqx.field(static=True)
    btype: str = eqx.field(static=True)
    padtype: str | None = eqx.field(static=True)
    padlen: int = eqx.field(static=True)

    def __init__(
        self,
        order: int,
        cutoff_hz: float | tuple[float, float],
        sample_rate_hz: float,
        btype: str = "highpass",
        padtype: str | None = "odd",
        padlen: int | None = None,
    ):
        if btype not in ("highpass", "lowpass", "bandpass", "bandstop"):
            raise ValueError(f"unknown btype {btype!r}")
        if padtype not in _PADTYPES:
            raise ValueError(f"padtype must be one of {_PADTYPES}, got {padtype!r}")
        if isinstance(order, bool) or not isinstance(order, (int, np.integer)):
            raise TypeError(f"order must be an integer >= 1, got {order!r}")
        order = int(order)
        if order < 1:
            raise ValueError(f"order must be >= 1, got {order}")
        if isinstance(sample_rate_hz, (bool, str, bytes)) or not hasattr(sample_rate_hz, "__float__"):
            raise TypeError(f"sample_rate_hz must be a number of Hz, got {sample_rate_hz!r}")
        if not (math.isfinite(float(sample_rate_hz)) and float(sample_rate_hz) > 0):
            raise ValueError(f"sample_rate_hz must be finite and > 0 Hz, got {sample_rate_hz!r}")
        nyquist = 0.5 * float(sample_rate_hz)
        edges = np.atleast_1d(np.asarray(cutoff_hz, dtype=float))
        if np.any(edges <= 0) or np.any(edges >= nyquist):
            raise ValueError(f"cut-off {cutoff_hz} Hz must lie in (0, {nyquist}) Hz")
        import scipy.signal  # the filter design is numpy-side; imported when used

        sos = scipy.signal.butter(order, cutoff_hz, btype=btype, fs=float(sample_rate_hz), output="sos")
        self.sos = jnp.asarray(sos)
        self.zi = jnp.asarray(scipy.signal.sosfilt_zi(sos))
        self.order = order
        self.cutoff_hz = tuple(float(c) for c in edges) if edges.size > 1 else float(edges[0])
        self.sample_rate_hz = float(sample_rate_hz)
        self.btype = btype
        self.padtype = padtype
        self.padlen = 0 if padtype is None else (_default_padlen(sos) if padlen is None else int(padlen))

    @classmethod
    def paper_highpass(
        cls, sample_rate_hz: float, order: int = int(ASSUMPTIONS["highpass_order"].value)
    ) -> "ButterworthFilter":
        """The paper's high-pass (sec. 4.2, Fig. 13): cut-off `ASSUMPTIONS["highpass_cutoff"]`, above
        the response to track irregularity; the order, not given there, `ASSUMPTIONS["highpass_order"]`."""
        return cls(order, ASSUMPTIONS["highpass_cutoff"].value, sample_rate_hz, btype="highpass")

    def __call__(self, x: Float[ArrayLike, "... n"]) -> Float[Array, "... n"]:
        """Zero-phase filtered x, shape (..., n), n > padlen; filters along the last axis."""
        return sosfiltfilt(self.sos, x, zi=self.zi, padlen=self.padlen, padtype=self.padtype)

    def causal(self, x: Float[ArrayLike, "... n"]) -> Float[Array, "... n"]:
        """Single forward pass from rest (scipy.signal.sosfilt(sos, x)), shape (..., n)."""
        return sosfilt(self.sos, x)

    def response(self, freqs_hz: Float[ArrayLike, "..."]) -> Float[Array, "..."]:
        """Magnitude |H(f)|^2 of the zero-phase filter (the single pass squared), any shape.

        H(f) = prod_s (b0 + b1 z^-1 + b2 z^-2) / (1 + a1 z^-1 + a2 z^-2), z = exp(2 pi i f / fs).
        At the cut-off this is 1/2, i.e. -6.02 dB.
        """
        f = jnp.asarray(freqs_hz, dtype=float)
        zinv = jnp.exp(-2j * jnp.pi * f / self.sample_rate_hz)[..., None]
        sos = _prepend(self.sos, f.ndim + 2)
        num = sos[..., 0] + sos[..., 1] * zinv + sos[..., 2] * zinv**2
        den = sos[..., 3] + sos[..., 4] * zinv + sos[..., 5] * zinv**2
        h = jnp.prod(num / den, axis=-1)
        return jnp.real(h) ** 2 + jnp.imag(h) ** 2


def _prepend(a: Array, ndim: int) -> Array:
    return a.reshape((1,) * (ndim - a.ndim) + a.shape)
