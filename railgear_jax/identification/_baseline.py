"""The paper's indicators as a baseline: how much they can tell about the spall length.

For each indicator I (RMS, kurtosis, crest factor, variance of the raw and of the 350 Hz
high-passed housing signal), the equivalent length error of a record is

    noise:     sd_L = sd(I) / |dI/dL|,  sd(I) = revolution-to-revolution scatter / sqrt(n)
    nuisance:  b_L  = sqrt(sum_j (dI/dq_j s_j)^2) / |dI/dL|   (s_j the prior sd of PRIORS)

i.e. the inverse square root of the indicator's Fisher information about L, and the length
error the nuisance uncertainty alone produces. dI/dL and dI/dq_j come from the model window
by forward mode (the same ForwardModel as `identify`); the TSA features' own figure is the
marginal standard deviation of the length in `Identification.covariance`.
"""

from __future__ import annotations

import math

import numpy as np

HIGHPASS_HZ = 350.0
HIGHPASS_ORDER = 4


def indicator_information(record, vehicle=None, *, wheelset: int = 1, length: float = 10e-3, settle_s: float = 0.5):
    """{indicator: dict(value, sd, dI_dL, sd_length_m, nuisance_bias_length_m)} for one record."""
    from .._precision import require_x64

    require_x64("indicator_information")
    import jax
    import jax.numpy as jnp

    from ..signal._filters import ButterworthFilter
    from ..signal._indicators import paper_indicators
    from ..vehicle._vehicle import Vehicle
    from . import _identify as I
    from ._forward import PARAMETERS

    vehicle = Vehicle() if vehicle is None else vehicle
    cfg, data, info = I._prepare(record, vehicle, wheelset, ("length",), I.NUISANCE[:3], None, ("gearbox_acc_z",),
                                 None, None, 1, 2.0e-5, 64)
    fs = 1.0 / (cfg.n_sub * cfg.dt)
    hp = ButterworthFilter(HIGHPASS_ORDER, HIGHPASS_HZ, fs, btype="highpass")

    def indicators(x):
        out = {}
        for tag, y in (("raw", x), ("hp350", hp(x))):
            for k, v in paper_indicators(y).items():
                out[f"{k} ({tag})"] = v
        return out

    x = np.asarray(record["gearbox_acc_z"].sel(wheelset=wheelset).values, dtype=float)
    per = int(round(fs / info["shaft"]))
    nb = x.size // per
    whole = {k: float(v) for k, v in indicators(jnp.asarray(x)).items()}
    blocks = indicators(jnp.asarray(x[: nb * per].reshape(nb, per)))
    sd = {k: float(np.std(np.asarray(v), ddof=1) / math.sqrt(nb)) for k, v in blocks.items()}

    fm = I._model(cfg, vehicle)
    n_cold = int(math.ceil(settle_s * fs))
    free = ("length",) + I.NUISANCE[:3]
    idx = [PARAMETERS.index(n) for n in free]
    p0 = jnp.asarray(data["fixed"]).at[0].set(length)
    for n in I.NUISANCE[:3]:
        p0 = p0.at[PARAMETERS.index(n)].set(I.PRIORS[n][0])

    @jax.jit
    def model(q):
        p = p0.at[jnp.asarray(idx)].set(q)
        v_shaft = data["shaft_rate"] * vehicle.wheel_radius / vehicle.ratio
        y0, creep = fm.quiet_start(p, v_shaft)
        y = fm.run(p, v_shaft - creep[cfg.spall_wheelset], y0, n_cold)
        out, _, _ = fm(p, v_shaft - creep[cfg.spall_wheelset], y)
        return indicators(out[:, 0])

    q0 = p0[jnp.asarray(idx)]
    J = jax.jit(jax.jacfwd(model))(q0)
    prior_sd = np.array([I.PRIORS[n][1] for n in I.NUISANCE[:3]])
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


__all__ = ["indicator_information", "HIGHPASS_HZ"]
