"""The forward model of the identification: physical parameters -> housing accelerations.

Every use of the simulator's internals by `railgear_jax.identification` is in this module, so
that one place follows the simulator's API. The functions are pure and traceable (no
Python validation inside: `identify` validates once, before compiling), built for
`jax.jit`, `jax.jacfwd` and `jax.vmap`:

    p = (length, width, depth, zeta, A_l, A_s, phi_l), speed
        -> stiffness tables (spall on one drive, built inside the trace; the drive is data)
        -> Case at constant speed, smooth track
        -> the simulator's RK4 (`simulation._solvers.advance`) from a start state:
           n_settle + n_window output samples, n_sub steps each
        -> gearbox accelerations of the chosen housings (n_window, C) and the exact
           pinion angle theta_p = s z_g / (z_p r_w) - q_beta_p (the table's angle).

The vector field does not depend on time at constant speed on a smooth track (autonomous),
so a window may start from any state: `identify` starts each window from the end of the
previous one (continuation), which is how the model reaches its periodic steady state
although the housing's slowest mode decays over ~0.1 s (docs/design.md sec. 8).

Units: SI (m, rad, s, m/s^2).
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp

from .._assumption_model import with_assumption
from ..gear._spall import Spall
from ..simulation import build_case
from ..simulation._solvers import advance, cast_floats
from ..vehicle._dynamics import P_B, signals
from ..vehicle._equilibrium import equilibrium
from ..vehicle._scenario import ConstantSpeed
from ..vehicle._vehicle import Vehicle

PARAMETERS = ("length", "width", "depth", "damping_ratio", "eccentricity", "manufacturing", "eccentricity_phase")
"""Order of the physical parameter vector p (7 + V,): spall length, width, depth (m), mesh
damping ratio (-), eccentricity and manufacturing transmission-error amplitudes (m), and
the eccentricity's phase relative to the spalled tooth (rad; the spall sits on tooth 0);
then the V vehicle parameters estimated as nuisance (`ForwardModel.vehicle_nuisance`, SI)."""


def in_precision(tree, dtype):
    """`tree`'s floating-point arrays in `dtype` (the simulator's `cast_floats`)."""
    return cast_floats(tree, dtype)


def constant_speed(speed, duration):
    """The simulator's constant-speed scenario at `speed` (m/s) lasting `duration` (s)."""
    return ConstantSpeed(speed=speed, duration=duration)


class ForwardModel(eqx.Module):
    """One model window (static sizes; the vehicle is a pytree of arrays).

    Attributes:
        vehicle: the Vehicle (its TE amplitudes and mesh damping ratio are replaced by p).
        channels: the signal name of each output column, e.g. ("gearbox_acc_z",).
        housings: (C,) int, the 0-based housing of each output column (an array: traced).
        drive: () int, the 0-based drive that carries the spall; its pinion angle is returned
            (an array: traced, so models of different drives vmap into one program).
        n_settle, n_window: output samples run before / returned in the window.
        n_sub: RK4 steps per output sample; dt: step, s.
        points_per_mesh: stiffness-table resolution.
        vehicle_nuisance: ASSUMPTIONS entries of the Vehicle set from p[7:] (`with_assumption`).
    """

    vehicle: Vehicle
    channels: tuple = eqx.field(static=True)
    housings: jax.Array
    drive: jax.Array
    n_settle: int = eqx.field(static=True)
    n_window: int = eqx.field(static=True)
    n_sub: int = eqx.field(static=True)
    dt: float = eqx.field(static=True)
    points_per_mesh: int = eqx.field(static=True, default=64)
    vehicle_nuisance: tuple = eqx.field(static=True, default=())

    @property
    def sample_rate(self) -> float:
        return 1.0 / (self.n_sub * self.dt)

    def case(self, p, speed):
        """The simulator's Case for parameters p (7 + V,) at vehicle speed `speed` (m/s); pure."""
        veh = eqx.tree_at(
            lambda v: (v.mesh_damping_ratio, v.eccentricity_error, v.manufacturing_error, v.eccentricity_phase),
            self.vehicle,
            (p[3], p[4], p[5], p[6]),
        )
        for i, name in enumerate(self.vehicle_nuisance):
            veh = with_assumption(veh, name, p[len(PARAMETERS) + i])
        spall = Spall(p[0], p[1], p[2])
        scenario = constant_speed(speed, float((self.n_settle + self.n_window) * self.n_sub * self.dt))
        # build_case numbers the drives 1..4 as the API does; this module keeps array indices
        # the fit's spall sizes come from bounded coordinates; an invalid one gives NaN (a
        # non-finite cost, which the fit rejects) rather than a host callback, so that the
        # fit's programs can be kept in the persistent compilation cache and exported
        case = build_case(veh, scenario, spall, None, spall_wheelset=self.drive + 1, points_per_mesh=self.points_per_mesh,
                          on_invalid="nan")
        # float32 parameters: the whole case in float32 (some geometry constants are float64)
        return cast_floats(case, jnp.result_type(p))

    def quiet_start(self, p, speed):
        """(steady state y0 (165,) under the mean stiffness, creep velocities (4,) m/s)."""
        eq = equilibrium(self.case(p, speed))
        return eq.y0, eq.creep

    def _substeps(self, case, yc):
        """One output interval (the simulator's `advance`) from (y, carry). float32
        accumulates with compensation (`compensated_rk4`: the distance would drift, and the
        mesh phase with it); float64 plainly, the carry unused. The field is autonomous, so
        every interval starts at t = 0."""
        y, carry = yc
        if y.dtype == jnp.float32:
            return advance(case, 0.0, y, carry, self.n_sub, self.dt)
        return advance(case, 0.0, y, None, self.n_sub, self.dt)[0], carry

    def _advance(self, case, y, n):
        yc, _ = jax.lax.scan(lambda yc, _: (self._substeps(case, yc), None), (y, jnp.zeros_like(y)), None, length=n)
        return yc[0]

    def run(self, p, speed, y_start, n_samples: int):
        """The state after n_samples output samples from y_start (no output kept)."""
        return self._advance(self.case(p, speed), y_start, n_samples)

    def __call__(self, p, speed, y_start):
        """(signals (n_window, C) m/s^2, pinion angle (n_window,) rad, end state (165,)), in
        the dtype of y_start and p."""
        case = self.case(p, speed)
        ratio_r = case.vehicle.ratio / case.vehicle.wheel_radius
        y = self._advance(case, y_start, self.n_settle)

        def sample(yc, _):
            yc = self._substeps(case, yc)
            y = yc[0]
            sig = signals(0.0, y, case)
            out = jnp.stack([jnp.take(sig[name], self.housings[j]) for j, name in enumerate(self.channels)])
            angle = y[0] * ratio_r - jnp.take(y, 3 + jnp.take(jnp.asarray(P_B), self.drive))
            return yc, (out, angle)

        (y_end, _), (out, angle) = jax.lax.scan(sample, (y, jnp.zeros_like(y)), None, length=self.n_window)
        return out, angle, y_end
