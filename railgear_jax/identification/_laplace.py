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


@dataclasses.dataclass(frozen=True)
class Laplace:
    """The Gaussian approximation at the optimum theta (n,) of the free parameters (SI).

    estimate (n,): p; covariance (n, n): in p; fisher (n, n): of the features alone, in p;
    interval_95: [(low, high)] per parameter, the sigmoid image of theta +- 1.96 sd;
    condition_number, weakest (n_unknowns,), weakest_spread: the unknowns' identifiability
    (`identifiability`); at_bound: an unknown within AT_BOUND of a bound.
    """

    estimate: np.ndarray
    covariance: np.ndarray
    fisher: np.ndarray
    interval_95: list
    condition_number: float
    weakest: np.ndarray
    weakest_spread: float
    at_bound: bool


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


def laplace(theta, J, lo, hi, n_features: int, n_unknowns: int) -> Laplace:
    """The Laplace summary at theta (n,) from the residuals' Jacobian J (R, n), features first
    (n_features rows), bounds lo, hi (n,) of the free parameters."""
    dpdt = slope(theta, lo, hi)
    H = J.T @ J
    Jp = J[:n_features] / dpdt[None, :]  # features only, physical parameters
    try:
        cov_t = np.linalg.inv(H)
    except np.linalg.LinAlgError:
        cov_t = np.linalg.pinv(H)
    sd_t = np.sqrt(np.clip(np.diag(cov_t), 0, None))
    interval = [(float(to_physical(theta[i] - 1.96 * sd_t[i], lo[i], hi[i])), float(to_physical(theta[i] + 1.96 * sd_t[i], lo[i], hi[i])))
                for i in range(theta.shape[0])]
    cond, weakest, spread = identifiability(H, dpdt, hi[:n_unknowns] - lo[:n_unknowns])
    x = sigmoid(theta)
    return Laplace(
        estimate=to_physical(theta, lo, hi), covariance=cov_t * np.outer(dpdt, dpdt), fisher=Jp.T @ Jp, interval_95=interval,
        condition_number=cond, weakest=weakest, weakest_spread=spread,
        at_bound=bool(any(min(v, 1 - v) < AT_BOUND for v in x[:n_unknowns])),
    )


def status(finite: bool, lap: Laplace, n_unknowns: int) -> str:
    """"failed" (non-finite fit), "not_identifiable" (CONDITION_LIMIT, SPREAD_LIMIT), "at_bound" or "converged"."""
    if not finite:
        return "failed"
    if (n_unknowns > 1 and lap.condition_number > CONDITION_LIMIT) or lap.weakest_spread > SPREAD_LIMIT:
        return "not_identifiable"
    return "at_bound" if lap.at_bound else "converged"
