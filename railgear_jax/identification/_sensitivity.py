"""Which of the vehicle's assumed parameters move a record's fitted length: `vehicle_sensitivity`."""

from __future__ import annotations

import dataclasses

import numpy as np


@dataclasses.dataclass(frozen=True)
class VehicleSensitivity:
    """One assumed Vehicle parameter's effect on a record's features.

    name: the ASSUMPTIONS entry; sd: its prior sd (the plausible range over
    `VEHICLE_PRIOR_SPAN_SD`, SI); shift: the features' move for a one-sd step, in units of the
    record's TSA noise (the norm over features); equivalent_length: the spall length (m) whose
    step moves the features as far (shift over the norm of the length's derivative).
    """

    name: str
    sd: float
    shift: float
    equivalent_length: float


def vehicle_sensitivity(record, vehicle=None, *, wheelset: int = 1, names=None, length: float = 10e-3,
                        nuisance=None) -> list[VehicleSensitivity]:
    """The assumed Vehicle parameters ranked by how far a one-sd step of each moves the record's features.

    The identification's model window (its features, its cold start) at `length` (m) and the
    nuisance priors' means; its forward-mode Jacobian over [length, nuisance (default
    DEFAULT_NUISANCE), the candidates `names`] (default: every physical ASSUMPTIONS entry of
    the Vehicle body, suspensions, couplings, heights and traction with a range, not the gear's
    geometry), each feature's row divided by the record's TSA noise sigma_k:

        shift_a = || (dA_k / dp_a) sd_a / sigma_k ||,   equivalent_length_a = shift_a / || dA_k / dL / sigma_k ||

    sd_a the prior sd of `identify`'s vehicle nuisance (`_priors.vehicle_nuisance_prior`). A
    parameter whose shift is large beside the record's noise biases a fit that holds it at
    its default; estimating it (`identify(nuisance=DEFAULT_NUISANCE + (name,))`) removes that.

    Returns the list sorted by shift, largest first.
    """
    from .._precision import require_x64

    require_x64("vehicle_sensitivity")
    import jax
    import jax.numpy as jnp

    from .._assumption_model import assumption_fields
    from .._assumptions import ASSUMPTIONS
    from ..vehicle._vehicle import Vehicle
    from . import _features as F
    from ._priors import DEFAULT_NUISANCE, NUISANCE_ASSUMPTIONS, PRIORS
    from ._problem import MODEL_REVS, build_problem
    from ._residuals import forward_model, speed_and_cold_state

    vehicle = Vehicle() if vehicle is None else vehicle
    if names is None:  # the entries `identify` estimates as its own nuisance are not candidates
        names = tuple(n for n, a in ASSUMPTIONS.items() if a.is_physical and a.low is not None and assumption_fields(n, vehicle)
                      and n not in NUISANCE_ASSUMPTIONS.values() and not any(q.startswith("Vehicle.gear.") for q in ASSUMPTIONS[n].paths))
    nuisance = tuple(DEFAULT_NUISANCE if nuisance is None else nuisance)
    problem = build_problem(record, vehicle, wheelset=wheelset, nuisance=nuisance + tuple(names))
    s = problem.settings
    p0 = jnp.asarray(problem.fixed).at[0].set(length)
    for n in nuisance:
        if n in PRIORS:
            p0 = p0.at[s.names.index(n)].set(PRIORS[n][0])
    idx = np.asarray(s.index)
    fm = forward_model(problem, vehicle)
    orders = np.asarray(s.orders)

    @jax.jit
    def jacobian(q):
        v, y = speed_and_cold_state(problem, vehicle, p0)

        def amplitudes(q):
            out, angle, _ = fm(p0.at[idx].set(q), v, y)
            return F.tsa_statistics(out.T, angle, MODEL_REVS, orders)[0].reshape(-1)

        return jax.jacfwd(amplitudes)(q)

    J = np.asarray(jacobian(p0[idx])) / np.asarray(problem.sigma)[:, None]
    per_length = float(np.linalg.norm(J[:, 0]))
    out = []
    for j, n in enumerate(names):
        sd = float(problem.prior_sd[s.names.index(n)])
        shift = float(np.linalg.norm(J[:, 1 + len(nuisance) + j])) * sd
        out.append(VehicleSensitivity(n, sd, shift, shift / per_length))
    # a parameter without a finite derivative at its default (a kink) sorts last
    return sorted(out, key=lambda r: (not np.isfinite(r.shift), -r.shift if np.isfinite(r.shift) else 0.0))
