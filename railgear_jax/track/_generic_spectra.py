"""The track-spectrum interface and the generic spectra: a smooth track, a user table, a user
function, and two spectra joined at a wavelength (PSD convention: `railgear_jax.track`)."""

from __future__ import annotations

import math
from collections.abc import Callable

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, ArrayLike, Float

_TWO_PI = 2.0 * math.pi


class TrackSpectrum(eqx.Module):
    """A one-sided vertical-profile PSD S(Omega), m^2/(rad/m), Omega in rad/m (any shape).

    Subclasses implement ``__call__``. Numeric parameters are pytree leaves (pass jax arrays
    to differentiate or vmap over them); ``valid_wavelengths`` (static, m) records the band
    over which the published fit was made, or None. Evaluating outside it extrapolates the
    formula; nothing stops you, the attribute is there to be checked.
    """

    def __call__(self, omega: ArrayLike) -> Float[Array, "..."]:
        raise NotImplementedError

    @property
    def valid_band(self) -> tuple[float, float] | None:
        """``valid_wavelengths`` (min, max) in m, or None when unknown / unbounded."""
        return getattr(self, "valid_wavelengths", None)


class NoIrregularity(TrackSpectrum):
    """A smooth track: S(Omega) = 0. `sample_track` returns a zero profile for it."""

    def __call__(self, omega: ArrayLike) -> Float[Array, "..."]:
        return jnp.zeros_like(jnp.asarray(omega, dtype=float))


class TabulatedSpectrum(TrackSpectrum):
    """A user PSD given as a table, interpolated linearly in log(Omega)-log(S).

    Between table points S follows the local power law through its neighbours; beyond the
    table it continues the power law of the first / last segment (not a constant, which would
    add white noise). ``valid_wavelengths`` is set to the table's range.

    Args:
        omega: (m,) strictly increasing spatial angular frequencies, rad/m, m >= 2, all > 0.
        psd: (m,) one-sided PSD values, m^2/(rad/m), all > 0 (log-log needs them positive).
    """

    log_omega: Float[Array, " m"]
    log_psd: Float[Array, " m"]
    valid_wavelengths: tuple[float, float] | None = eqx.field(static=True, default=None)

    def __init__(self, omega: ArrayLike, psd: ArrayLike):
        omega = np.asarray(omega, dtype=float)
        psd = np.asarray(psd, dtype=float)
        if omega.ndim != 1 or psd.shape != omega.shape or omega.size < 2:
            raise ValueError(
                f"a PSD table needs two 1-D arrays of the same length >= 2, got shapes {omega.shape} and {psd.shape}"
            )
        if not (np.all(np.isfinite(omega)) and np.all(np.isfinite(psd))):
            raise ValueError("a PSD table must be finite (found NaN or inf)")
        if np.any(omega <= 0) or np.any(np.diff(omega) <= 0):
            raise ValueError("PSD table frequencies (rad/m) must be positive and strictly increasing")
        if np.any(psd <= 0):
            raise ValueError("PSD table values must be positive (they are interpolated in log-log)")
        self.log_omega = np.log(omega)
        self.log_psd = np.log(psd)
        self.valid_wavelengths = (_TWO_PI / float(omega[-1]), _TWO_PI / float(omega[0]))

    def __call__(self, omega: ArrayLike) -> Float[Array, "..."]:
        x = jnp.log(jnp.asarray(omega, dtype=float))
        xp, yp = jnp.asarray(self.log_omega), jnp.asarray(self.log_psd)
        y = jnp.interp(x, xp, yp)
        slope_lo = (yp[1] - yp[0]) / (xp[1] - xp[0])
        slope_hi = (yp[-1] - yp[-2]) / (xp[-1] - xp[-2])
        y = jnp.where(x < xp[0], yp[0] + slope_lo * (x - xp[0]), y)
        y = jnp.where(x > xp[-1], yp[-1] + slope_hi * (x - xp[-1]), y)
        return jnp.exp(y)


class CallableSpectrum(TrackSpectrum):
    """A user PSD given as a function Omega (rad/m, any shape) -> S (m^2/(rad/m), same shape).

    The function must be written with jax.numpy (it is traced); it is a static field, so
    equal functions share compilations.
    """

    fn: Callable[[Array], Array] = eqx.field(static=True)
    valid_wavelengths: tuple[float, float] | None = eqx.field(static=True, default=None)

    def __call__(self, omega: ArrayLike) -> Float[Array, "..."]:
        omega = jnp.asarray(omega, dtype=float)
        return jnp.broadcast_to(jnp.asarray(self.fn(omega), dtype=float), omega.shape)


class BandJoinedSpectrum(TrackSpectrum):
    """A long-wave spectrum joined to a short-wave one at a wavelength.

        S(Omega) = long(Omega)   for wavelengths >= join_wavelength  (Omega <= 2 pi / join)
                   short(Omega)  for shorter wavelengths

    E.g. ``BandJoinedSpectrum(track_spectrum("fra5"), track_spectrum("china_60kg_welded"), 1.0)``,
    the usual way of covering 0.01-1 m with measured short-wave data. The join is not
    smoothed: the PSD may jump there, which is what the two fits say.

    Attributes:
        long: spectrum used at long wavelengths.
        short: spectrum used at short wavelengths.
        join_wavelength: the wavelength of the join, m (static).
    """

    long: TrackSpectrum
    short: TrackSpectrum
    join_wavelength: float = eqx.field(static=True, default=1.0)

    @property
    def valid_band(self) -> tuple[float, float] | None:
        lo, hi = self.short.valid_band, self.long.valid_band
        if lo is None or hi is None:
            return None
        return (lo[0], hi[1])

    def __call__(self, omega: ArrayLike) -> Float[Array, "..."]:
        omega = jnp.asarray(omega, dtype=float)
        return jnp.where(omega <= _TWO_PI / self.join_wavelength, self.long(omega), self.short(omega))
