"""A periodic table of the mesh stiffness in pinion angle, and its interpolant.

The vehicle ODE needs K_m as a function of the pinion angle (paper eq. 23), evaluated at
every stage of every step. Evaluating the potential-energy quadrature there would cost
thousands of flops per call; instead the stiffness is tabulated once over one period of
the tooth-contact pattern (one pinion revolution, or one gear revolution when the gear
carries a spall) and interpolated. The table is a differentiable function of the spall, so
gradients flow from the ODE back to the spall's size through `values`.
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
from jaxtyping import Array, ArrayLike, Float


class MeshStiffnessTable(eqx.Module):
    """Mesh stiffness sampled uniformly over one period of pinion angle.

    `values[..., k]` is the stiffness (N/m) at pinion angle `k * period / n`, `n =
    values.shape[-1]`. Between samples the interpolant is linear: the true TVMS jumps
    where a tooth pair enters or leaves contact, and a linear interpolant neither rings
    nor overshoots there (a cubic spline would).

    Attributes:
        values: (..., n) stiffness samples, N/m. Leading axes are a batch of tables.
        period: the period in pinion angle, rad (static: it follows from tooth counts).
    """

    values: Float[Array, "... n"]
    period: float = eqx.field(static=True)

    def __call__(self, pinion_angle: ArrayLike) -> Float[Array, "..."]:
        """K_m(theta_p), N/m, for a pinion angle (rad) of any shape.

        With a batch of tables (values of shape (..., n)), `pinion_angle` must broadcast
        against the batch shape.
        """
        n = self.values.shape[-1]
        u = jnp.asarray(pinion_angle) * (n / self.period)
        base = jnp.floor(u)
        frac = u - base
        i0 = jnp.mod(base.astype(jnp.int32), n)
        i1 = jnp.mod(i0 + 1, n)
        if self.values.ndim == 1:
            v0, v1 = self.values[i0], self.values[i1]
        else:
            v0 = jnp.take_along_axis(self.values, i0[..., None], axis=-1)[..., 0]
            v1 = jnp.take_along_axis(self.values, i1[..., None], axis=-1)[..., 0]
        return v0 + frac * (v1 - v0)

    @property
    def angles(self) -> Float[Array, " n"]:
        """The pinion angles of the samples, rad, shape (n,)."""
        n = self.values.shape[-1]
        return jnp.arange(n) * (self.period / n)

    @property
    def mean(self) -> Float[Array, "..."]:
        """The mean stiffness over the period, N/m (exact for the linear interpolant)."""
        return jnp.mean(self.values, axis=-1)

    @classmethod
    def constant(cls, stiffness: float, period: float = 2 * jnp.pi, n: int = 8) -> "MeshStiffnessTable":
        """A table of constant stiffness (N/m): for tests and linear analysis."""
        return cls(values=jnp.full((n,), stiffness, dtype=float), period=float(period))
