"""Phase-free order-domain features of a housing acceleration, and their likelihood.

Pipeline (the same code for the record and for the model, docs/design.md sec. 8):

1. Angular resampling at the pinion shaft: the signal, linearly interpolated at
   `samples_per_rev` uniform increments of the pinion angle theta_p over `n_revs`
   whole revolutions (the model knows its angle; the record's is estimated from its
   mesh line, `_record.shaft_angle`).
2. One DFT per revolution, X_k^(r) = (2 / N) sum_j x_rj exp(-2 pi i k j / N), k = order.
   Their mean over revolutions is the DFT of the time-synchronous average (TSA). Its noise
   sigma_k^2 (complex variance) is everything not locked to the pinion (sensor noise, the
   track's response, transients) that falls on the TSA's line. A record's is read from the
   spectrum of all its n_revs revolutions at once, where order k is bin k n_revs and the bins
   beside it, 1 / n_revs of an order apart, hold that content near the line
   (`tsa_line_statistics`). The revolution-to-revolution scatter, var_r(X_k^(r)) / n_revs,
   reads it over a whole order's band instead: right for white noise, but the track's response
   on a housing is narrow-band (light modes between the integer orders), so there the scatter
   overstates the TSA's noise by up to 100x (docs/identification.md, "The TSA's noise"). The
   scatter serves the model windows' few revolutions (`tsa_statistics`).
3. Features: the amplitudes a_k = |TSA_k| at a set of orders. A spall on tooth j of the
   pinion shifts the TSA circularly by j/z_p of a revolution: amplitudes do not see
   which tooth is spalled, nor the angular origin of a tacho-less record.

A spall's TSA energy sits at pinion orders ~3-12 (the housing's lightly damped modes
near 300 Hz), below the mesh order z_p = 22: there is no high-pass anywhere here (the
paper's 350 Hz high-pass removes most of it).

Likelihood: the measured amplitude of a complex Gaussian TSA coefficient of mean of
modulus A and complex variance sigma^2 is Rice distributed; its mean and variance are

    E[a] = s sqrt(pi/2) L_{1/2}(-A^2 / 2 s^2),   Var[a] = A^2 + 2 s^2 - E[a]^2,   s^2 = sigma^2 / 2,

with L_{1/2}(-x) = exp(-x/2) [(1 + x) I0(x/2) + x I1(x/2)]. Each feature's residual is
(a - E[a]) / sqrt(Var[a] + (f A)^2), f the relative model-error floor (`MODEL_ERROR`):
a Gaussian approximation of the Rice likelihood with its exact first two moments, honest
at low signal-to-noise (a healthy order reads its Rayleigh noise floor, not zero).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
from jax.scipy.special import i0e, i1e

SAMPLES_PER_REV = 256
"""Angular samples per pinion revolution: order Nyquist 128, above 5 mesh harmonics."""

MODEL_ERROR = 0.01
"""Relative model-error floor f of every feature's standard deviation: above the change of the
TSA amplitudes between the identification's discretisation (step 2e-5 s, 64 points per mesh)
and a finer one (docs/identification.md, "Likelihood"); it keeps the mesh-harmonic features
from dominating."""


def default_orders(pinion_teeth: int, highest: int = 48) -> np.ndarray:
    """Orders used by default: 1 .. `highest` except the two sidebands next to each mesh
    harmonic (z_p m +- 1 carry the eccentricity's modulation of the mesh, phase-mixed
    with the spall's share); the mesh harmonics themselves and order 1 inform the
    transmission-error nuisance."""
    k = np.arange(1, highest + 1)
    near = np.zeros_like(k, dtype=bool)
    for m in range(1, highest // pinion_teeth + 2):
        near |= np.abs(k - m * pinion_teeth) == 1
    return k[~near]


LINE_NOISE_BINS = 8
"""Bins J on each side of a TSA line whose power gives a record's TSA noise (2 J complex
values, 4 J degrees of freedom: sigma_k to about 1 / sqrt(4 J) = 13 %). On FRA 6 records the
mean TSA power of healthy records over 8 track seeds is 0.92 (vertical) and 1.00
(longitudinal) of this estimate at orders 2-12, median, where the revolution scatter gives
0.02 and 0.01 (`benchmarks/tsa_noise.py`). Fewer bins where the record has fewer than 2 J + 1
revolutions: J = n_revs // 2 then spans the half-orders on each side."""


def angular_resample(signal, angle, n_revs: int, samples_per_rev: int = SAMPLES_PER_REV):
    """The signal at `samples_per_rev` uniform increments of the angle over `n_revs` whole
    revolutions from its start, linear interpolation: (..., n_revs * samples_per_rev).

    signal (..., n) and angle (n,) or (..., n), angle increasing (rad). n_revs static.
    """
    signal = jnp.asarray(signal)
    angle = jnp.asarray(angle)
    m = n_revs * samples_per_rev
    grid = angle[..., :1] + jnp.arange(m) * (2.0 * jnp.pi / samples_per_rev)
    lead = jnp.broadcast_shapes(signal.shape[:-1], angle.shape[:-1])
    sig = jnp.broadcast_to(signal, lead + signal.shape[-1:])
    ang = jnp.broadcast_to(angle, lead + angle.shape[-1:])
    grd = jnp.broadcast_to(grid, lead + grid.shape[-1:])
    return jnp.vectorize(jnp.interp, signature="(m),(n),(n)->(m)")(grd, ang, sig)


