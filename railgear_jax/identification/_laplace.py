"""The fit's uncertainty and identifiability: the Laplace covariance from the Gauss-Newton matrix
J^T J at the optimum (priors included), the Fisher information of the features, and whether
the unknowns are determined (host-side numpy)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ._priors import sigmoid, slope, to_physical

CONDITION_LIMIT = 1.0e4
"""Largest condition number of the unknowns' marginal Fisher matrix (normalised to unit
diagonal) for which they are called identifiable."""

SPREAD_LIMIT = 0.25
"""Largest 95 % half-width (1.96 sd) of the unknowns' least determined combination, in units
of each unknown's allowed range (its `parameter_bounds`), for which they are called
identifiable: beyond it the data leave that combination free over much of its range even
when it is not collinear with the others (the condition number misses such a weak,
uncorrelated direction)."""

AT_BOUND = 2.0e-3
"""Fraction of a parameter's range from a bound that counts as at the bound."""

VEHICLE_CONFOUNDING_LIMIT = 3.0
"""Largest widening of the length's sd by the vehicle entries estimated with it (the sd with
them estimated over the sd with them held at their estimates) for which the status stays as
it is; beyond it the status is "vehicle_confounded". The widening is 1 / sqrt(1 - rho^2), rho^2
the share of the length's information that the vehicle entries can mimic: 3 is rho^2 = 0.89,
the record then telling the spall from the vehicle by a ninth of what it says of the spall."""

STATUSES = ("converged", "at_bound", "vehicle_confounded", "not_identifiable", "failed")
"""The statuses `status` reports."""


@dataclasses.dataclass(frozen=True)
class Laplace:
    """The Gaussian approximation at the optimum theta (n,) of the free parameters (SI).

    estimate (n,): p; covariance (n, n): in p; fisher (n, n): of the features alone, in p;
    interval_95: [(low, high)] per parameter, the sigmoid image of theta +- 1.96 sd;
    condition_number, weakest (n_unknowns,), weakest_spread: the unknowns' identifiability
    (`identifiability`); at_bound: an unknown within AT_BOUND of a bound; vehicle_widening:
    the length's sd with the vehicle entries estimated over its sd with them held
    (`vehicle_widening`; 1 without vehicle entries).
    """

    estimate: np.ndarray
    covariance: np.ndarray
    fisher: np.ndarray
    interval_95: list
    condition_number: float
    weakest: np.ndarray
    weakest_spread: float
    at_bound: bool
    vehicle_widening: float = 1.0


def identifiability(H, dpdt, span):
    """(condition number, least determined combination, its 95 % half-width) of the unknowns.

    H (n, n): the Gauss-Newton matrix in the coordinates; dpdt (n,): dp/dtheta; span
    (n_unknowns,): the unknowns' allowed ranges. The unknowns' marginal Fisher matrix (nuisance
    marginalised with their priors), normalised to unit diagonal, gives the condition number;
    measured in allowed ranges, its least eigenvector the combination (sign: largest entry
    positive) and 1.96 / sqrt(eigenvalue) the half-width.
    """
    nu = span.shape[0]
    Hp = H / np.outer(dpdt, dpdt)
    Huu = Hp[:nu, :nu]
    if H.shape[0] > nu:
        Huu = Huu - Hp[:nu, nu:] @ np.linalg.solve(Hp[nu:, nu:], Hp[nu:, :nu])
    dg = np.sqrt(np.clip(np.diag(Huu), 1e-300, None))
    w = np.linalg.eigvalsh(Huu / np.outer(dg, dg))
    cond = float(w[-1] / max(w[0], 1e-300))
    w_r, V_r = np.linalg.eigh(Huu * np.outer(span, span))
    spread = float(1.96 / math.sqrt(max(w_r[0], 1e-300)))
    vec = V_r[:, 0] * np.sign(V_r[np.argmax(np.abs(V_r[:, 0])), 0])
    return cond, vec, spread


def _inverse(a):
    """a^-1, or its pseudo-inverse where a is singular."""
    try:
        return np.linalg.inv(a)
    except np.linalg.LinAlgError:
        return np.linalg.pinv(a)


def vehicle_widening(H, vehicle) -> float:
    """sqrt([H^-1]_00 / [(H_rr)^-1]_00): how much estimating the parameters where `vehicle`
    (n,) bool is True widens the first parameter's (the length's) sd, H (n, n) the Gauss-Newton
    matrix with the priors, r the other parameters. The ratio is the same in any coordinates
    that map each parameter on its own."""
    vehicle = np.asarray(vehicle, dtype=bool)
    if vehicle[0]:
        raise ValueError("vehicle_widening: the first parameter is the length's, not a vehicle entry")
    if not vehicle.any():
        return 1.0
    keep = ~vehicle
    return float(math.sqrt(max(_inverse(H)[0, 0], 0.0) / max(_inverse(H[np.ix_(keep, keep)])[0, 0], 1e-300)))


def laplace(theta, J, lo, hi, n_features: int, n_unknowns: int, vehicle=None) -> Laplace:
    """The Laplace summary at theta (n,) from the residuals' Jacobian J (R, n), features first
    (n_features rows), bounds lo, hi (n,) of the free parameters; vehicle (n,) bool: the
    vehicle entries among them (default none)."""
    dpdt = slope(theta, lo, hi)
    H = J.T @ J
    Jp = J[:n_features] / dpdt[None, :]  # features only, physical parameters
    cov_t = _inverse(H)
    sd_t = np.sqrt(np.clip(np.diag(cov_t), 0, None))
    interval = [(float(to_physical(theta[i] - 1.96 * sd_t[i], lo[i], hi[i])), float(to_physical(theta[i] + 1.96 * sd_t[i], lo[i], hi[i])))
                for i in range(theta.shape[0])]
    cond, weakest, spread = identifiability(H, dpdt, hi[:n_unknowns] - lo[:n_unknowns])
    x = sigmoid(theta)
    return Laplace(
        estimate=to_physical(theta, lo, hi), covariance=cov_t * np.outer(dpdt, dpdt), fisher=Jp.T @ Jp, interval_95=interval,
        condition_number=cond, weakest=weakest, weakest_spread=spread,
        at_bound=bool(any(min(v, 1 - v) < AT_BOUND for v in x[:n_unknowns])),
        vehicle_widening=vehicle_widening(H, np.zeros(theta.shape[0], bool) if vehicle is None else vehicle),
    )


def status(finite: bool, lap: Laplace, n_unknowns: int) -> str:
    """One of STATUSES, the first that holds: "failed" (non-finite fit), "not_identifiable"
    (CONDITION_LIMIT, SPREAD_LIMIT), "vehicle_confounded" (VEHICLE_CONFOUNDING_LIMIT),
    "at_bound", "converged"."""
    if not finite:
        return "failed"
    if (n_unknowns > 1 and lap.condition_number > CONDITION_LIMIT) or lap.weakest_spread > SPREAD_LIMIT:
        return "not_identifiable"
    if lap.vehicle_widening > VEHICLE_CONFOUNDING_LIMIT:
        return "vehicle_confounded"
    return "at_bound" if lap.at_bound else "converged"
