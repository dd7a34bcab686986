"""The joint fit of a record at varying speed: one parameter vector, model windows per speed band.

    record --`band_problems`--> K band Problems (stacked: leading band axis, the slowest band's windows)
           --`joint_fit_program`--> Levenberg-Marquardt over r = (r_1, ..., r_K, priors)
           --`joint_profile_program`--> the length's profile over the same joint residual
           --> `_identify`'s summary --> `BandedIdentification` (speed_bands_kmh added)

Each band k has SWEEP_POINTS model windows spread over its speeds (`_sweep`: their spectra
averaged as the record's sweep averages them), each with its own cold start and continued state
(`Anchor`, leading axes band x window), and its own held torque (`band_vehicles`: the traction
run's mesh torque at the band's acceleration). The bands share the parameters (unknowns and
nuisance), so the residual vector is the bands' feature residuals (vmapped over the bands: one
compiled program) followed by the priors, once. The Levenberg-Marquardt solver, the profile's
deviance and interval, the Laplace covariance and the detection test are the constant-speed
fit's, applied to this residual.
"""

from __future__ import annotations

import dataclasses
import functools
import time as _time

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .._units import KMH
from ._fit import Fit
from ._lm import LevenbergMarquardt
from ._programs import PROGRAMS_KEPT
from ._priors import to_coordinate
from ._profile import GRID_MARGIN
from ._residuals import Anchor, in_model_dtype, model_drift, speed_and_cold_state
from ._result import Identification
from ._sweep import band_residual_fn, sweep_factors


@dataclasses.dataclass(frozen=True, repr=False)
class BandedIdentification(Identification):
    """An `Identification` of a record at varying speed; speed_bands: the bands' mean vehicle
    speeds (m/s). `feature_names`, `measured`, `fitted`, `sigma`, `model_drift` run over the bands
    in turn; `shaft_speed` and `model_speed` are the bands' means."""

    speed_bands: tuple = ()

    def to_json(self) -> dict:
        return {**super().to_json(), "speed_bands_kmh": [float(v) / KMH for v in self.speed_bands]}


def joint_residuals(r, n_features: int):
    """(K, F + P) band residual vectors -> (K F + P,): every band's features, the priors once
    (each band's residual ends with the same prior terms of the shared parameters)."""
    return jnp.concatenate([r[:, :n_features].reshape((-1,) + r.shape[2:]), r[0, n_features:]])


def band_vehicles(vehicle, speed, shaft_rate, acceleration):
    """The vehicle of each band's model windows (leaves with a leading band axis, K).

    A constant-speed window holds the motor curve's torque at its vehicle speed, T(v z_g /
    (z_p r_w)) (`ConstantSpeed`); in a traction run the motor delivers the curve's torque at the
    rotor's speed, T(omega_p) (the wheels creep: the rotor turns faster), and the mesh carries
    T(omega_p) - (I_rotor + I_pinion) alpha_p, the rest accelerating the drive's rotating parts.
    Each band's motor curve is scaled so that its windows hold the run's mesh torque (3 % less than
    the curve at 1 m/s^2 for `Vehicle()`). speed, shaft_rate, acceleration: (K,) the bands' vehicle
    speeds (m/s), pinion speeds (rad/s) and pinion angular accelerations (rad/s^2).
    """
    from ..vehicle._motor import motor_curve

    t_max, p_max = np.asarray(vehicle.motor_max_torque, float), np.asarray(vehicle.motor_max_power, float)
    inertia = float(np.asarray(vehicle.rotor_inertia)) + float(np.asarray(vehicle.pinion_inertia))
    held = motor_curve(np.asarray(speed) * vehicle.ratio / float(np.asarray(vehicle.wheel_radius)), t_max, p_max)
    scale = (motor_curve(np.asarray(shaft_rate), t_max, p_max) - inertia * np.asarray(acceleration)) / held
    stacked = jax.tree.map(lambda x: np.stack([np.asarray(x)] * scale.size), vehicle)
    return eqx.tree_at(lambda v: (v.motor_max_torque, v.motor_max_power), stacked, (scale * t_max, scale * p_max))


def _cold_states(bands, vehicles, factors, p0):
    """(speeds (K, S) m/s, cold states (K, S, 165)): each window's quiet start and cold run at its
    pinion speed, the band's mean times `factors` (K, S)."""

    def one(pr, veh, f):
        return speed_and_cold_state(eqx.tree_at(lambda q: q.shaft, pr, pr.shaft * f), veh, p0(pr))

    return jax.vmap(lambda pr, veh, fs: jax.vmap(lambda f: one(pr, veh, f))(fs))(bands, vehicles, factors)


