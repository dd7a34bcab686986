"""A gradient fit of leading assumptions to the paper's Fig. 8 / Fig. 10 sizes, with optax.

What is fitted: `CALIBRATED_NAMES`, the assumptions that move #3's short form most by the
local sensitivities (docs/robustness.md) apart from the primary vertical stiffness, whose
derivative does not predict its finite changes (the short form wiggles in it on a scale of
1e-4 of its value) and would feed the fit noise.

Each assumption is kept inside its plausible range by the sigmoid map
theta = low + (high - low) sigmoid(u), u free, started at the default.

What it is fitted to: the paper's sizes (#3 vertical CF about +8 % at 20 mm, #6 the
longitudinal CF about 3 points below it, #4 RMS, kurtosis and variance below 1 %), carried
onto the paper-sized short form (`paper_form`) by the ratio of the short form to the full run
at the defaults (`FULL_RUN_AT_DEFAULTS`, from `reproduce` with `FULL`): the target of each
component is target_paper x short_default / full_default. This assumes the short form moves in
proportion to the full run's quantity; the comparison re-run at the calibrated values (the
findings registry on `reproduce`) is the check of that assumption.

Loss (dimensionless):
    L = ((cf_z - t_z) / t_z)^2 + ((cf_x - t_x) / t_x)^2 + sum_k max(|c_k| / b_k - 1, 0)^2
with c_k the RMS, kurtosis and variance changes and b_k their carried 1 % bounds.
"""

from __future__ import annotations

import sys
import time

import jax
import jax.numpy as jnp
import numpy as np

from ..._assumption_model import assumption
from ._paper_form import PAPER_FORM_COMPONENTS, paper_form
from ._registry import PAPER_CF_CHANGE, PAPER_LONGITUDINAL_GAP, PAPER_OTHERS_BOUND
from ._sensitivity import _on_vehicle, assumption_values

#: The assumptions the calibration moves (module docstring).
CALIBRATED_NAMES = ("gearbox_suspender_lever", "primary_bottom_height", "primary_longitudinal_stiffness",
                    "coupling_torsional_stiffness", "face_width")
#: eq. (30) at 20 mm of `PAPER_FORM_COMPONENTS` in the full run at the defaults (`reproduce`
#: with `FULL`, last 2 s, smooth track; docs/paper_comparison.md), %.
FULL_RUN_AT_DEFAULTS = (7.08, 0.163, 0.307, 0.327, 2.52)
#: The fit's optimiser settings: Adam's step in the free coordinates u and the iteration count.
LEARNING_RATE = 0.3
ITERATIONS = 12


def paper_targets() -> np.ndarray:
    """The paper's values of `PAPER_FORM_COMPONENTS` at 20 mm: [CF_z, RMS, kurtosis, variance
    bounds, CF_x = CF_z - gap], %."""
    b = PAPER_OTHERS_BOUND
    return np.array([PAPER_CF_CHANGE, b, b, b, PAPER_CF_CHANGE - PAPER_LONGITUDINAL_GAP])


def carried_targets(short_at_defaults) -> np.ndarray:
    """`paper_targets` carried onto the short form: target x short / full at the defaults, (5,)."""
    return paper_targets() * np.asarray(short_at_defaults) / np.asarray(FULL_RUN_AT_DEFAULTS)


def calibration_loss(form_values, targets):
    """L of the module docstring from `paper_form`'s (5,) values and the carried targets (5,)."""
    cz, cx = form_values[0], form_values[4]
    hinge = jnp.maximum(jnp.abs(form_values[1:4]) / targets[1:4] - 1.0, 0.0)
    return ((cz - targets[0]) / targets[0]) ** 2 + ((cx - targets[4]) / targets[4]) ** 2 + jnp.sum(hinge**2)


def _ranges(names):
    low = jnp.array([assumption(n).low for n in names])
    return low, jnp.array([assumption(n).high for n in names]) - low


