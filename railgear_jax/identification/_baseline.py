"""The paper's indicators as a baseline: how much they can tell about the spall length.

For each indicator I (RMS, kurtosis, crest factor, variance of the raw and of the 350 Hz
high-passed housing signal), the equivalent length error of a record is

    noise:     sd_L = sd(I) / |dI/dL|,  sd(I) = revolution-to-revolution scatter / sqrt(n)
    nuisance:  b_L  = sqrt(sum_j (dI/dq_j s_j)^2) / |dI/dL|   (s_j the prior sd of PRIORS)

i.e. the inverse square root of the indicator's Fisher information about L, and the length
error the nuisance uncertainty alone produces. dI/dL and dI/dq_j come from the model window
by forward mode (the same ForwardModel as `identify`); the TSA features' own figure is the
marginal standard deviation of the length in `Identification.covariance`.

`tsa_information` gives the Cramer-Rao bound of the length for the identification's own
features and for the complex TSA coefficients they are taken from, with the nuisance known
or marginalised: which feature set to use, and how precise any estimate from the record
can be.
"""

from __future__ import annotations

import math

import numpy as np

from ._priors import DEFAULT_NUISANCE, NUISANCE, PRIORS


def indicator_information(record, vehicle=None, *, wheelset: int = 1, length: float = 10e-3, settle_s: float = 0.5):
    """{indicator: dict(value, sd, dI_dL, sd_length_m, nuisance_bias_length_m)} for one record."""
    from .._precision import require_x64

    require_x64("indicator_information")
    import jax
    import jax.numpy as jnp

    from ..signal._filters import ButterworthFilter
    from ..signal._indicators import paper_indicators
    from ..vehicle._vehicle import Vehicle
    from ._forward import PARAMETERS
    from ._problem import build_problem
    from ._record import check_record
    from ._residuals import forward_model
    from ._residuals import speed_and_cold_state

    vehicle = Vehicle() if vehicle is None else vehicle
    problem = build_problem(record, vehicle, wheelset=wheelset, nuisance=NUISANCE[:3], channels=("gearbox_acc_z",))
    fs = problem.settings.sample_rate
    hp = ButterworthFilter.paper_highpass(fs)

    def indicators(x):
        out = {}
        for tag, y in (("raw", x), ("hp350", hp(x))):
            for k, v in paper_indicators(y).items():
                out[f"{k} ({tag})"] = v
        return out

    rec = check_record(record, vehicle, wheelset)
    x = rec.acc[:, list(rec.wheelsets).index(wheelset)]  # m/s^2, the record's units converted
    per = int(round(fs / float(problem.shaft)))
    nb = x.size // per
    whole = {k: float(v) for k, v in indicators(jnp.asarray(x)).items()}
    blocks = indicators(jnp.asarray(x[: nb * per].reshape(nb, per)))
    sd = {k: float(np.std(np.asarray(v), ddof=1) / math.sqrt(nb)) for k, v in blocks.items()}

    fm = forward_model(problem, vehicle)
    # the model's state at the record's start as `identify` makes it
    cold = problem.replace(n_cold=int(math.ceil(settle_s * fs)))
    free = ("length",) + NUISANCE[:3]
    idx = [PARAMETERS.index(n) for n in free]
    p0 = jnp.asarray(problem.fixed).at[0].set(length)
    for n in NUISANCE[:3]:
        p0 = p0.at[PARAMETERS.index(n)].set(PRIORS[n][0])

    @jax.jit
    def model(q):
        p = p0.at[jnp.asarray(idx)].set(q)
        v, y = speed_and_cold_state(cold, vehicle, p)
        out, _, _ = fm(p, v, y)
        return indicators(out[:, 0])

    q0 = p0[jnp.asarray(idx)]
    J = jax.jit(jax.jacfwd(model))(q0)
    prior_sd = np.array([PRIORS[n][1] for n in NUISANCE[:3]])
    res = {}
    for k in whole:
        g = np.asarray(J[k])
        dl = float(g[0])
        res[k] = dict(
            value=whole[k], sd=sd[k], dI_dL=dl,
            sd_length_m=sd[k] / abs(dl) if dl != 0 else math.inf,
            nuisance_bias_length_m=float(np.sqrt(np.sum((g[1:] * prior_sd) ** 2)) / abs(dl)) if dl != 0 else math.inf,
        )
    return res


