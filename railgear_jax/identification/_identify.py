"""Spall size from gearbox-housing vibration: a weighted least-squares fit through the simulator.

    record --(mesh line: shaft speed, tacho-less)--> angle --> TSA amplitudes a_k, sigma_k
    theta (unknowns + nuisance) --bijection--> p --ForwardModel--> model TSA amplitudes A_k(p)
    loss(theta) = sum_k r_k^2 + priors,  r_k = (a_k - E[a | A_k]) / sd_k    (`_features.residuals`)

Optimiser: Levenberg-Marquardt with forward-mode Jacobians (`jax.jacfwd`: 1 + n tangents
through one model window, no stored trajectory), a fixed number of iterations in one
`lax.scan` so that starts and records vmap into one compiled program. Each window starts
from the previous window's end state, moved along its own tangent, y_start(theta) =
y_a + T_a (theta - theta_a): the model's periodic steady state and its sensitivities are
continued across iterations instead of being re-settled from rest each time (the housing's
slowest mode needs ~0.5 s to settle from a quiet start; each window runs 5 revolutions).

Unknowns and nuisance are mapped onto their bounds by p = lo + (hi - lo) sigmoid(theta).
Nuisance parameters carry weak Gaussian priors (`PRIORS`). Uncertainty: the Gauss-Newton
matrix J^T J at the optimum (Laplace approximation); the length's 95 % interval is the
profile-likelihood interval {L : D(L) <= 3.84}, D(L) = loss(L, others re-fitted) - loss_min,
the others re-fitted to first order about the optimum from a fresh, longer-settled model
run at each grid length. Detection: D(0) > 2.71, the 5 % level of the likelihood-ratio
test against a healthy gear with the length on its boundary (asymptotic law
0.5 chi2_0 + 0.5 chi2_1).
"""

from __future__ import annotations

import dataclasses
import functools
import math
import time as _time

import numpy as np

from .._assumptions import ASSUMPTIONS
from ._record import RecordError, check_record, mesh_line

UNKNOWNS = ("length", "width", "depth")
NUISANCE = ("damping_ratio", "eccentricity", "manufacturing", "eccentricity_phase")
"""Every nuisance parameter `identify` can estimate."""

DEFAULT_NUISANCE = ("damping_ratio", "eccentricity", "manufacturing")
"""The nuisance `identify` estimates unless told otherwise. The eccentricity's phase relative
to the spalled tooth is held at the vehicle's value: the TSA amplitudes are nearly blind to
it (a 1.5 rad change moves them by 0.05 sigma rms at 51.5 km/h, 10 mm), while each step of it
moves the model's continued start state off its steady state (0.4 sigma rms of transient in
the next window for 0.5 rad, 2.6 sigma for 1.5 rad). Estimating it cost twice the starts and,
on the 16-record benchmark batch, raised the RMS length error from 0.55 to 0.80 mm."""

PRIORS = {
    # name: (mean, standard deviation), SI: the vehicle's defaults and the spreads of
    # ASSUMPTIONS (weak priors; docs/design.md sec. 8).
    name: (ASSUMPTIONS[key].value, ASSUMPTIONS["prior_sd_" + key].value)
    for name, key in (
        ("damping_ratio", "mesh_damping_ratio"),
        ("eccentricity", "eccentricity_error"),
        ("manufacturing", "manufacturing_error"),
    )
}
NUISANCE_BOUNDS = {
    "damping_ratio": (0.005, 0.3),
    "eccentricity": (0.0, 60.0e-6),
    "manufacturing": (0.0, 30.0e-6),
    # which tooth is spalled, relative to the eccentricity: a phase, no prior; the range
    # exceeds one turn so that the bijection never pins a start at a bound
    "eccentricity_phase": (-2.0 * math.pi, 2.0 * math.pi),
}
PHASE_STARTS = (0.0, math.pi)

CONDITION_LIMIT = 1.0e4
"""Largest condition number of the unknowns' marginal Fisher matrix (normalised to unit
diagonal) for which they are called identifiable."""

SPREAD_LIMIT = 0.25
"""Largest 95 % half-width (1.96 sd) of the unknowns' least determined combination, in units
of each unknown's allowed range (its `parameter_bounds`), for which they are called
identifiable: beyond it the data leave that combination free over much of its range even
when it is not collinear with the others (the condition number misses such a weak,
uncorrelated direction)."""

DETECTION_THRESHOLD = 2.71
"""D(0) above this rejects the healthy gear at the 5 % level (0.5 chi2_0 + 0.5 chi2_1)."""

INTERVAL_THRESHOLD = 3.84
"""chi2_1 95 % quantile: the profile-likelihood interval's threshold."""

MODEL_REVS = 8  # revolutions in each model window's TSA (4: intervals 1.7x wider, measured)
SETTLE_REVS = 1  # revolutions run before each window (the state is continued)
PROFILE_SETTLE_REVS = 8  # a profile point moves far from the anchor: settle longer
COLD_START_S = 0.5  # s from the quiet start before the first window (slowest mode ~0.1 s)
DRIFT_WINDOWS = 8
"""Successive model windows (after the cold start, at the start parameters) over which the
model's own feature drift is measured when `identify(model_drift=True)`: 8 windows of 1 + 8
revolutions span 1.6-2.8 s of model time at 70-40 km/h, the order of the beat periods of the
four drives' mesh phases (2-5 s)."""
AT_BOUND = 2.0e-3  # fraction of a parameter's range from a bound that counts as at the bound


