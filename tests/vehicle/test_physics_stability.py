"""The step against RK4's stability limit: refused before the run, and divergence during a
run reported as Status.DIVERGED (never status 0)."""

import math

import jax
import jax.numpy as jnp
import pytest

from railgear_jax import KMH, Status
from railgear_jax.simulation import (
    RK4_STABILITY_LIMIT,
    highest_natural_frequency,
    integrate,
    max_stable_step,
    prepare,
    validate_inputs,
)
from railgear_jax.vehicle import ConstantSpeed

from _shared import VEHICLE as VEH
SC = ConstantSpeed(speed=60 * KMH, duration=0.02)


@pytest.fixture(scope="module")
def prepared():
    """The 60 km/h case prepared once (a coarse 16-point table) for the runs below."""
    return prepare(VEH, SC, points_per_mesh=16)


@pytest.mark.slow
def test_highest_frequency_matches_the_linearised_model():
    """Independent method: natural_frequencies (the Jacobian of the full model about its
    steady state, mesh at its mean stiffness) gives the top mode within a few percent below
    the check's bound (the check takes the table's largest mesh stiffness)."""
    from railgear_jax.simulation import natural_frequencies

    f, _, _ = natural_frequencies(VEH)
    bound = highest_natural_frequency(VEH) / (2 * math.pi)
    assert 4000.0 < f[-1] <= bound * (1 + 1e-9) < 1.1 * f[-1]


def test_limit_scales_with_stiffness():
    """omega_max of a bearing-dominated mode scales as sqrt(k): with the bearings 100x and
    400x stiffer than the mesh, quadrupling them doubles omega_max."""
    w1 = highest_natural_frequency(VEH.replace({"kb": 1.6e11}))
    w2 = highest_natural_frequency(VEH.replace({"kb": 6.4e11}))
    assert w2 / w1 == pytest.approx(2.0, rel=0.01)
    assert max_stable_step(VEH) == pytest.approx(RK4_STABILITY_LIMIT / highest_natural_frequency(VEH))


@pytest.mark.parametrize("dt, fs", [(1.5e-4, 3333.3333333333), (1e-4, 5000.0)])
def test_step_beyond_the_limit_is_refused(dt, fs):
    limit = max_stable_step(VEH)
    assert 5e-5 < limit < 9e-5
    with pytest.raises(ValueError, match=rf"stability limit {limit:.4g} s"):
        validate_inputs(VEH, SC, sample_rate=fs, dt=dt)
    validate_inputs(VEH, SC, sample_rate=10_000.0, dt=2e-5)  # the default is inside


def test_unstable_run_is_flagged_diverged(prepared):
    """Past the limit (integrate skips validation) the run must not report OK; at the
    default step the same case reports OK."""
    p = prepared
    good = jax.jit(lambda c, y: integrate(c, y, n_samples=50, n_sub=5, dt=2e-5)[2])(p.case, p.y0)
    bad = jax.jit(lambda c, y: integrate(c, y, n_samples=50, n_sub=2, dt=1.5e-4)[2])(p.case, p.y0)
    assert int(good) == Status.OK
    assert int(bad) in (Status.DIVERGED, Status.NONFINITE)


def test_blow_up_is_diverged_not_ok(prepared):
    """A pinion flung at 100 m/s (its mesh deflecting far faster than any physical rate) is
    flagged DIVERGED while the state is still finite."""
    from railgear_jax.vehicle import PINION, N_DOF

    p = prepared
    y0 = p.y0.at[3 + N_DOF + 3 * PINION[0] + 1].add(100.0)
    sig, y1, st = jax.jit(lambda c, y: integrate(c, y, n_samples=2, n_sub=5, dt=2e-5))(p.case, y0)
    assert bool(jnp.all(jnp.isfinite(y1)))
    assert int(st) == Status.DIVERGED
