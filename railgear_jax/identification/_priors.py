"""The parameters `identify` estimates: their names, priors, bounds and the sigmoid map onto them."""

from __future__ import annotations

import math

import numpy as np

from .._assumptions import ASSUMPTIONS

UNKNOWNS = ("length", "width", "depth")
NUISANCE = ("damping_ratio", "eccentricity", "manufacturing", "eccentricity_phase")
"""Every nuisance parameter `identify` can estimate."""

DEFAULT_NUISANCE = ("damping_ratio", "eccentricity", "manufacturing")
"""The nuisance `identify` estimates unless told otherwise. The eccentricity's phase relative
to the spalled tooth is held at the vehicle's value: the TSA amplitudes are nearly blind to
it, while each step of it moves the model's continued start state off its steady state
(docs/identification.md, "Unknowns and nuisance", for the measured figures)."""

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
"""Start phases (rad) of the eccentricity phase, when it is estimated: each start length runs
from each of them."""

START_MARGIN = 1.0e-4
"""A start value's least distance from its bounds, as a fraction of its range."""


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


def sigmoid(x):
    """1 / (1 + exp(-x)): numpy for numpy arrays and Python numbers, jax otherwise (traced)."""
    if isinstance(x, (np.ndarray, np.generic, float, int)):
        with np.errstate(over="ignore"):  # exp(-x) = inf for x << 0: the limit 0 is exact
            return 1.0 / (1.0 + np.exp(-x))
    import jax

    return jax.nn.sigmoid(x)


def to_physical(theta, lo, hi):
    """The bijection p = lo + (hi - lo) sigmoid(theta) from the fit's coordinates onto the bounds."""
    return lo + (hi - lo) * sigmoid(theta)


def slope(theta, lo, hi):
    """dp/dtheta = (hi - lo) s (1 - s), s = sigmoid(theta)."""
    s = sigmoid(theta)
    return (hi - lo) * s * (1 - s)


def to_coordinate(p, lo, hi, margin: float = START_MARGIN):
    """theta = logit((p - lo) / (hi - lo)), the fraction clipped to [margin, 1 - margin]."""
    if isinstance(p, (np.ndarray, np.generic, float, int)):
        x = np.clip((p - lo) / (hi - lo), margin, 1 - margin)
        return np.log(x) - np.log1p(-x)
    import jax.numpy as jnp

    x = jnp.clip((p - lo) / (hi - lo), margin, 1 - margin)
    return jnp.log(x) - jnp.log1p(-x)
