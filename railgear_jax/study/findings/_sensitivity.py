"""Local sensitivities of a finding to the physical assumptions, by forward mode through the
whole chain (stiffness table, vehicle, steady state, RK4, indicator).

The finding is taken on its short form: a constant-speed window, the healthy pinion and the
paper's 20 mm spall (width = depth = 4 mm) side by side as a batch of two. The crest
factor's max has no derivative where the largest sample changes; the short form uses a
documented smooth surrogate, the p-norm crest factor

    CF_p(x) = (mean x^p)^(1/p) / sqrt(mean x^2),   p = `SMOOTH_CF_ORDER` (even),

which tends to max|x| / RMS as p grows and is smooth in every sample. Eq. (30) of it is the
short form of "cf_change_20mm" (#3). Each derivative is scaled by the assumption's range,
(high - low) dF/dtheta: the change across the plausible range to first order.
"""

from __future__ import annotations

from collections.abc import Sequence

import jax
import jax.numpy as jnp

from ..._assumption_model import assumption, with_assumption
from ..._defaults import (
    DEFAULT_SAMPLE_RATE,
    DEFAULT_SPALL_SIZE,
    DEFAULT_STEP,
    effective_step,
)
from ..._units import KMH, MM

#: Order p of the smooth crest factor CF_p (even, so that x^p is smooth and non-negative).
SMOOTH_CF_ORDER = 16
#: The short form's window: constant speed (the end of the paper's run), length and the part
#: left out at its start (the response to starting from the steady state), s.
SHORT_SPEED = 70.0 * KMH
SHORT_DURATION = 0.05
SHORT_SKIP = 0.01
#: The paper's largest spall, m.
PAPER_SPALL_LENGTH = 20.0 * MM


def smooth_crest_factor(x, p: int = SMOOTH_CF_ORDER):
    """CF_p of x (..., n) over its last axis (module docstring); the mean is removed first."""
    x = x - jnp.mean(x, axis=-1, keepdims=True)
    return jnp.mean(x**p, axis=-1) ** (1.0 / p) / jnp.sqrt(jnp.mean(x * x, axis=-1))


def short_cf_change(vehicle, *, speed: float = SHORT_SPEED, duration: float = SHORT_DURATION, skip: float = SHORT_SKIP):
    """Eq. (30) of CF_p of the first gearbox housing's vertical acceleration, 20 mm spall vs
    healthy, at constant `speed` (m/s) over `duration` s from the steady state, the first
    `skip` s left out; %. Pure in `vehicle` (jit, jvp, jacfwd apply)."""
    from ...gear import Spall
    from ...simulation import build_case, integrate
    from ...vehicle import ConstantSpeed, equilibrium

    n_sub, dt = effective_step(DEFAULT_SAMPLE_RATE, DEFAULT_STEP)
    n, k = round(duration * DEFAULT_SAMPLE_RATE), round(skip * DEFAULT_SAMPLE_RATE)
    scenario = ConstantSpeed(speed=speed, duration=duration)

    def cf(length):
        case = build_case(vehicle, scenario, Spall(length, DEFAULT_SPALL_SIZE, DEFAULT_SPALL_SIZE))
        sig, _, _ = integrate(case, equilibrium(case).y0, n_samples=n, n_sub=n_sub, dt=dt, solver="scan")
        return smooth_crest_factor(sig["gearbox_acc_z"][k:, 0])

    c = jax.vmap(cf)(jnp.array([0.0, PAPER_SPALL_LENGTH]))
    return 100.0 * (c[1] - c[0]) / c[0]


def _on_vehicle(vehicle, names: Sequence[str], values):
    for i, name in enumerate(names):
        vehicle = with_assumption(vehicle, name, values[i])
    return vehicle


def assumption_values(names: Sequence[str], vehicle=None):
    """The values of the named assumptions on `vehicle` (default: the registry's defaults), (k,)."""
    from ..._assumption_model import assumption_fields

    if vehicle is None:
        return jnp.array([assumption(n).value for n in names])
    out = []
    for n in names:
        obj = vehicle
        for part in assumption_fields(n, vehicle)[0].split("."):
            obj = getattr(obj, part)
        out.append(obj)
    return jnp.asarray(out, dtype=float)


def local_sensitivities(finding, names: Sequence[str], vehicle=None):
    """(value, scaled): the finding `finding(vehicle) -> scalar` (or (m,) vector) at `vehicle`
    (default `Vehicle()`) and (high - low) dF/dtheta for each assumption of `names` ((k,) or (m, k)), by forward
    mode: one tangent per assumption, batched (jax.jacfwd).

    "dedendum_coefficient" has no finite derivative at its default: the ISO 53 A rack's tip
    radius (0.38 m) is the largest its clearance (0.25 m) admits, so the fillet is at its
    geometric limit there; a non-finite tangent spreads through the batch, so leave it out.

    Raises:
        ValueError: a name that is not a physical assumption on the Vehicle; derivatives
            that are not finite.
    """
    from ...vehicle import Vehicle

    vehicle = Vehicle() if vehicle is None else vehicle
    for n in names:
        with_assumption(vehicle, n, assumption(n).value)  # refuses conventions and non-Vehicle entries
    theta = assumption_values(names, vehicle)
    span = jnp.array([assumption(n).high - assumption(n).low for n in names])
    def f(th):
        return finding(_on_vehicle(vehicle, names, th))

    def f_and_value(th):
        y = f(th)
        return y, y

    # the value comes with the tangents from the same primal pass
    jac, value = jax.jit(jax.jacfwd(f_and_value, has_aux=True))(theta)
    if not bool(jnp.all(jnp.isfinite(jac))):
        raise ValueError(f"local_sensitivities: derivatives not finite for {list(names)}; an entry at a limit of its model "
                         "(dedendum_coefficient at its default) spreads nan through the batch: leave it out")
    # a vector finding (m,) has a jacobian (m, k): each row scaled by the ranges
    return value, jac * span.reshape((1,) * (jac.ndim - 1) + span.shape)
