"""The paper-sized short form: the Fig. 8 / Fig. 10 quantities on a window long enough to carry
their size, for the calibration against the paper.

The constant-speed short form of `_sensitivity` (0.04 s at 70 km/h) gives +0.28 % for #3
against the full run's +7.08 %, and it does not grow with its length: at constant speed every
pinion revolution repeats the same impact (0.05-0.4 s give a max-based CF change of +0.9 to
+1.6 %). The full run's record is taken while the train accelerates, so successive impacts
meet the housing's ringing at other phases and the record's largest sample picks the worst.
The paper-sized form therefore is a traction window: `PAPER_FORM_STABLE` s held at
`PAPER_FORM_SPEED` (the end of the paper's run), then full traction (the torque ramped over
the scenario's ramp time) for `PAPER_FORM_TRACTION` s; the indicators are taken over the last
`PAPER_FORM_RECORD` s, healthy pinion against the paper's 20 mm spall (width = depth = 4 mm)
as a batch of two, on a smooth track.

The crest factor is the p-norm surrogate CF_p (`smooth_crest_factor`) with p =
`PAPER_FORM_CF_ORDER` = 64: on the 2 s record of a traction window from 68 km/h, p = 16
carries +0.46 % of the max-based +5.70 %, p = 32 +1.27 % and p = 64 +3.31 % (over its last
0.5 s: +0.25, +0.86, +2.39 % of +3.75 %). The higher the order, the rougher the form in the
parameters; at p = 64 its gradients are finite and the calibration converges (`_calibration`).

`paper_form(vehicle)` returns eq. (30), %, of [vertical CF_p, vertical RMS, vertical kurtosis,
vertical variance, longitudinal CF_p] of the first gearbox housing (shape (5,)).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from ..._defaults import (
    DEFAULT_SAMPLE_RATE,
    DEFAULT_SPALL_SIZE,
    DEFAULT_STEP,
    effective_step,
)
from ..._units import KMH
from ._sensitivity import PAPER_SPALL_LENGTH, smooth_crest_factor

#: The window: held speed, m/s; stable period, full-traction period and the record at its end, s.
PAPER_FORM_SPEED = 70.0 * KMH
PAPER_FORM_STABLE = 0.05
PAPER_FORM_TRACTION = 0.75
PAPER_FORM_RECORD = 0.5
#: Order p of the crest factor surrogate on this form (module docstring).
PAPER_FORM_CF_ORDER = 64
#: The components of `paper_form`, in order.
PAPER_FORM_COMPONENTS = ("cf_vertical", "rms_vertical", "kurtosis_vertical", "variance_vertical", "cf_longitudinal")


def _indicators(z, x, p: int):
    from ...signal import kurtosis, rms, variance

    return jnp.stack([smooth_crest_factor(z, p), rms(z), kurtosis(z), variance(z), smooth_crest_factor(x, p)])


def paper_form(vehicle, *, speed: float = PAPER_FORM_SPEED, stable: float = PAPER_FORM_STABLE,
               traction: float = PAPER_FORM_TRACTION, record: float = PAPER_FORM_RECORD, p: int = PAPER_FORM_CF_ORDER,
               solver=None):
    """Eq. (30) of `PAPER_FORM_COMPONENTS` for the 20 mm spall vs healthy on the traction window
    (module docstring), %, shape (5,). Pure in `vehicle`: jax.grad through the default
    integrator (reverse mode in O(sqrt n) memory); `solver="scan"` under jax.jvp / jacfwd."""
    from ...gear import Spall
    from ...simulation import build_case, integrate
    from ...vehicle import TractionRun, equilibrium

    n_sub, dt = effective_step(DEFAULT_SAMPLE_RATE, DEFAULT_STEP)
    n = round((stable + traction) * DEFAULT_SAMPLE_RATE)
    k = n - round(record * DEFAULT_SAMPLE_RATE)
    scenario = TractionRun(start_speed=speed, stable_time=stable, traction_time=traction)

    def one(length):
        case = build_case(vehicle, scenario, Spall(length, DEFAULT_SPALL_SIZE, DEFAULT_SPALL_SIZE))
        kw = {} if solver is None else {"solver": solver}
        sig, _, _ = integrate(case, equilibrium(case).y0, n_samples=n, n_sub=n_sub, dt=dt, **kw)
        return _indicators(sig["gearbox_acc_z"][k:, 0], sig["gearbox_acc_x"][k:, 0], p)

    c = jax.vmap(one)(jnp.array([0.0, PAPER_SPALL_LENGTH]))
    return 100.0 * (c[1] - c[0]) / c[0]


def _others(y):
    return jnp.max(jnp.abs(y[1:4]))


#: The registry's findings that the paper form measures: key -> its value from `paper_form`'s
#: (5,) output (#3 the vertical CF change, #4 the largest |change| of the other three, #6 the
#: vertical minus the longitudinal CF change).
PAPER_FORM_FINDINGS = {
    "cf_change_20mm": lambda y: y[0],
    "others_below_1pct": _others,
    "longitudinal_gap": lambda y: y[0] - y[4],
}