def revolution_spectra(signal, angle, n_revs: int, samples_per_rev: int = SAMPLES_PER_REV):
    """Per-revolution DFTs X (..., n_revs, samples_per_rev // 2 + 1), complex, signal units
    (arguments as `angular_resample`'s)."""
    x = angular_resample(signal, angle, n_revs, samples_per_rev)
    x = x.reshape(x.shape[:-1] + (n_revs, samples_per_rev))
    return jnp.fft.rfft(x, axis=-1) * (2.0 / samples_per_rev)


def tsa_statistics(signal, angle, n_revs: int, orders, samples_per_rev: int = SAMPLES_PER_REV):
    """(amplitudes |TSA_k| (..., K), sigma_k (..., K)) at `orders` (static int array).

    sigma_k^2 = sum_r |X_k^(r) - mean|^2 / (n_revs (n_revs - 1)): the complex variance of
    the TSA coefficient from its revolution-to-revolution scatter (the model windows' few
    revolutions; a record's noise is `tsa_line_statistics`').
    """
    X = revolution_spectra(signal, angle, n_revs, samples_per_rev)[..., np.asarray(orders)]
    mean = jnp.mean(X, axis=-2)
    dev = X - mean[..., None, :]
    var = jnp.sum(jnp.real(dev * jnp.conj(dev)), axis=-2) / (n_revs * (n_revs - 1))
    return jnp.abs(mean), jnp.sqrt(var)


def tsa_line_statistics(
    signal, angle, n_revs: int, orders, samples_per_rev: int = SAMPLES_PER_REV, half_width: int = LINE_NOISE_BINS,
):
    """(amplitudes |TSA_k| (..., K), sigma_k (..., K)) of a record at `orders` (static ints).

    With Y_m = (2 / (N n_revs)) sum_j x_j exp(-2 pi i m j / (N n_revs)) the DFT of all
    n_revs revolutions (N = samples_per_rev), TSA_k = Y_{k n_revs} and

        sigma_k^2 = mean_{0 < |j| <= J} |Y_{k n_revs + j}|^2,   J = min(half_width, n_revs // 2),

    the power beside the line: the complex variance of TSA_k wherever what is not locked to
    the pinion has a spectrum smooth over J / n_revs of an order (white noise, the track's
    response), whatever its shape over a whole order.
    """
    orders = np.asarray(orders)
    x = angular_resample(signal, angle, n_revs, samples_per_rev)
    Y = jnp.fft.rfft(x, axis=-1) * (2.0 / (samples_per_rev * n_revs))
    j = np.arange(1, min(int(half_width), n_revs // 2) + 1)
    if j.size == 0:
        raise ValueError(f"tsa_line_statistics needs at least 2 revolutions, got n_revs={n_revs}")
    beside = orders[:, None] * n_revs + np.concatenate([-j, j])[None, :]  # (K, 2J)
    power = jnp.mean(jnp.real(Y[..., beside] * jnp.conj(Y[..., beside])), axis=-1)
    return jnp.abs(Y[..., orders * n_revs]), jnp.sqrt(power)


def tsa_amplitudes(signal, angle, n_revs: int, orders, samples_per_rev: int = SAMPLES_PER_REV):
    """|TSA_k| (..., K) at `orders`: the model's features (its own scatter is not used)."""
    return tsa_statistics(signal, angle, n_revs, orders, samples_per_rev)[0]


def rice_moments(A, sigma):
    """(mean, variance) of |Z| for complex Gaussian Z, |E Z| = A, E|Z - EZ|^2 = sigma^2."""
    s2 = 0.5 * sigma**2
    nu = A**2 / (4.0 * s2)
    lag = (1.0 + 2.0 * nu) * i0e(nu) + 2.0 * nu * i1e(nu)
    mean = jnp.sqrt(s2 * jnp.pi / 2.0) * lag
    var = jnp.maximum(A**2 + 2.0 * s2 - mean**2, 1e-3 * s2)
    return mean, var


def residuals(model_amplitude, measured_amplitude, sigma, model_sigma=0.0, model_error: float = MODEL_ERROR):
    """Standardised residuals (a - E[a | A]) / sd (see the module docstring), dimensionless.

    `model_sigma`: the model window's own TSA scatter (its non-synchronous content over a
    few revolutions), added to the variance as a fixed weight (no gradient).
    """
    mean, var = rice_moments(model_amplitude, sigma)
    extra = jax.lax.stop_gradient(jnp.asarray(model_sigma) ** 2)
    return (measured_amplitude - mean) / jnp.sqrt(var + extra + (model_error * model_amplitude) ** 2)