def tsa_information(record, vehicle=None, *, wheelset: int = 1, parameters=None, nuisance=None, settle_s: float = 0.5) -> dict:
    """Cramer-Rao bounds (sd, m) of the spall length from one record's TSA features.

    The model window (the identification's ForwardModel, one housing's z and x channels
    when recorded) is run at `parameters` ({name: SI value} of PARAMETERS; default: the
    priors' means, a 10 mm spall) after `settle_s` from the quiet start; its Jacobian by
    forward mode gives the Fisher information

        amplitudes a_k = |X_k|:  I = J_a^T W J_a,  J_a = d E[a_k] / d p,  W = 1 / Var[a_k]
                                 (the Rice moments of `_features`, with the 1 % model floor);
        complex X_k:             I = J_x^T W J_x over Re and Im, each of variance sigma_k^2 / 2,
                                 with one more nuisance, the angular origin tau
                                 (dX_k / dtau = i k X_k: the record's origin is unknown);

    sigma_k the record's own TSA noise. Returns {"amplitudes" | "complex": {"known": sd,
    "marginal": sd}}: the length's sd with the nuisance known, or estimated (`nuisance`,
    default identify's DEFAULT_NUISANCE; those with PRIORS carry them, a phase none).
    A smaller sd for "complex" is the information the amplitudes give away.
    """
    from .._precision import require_x64

    require_x64("tsa_information")
    import jax
    import jax.numpy as jnp

    from ..vehicle._vehicle import Vehicle
    from . import _features as F
    from ._forward import PARAMETERS
    from ._problem import MODEL_REVS, build_problem
    from ._residuals import forward_model, speed_and_cold_state

    vehicle = Vehicle() if vehicle is None else vehicle
    problem = build_problem(record, vehicle, wheelset=wheelset, nuisance=NUISANCE)
    values = {"length": 10e-3, **{n: PRIORS[n][0] for n in PRIORS}, "eccentricity_phase": 0.0}
    values.update(parameters or {})
    p0 = jnp.asarray(problem.fixed)
    for n, val in values.items():
        p0 = p0.at[PARAMETERS.index(n)].set(val)
    free = ("length",) + tuple(DEFAULT_NUISANCE if nuisance is None else nuisance)
    idx = jnp.asarray([PARAMETERS.index(n) for n in free])
    fm = forward_model(problem, vehicle)
    orders = np.asarray(problem.settings.orders)
    # the model's state at the record's start as `identify` makes it
    cold = problem.replace(n_cold=int(math.ceil(settle_s * fm.sample_rate)))

    @jax.jit
    def coefficients_and_jacobian(q):
        v, y = speed_and_cold_state(cold, vehicle, p0)

        def X(q):
            out, angle, _ = fm(p0.at[idx].set(q), v, y)
            Xk = jnp.mean(F.revolution_spectra(out.T, angle, MODEL_REVS)[..., orders], axis=-2).reshape(-1)
            return jnp.stack([jnp.real(Xk), jnp.imag(Xk)])

        return X(q), jax.jacfwd(X)(q)

    Xri, Jri = (np.asarray(a) for a in coefficients_and_jacobian(p0[idx]))
    X = Xri[0] + 1j * Xri[1]
    A = np.abs(X)
    sigma = np.asarray(problem.sigma)
    k = np.tile(orders, A.size // orders.size).astype(float)
    floor = (F.MODEL_ERROR * A) ** 2
    # amplitudes: d E[a] / dp = (dE[a] / dA) (dA / dp), dA = Re(conj(X) dX) / |X|
    dmean = np.asarray(jax.vmap(jax.grad(lambda a, s: F.rice_moments(a, s)[0]))(jnp.asarray(A), jnp.asarray(sigma)))
    var = np.asarray(F.rice_moments(jnp.asarray(A), jnp.asarray(sigma))[1]) + floor
    Ja = (dmean / np.sqrt(var))[:, None] * (Xri[0][:, None] * Jri[0] + Xri[1][:, None] * Jri[1]) / A[:, None]
    # complex coefficients: Re and Im rows, and the angular origin's column
    sd_c = np.sqrt(sigma**2 / 2.0 + floor)
    Jc = np.concatenate([Jri[0] / sd_c[:, None], Jri[1] / sd_c[:, None]])
    tau = np.concatenate([-k * X.imag / sd_c, k * X.real / sd_c])[:, None]
    prior = np.array([0.0] + [1.0 / PRIORS[n][1] ** 2 if n in PRIORS else 0.0 for n in free[1:]])
    # units of similar size for the conditioning: mm, -, um, um, rad
    scale = np.array([{"length": 1e-3, "damping_ratio": 0.01}.get(n, 1e-6 if n in PRIORS else 1.0) for n in free])

    def sd_length(J, extra=None):
        known = J[:, :1] * scale[0]
        marg = J * scale[None, :]
        if extra is not None:
            known, marg = np.concatenate([known, extra], 1), np.concatenate([marg, extra], 1)
        Hk = known.T @ known
        Hm = marg.T @ marg
        Hm[: len(free), : len(free)] += np.diag(prior * scale**2)
        return {"known": float(scale[0] * math.sqrt(np.linalg.inv(Hk)[0, 0])),
                "marginal": float(scale[0] * math.sqrt(np.linalg.inv(Hm)[0, 0]))}

    return {"amplitudes": sd_length(Ja), "complex": sd_length(Jc, tau)}