def parameter_bounds(vehicle) -> dict:
    """Bounds (lo, hi) in SI of every parameter, from the pinion's geometry and NUISANCE_BOUNDS.

    length < face width; width: the spall (centred on the pitch circle) stays on the
    active flank; depth < the tooth thickness at the widest spall's outer edge.
    """
    g = vehicle.gear
    pin = g.pinion
    r = float(pin.pitch_radius)
    half = min(r - float(g.start_of_active_profile("pinion")), float(pin.tip_radius) - r)
    thick = float(pin.thickness(r + half))
    b = {"length": (0.0, 0.999 * float(g.face_width)), "width": (0.2e-3, 0.999 * 2 * half), "depth": (0.2e-3, 0.999 * thick)}
    b.update(NUISANCE_BOUNDS)
    return b


@dataclasses.dataclass(frozen=True)
class Identification:
    """The result of `identify` (SI units; `repr` in mm).

    Attributes:
        unknowns, nuisance: names of the estimated parameters.
        estimate: {name: value} of every estimated parameter (m, or - for damping).
        interval_95: {name: (low, high)}; the length's is the profile-likelihood interval.
        covariance: (n, n) Laplace covariance of the estimated parameters (SI, order
            unknowns + nuisance), from the Gauss-Newton matrix with the priors.
        fisher: (n, n) Fisher information of the features alone (SI), `fisher_names`.
        condition_number: of the unknowns' marginal Fisher matrix, normalised.
        weakest: {name: coefficient} the least determined combination of the unknowns (unit
            vector in parameters measured in their allowed ranges).
        weakest_spread: that combination's 95 % half-width, in allowed ranges (`SPREAD_LIMIT`).
        status: "converged", "at_bound", "not_identifiable" or "failed".
        detected: the healthy gear is rejected at the 5 % level (`detection_statistic`).
        profile_length, profile_deviance: the length's profile D(L) on a grid (m, -).
        loss_history: loss per iteration of the best start.
        starts: per start (estimate dict, final loss).
        feature_names, measured, fitted, sigma: the features, their model values at the
            estimate and their noise (m/s^2).
        model_drift: the model's own drift of each feature (m/s^2, `_model_drift`), which
            enters the residuals' variance twice; zeros unless `identify(model_drift=True)`.
        loss: final loss (sum of squared standardised residuals, priors included).
        shaft_speed: estimated pinion speed, rev/s; model_speed: vehicle speed used, m/s.
        wall_s: wall time of the call, s.
    """

    unknowns: tuple
    nuisance: tuple
    estimate: dict
    interval_95: dict
    covariance: np.ndarray
    fisher: np.ndarray
    fisher_names: tuple
    condition_number: float
    weakest: dict
    weakest_spread: float
    status: str
    detected: bool
    detection_statistic: float
    profile_length: np.ndarray
    profile_deviance: np.ndarray
    loss_history: np.ndarray
    starts: tuple
    feature_names: tuple
    measured: np.ndarray
    fitted: np.ndarray
    sigma: np.ndarray
    model_drift: np.ndarray
    loss: float
    shaft_speed: float
    model_speed: float
    wall_s: float

    def __repr__(self) -> str:
        parts = []
        for n in self.unknowns:
            lo, hi = self.interval_95[n]
            parts.append(f"{n} {1e3 * self.estimate[n]:.2f} mm [{1e3 * lo:.2f}, {1e3 * hi:.2f}]")
        return (
            f"Identification({'; '.join(parts)}; status {self.status}; "
            f"{'detected' if self.detected else 'not detected'} (D(0) = {self.detection_statistic:.1f}); "
            f"{self.wall_s:.1f} s)"
        )

    def to_json(self) -> dict:
        """The JSON summary (mm at this edge): estimate_mm, interval_95_mm, status, detected, ..."""
        mm = lambda n, x: 1e3 * x if n in UNKNOWNS or n in ("eccentricity", "manufacturing") else x  # noqa: E731
        return {
            "estimate_mm": {n: mm(n, self.estimate[n]) for n in self.unknowns},
            "interval_95_mm": {n: [mm(n, self.interval_95[n][0]), mm(n, self.interval_95[n][1])] for n in self.unknowns},
            "nuisance": {
                n: {"estimate": mm(n, self.estimate[n]), "interval_95": [mm(n, v) for v in self.interval_95[n]],
                    "unit": "-" if n == "damping_ratio" else "mm"}
                for n in self.nuisance
            },
            "status": self.status,
            "detected": bool(self.detected),
            "detection_statistic": float(self.detection_statistic),
            "condition_number": float(self.condition_number),
            "weakest_combination": self.weakest,
            "weakest_spread": float(self.weakest_spread),
            "loss": float(self.loss),
            "n_features": len(self.feature_names),
            "shaft_speed_rev_s": float(self.shaft_speed),
            "wall_s": float(self.wall_s),
        }


# ---- static configuration and the compiled programs ---------------------------------------
@dataclasses.dataclass(frozen=True)
class _Config:
    free: tuple  # names, unknowns first
    channels: tuple  # ((signal, 0-based housing), ...)
    spall_wheelset: int  # 0-based
    n_sub: int
    dt: float
    points_per_mesh: int
    orders: tuple
    n_settle: int
    n_window: int
    n_profile_settle: int
    n_cold: int
    iterations: int
    dtype: str = "float64"  # the model's precision; the fit's linear algebra is float64
    model_drift: bool = False  # the model's drift as a variance term (`_model_drift`)

    @property
    def index(self):
        from ._forward import PARAMETERS

        return tuple(PARAMETERS.index(n) for n in self.free)


def _model(cfg: _Config, vehicle, n_settle=None):
    from ._forward import ForwardModel

    return ForwardModel(
        vehicle,
        cfg.channels,
        cfg.spall_wheelset,
        n_settle=cfg.n_settle if n_settle is None else n_settle,
        n_window=cfg.n_window,
        n_sub=cfg.n_sub,
        dt=cfg.dt,
        points_per_mesh=cfg.points_per_mesh,
    )


