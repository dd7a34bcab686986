"""The spalled drive of a Case may be data: `build_case(..., spall_wheelset=k)` with k a traced
integer (vmapped over the four drives) builds the same tables as with each static k, the spall's
table on drive k alone and the healthy one, tiled onto its period, on the other three."""

import jax
import jax.numpy as jnp
import numpy as np

from railgear_jax import ConstantSpeed
from railgear_jax.gear import Spall
from railgear_jax.simulation import build_case
from _shared import VEHICLE

SC = ConstantSpeed(speed=60 / 3.6, duration=0.01)
SPALL = Spall(length=8e-3, width=4e-3, depth=4e-3, tooth=3)


def _tables(k):
    return build_case(VEHICLE, SC, SPALL, spall_wheelset=k, points_per_mesh=16).tables.values


def test_a_traced_drive_builds_the_static_drives_tables():
    static = np.stack([np.asarray(_tables(k)) for k in (1, 2, 3, 4)])
    traced = np.asarray(jax.jit(jax.vmap(_tables))(jnp.arange(1, 5)))
    np.testing.assert_array_equal(traced, static)
    healthy = np.asarray(build_case(VEHICLE, SC, None, points_per_mesh=16).tables.values[0, :16])
    for k in range(4):
        for i in range(4):
            row = static[k, i]
            if i == k:  # the spall lowers the stiffness where the spalled tooth meshes
                assert row.min() < healthy.min() - 1e-3 * healthy.max()
            else:
                np.testing.assert_array_equal(row, np.tile(healthy, row.size // 16))
