"""Track profiles z0(s) on a uniform grid (sampled or measured), read by a cubic Hermite interpolant,
and the wheelsets' offsets along the car (see railgear_jax.track for the PSD convention)."""

from __future__ import annotations

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, ArrayLike, Float
import re
from pathlib import Path

# ---- profiles -----------------------------------------------------------------------------


class TrackProfile(eqx.Module):
    """Vertical track irregularity z0(s) on a uniform grid in distance, read by interpolation.

    Node k lies at s_k = start + k dx and carries the elevation ``values[k]`` (m) and the slope
    ``slopes[k]`` = dz0/ds (-). Between nodes z0 is the cubic Hermite polynomial matching both,
    so z0 is C1, its slope is continuous (the contact sees no velocity jumps, unlike a linear
    interpolant whose slope jumps at every node) and an evaluation is four gathers and a cubic:
    O(1), whatever the profile's length. `elevation` and `slope` are pure jax functions of s
    of any shape (jit/vmap/grad-safe), and jax.grad of `elevation` equals `slope` exactly.

    Beyond the grid:

    - ``periodic=True`` (profiles from `sample_track`): z0 repeats with period n dx. A sampled
      profile is a finite Fourier series on exactly that period, so the repetition is seamless.
    - ``periodic=False`` (measured profiles): z0 is held at the end values, slope 0.

    For a batch (one profile per case), vmap over profiles (`sample_track` vmaps over keys);
    to share one profile across cases, close over it (or in_axes=None).

    Attributes:
        values: (n,) elevations z0 at the nodes, m.
        slopes: (n,) dz0/ds at the nodes, -.
        start: distance of node 0, m (static).
        dx: node spacing, m (static).
        periodic: extension beyond the grid, see above (static).
    """

    values: Float[Array, " n"]
    slopes: Float[Array, " n"]
    start: float = eqx.field(static=True, default=0.0)
    dx: float = eqx.field(static=True, default=1.0)
    periodic: bool = eqx.field(static=True, default=False)

    def __check_init__(self):
        # Shapes and the static grid always; element values only where concrete (a profile
        # built inside jit/vmap holds tracers).
        for name in ("start", "dx"):
            v = getattr(self, name)
            if isinstance(v, (bool, str, bytes)) or not isinstance(v, (int, float, np.integer, np.floating)):
                raise TypeError(f"TrackProfile.{name} must be a number of metres (float), got {v!r} ({type(v).__name__})")
            if not math.isfinite(v) or (name == "dx" and v <= 0):
                raise ValueError(f"TrackProfile.{name} must be finite{' and > 0' if name == 'dx' else ''} m, got {v!r}")
        if not isinstance(self.periodic, (bool, np.bool_)):
            raise TypeError(f"TrackProfile.periodic must be True or False, got {self.periodic!r}")
        shapes = {}
        for name in ("values", "slopes"):
            v = getattr(self, name)
            shape = getattr(v, "shape", None)
            dtype = getattr(v, "dtype", None)
            if shape is None or dtype is None or np.dtype(dtype).kind not in "iuf":
                raise TypeError(f"TrackProfile.{name} must be an array of floats (m, or - for slopes), got {type(v).__name__}")
            if len(shape) < 1 or shape[-1] < 2:
                raise ValueError(f"TrackProfile.{name} must have shape (n,) with n >= 2 nodes (or (batch, n)), got {tuple(shape)}")
            shapes[name] = tuple(shape)
        if shapes["values"] != shapes["slopes"]:
            raise ValueError(f"TrackProfile.values and slopes must have the same shape, got {shapes['values']} and {shapes['slopes']}")
        if not isinstance(self.values, jax.core.Tracer) and not isinstance(self.slopes, jax.core.Tracer):
            for name in ("values", "slopes"):
                if not bool(np.all(np.isfinite(np.asarray(getattr(self, name))))):
                    raise ValueError(f"TrackProfile.{name} must be finite (found NaN or inf)")

    # -- evaluation ------------------------------------------------------------------------

    def _segment(self, s: ArrayLike):
        n = self.values.shape[-1]
        u = (jnp.asarray(s, dtype=self.values.dtype) - self.start) / self.dx
        if self.periodic:
            u = jnp.mod(u, n)
            base = jnp.clip(jnp.floor(u), 0, n - 1)
            inside = None
        else:
            inside = (u >= 0) & (u <= n - 1)
            # clip has zero derivative outside: held end values have zero slope under grad too
            u = jnp.clip(u, 0.0, n - 1.0)
            base = jnp.clip(jnp.floor(u), 0, n - 2)
        t = u - base
        i0 = base.astype(jnp.int32)
        i1 = jnp.mod(i0 + 1, n) if self.periodic else i0 + 1
        z0, z1 = self.values[i0], self.values[i1]
        m0, m1 = self.slopes[i0] * self.dx, self.slopes[i1] * self.dx
        d = z1 - z0
        # p(t) = z0 + c1 t + c2 t^2 + c3 t^3, the cubic Hermite form in the local coordinate t
        c1, c2, c3 = m0, 3.0 * d - 2.0 * m0 - m1, m0 + m1 - 2.0 * d
        return t, z0, c1, c2, c3, inside

    def elevation(self, s: ArrayLike) -> Float[Array, "..."]:
        """z0(s), m, for distances s (m) of any shape."""
        t, z0, c1, c2, c3, _ = self._segment(s)
        return z0 + t * (c1 + t * (c2 + t * c3))

    __call__ = elevation

    def slope(self, s: ArrayLike) -> Float[Array, "..."]:
        """dz0/ds at s (m, any shape), -: the derivative of the interpolant `elevation`."""
        t, _, c1, c2, c3, inside = self._segment(s)
        ds = (c1 + t * (2.0 * c2 + t * 3.0 * c3)) / self.dx
        return ds if inside is None else jnp.where(inside, ds, 0.0)

    def under_wheelsets(self, s: ArrayLike, offsets: ArrayLike) -> Float[Array, "... w"]:
        """z0 under each wheelset: ``elevation(s[..., None] - offsets)``, m.

        Args:
            s: (...) distance travelled by the reference point of the car, m.
            offsets: (w,) distance of each wheelset *behind* the reference point, m (negative
                for wheelsets ahead of it); see `wheelset_offsets`. Wheelset i sees the
                profile the reference point saw offsets[i] metres earlier.

        Returns:
            (..., w) elevations, m.
        """
        return self.elevation(self._wheel_positions(s, offsets))

    def slopes_under_wheelsets(self, s: ArrayLike, offsets: ArrayLike) -> Float[Array, "... w"]:
        """dz0/ds under each wheelset, shape (..., w), same convention as `under_wheelsets`.

        The irregularity's rate seen by a wheelset moving at speed v is v times this.
        """
        return self.slope(self._wheel_positions(s, offsets))

    @staticmethod
    def _wheel_positions(s: ArrayLike, offsets: ArrayLike) -> Array:
        s = jnp.asarray(s, dtype=float)
        off = jnp.asarray(offsets, dtype=float)
        if off.ndim != 1:
            raise ValueError(f"offsets must have shape (w,), got {off.shape}")
        # explicit reshape: implicit rank promotion is an error in this project
        return s[..., None] - off.reshape((1,) * s.ndim + off.shape)

    # -- grid ------------------------------------------------------------------------------

    @property
    def n(self) -> int:
        """Number of nodes."""
        return self.values.shape[-1]

    @property
    def distances(self) -> Float[np.ndarray, " n"]:
        """The node distances s_k = start + k dx, m, shape (n,)."""
        return self.start + self.dx * np.arange(self.n)

    @property
    def length(self) -> float:
        """Covered distance, m: the period n dx if periodic, else the span (n - 1) dx."""
        return self.dx * (self.n if self.periodic else self.n - 1)

    # -- constructors ----------------------------------------------------------------------

    @classmethod
    def flat(cls, length: float, dx: float = 0.1, start: float = 0.0) -> "TrackProfile":
        """A smooth track (z0 = 0) covering `length` m: the profile of the spectrum "none"."""
        n = max(int(math.ceil(float(length) / float(dx))), 2)
        zeros = jnp.zeros((n,), dtype=float)
        return cls(values=zeros, slopes=zeros, start=float(start), dx=float(dx), periodic=True)

    @classmethod
    def from_samples(
        cls, distance: ArrayLike, elevation: ArrayLike, dx: float | None = None
    ) -> "TrackProfile":
        """A measured profile from samples (distance m, elevation m), resampled to a uniform grid.

        The grid starts at the first distance with spacing `dx` (default: the median sample
        spacing, so an evenly sampled record is kept node for node). Elevations are resampled
        linearly (no overshoot; no anti-alias filter either, so choose dx no coarser than the
        data or low-pass the data first) and node slopes are second-order finite differences.
        Beyond the data the profile is held at its end values (periodic=False): a measured
        record does not repeat smoothly.

        Raises:
            ValueError: fewer than 3 samples, non-finite values, distances not strictly
                increasing, or a non-positive dx.
        """
        d = np.asarray(distance, dtype=float).reshape(-1)
        z = np.asarray(elevation, dtype=float).reshape(-1)
        if d.shape != z.shape:
            raise ValueError(f"distance and elevation must have the same length, got {d.size} and {z.size}")
        if d.size < 3:
            raise ValueError(f"a measured profile needs at least 3 points, got {d.size}")
        bad = np.flatnonzero(~(np.isfinite(d) & np.isfinite(z)))
        if bad.size:
            i = int(bad[0])
            raise ValueError(f"non-finite value in sample {i}: distance={d[i]!r}, elevation={z[i]!r}")
        steps = np.diff(d)
        bad = np.flatnonzero(steps <= 0)
        if bad.size:
            i = int(bad[0])
            raise ValueError(
                f"distances must be strictly increasing: sample {i + 1} ({d[i + 1]!r} m) "
                f"follows sample {i} ({d[i]!r} m)"
            )
        if dx is None:
            dx = float(np.median(steps))
        dx = float(dx)
        if not (dx > 0 and math.isfinite(dx)):
            raise ValueError(f"dx must be a positive number of metres, got {dx!r}")
        span = d[-1] - d[0]
        # the tolerance keeps an evenly sampled record's last point despite round-off in d
        n = int(math.floor(span / dx * (1 + 1e-9) + 1e-9)) + 1
        if n < 2:
            raise ValueError(f"dx = {dx} m leaves fewer than 2 grid points over the {span} m record")
        grid = d[0] + dx * np.arange(n)
        values = np.interp(grid, d, z)
        slopes = np.gradient(values, dx, edge_order=2 if n >= 3 else 1)
        return cls(values=jnp.asarray(values), slopes=jnp.asarray(slopes), start=float(d[0]), dx=dx, periodic=False)

    @classmethod
    def from_file(cls, path: str | Path, dx: float | None = None) -> "TrackProfile":
        """A measured profile from a text file of two columns: distance (m), elevation (m).

        Columns may be separated by commas, semicolons, tabs or blanks; a header line before
        the data, blank lines and '#' comments are skipped. See `from_samples` for the
        resampling and the extension beyond the data.

        Raises:
            ValueError: with the file name and line number for a line that does not hold
                exactly two numbers, for NaN/inf, and (from `from_samples`) for too few
                points or distances that are not strictly increasing.
        """
        path = Path(path)
        rows: list[tuple[float, float]] = []
        header_seen = False
        for lineno, line in enumerate(path.read_text().splitlines(), start=1):
            text = line.split("#", 1)[0].strip()
            if not text:
                continue
            fields = [f for f in re.split(r"[,;\s]+", text) if f]
            try:
                numbers = [float(f) for f in fields]
            except ValueError:
                if not rows and not header_seen:
                    header_seen = True
                    continue
                raise ValueError(
                    f"{path}:{lineno}: expected two numbers (distance m, elevation m), got {line!r}"
                ) from None
            if len(numbers) != 2:
                raise ValueError(
                    f"{path}:{lineno}: expected two columns (distance m, elevation m), got {len(numbers)}: {line!r}"
                )
            if not all(math.isfinite(v) for v in numbers):
                raise ValueError(f"{path}:{lineno}: non-finite value (NaN or inf): {line!r}")
            rows.append((numbers[0], numbers[1]))
        if len(rows) < 3:
            raise ValueError(f"{path}: a measured profile needs at least 3 data lines, found {len(rows)}")
        data = np.asarray(rows)
        return cls.from_samples(data[:, 0], data[:, 1], dx=dx)

    def to_file(self, path: str | Path) -> None:
        """Write the nodes as CSV (header ``distance_m,elevation_m``), readable by `from_file`."""
        table = np.column_stack([self.distances, np.asarray(self.values)])
        np.savetxt(path, table, delimiter=",", header="distance_m,elevation_m", comments="", fmt="%.17g")


def wheelset_offsets(half_wheelbase: float, half_bogie_spacing: float, reference: str = "centre") -> np.ndarray:
    """Distances of the four wheelsets behind a reference point of the car, m, shape (4,).

    Wheelsets are ordered front to rear: leading bogie (front, rear axle), trailing bogie
    (front, rear axle). With a = half wheelbase and l = half bogie spacing the wheelsets sit at
    l + a, l - a, -l + a, -l - a ahead of the car centre.

    Args:
        half_wheelbase: a, m.
        half_bogie_spacing: l, m.
        reference: "centre" (offsets relative to the car centre: -(l + a), -(l - a), l - a,
            l + a) or "leading" (relative to the leading wheelset: 0, 2a, 2l, 2l + 2a).
    """
    a, l_ = float(half_wheelbase), float(half_bogie_spacing)
    ahead = np.array([l_ + a, l_ - a, -l_ + a, -l_ - a])
    if reference == "centre":
        return -ahead
    if reference == "leading":
        return ahead[0] - ahead
    raise ValueError(f"reference must be 'centre' or 'leading', got {reference!r}")