def _physical(cfg, theta, data):
    """p (6,) from the free coordinates theta (n,) and the record's fixed values."""
    import jax
    import jax.numpy as jnp

    idx = jnp.asarray(cfg.index)
    lo, hi = data["lo"][idx], data["hi"][idx]
    return data["fixed"].at[idx].set(lo + (hi - lo) * jax.nn.sigmoid(theta))


def _residual_fn(cfg, vehicle, data, n_settle=None):
    """theta, anchor -> ((residuals, end state), (residuals, end state, model amplitudes))."""
    import jax.numpy as jnp

    from . import _features as F

    fm = _model(cfg, vehicle, n_settle)
    orders = np.asarray(cfg.orders)
    idx = np.asarray(cfg.index)

    def f(theta, anchor):
        theta_a, y_a, T_a = anchor
        p = _physical(cfg, theta, data)
        y0 = y_a + T_a @ (theta - theta_a)
        out, angle, y_end = fm(p, data["speed"], y0)
        A, s_model = F.tsa_statistics(out.T, angle, MODEL_REVS, orders)
        A = A.reshape(-1)
        # the record's cross-talk phases and the model's are independent: their amplitudes'
        # difference has twice the model's drift variance
        extra = jnp.sqrt(s_model.reshape(-1) ** 2 + 2.0 * data.get("drift", 0.0) ** 2)
        r = F.residuals(A, data["measured"], data["sigma"], extra)
        prior = (p[idx] - data["prior_mean"][idx]) / data["prior_sd"][idx]
        res = jnp.concatenate([r, prior])
        return (res, y_end), (res, y_end, A)

    return f


def _speed_and_cold_state(cfg, vehicle, data, p0):
    """(vehicle speed, model state after the cold run of cfg.n_cold samples from the quiet
    start), in cfg.dtype, for physical parameters p0 (7,) and the record's shaft rate."""
    import jax
    import jax.numpy as jnp

    fm = _model(cfg, vehicle)
    # the record gives the shaft speed; the vehicle runs slower by the wheels' creep
    v_shaft = data["shaft_rate"] * vehicle.wheel_radius / vehicle.ratio
    # two quiet starts, at the shaft's speed (for the creep) and at the vehicle speed it
    # gives, as a two-step scan: one compiled copy of the equilibrium solve

    def settle(carry, _):
        v, _, _ = carry
        y, creep = fm.quiet_start(p0, v)
        return (v_shaft - creep[cfg.spall_wheelset], y, v), None

    y_shape = jax.eval_shape(fm.quiet_start, p0, v_shaft)[0]
    carry = (v_shaft, jnp.zeros(y_shape.shape, y_shape.dtype), v_shaft)
    (_, y0, v), _ = jax.lax.scan(settle, carry, None, length=2)
    # the equilibrium in the inputs' float64, the run from it in the model's precision
    vehicle, p0, v, y0 = _in_model_dtype(cfg, (vehicle, p0, v, y0))
    y = _model(cfg, vehicle).run(p0, v, y0, cfg.n_cold)
    return v, jnp.asarray(y)


def _model_drift(cfg, vehicle, data, theta, y):
    """sd (F,) of the model's TSA amplitudes over DRIFT_WINDOWS successive windows from y at
    coordinates theta (m/s^2): the model's state drift that a window's own scatter misses.

    The four wheelsets creep at slightly different speeds, so the other drives' contributions
    to the spalled housing (cross-talk at the pinion's orders) beat against it with periods of
    seconds. A record holds them at phases nobody knows; the residuals carry this spread as a
    model-error variance (`_residual_fn`) so that features the beat moves weigh less.
    """
    import jax
    import jax.numpy as jnp

    f = _residual_fn(cfg, vehicle, data)
    still = jnp.zeros((y.shape[0], theta.shape[0]), y.dtype)  # each window from the last one's end

    def window(y, _):
        _, (_, y_end, A) = f(theta, (theta, y, still))
        return y_end, A

    _, A = jax.lax.scan(window, y, None, length=DRIFT_WINDOWS)
    return jnp.std(A, axis=0, ddof=1)


def _in_model_dtype(cfg, tree):
    """`tree`'s float arrays in the model's precision `cfg.dtype`."""
    from ..simulation._solvers import cast_floats

    return cast_floats(tree, np.dtype(cfg.dtype))


