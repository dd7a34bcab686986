"""The span form: the findings that need several speeds or several spall lengths, on short
traction windows.

Figs. 8, 9a and 11a read the crest factor over the spall lengths at the end of the run and
the healthy crest factor over the 2 s windows of a run from 10 to 74 km/h. The span form
takes each of those points as a window of its own: `SPAN_STABLE_S` s held at a speed, then
full traction (the run's torque) for `SPAN_TRACTION_S` s, the indicators over the last
`SPAN_WINDOW_S` s, on a smooth track. Its cases (`SPAN_CASES`, (speed km/h, length mm)) are
the healthy pinion at each of `SPAN_SPEEDS_KMH` and each spalled length of `SPAN_LENGTHS_MM`
(the paper's, width = depth = 4 mm) at the top speed.

From the cases' indicators `span_measures` gives (the registry's quantities, `FINDINGS`):

- #2 "indicators_monotonic": the smallest rise of eq. (30) between neighbouring lengths over
  the four indicators (vertical), points;
- #5 "cf_linear_in_length": R^2 of a line through the vertical CF change over the spalled
  lengths;
- #8 "cf_speed_slope": the log-log slope of the healthy vertical CF against speed;
- #10 "longitudinal_cf_oscillates_more": the healthy CF's spread (max - min) / mean over the
  speeds, longitudinal over vertical;

with the statistics of `reproduce`'s analysis (`loglog_slope`, `spread`, `linearity_r2`),
written once and traceable. `span_form(vehicle)` computes them with the smooth crest factor
CF_p (p = `PAPER_FORM_CF_ORDER`) for forward-mode derivatives; the global study runs the same
cases through the sweep engine with the max-based crest factor (`SPAN_FORM`, `_global`). The
minimum, maximum and spread are differentiable wherever their arg-extremum is unique.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from ..._defaults import (
    DEFAULT_SAMPLE_RATE,
    DEFAULT_SPALL_SIZE,
    DEFAULT_STEP,
    effective_step,
)
from ..._units import KMH, MM
from ...signal._registry import PAPER_INDICATORS
from ..reproduce._config import FULL as FULL_STUDY
from ..reproduce._statistics import linearity_r2, loglog_slope, spread
from ._paper_form import PAPER_FORM_CF_ORDER
from ._registry import smallest_rise
from ._sensitivity import smooth_crest_factor

#: The healthy windows' speeds, km/h: the paper's run from 10 km/h to the end of the run.
SPAN_SPEEDS_KMH = (10.0, 20.0, 35.0, 50.0, 70.0)
#: The spall lengths at the top speed, mm (the paper's; healthy first).
SPAN_LENGTHS_MM = tuple(float(a) for a in FULL_STUDY.lengths_mm)
#: Each window: held speed period, full-traction period, the record at its end, s.
SPAN_STABLE_S = 0.05
SPAN_TRACTION_S = 0.3
SPAN_WINDOW_S = 0.25
#: The cases, (speed km/h, spall length mm): healthy at each speed, then the spalled lengths
#: at the top speed (its healthy case is the last of the first group).
SPAN_CASES = tuple((s, 0.0) for s in SPAN_SPEEDS_KMH) + tuple((SPAN_SPEEDS_KMH[-1], a) for a in SPAN_LENGTHS_MM[1:])
#: The registry's findings the span form measures, in `span_form`'s order.
SPAN_FINDINGS = ("indicators_monotonic", "cf_linear_in_length", "cf_speed_slope", "longitudinal_cf_oscillates_more")


def span_measures(table) -> dict:
    """The span findings from the cases' indicators.

    Args:
        table: {"vertical" | "longitudinal": {indicator: (len(SPAN_CASES),)}}, the paper's four
            indicators of the first gearbox housing's acceleration per case, in `SPAN_CASES`'
            order (NumPy or JAX arrays).

    Returns:
        {finding key: 0-d array} for `SPAN_FINDINGS` (traceable).
    """
    from ...signal import relative_change

    n = len(SPAN_SPEEDS_KMH)
    at_top = np.r_[n - 1, n : len(SPAN_CASES)]  # the lengths at the top speed, healthy first
    z, x = table["vertical"], table["longitudinal"]
    change = {k: relative_change(jnp.asarray(z[k])[at_top]) for k in PAPER_INDICATORS}
    cf_z, cf_x = jnp.asarray(z["crest_factor"])[:n], jnp.asarray(x["crest_factor"])[:n]
    return {
        "indicators_monotonic": smallest_rise(change),
        "cf_linear_in_length": linearity_r2(np.asarray(SPAN_LENGTHS_MM), change["crest_factor"]),
        "cf_speed_slope": loglog_slope(cf_z, jnp.asarray(SPAN_SPEEDS_KMH)),
        "longitudinal_cf_oscillates_more": spread(cf_x) / spread(cf_z),
    }


def span_indicators(vehicle, *, p: int = PAPER_FORM_CF_ORDER, solver="scan") -> dict:
    """The paper's four indicators (the crest factor as CF_p) of the first gearbox housing's
    vertical and longitudinal acceleration for each of `SPAN_CASES`: the `table` of
    `span_measures`. Pure in `vehicle` (jit, jvp, jacfwd apply with `solver="scan"`)."""
    from ...gear import Spall
    from ...signal import kurtosis, rms, variance
    from ...simulation import build_case, integrate
    from ...vehicle import TractionRun, equilibrium

    n_sub, dt = effective_step(DEFAULT_SAMPLE_RATE, DEFAULT_STEP)
    n = round((SPAN_STABLE_S + SPAN_TRACTION_S) * DEFAULT_SAMPLE_RATE)
    k = n - round(SPAN_WINDOW_S * DEFAULT_SAMPLE_RATE)
    speeds, lengths = (jnp.array(c) for c in zip(*SPAN_CASES))

    def one(speed_kmh, length_mm):
        scenario = TractionRun(start_speed=speed_kmh * KMH, stable_time=SPAN_STABLE_S, traction_time=SPAN_TRACTION_S)
        case = build_case(vehicle, scenario, Spall(length_mm * MM, DEFAULT_SPALL_SIZE, DEFAULT_SPALL_SIZE))
        sig, _, _ = integrate(case, equilibrium(case).y0, n_samples=n, n_sub=n_sub, dt=dt, solver=solver)
        out = {}
        for d, key in (("vertical", "gearbox_acc_z"), ("longitudinal", "gearbox_acc_x")):
            a = sig[key][k:, 0]
            out[d] = {"crest_factor": smooth_crest_factor(a, p), "rms": rms(a), "kurtosis": kurtosis(a), "variance": variance(a)}
        return out

    return jax.vmap(one)(speeds, lengths)


def span_form(vehicle, *, p: int = PAPER_FORM_CF_ORDER, solver="scan"):
    """`SPAN_FINDINGS`' values on the span form with the smooth crest factor, shape (4,)."""
    m = span_measures(span_indicators(vehicle, p=p, solver=solver))
    return jnp.stack([m[k] for k in SPAN_FINDINGS])
