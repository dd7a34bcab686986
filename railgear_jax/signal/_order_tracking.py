"""Order tracking: resampling a time signal onto uniform increments of shaft angle.

Under traction the speed changes, so the mesh frequency sweeps and a time spectrum smears
it over many bins. Sampled at uniform increments of the pinion angle instead (computed
order tracking), every component locked to the shaft, f(t) = k * (dθ/dt) / (2π), becomes a
fixed order k (cycles per revolution), whatever the speed: mesh orders, their sidebands and
the once-per-revolution spall impulse stand still. The simulator provides the pinion angle
θ_p(t) directly, so no tachometer reconstruction is needed.

Indicators and spectra then read the order domain with `sample_rate = samples_per_rev`
(samples per revolution) and frequencies in orders (e.g. `MeshComponents.from_teeth(22)`).
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, ArrayLike, Float

from ._spectra import amplitude_spectrum


def _interp_last(x: Array, xp: Array, fp: Array) -> Array:
    """jnp.interp over the last axis, broadcasting the leading axes of x, xp and fp."""
    return jnp.vectorize(jnp.interp, signature="(m),(n),(n)->(m)")(x, xp, fp)


def resample_to_angle(
    signal: Float[ArrayLike, "... n"],
    angle: Float[ArrayLike, "... n"],
    samples_per_rev: int,
    n_revs: int,
) -> tuple[Float[Array, "... m"], Float[Array, "... m"]]:
    """Resample a time signal at uniform increments of a monotonically increasing angle.

    The output samples sit at θ_j = θ(t_0) + 2π j / samples_per_rev, j = 0..m-1,
    m = n_revs * samples_per_rev (static), and take the linearly interpolated signal value
    where the angle passes θ_j (jnp.interp in θ). Differentiable w.r.t. both the signal
    and the angle.

    Preconditions, not checked in traced code: `angle` increases strictly; it covers at
    least n_revs revolutions (θ_{m-1} <= θ(t_end); beyond it jnp.interp repeats the last
    value; see `revolutions_available`); and the signal holds no orders above
    samples_per_rev / 2 (the angular Nyquist), else they alias: low-pass the signal first
    (`ButterworthFilter(..., btype="lowpass")` at samples_per_rev / 2 times the lowest shaft
    speed in rev/s). Linear interpolation attenuates a component of f Hz sampled at fs Hz
    by about (π f / fs)^2 / 6 (0.16% at fs = 10 f), so keep the time signal well oversampled.

    Args:
        signal: (..., n) time signal (e.g. m/s^2) at the instants where `angle` is given.
        angle: (..., n) or (n,) shaft angle, rad, at the same instants; leading axes
            broadcast against the signal's.
        samples_per_rev: angular samples per revolution (static).
        n_revs: number of whole revolutions to resample (static); over a whole number of
            revolutions every shaft order falls exactly on a bin of the order spectrum.

    Returns:
        (angles, resampled): both (..., m); angles in rad from θ(t_0).
    """
    signal = jnp.asarray(signal, dtype=float)
    angle = jnp.asarray(angle, dtype=float)
    m = int(n_revs) * int(samples_per_rev)
    if m < 1:
        raise ValueError("need n_revs >= 1 and samples_per_rev >= 1")
    # jnp.vectorize refuses implicit rank promotion: give both the same leading shape.
    lead = jnp.broadcast_shapes(signal.shape[:-1], angle.shape[:-1])
    signal = jnp.broadcast_to(signal, lead + signal.shape[-1:])
    angle = jnp.broadcast_to(angle, lead + angle.shape[-1:])
    step = 2.0 * jnp.pi / samples_per_rev
    offsets = jnp.arange(m) * step
    grid = angle[..., :1] + offsets.reshape((1,) * (angle.ndim - 1) + (m,))
    return grid, _interp_last(grid, angle, signal)


def revolutions_available(angle: ArrayLike) -> int:
    """Whole revolutions covered by every record of a (concrete) angle array (..., n), rad.

    An eager helper (numpy, not traceable) to choose the static `n_revs` of
    `resample_to_angle`: floor of the smallest (θ_end - θ_start) / 2π over the records.
    The last resampled point then lies inside the record for samples_per_rev >= 1.
    """
    a = np.asarray(angle, dtype=float)
    span = np.min(a[..., -1] - a[..., 0])
    return int(np.floor(span / (2.0 * np.pi)))


def order_spectrum(
    resampled: Float[ArrayLike, "... m"],
    samples_per_rev: int,
    window: Float[ArrayLike, " m"] | None = None,
) -> tuple[Float[Array, " k"], Float[Array, "... k"]]:
    """Single-sided amplitude spectrum of an angle-resampled signal, against order.

    Orders are cycles per revolution: bin j is order j / n_revs (resolution 1 / n_revs),
    up to samples_per_rev / 2. Normalised as `amplitude_spectrum`: a component
    A cos(k θ) with integer k n_revs reads A at order k.

    Returns:
        (orders (k,), amplitude (..., k)), k = m // 2 + 1.
    """
    return amplitude_spectrum(resampled, float(samples_per_rev), window)