@functools.lru_cache(maxsize=None)
def _solver(cfg: _Config):
    """A jitted (vehicle, data, starts (S, n)) -> per-start results, vmappable over records."""
    import equinox as eqx
    import jax
    import jax.numpy as jnp

    def solve(vehicle, data, starts):
        v, y_cold = _speed_and_cold_state(cfg, vehicle, data, _physical(cfg, starts[0], data))
        vehicle, data, starts = _in_model_dtype(cfg, (vehicle, data, starts))
        data = dict(data, speed=v)
        n_features = data["measured"].shape[-1]
        data["drift"] = (_model_drift(cfg, vehicle, data, starts[0], y_cold)
                         if cfg.model_drift else jnp.zeros(n_features, y_cold.dtype))
        f = _residual_fn(cfg, vehicle, data)
        n = len(cfg.free)

        def evaluate(theta, anchor):
            (jr, jy), (r, y_end, A) = jax.jacfwd(lambda th: f(th, anchor), has_aux=True)(theta)
            return r, jr, (theta, y_end, jy), A

        def one_start(theta0):
            # One scan holds the only copy of `evaluate` in the program (each copy of the
            # forward-mode model is compiled anew): step 0 evaluates the start, steps
            # 1..iterations take damped Gauss-Newton steps, and the last two re-evaluate
            # the estimate, settling the continued state for its residual and Jacobian.
            anchor0 = (theta0, y_cold, jnp.zeros((y_cold.shape[0], n), y_cold.dtype))
            r0, J0, _, A0 = jax.tree.map(
                lambda x: jnp.zeros(x.shape, x.dtype), jax.eval_shape(evaluate, theta0, anchor0)
            )

            def step(carry, k):
                theta, lam, r, J, anchor, A = carry
                # the normal equations in float64 whatever the model's precision
                J64, r64 = J.astype(jnp.float64), r.astype(jnp.float64)
                g = J64.T @ r64
                H = J64.T @ J64
                D = jnp.diag(jnp.diag(H)) + 1e-9 * jnp.eye(n)
                delta = -jnp.linalg.solve(H + lam * D, g)
                delta = jnp.clip(delta, -1.0, 1.0)  # sigmoid coordinates: bounded moves
                moves = (k >= 1) & (k <= cfg.iterations)
                theta_t = theta + jnp.where(moves, delta, 0.0).astype(theta.dtype)
                r_t, J_t, anchor_t, A_t = evaluate(theta_t, anchor)
                cost_t = jnp.sum(r_t * r_t)
                # The model state is continued from every evaluation: each window settles it
                # further, and the model's own scatter (in the weights) shrinks with it, so
                # costs of successive windows are not comparable: every finite step is taken
                # (a damped Gauss-Newton step, bounded in the sigmoid coordinates).
                ok = jnp.isfinite(cost_t) & jnp.all(jnp.isfinite(J_t)) & jnp.all(jnp.isfinite(anchor_t[1]))
                ok = ok | (k == 0)
                pick = lambda a, b: jax.tree.map(lambda x, y: jnp.where(ok, x, y), a, b)  # noqa: E731
                theta, r, J, anchor, A = pick((theta_t, r_t, J_t, anchor_t, A_t), (theta, r, J, anchor, A))
                lam = jnp.clip(jnp.where(ok, lam, lam * 4.0), 1e-6, 1e6)
                return (theta, lam, r, J, anchor, A), (cost_t, theta)

            carry = (theta0, jnp.asarray(1e-2, jnp.float64), r0, J0, anchor0, A0)
            carry, (costs, thetas) = jax.lax.scan(step, carry, jnp.arange(cfg.iterations + 3))
            theta, _, r, J, anchor, A = carry
            return dict(theta=theta, cost=jnp.sum(r * r), r=r, J=J, A=A, history=costs[1 : cfg.iterations + 1],
                        theta_history=thetas[1 : cfg.iterations + 1],
                        y_a=anchor[1], T_a=anchor[2], theta_a=anchor[0])

        out = jax.vmap(one_start)(starts)
        out["speed"] = v
        out["drift"] = data["drift"]
        return out

    return eqx.filter_jit(solve), eqx.filter_jit(jax.vmap(solve, in_axes=(None, 0, 0)))


@functools.lru_cache(maxsize=None)
def _profiler(cfg: _Config):
    """A jitted (vehicle, data, best, grid (G,)) -> (residual vectors (G, R)): length profile."""
    import equinox as eqx
    import jax
    import jax.numpy as jnp

    def profile(vehicle, data, best, grid):
        # in float64 whatever the fit's precision: float32 rounding in the model's features
        # moves the profile's minimum by more than a millimetre (measured), the fit's far less
        f = _residual_fn(cfg, vehicle, dict(data, speed=best["speed"], drift=best["drift"]), n_settle=cfg.n_profile_settle)
        lo, hi = data["lo"][0], data["hi"][0]
        anchor = (best["theta_a"], best["y_a"], best["T_a"])

        def at(L):
            x = jnp.clip((L - lo) / (hi - lo), 1e-7, 1 - 1e-7)
            theta = best["theta"].at[0].set(jnp.log(x) - jnp.log1p(-x))
            (r, _), _ = f(theta, anchor)
            return r

        return jax.vmap(at)(grid)

    return eqx.filter_jit(profile), eqx.filter_jit(jax.vmap(profile, in_axes=(None, 0, 0, 0)))