def to_free(theta, names):
    """u with low + (high - low) sigmoid(u) = theta (theta strictly inside the ranges)."""
    low, span = _ranges(names)
    s = (jnp.asarray(theta) - low) / span
    return jnp.log(s) - jnp.log1p(-s)


def from_free(u, names):
    """theta = low + (high - low) sigmoid(u), inside each range."""
    low, span = _ranges(names)
    return low + span * jax.nn.sigmoid(u)


def loss_function(names, targets, vehicle=None, **form):
    """u -> (L, paper_form values): the calibration's objective in the free coordinates."""
    from ...vehicle import Vehicle

    vehicle = Vehicle() if vehicle is None else vehicle
    targets = jnp.asarray(targets)

    def f(u):
        y = paper_form(_on_vehicle(vehicle, names, from_free(u, names)), **form)
        return calibration_loss(y, targets), y

    return f


def range_distance(values, names) -> np.ndarray:
    """(x - default) / (high - low) of each named assumption."""
    a = [assumption(n) for n in names]
    return np.array([(float(x) - e.value) / (e.high - e.low) for x, e in zip(values, a)])


def range_record(names, values) -> dict:
    """The defaults, ranges and (x - default) / (high - low) of the named assumptions at `values`."""
    return {"defaults": [assumption(n).value for n in names], "low": [assumption(n).low for n in names],
            "high": [assumption(n).high for n in names], "range_distance": range_distance(values, names).tolist()}


def calibrate(names=CALIBRATED_NAMES, *, iterations: int = ITERATIONS, learning_rate: float = LEARNING_RATE,
              progress: bool = False, **form) -> dict:
    """Fit `names` to the carried paper targets by optax.adam on jax.value_and_grad of the loss,
    a fixed number of iterations in one jitted step; returns the history and the best iterate.

    Returns a JSON-ready dict: names, defaults, low, high, short_at_defaults, targets,
    loss_history (one per iteration, at the iterate before the step), form_history, values
    (the iterate of the lowest loss), loss, best_iteration, range_distance, wall_s.
    """
    import optax

    from ...vehicle import Vehicle

    names = tuple(names)
    t0 = time.perf_counter()
    vehicle = Vehicle()
    theta0 = assumption_values(names, vehicle)
    short0 = np.asarray(jax.jit(lambda v: paper_form(v, **form))(vehicle))
    targets = carried_targets(short0)
    opt = optax.adam(learning_rate)
    grad_fn = jax.value_and_grad(loss_function(names, targets, vehicle, **form), has_aux=True)

    @jax.jit
    def step(u, state):
        (loss, y), g = grad_fn(u)
        updates, state = opt.update(g, state, u)
        return optax.apply_updates(u, updates), state, loss, y

    u = to_free(theta0, names)
    state = opt.init(u)
    us, losses, ys = [], [], []
    for i in range(iterations):
        us.append(np.asarray(u))
        u, state, loss, y = step(u, state)
        losses.append(float(loss))
        ys.append(np.asarray(y).tolist())
        if progress:
            print(f"railgear robustness: calibration {i + 1}/{iterations}: loss {float(loss):.5g}, "
                  f"CF_z {ys[-1][0]:+.4f} %, CF_x {ys[-1][4]:+.4f} % ({time.perf_counter() - t0:.0f} s)", file=sys.stderr, flush=True)
    best = int(np.argmin(losses))
    values = np.asarray(from_free(jnp.asarray(us[best]), names))
    return {
        "names": list(names), **range_record(names, values),
        "components": list(PAPER_FORM_COMPONENTS), "paper_targets": paper_targets().tolist(),
        "full_run_at_defaults": list(FULL_RUN_AT_DEFAULTS), "short_at_defaults": short0.tolist(),
        "targets": targets.tolist(), "loss_history": losses, "form_history": ys,
        "values": values.tolist(), "loss": losses[best], "loss_at_defaults": losses[0], "best_iteration": best,
        "optimizer": f"optax.adam(learning_rate={learning_rate:g}), {iterations} iterations",
        "wall_s": time.perf_counter() - t0,
    }
