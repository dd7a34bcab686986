"""Gradients of a gearbox indicator w.r.t. the spall's three sizes through the integrator:
reverse mode under diffrax's checkpointed adjoint (few checkpoints, so the recursion is
exercised) against forward mode (jax.jacfwd under diffrax.ForwardMode) and against central
finite differences."""

import diffrax
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from railgear_jax import ConstantSpeed
from railgear_jax.gear import Spall
from railgear_jax.simulation import build_case, integrate
from railgear_jax.simulation import as_array
from railgear_jax.simulation import effective_step
from railgear_jax.simulation import DEFAULT_SAMPLE_RATE, DEFAULT_STEP
from railgear_jax.vehicle import equilibrium

from _shared import VEHICLE

VEH = jax.tree.map(as_array, VEHICLE)
SC = jax.tree.map(as_array, ConstantSpeed(speed=60 / 3.6, duration=0.06))
N_SUB, DT = effective_step(DEFAULT_SAMPLE_RATE, DEFAULT_STEP)
N = 600  # 0.06 s at 10 kHz
X0 = jnp.array([16e-3, 4e-3, 4e-3])
pytestmark = pytest.mark.slow  # three compilations of a 600-sample solve (~1 min each on 2 shared cores)


def rms(x, adjoint):
    case = build_case(VEH, SC, Spall(length=x[0], width=x[1], depth=x[2]))
    y0 = equilibrium(case).y0
    sig, _, _ = integrate(case, y0, n_samples=N, n_sub=N_SUB, dt=DT, adjoint=adjoint)
    a = sig["gearbox_acc_z"][:, 0]
    a = a - jnp.mean(a)
    return jnp.sqrt(jnp.mean(a * a))


@pytest.fixture(scope="module")
def grads():
    rev = jax.jit(jax.grad(lambda x: rms(x, diffrax.RecursiveCheckpointAdjoint(checkpoints=7))))(X0)
    fwd = jax.jit(jax.jacfwd(lambda x: rms(x, diffrax.ForwardMode())))(X0)
    return np.asarray(rev), np.asarray(fwd)


def test_reverse_equals_forward_mode(grads):
    rev, fwd = grads
    assert np.all(np.isfinite(rev))
    # two orders of the same derivative of the same arithmetic: round-off only
    assert np.allclose(rev, fwd, rtol=1e-7, atol=0)


def test_reverse_matches_central_differences(grads):
    rev, _ = grads
    f = jax.jit(lambda x: rms(x, None))
    for i in range(3):
        h = 1e-3 * float(X0[i])
        e = jnp.zeros(3).at[i].set(h)
        fd = float((f(X0 + e) - f(X0 - e)) / (2 * h))
        # central differences: truncation O(h^2) of a smooth table, ~1e-5 relative here
        assert abs(rev[i] - fd) <= 1e-3 * abs(fd), (i, rev[i], fd)