# ---- the user's way in ----------------------------------------------------------------------
def _prepare(record, vehicle, wheelset, unknowns, nuisance, housings, channels, orders, fixed, iterations, dt, points_per_mesh):
    """Validate (before compiling) and extract the record's features. Returns (cfg, data, info)."""
    import jax.numpy as jnp

    from . import _features as F
    from ._forward import PARAMETERS

    for u in unknowns:
        if u not in UNKNOWNS:
            raise ValueError(f"unknowns: {u!r} is not one of {', '.join(UNKNOWNS)} (position is not supported)")
    if "length" not in unknowns:
        raise ValueError(f"unknowns must include 'length', got {tuple(unknowns)}")
    if len(set(unknowns)) != len(unknowns):
        raise ValueError(f"unknowns has repeated names: {tuple(unknowns)}")
    for n in nuisance:
        if n not in NUISANCE:
            raise ValueError(f"nuisance: {n!r} is not one of {', '.join(NUISANCE)}")
    if not (isinstance(iterations, int) and iterations >= 1):
        raise ValueError(f"iterations must be an integer >= 1, got {iterations!r}")
    rec = check_record(record, vehicle, wheelset)
    # channels: (signal, housing) pairs present in the record
    hs = (wheelset,) if housings is None else tuple(housings)
    if housings == "all":
        hs = tuple(int(w) for w in rec.wheelsets)
    for h in hs:
        if h not in list(rec.wheelsets):
            raise RecordError(f"housings: the record holds housings {list(rec.wheelsets)}, not {h}")
    if channels is None:
        channels = ("gearbox_acc_z",) + (("gearbox_acc_x",) if "gearbox_acc_x" in record else ())
    sigs = {"gearbox_acc_z": rec.acc}
    if "gearbox_acc_x" in channels:
        if "gearbox_acc_x" not in record:
            raise RecordError("channels: the record has no 'gearbox_acc_x'")
        ax = record["gearbox_acc_x"]
        from ._record import ACC_UNITS, _units

        _units(ax, ACC_UNITS, "gearbox_acc_x")
        ax = np.asarray(ax.transpose("time", "wheelset").values if "wheelset" in ax.dims else ax.values[:, None], dtype=float)
        if not np.isfinite(ax).all():
            raise RecordError(f"channel 'gearbox_acc_x' has {int((~np.isfinite(ax)).sum())} NaN or infinite samples")
        sigs["gearbox_acc_x"] = ax
    for c in channels:
        if c not in sigs:
            raise ValueError(f"channels: {c!r} is not one of gearbox_acc_z, gearbox_acc_x")
    ws = list(rec.wheelsets)
    # shaft speed from the spalled housing's mesh line
    r_w = float(np.asarray(vehicle.wheel_radius))
    zp = vehicle.gear.pinion_teeth
    f_guess = vehicle.gear.gear_teeth * float(np.mean(rec.speed)) / (2 * math.pi * r_w)
    fm = mesh_line(rec.acc[:, ws.index(wheelset)], rec.sample_rate, f_guess)
    shaft = fm / zp
    t = rec.time - rec.time[0]
    angle = 2 * math.pi * shaft * t
    n_revs = int(np.floor(angle[-1] / (2 * math.pi))) - 1
    from ._record import MIN_REVOLUTIONS

    if n_revs < MIN_REVOLUTIONS:
        raise RecordError(f"the record holds {n_revs} whole pinion revolutions; at least {MIN_REVOLUTIONS} are needed")
    orders = np.asarray(F.default_orders(zp) if orders is None else orders, dtype=int)
    if orders.ndim != 1 or orders.size < 1 or orders.min() < 1 or orders.max() >= F.SAMPLES_PER_REV // 2:
        raise ValueError(f"orders must be integers 1..{F.SAMPLES_PER_REV // 2 - 1}, got {orders}")
    meas, sig, names, chan = [], [], [], []
    for c in channels:
        for h in hs:
            x = sigs[c][:, ws.index(h)]
            a, s = F.tsa_statistics(jnp.asarray(x), jnp.asarray(angle), n_revs, orders)
            meas.append(np.asarray(a))
            sig.append(np.asarray(s))
            names += [f"{c}[{h}] order {k}" for k in orders]
            chan.append((c, h - 1))
    # numerics of the model window
    fs = rec.sample_rate
    n_sub = max(int(round(1.0 / (fs * dt))), 1)
    dt_m = float(1.0 / (fs * n_sub))
    per_rev = fs / shaft
    b = parameter_bounds(vehicle)
    lo = np.array([b[n][0] for n in PARAMETERS])
    hi = np.array([b[n][1] for n in PARAMETERS])

    base = {"length": 0.0, "width": 4.0e-3, "depth": 4.0e-3,
            "damping_ratio": float(np.asarray(vehicle.mesh_damping_ratio)),
            "eccentricity": float(np.asarray(vehicle.eccentricity_error)),
            "manufacturing": float(np.asarray(vehicle.manufacturing_error)),
            "eccentricity_phase": float(np.asarray(vehicle.eccentricity_phase))}
    for k, val in (fixed or {}).items():
        if k not in base:
            raise ValueError(f"fixed: {k!r} is not one of {', '.join(base)}")
        lo_k, hi_k = b[k]
        if not (np.isfinite(val) and lo_k <= val <= hi_k):
            raise ValueError(f"fixed: {k} = {val!r} is outside its bounds {lo_k:g}..{hi_k:g} (SI)")
        base[k] = float(val)
    free = tuple(unknowns) + tuple(n for n in nuisance)
    prior_mean = np.array([PRIORS.get(n, (0.0, np.inf))[0] for n in PARAMETERS])
    prior_sd = np.array([PRIORS.get(n, (0.0, np.inf))[1] for n in PARAMETERS])
    cfg = _Config(
        free=free, channels=tuple(chan), spall_wheelset=wheelset - 1, n_sub=n_sub, dt=dt_m,
        points_per_mesh=points_per_mesh, orders=tuple(int(k) for k in orders),
        n_settle=int(math.ceil(SETTLE_REVS * per_rev)), n_window=int(math.ceil(MODEL_REVS * per_rev)) + 4,
        n_profile_settle=int(math.ceil(PROFILE_SETTLE_REVS * per_rev)), n_cold=int(math.ceil(COLD_START_S * fs)),
        iterations=iterations,
    )
    data = dict(
        measured=np.concatenate(meas), sigma=np.concatenate(sig), shaft_rate=2 * math.pi * shaft,
        fixed=np.array([base[n] for n in PARAMETERS]), lo=lo, hi=hi, prior_mean=prior_mean, prior_sd=prior_sd,
    )
    return cfg, data, dict(names=tuple(names), shaft=shaft, n_revs=n_revs)


def _start_thetas(cfg, data, starts):
    """(S, n) start coordinates: lengths `starts` (m) x PHASE_STARTS (when the phase is
    estimated), the others at their prior means (or fixed values)."""
    from ._forward import PARAMETERS

    rows = []
    phases = PHASE_STARTS if "eccentricity_phase" in cfg.free else (None,)
    for L, ph in ((L, ph) for L in starts for ph in phases):
        th = []
        for n in cfg.free:
            i = PARAMETERS.index(n)
            val = L if n == "length" else ph if n == "eccentricity_phase" else (PRIORS[n][0] if n in PRIORS else data["fixed"][i])
            x = np.clip((val - data["lo"][i]) / (data["hi"][i] - data["lo"][i]), 1e-4, 1 - 1e-4)
            th.append(math.log(x / (1 - x)))
        rows.append(th)
    return np.array(rows)


def _sigmoid(x):
    return 1.0 / (1.0 + np.exp(-x))


