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

NUISANCE_ASSUMPTIONS = {"damping_ratio": "mesh_damping_ratio", "eccentricity": "eccentricity_error",
                        "manufacturing": "manufacturing_error"}
"""The ASSUMPTIONS entry of each nuisance parameter that has one."""

PRIORS = {
    # name: (mean, standard deviation), SI: the vehicle's defaults and the spreads of
    # ASSUMPTIONS (weak priors; docs/design.md sec. 8).
    name: (ASSUMPTIONS[key].value, ASSUMPTIONS["prior_sd_" + key].value)
    for name, key in NUISANCE_ASSUMPTIONS.items()
}
NUISANCE_BOUNDS = {
    "damping_ratio": (0.005, 0.3),
    "eccentricity": (0.0, 60.0e-6),
    "manufacturing": (0.0, 30.0e-6),
    # which tooth is spalled, relative to the eccentricity: a phase, no prior; the range
    # exceeds one turn so that the bijection never pins a start at a bound
    "eccentricity_phase": (-2.0 * math.pi, 2.0 * math.pi),
}
VEHICLE_PRIOR_SPAN_SD = 4.0
"""A vehicle parameter estimated as nuisance (`vehicle_nuisance`) has a Gaussian prior whose mean
is the vehicle's value and whose standard deviation is its plausible range (ASSUMPTIONS low to
high) over this: the range read as +-2 sd, a weak prior that keeps the fit inside it."""


LEADING_VEHICLE_NUISANCE = ("wheel_radius", "coupling_radial_stiffness", "gearbox_suspender_lever",
                            "coupling_torsional_stiffness")
"""The four assumed Vehicle parameters that moved the features most (`vehicle_sensitivity`,
largest shift per prior sd) on the reference record: 2 s, smooth, 60 km/h, 10 mm on drive 1,
the default vehicle (docs/identification.md, "The vehicle's assumed parameters", for the table).
`railgear identify --vehicle-nuisance leading` estimates them."""


def parse_vehicle_nuisance(spec: str) -> tuple:
    """The vehicle nuisance names a comma-separated `spec` gives ("" for none); "leading" is
    `LEADING_VEHICLE_NUISANCE`. The names are not checked here (`check_nuisance` does)."""
    names = tuple(n.strip() for n in spec.split(",") if n.strip())
    return LEADING_VEHICLE_NUISANCE if names == ("leading",) else names


def is_vehicle_nuisance(name: str) -> bool:
    """A free parameter's name that is an ASSUMPTIONS entry of the Vehicle: neither one of
    NUISANCE nor a spall size (UNKNOWNS)."""
    return name not in NUISANCE and name not in UNKNOWNS


def check_nuisance(names, vehicle) -> tuple:
    """`names`, each one of NUISANCE or a physical ASSUMPTIONS entry that sets a field of the
    Vehicle (`with_assumption`); ValueError naming the one that is neither."""
    from .._assumption_model import assumption_fields

    for n in names:
        if n in NUISANCE:
            continue
        own = [k for k, v in NUISANCE_ASSUMPTIONS.items() if v == n]
        if own:
            raise ValueError(f"nuisance: {n!r} is the nuisance parameter {own[0]!r}; name it so")
        a = ASSUMPTIONS.get(n)
        if a is None or not a.is_physical or a.low is None or not assumption_fields(n, vehicle):
            raise ValueError(f"nuisance: {n!r} is not one of {', '.join(NUISANCE)} nor a physical assumption of the "
                             "Vehicle with a range (railgear_jax.ASSUMPTIONS, e.g. 'coupling_torsional_stiffness')")
    if len(set(names)) != len(names):
        raise ValueError(f"nuisance has repeated names: {tuple(names)}")
    return tuple(names)


def vehicle_nuisance_prior(name: str, vehicle) -> tuple[float, float, float, float]:
    """(value, low, high, prior sd) of vehicle nuisance `name` (SI): the vehicle's value, the
    entry's plausible range and `VEHICLE_PRIOR_SPAN_SD`'s prior."""
    from .._assumption_model import assumption_value

    a = ASSUMPTIONS[name]
    return assumption_value(vehicle, name), float(a.low), float(a.high), (float(a.high) - float(a.low)) / VEHICLE_PRIOR_SPAN_SD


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
