"""Numerical defaults and limits: plain numbers, importable without JAX (the command line
reads its defaults here), each written once (docs/design.md sec. 4 and 7). Numbers that
follow from a model (a vehicle's stability limit, its mesh frequency) are computed by the
library from that model, not stored here.

Physical parameters the paper does not give are not here but in `ASSUMPTIONS`.
"""

from __future__ import annotations

from ._units import KMH

# ---- gear ---------------------------------------------------------------------------------
DEFAULT_SPALL_SIZE = 4e-3
"""m: the default spall length, width and depth (paper Sec. 4.1 holds width = depth = 4 mm
and starts its length series at 4 mm)."""

MIN_POINTS_PER_MESH = 8
"""The fewest table samples per mesh period: the linear interpolant must resolve the two
switches between double and single contact in each period. With the paper's contact ratio
1.73 single contact lasts 27 % of the period; 8 samples put at least two samples in each
zone for any contact ratio between 1.25 and 1.75, fewer leave a zone with one or none (1
sample gives a constant table, 0 none at all)."""

# ---- simulation ---------------------------------------------------------------------------
DEFAULT_STEP = 2.0e-5
"""Default integration step, s: a step whose halving changes the gearbox indicators by less
than 1 % (docs/design.md sec. 4), inside RK4's stability limit for `Vehicle()`
(`max_stable_step`)."""

DEFAULT_SAMPLE_RATE = 10_000.0
"""Default output rate, Hz: above twice the mesh frequency up to 200 km/h."""

DEFAULT_POINTS_PER_MESH = 64
"""Default samples of the mesh stiffness table per mesh period."""


EQUILIBRIUM_TOLERANCE = 1e-3
"""N: the steady state's largest admitted force residual, far above a converged case's
(docs/design.md sec. 4)."""

RK4_STABILITY_LIMIT = 2.785
"""|dt lambda| of the classical RK4 method's stability boundary on the negative real axis, its
nearest point to the origin in the left half-plane (2 sqrt 2 = 2.83 on the imaginary axis):
dt omega_max <= 2.785 keeps every mode stable, lightly or heavily damped."""

DIVERGENCE_DISPLACEMENT = 0.1
"""m: the largest admitted body displacement perturbation (x, z of any body) or gear mesh
deflection; physical ones are millimetres (suspension) and micrometres (teeth)."""

DIVERGENCE_ROTATION = 1.0
"""rad: the largest admitted pitch perturbation of a body that does not roll (car body,
frames, axleboxes, housings); physical ones are milliradians."""

DIVERGENCE_MESH_RATE = 5.0
"""m/s: the largest admitted rate of a gear mesh deflection: above the rates of stable runs
on rough track with large spalls, below those of a run past RK4's stability limit
(docs/design.md sec. 4). A step just past the limit stays below every state bound (the
teeth separate and cap the growth): `validate_inputs` refuses it."""

SOLVERS = ("diffrax", "scan")
"""The integrators `simulate(solver=...)` accepts, by name (`railgear_jax.Integrator`)."""

DTYPES = ("float64", "float32")
"""The floating-point precisions of a simulation, by name (`simulate(dtype=...)`)."""

DEFAULT_SOLVER = "diffrax"
"""The default integrator: classical RK4 through diffrax (`RK4Substeps`, one diffrax step per
output sample; reverse-mode gradients in bounded memory by checkpointing). "scan" is the same
method as a hand-written lax.scan, equal to round-off and as fast for batches."""


def effective_step(sample_rate: float, dt: float) -> tuple[int, float]:
    """(n_sub, dt_used): steps per output sample and the step rounded so samples fall on steps."""
    n_sub = max(int(round(1.0 / (sample_rate * dt))), 1)
    return n_sub, 1.0 / (sample_rate * n_sub)


MAX_SEED = 2**32 - 1
"""The largest track seed: jax.random.PRNGKey takes seeds 0 .. 2**32 - 1."""


# ---- scenarios ----------------------------------------------------------------------------
DEFAULT_START_SPEED = 10.0 * KMH
"""The paper's start speed of the traction run, m/s (10 km/h, Section 4.2)."""

TRACTION_STABLE_TIME = 5.0
"""s: the traction run's stable period at its start speed (paper Section 4.2)."""

TRACTION_TIME = 20.0
"""s: the traction run's full-traction period after it (the paper's 25 s run)."""

SMOOTH_TRACK_WORDS = ("none", "smooth")
"""Track arguments that mean a smooth track (no irregularity), case ignored."""