def _summarise(cfg, data, info, out, prof_r, grid, wall_s) -> Identification:
    """Estimates, covariance, intervals, status and detection from the compiled results (numpy)."""

    costs = np.asarray(out["cost"])
    ok = np.isfinite(costs)
    b = int(np.argmin(np.where(ok, costs, np.inf))) if ok.any() else 0
    pick = lambda k: np.asarray(out[k])[b]  # noqa: E731
    theta, r, J = pick("theta"), pick("r"), pick("J")
    idx = np.asarray(cfg.index)
    lo, hi = data["lo"][idx], data["hi"][idx]
    s = _sigmoid(theta)
    p = lo + (hi - lo) * s
    dpdt = (hi - lo) * s * (1 - s)  # dp/dtheta
    n = len(cfg.free)
    nf = len(info["names"])
    H = J.T @ J
    Jp = J[:nf] / dpdt[None, :]  # features only, physical parameters
    fisher = Jp.T @ Jp
    try:
        cov_t = np.linalg.inv(H)
    except np.linalg.LinAlgError:
        cov_t = np.linalg.pinv(H)
    cov = cov_t * np.outer(dpdt, dpdt)
    sd_t = np.sqrt(np.clip(np.diag(cov_t), 0, None))
    est = {nm: float(p[i]) for i, nm in enumerate(cfg.free)}
    interval = {}
    for i, nm in enumerate(cfg.free):
        a, c = theta[i] - 1.96 * sd_t[i], theta[i] + 1.96 * sd_t[i]
        interval[nm] = (float(lo[i] + (hi[i] - lo[i]) * _sigmoid(a)), float(lo[i] + (hi[i] - lo[i]) * _sigmoid(c)))
    # profile of the length: others re-fitted to first order about the optimum
    cost_min = float(np.sum(r * r))
    Jo = J[:, 1:]
    dev = []
    for rg in np.asarray(prof_r):
        if n > 1:
            d = np.linalg.lstsq(Jo, -rg, rcond=None)[0]
            rr = rg + Jo @ d
        else:
            rr = rg
        dev.append(float(np.sum(rr * rr)) - cost_min)
    dev = np.array(dev)
    grid = np.asarray(grid)
    order = np.argsort(grid)
    grid, dev = grid[order], dev[order]
    # D(L) relative to the profile's own minimum: its points run from a longer-settled state
    # than the fit's last window, so their losses are compared with each other only
    dev = dev - float(dev.min())
    d0 = float(dev[0]) if grid[0] == 0.0 else float("nan")
    inside = dev <= INTERVAL_THRESHOLD
    Lhat = est["length"]
    if inside.any():
        i_lo, i_hi = int(np.argmax(inside)), len(inside) - 1 - int(np.argmax(inside[::-1]))
        low = grid[0] if i_lo == 0 else float(np.interp(INTERVAL_THRESHOLD, [dev[i_lo], dev[i_lo - 1]], [grid[i_lo], grid[i_lo - 1]]))
        high = data["hi"][0] if i_hi == len(grid) - 1 else float(
            np.interp(INTERVAL_THRESHOLD, [dev[i_hi], dev[i_hi + 1]], [grid[i_hi], grid[i_hi + 1]]))
        # The iterates keep moving with the continued model state (the loss by tens of
        # percent from window to window): their scatter over the second half of the
        # iterations is a model error the profile does not see; it widens the interval in
        # quadrature.
        tail = np.asarray(out["theta_history"])[b][cfg.iterations // 2 :, 0]
        jitter = 1.96 * float(np.std(lo[0] + (hi[0] - lo[0]) * _sigmoid(tail)))
        low = Lhat - math.hypot(max(Lhat - low, 0.0), jitter)
        high = Lhat + math.hypot(max(high - Lhat, 0.0), jitter)
        interval["length"] = (float(max(min(low, Lhat), lo[0])), float(min(max(high, Lhat), hi[0])))
    # identifiability of the unknowns: marginal Fisher (nuisance with priors), unit diagonal
    nu = sum(1 for nm in cfg.free if nm in UNKNOWNS)
    Hp = H / np.outer(dpdt, dpdt)
    Huu = Hp[:nu, :nu]
    if n > nu:
        Huu = Huu - Hp[:nu, nu:] @ np.linalg.solve(Hp[nu:, nu:], Hp[nu:, :nu])
    dg = np.sqrt(np.clip(np.diag(Huu), 1e-300, None))
    Hn = Huu / np.outer(dg, dg)
    w = np.linalg.eigvalsh(Hn)
    cond = float(w[-1] / max(w[0], 1e-300))
    # the least determined combination, each unknown measured in its allowed range
    span = hi[:nu] - lo[:nu]
    w_r, V_r = np.linalg.eigh(Huu * np.outer(span, span))
    spread = float(1.96 / math.sqrt(max(w_r[0], 1e-300)))
    vec = V_r[:, 0] * np.sign(V_r[np.argmax(np.abs(V_r[:, 0])), 0])
    weakest = {nm: float(vec[i]) for i, nm in enumerate(cfg.free[:nu])}
    at_bound = any(min(x, 1 - x) < AT_BOUND for x in s[:nu])
    if not np.all(np.isfinite(theta)) or not np.isfinite(cost_min):
        status = "failed"
    elif (nu > 1 and cond > CONDITION_LIMIT) or spread > SPREAD_LIMIT:
        status = "not_identifiable"
    elif at_bound:
        status = "at_bound"
    else:
        status = "converged"
    starts = tuple(
        ({nm: float(v) for nm, v in zip(cfg.free, lo + (hi - lo) * _sigmoid(np.asarray(out["theta"])[k]))}, float(costs[k]))
        for k in range(costs.shape[0])
    )
    return Identification(
        unknowns=tuple(nm for nm in cfg.free if nm in UNKNOWNS), nuisance=tuple(nm for nm in cfg.free if nm not in UNKNOWNS),
        estimate=est, interval_95=interval, covariance=cov, fisher=fisher, fisher_names=tuple(cfg.free),
        condition_number=cond, weakest=weakest, weakest_spread=spread, status=status,
        detected=bool(np.isfinite(d0) and d0 > DETECTION_THRESHOLD), detection_statistic=d0,
        profile_length=grid, profile_deviance=dev, loss_history=np.asarray(out["history"])[b], starts=starts,
        feature_names=info["names"], measured=data["measured"], fitted=np.asarray(out["A"])[b], sigma=data["sigma"],
        model_drift=np.asarray(out["drift"]), loss=cost_min, shaft_speed=info["shaft"], model_speed=float(np.asarray(out["speed"])), wall_s=wall_s,
    )


def _profile_grid(cfg, data, out, n_grid):
    """Lengths (m) for the profile: 0 and n_grid - 1 points about the best start's estimate."""
    costs = np.asarray(out["cost"])
    b = int(np.nanargmin(costs))
    theta = np.asarray(out["theta"])[b]
    J = np.asarray(out["J"])[b]
    lo, hi = data["lo"][0], data["hi"][0]
    s = _sigmoid(theta[0])
    L = lo + (hi - lo) * s
    try:
        sd_t = math.sqrt(max(np.linalg.inv(J.T @ J)[0, 0], 0.0))
    except np.linalg.LinAlgError:
        sd_t = 1.0
    sd = max((hi - lo) * s * (1 - s) * sd_t, 0.05e-3)
    span = min(max(4.0 * sd, 0.5e-3), 0.5 * (hi - lo))
    pts = np.linspace(max(L - span, 0.0), min(L + span, hi), n_grid - 1)
    return np.concatenate([[0.0], pts[pts > 1e-6] if (pts > 1e-6).all() else np.linspace(max(L - span, 1e-4), min(L + span, hi), n_grid - 1)])


def identify(
    record,
    vehicle=None,
    *,
    wheelset: int = 1,
    unknowns=("length",),
    nuisance=DEFAULT_NUISANCE,
    housings=None,
    channels=None,
    orders=None,
    fixed=None,
    starts=(8.0e-3,),
    iterations: int = 10,
    profile_points: int = 13,
    dt: float = 2.0e-5,
    points_per_mesh: int = 64,
    dtype=None,
    model_drift: bool = False,
):
    """Identify the spall on drive `wheelset` from a gearbox-housing vibration record.

    Args:
        record: an xarray.Dataset (`railgear simulate` output, `record_from_arrays`,
            `read_record_csv`); or a sequence of them: a batch, identified by one vmapped
            program (records of the same length and sample rate).
        vehicle: the Vehicle (default `Vehicle()`).
        wheelset: the drive whose pinion is suspected, 1..4 (paper numbering).
        unknowns: subset of ("length", "width", "depth"), "length" required; the others
            are held at `fixed` (default 4 mm).
        nuisance: subset of NUISANCE estimated jointly (weak priors PRIORS), default
            DEFAULT_NUISANCE; the rest held at the vehicle's values.
        housings: housings whose features enter (default: the spalled drive's); "all".
        channels: signals used (default gearbox_acc_z, and gearbox_acc_x when recorded).
        orders: pinion orders of the TSA amplitudes (default `default_orders`).
        fixed: {name: value} SI for parameters not estimated.
        starts: initial lengths (m); with the eccentricity phase estimated each is run
            from every phase of PHASE_STARTS; all starts are one vmapped batch.
        iterations: Levenberg-Marquardt iterations (each: one forward-mode Jacobian).
        profile_points: points of the length's profile likelihood (0 included).
        dt, points_per_mesh: the model's step (s) and stiffness table.
        dtype: the fit's precision, jnp.float64 (None, the default) or jnp.float32 (the
            fit's simulations and their Jacobians; the quiet start, the Gauss-Newton algebra,
            the profile likelihood and the summary stay float64).
        model_drift: also weigh each feature by the model's own drift over DRIFT_WINDOWS
            successive windows (the other drives' beating cross-talk, docs/identification.md):
            features the beat moves weigh less. Off by default (measured trade-off there).

    Returns:
        An `Identification` (a list of them for a batch).

    Raises:
        RecordError (a ValueError) for a record that cannot be identified, before compiling.
    """
    from .._precision import require_x64

    require_x64("identify")
    from ..vehicle._vehicle import Vehicle

    vehicle = Vehicle() if vehicle is None else vehicle
    if not isinstance(vehicle, Vehicle):
        raise TypeError(f"vehicle must be a railgear_jax.Vehicle, got {type(vehicle).__name__}")
    if isinstance(unknowns, str):
        unknowns = tuple(s.strip() for s in unknowns.split(","))
    starts = tuple(float(s) for s in np.atleast_1d(starts))
    if not starts or not all(np.isfinite(starts)) or min(starts) <= 0:
        raise ValueError(f"starts must be positive lengths in m, got {starts}")
    if not (isinstance(profile_points, int) and profile_points >= 5):
        raise ValueError(f"profile_points must be an integer >= 5, got {profile_points!r}")
    from ..simulation._validate import check_dtype

    model_dtype = check_dtype(np.float64 if dtype is None else dtype).name
    if not isinstance(model_drift, bool):
        raise TypeError(f"model_drift must be True or False, got {model_drift!r}")
    batch = isinstance(record, (list, tuple))
    records = list(record) if batch else [record]
    if batch and not records:
        raise ValueError("record: an empty batch")
    t0 = _time.perf_counter()
    prepared = [
        _prepare(r, vehicle, wheelset, tuple(unknowns), tuple(nuisance), housings, channels, orders, fixed, iterations, dt, points_per_mesh)
        for r in records
    ]
    cfgs = [c for c, _, _ in prepared]
    # one program for the batch: the longest window (lowest speed) serves every record
    cfg = dataclasses.replace(
        cfgs[0],
        n_settle=max(c.n_settle for c in cfgs),
        n_window=max(c.n_window for c in cfgs),
        n_profile_settle=max(c.n_profile_settle for c in cfgs),
        n_cold=max(c.n_cold for c in cfgs),
        dtype=model_dtype,
        model_drift=model_drift,
    )
    for c in cfgs:
        if (c.n_sub, c.dt, c.channels, c.orders) != (cfg.n_sub, cfg.dt, cfg.channels, cfg.orders):
            raise RecordError("a batch of records must share sample rate, housings and channels")
    datas = [d for _, d, _ in prepared]
    th0 = np.stack([_start_thetas(cfg, d, starts) for d in datas])
    solve1, solveB = _solver(cfg)
    prof1, profB = _profiler(cfg)
    import jax

    if batch:
        dB = jax.tree.map(lambda *x: np.stack(x), *datas)
        out = _float64(jax.device_get(solveB(vehicle, dB, th0)))
        outs = [jax.tree.map(lambda x: x[i], out) for i in range(len(records))]
        grids = np.stack([_profile_grid(cfg, d, o, profile_points) for d, o in zip(datas, outs)])
        best = [_best(o) for o in outs]
        bB = jax.tree.map(lambda *x: np.stack(x), *best)
        prB = np.asarray(profB(vehicle, dB, bB, grids), dtype=np.float64)
        wall = _time.perf_counter() - t0
        return [_summarise(cfg, d, inf, o, prB[i], grids[i], wall / len(records))
                for i, (d, (_, _, inf), o) in enumerate(zip(datas, prepared, outs))]
    out = _float64(jax.device_get(solve1(vehicle, datas[0], th0[0])))
    grid = _profile_grid(cfg, datas[0], out, profile_points)
    pr = np.asarray(prof1(vehicle, datas[0], _best(out), grid), dtype=np.float64)
    wall = _time.perf_counter() - t0
    return _summarise(cfg, datas[0], prepared[0][2], out, pr, grid, wall)


def _float64(tree):
    """The compiled results as numpy, floats in float64 (the summary's precision)."""
    import jax

    return jax.tree.map(lambda x: np.asarray(x, np.float64) if np.issubdtype(np.asarray(x).dtype, np.floating) else np.asarray(x), tree)


def _best(out):
    costs = np.asarray(out["cost"])
    b = int(np.nanargmin(np.where(np.isfinite(costs), costs, np.nan))) if np.isfinite(costs).any() else 0
    return {k: np.asarray(out[k])[b] for k in ("theta", "theta_a", "y_a", "T_a")} | {k: np.asarray(out[k]) for k in ("speed", "drift")}


__all__ = [
    "identify", "loss_landscape", "Identification", "parameter_bounds", "UNKNOWNS", "NUISANCE", "DEFAULT_NUISANCE", "PRIORS",
    "CONDITION_LIMIT",
    "SPREAD_LIMIT",
]


def loss_landscape(record, grid: dict, vehicle=None, *, wheelset: int = 1, settle_s: float = 0.5, **fixed):
    """The loss (sum of squared standardised residuals) on a grid of spall sizes.

    Args:
        record: a record Dataset (see `identify`).
        grid: {name: 1-D array (m)} for one or two of "length", "width", "depth".
        vehicle: the Vehicle (default `Vehicle()`); its nuisance values are used unless
            given in `fixed` (SI, names of `NUISANCE` or sizes).
        settle_s: model time from the quiet start before the window, s.

    Returns:
        (loss array of the grid's shape (ij indexing), feature names). One vmapped program;
        every point is a fresh model run (no continuation), nuisance held fixed.
    """
    from .._precision import require_x64

    require_x64("loss_landscape")
    import equinox as eqx
    import jax
    import jax.numpy as jnp

    from . import _features as F
    from ._forward import PARAMETERS
    from ..vehicle._vehicle import Vehicle

    vehicle = Vehicle() if vehicle is None else vehicle
    names = tuple(grid)
    if not 1 <= len(names) <= 2 or any(n not in UNKNOWNS for n in names):
        raise ValueError(f"grid: give one or two of {', '.join(UNKNOWNS)}, got {names}")
    cfg, data, info = _prepare(record, vehicle, wheelset, ("length",), (), None, None, None, fixed or None, 1, 2.0e-5, 64)
    axes = [np.asarray(grid[n], dtype=float) for n in names]
    mesh = np.meshgrid(*axes, indexing="ij")
    P = np.repeat(data["fixed"][None, :], mesh[0].size, axis=0)
    for n, m in zip(names, mesh):
        P[:, PARAMETERS.index(n)] = m.ravel()
    cold = dataclasses.replace(cfg, n_cold=int(math.ceil(settle_s * (1.0 / (cfg.n_sub * cfg.dt)))))
    fm = _model(cfg, vehicle)
    orders = np.asarray(cfg.orders)

    @eqx.filter_jit
    def run(vehicle, P, data):
        def one(p):
            v, y = _speed_and_cold_state(cold, vehicle, data, p)
            out, angle, _ = fm(p, v, y)
            A, s = F.tsa_statistics(out.T, angle, MODEL_REVS, orders)
            r = F.residuals(A.reshape(-1), data["measured"], data["sigma"], s.reshape(-1))
            return jnp.sum(r * r)

        return jax.vmap(one)(P)

    loss = np.asarray(run(vehicle, jnp.asarray(P), {k: jnp.asarray(v) for k, v in data.items()}))
    return loss.reshape(mesh[0].shape), info["names"]
