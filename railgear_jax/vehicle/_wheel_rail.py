"""Wheel-rail contact (paper Section 2.2, eqs. 19-22): Hertz normal force with loss of
contact, and the exponential adhesion law.

Both laws are written so that jax.grad is finite everywhere ("double where" forms): the
force and its derivative are continuous at the loss of contact, and the odd extension of the
adhesion law has the exact slope c (b - a) at zero slip.
"""

from __future__ import annotations

import jax.numpy as jnp
from jaxtyping import Array, ArrayLike, Float


def hertz_force(penetration: ArrayLike, hertz_constant: ArrayLike) -> Float[Array, "..."]:
    """Normal force of one wheel, eq. (19): N = (delta / G)^(3/2) for delta > 0, else 0.

    Args:
        penetration: delta = z_w - z_r - z_0, m (z downward: the wheel pressed into the rail).
        hertz_constant: G, m / N^(2/3).

    Returns:
        N, newtons, same shape.
    """
    d = jnp.asarray(penetration)
    inside = d > 0
    safe = jnp.where(inside, d, 1.0)  # keeps the power's derivative finite where it is unused
    return jnp.where(inside, (safe / hertz_constant) ** 1.5, 0.0)


def hertz_energy(penetration: ArrayLike, hertz_constant: ArrayLike) -> Float[Array, "..."]:
    """Strain energy of one wheel contact, J: (2/5) delta^(5/2) / G^(3/2) for delta > 0."""
    d = jnp.asarray(penetration)
    inside = d > 0
    safe = jnp.where(inside, d, 1.0)
    return jnp.where(inside, 0.4 * safe**2.5 / hertz_constant**1.5, 0.0)


def adhesion_coefficient(v_slip: ArrayLike, a: ArrayLike, b: ArrayLike, c: ArrayLike, d: ArrayLike) -> Float[Array, "..."]:
    """mu(v_slip) of eq. (21), v_slip in m/s, extended as an odd function to negative slip.

    mu = sign(v) [c exp(-a |v|) - d exp(-b |v|)]. With c = d (the default) mu(0) = 0 and
    mu is continuously differentiable; near zero slip a series keeps the slope exact.
    """
    v = jnp.asarray(v_slip)
    av = jnp.abs(v)
    # mu = v * g(|v|) with g(u) = (c e^{-a u} - d e^{-b u}) / u when c = d; for c != d the
    # law itself jumps at zero slip, so fall back to the sign form.
    small = av < 1e-6
    u = jnp.where(small, 1.0, av)
    g = (c * jnp.exp(-a * u) - d * jnp.exp(-b * u)) / u
    g_series = c * (b - a) - 0.5 * (c * b * b - c * a * a) * av
    same = jnp.asarray(c) == jnp.asarray(d)
    mu_cd = v * jnp.where(small, g_series, g)
    mu_sign = jnp.sign(v) * (c * jnp.exp(-a * av) - d * jnp.exp(-b * av))
    return jnp.where(same, mu_cd, mu_sign)


def adhesion_peak(a: float, b: float, c: float, d: float) -> tuple[float, float]:
    """(v*, mu*) of the adhesion law's maximum (c = d): v* = ln(b/a) / (b - a)."""
    import math

    v = math.log(b * d / (a * c)) / (b - a)
    return v, c * math.exp(-a * v) - d * math.exp(-b * v)