def _fit_joint(settings, vehicles, bands, factors, starts) -> Fit:
    n_features = bands.measured.shape[-1]
    v, y_cold = _cold_states(bands, vehicles, factors, lambda pr: pr.physical(starts[0]))
    vehicles, bands, starts = in_model_dtype(bands, (vehicles, bands, starts))
    mid = factors.shape[1] // 2
    if settings.model_drift:  # at each band's middle window
        drift = jax.vmap(lambda pr, veh, vk, y: model_drift(pr, veh, vk[mid], starts[0], y[mid]))(bands, vehicles, v, y_cold)
    else:
        drift = jnp.zeros(bands.measured.shape, y_cold.dtype)

    def evaluate(theta, anchors):
        def band(pr, veh, vk, dk, anchor):
            f = band_residual_fn(pr, veh, vk, dk)
            (jr, jy), (r, y_end, A) = jax.jacfwd(lambda th: f(th, anchor), has_aux=True)(theta)
            return r, jr, Anchor(jnp.broadcast_to(theta, y_end.shape[:1] + theta.shape), y_end, jy), A

        r, J, anchors, A = jax.vmap(band)(bands, vehicles, v, drift, anchors)
        return joint_residuals(r, n_features), joint_residuals(J, n_features), anchors, A.reshape(-1)

    solver = LevenbergMarquardt(evaluate, settings.iterations)
    still = jax.vmap(jax.vmap(Anchor.still, in_axes=(None, 0)), in_axes=(None, 0))
    state = jax.vmap(lambda th: solver.run(th, still(th, y_cold)))(starts)
    return Fit(state, jnp.sum(state.residuals * state.residuals, axis=-1), v, drift)


@functools.lru_cache(maxsize=PROGRAMS_KEPT)
def joint_fit_program(settings):
    """A jitted (band vehicles, band Problem (K, ...), sweep factors (K, S), starts (S0, n)) ->
    Fit (speed (K, S), drift (K, F))."""
    return eqx.filter_jit(functools.partial(_fit_joint, settings))


def _profile_joint(settings, vehicles, bands, best, speed, drift, grid):
    n_features = bands.measured.shape[-1]

    def at(L):
        def band(pr, veh, vk, dk, anchor):
            f = band_residual_fn(pr, veh, vk, dk, n_settle=settings.n_profile_settle)
            theta = best.theta.at[0].set(to_coordinate(L, pr.lo[0], pr.hi[0], GRID_MARGIN))
            return f(theta, anchor)[0][0]

        return joint_residuals(jax.vmap(band)(bands, vehicles, speed, drift, best.anchor), n_features)

    return jax.vmap(at)(grid)


@functools.lru_cache(maxsize=PROGRAMS_KEPT)
def joint_profile_program(settings):
    """A jitted (band vehicles, band Problem, best LMState, speeds (K, S), drifts (K, F), grid (G,)) -> (G, R)."""
    return eqx.filter_jit(functools.partial(_profile_joint, settings))


def is_varying(record, vehicle, wheelset) -> bool:
    """Whether `record` (checked, RecordError otherwise) is fitted in speed bands: its speed
    changes by more than SPEED_TOLERANCE."""
    from ._bands import speed_varies
    from ._record import check_record

    return speed_varies(check_record(record, vehicle, wheelset, varying=True))


def fit_bands(bands_in, vehicle, *, starts, profile_points, dtype="float64", model_drift=False, t0=None):
    """The `BandedIdentification` of a record's `Bands` (`band_problems`)."""
    from ._identify import _summarise
    from ._problem import stack
    from ._profile import profile_grid

    t0 = _time.perf_counter() if t0 is None else t0
    problems, speeds = bands_in.problems, bands_in.speeds
    bands = stack(problems, dtype=dtype, model_drift=model_drift)
    vehicles = band_vehicles(vehicle, speeds, bands.shaft_rate, bands_in.accelerations)
    factors = sweep_factors(bands_in.sweeps)
    th0 = problems[0].start_coordinates(starts)
    fit = joint_fit_program(bands.settings)(vehicles, bands, factors, th0).host()
    best = fit.best()
    # the record as one problem over the bands' features (the summary's view)
    names = tuple(f"band {k + 1} ({v / KMH:.1f} km/h) {n}" for k, (p, v) in enumerate(zip(problems, speeds)) for n in p.feature_names)
    whole = dataclasses.replace(problems[0], settings=bands.settings, feature_names=names,
                                measured=np.concatenate([p.measured for p in problems]),
                                sigma=np.concatenate([p.sigma for p in problems]),
                                shaft=np.asarray(np.mean([p.shaft for p in problems])))
    grid = profile_grid(whole, best, profile_points)
    prof = np.asarray(joint_profile_program(bands.settings)(vehicles, bands, best, fit.speed, fit.drift, grid), np.float64)
    summary_fit = Fit(fit.starts, fit.costs, np.asarray(np.mean(fit.speed)), np.asarray(fit.drift).reshape(-1))
    res = _summarise(whole, summary_fit, (grid, prof), _time.perf_counter() - t0)
    return BandedIdentification(**{f.name: getattr(res, f.name) for f in dataclasses.fields(res)}, speed_bands=tuple(speeds))
