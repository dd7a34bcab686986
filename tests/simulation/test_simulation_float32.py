"""float32 mode against float64: the paper's four indicators of the spalled gearbox's vertical
acceleration and their eq. (30) changes from the healthy case, spall lengths 4-20 mm, 40 and
70 km/h, smooth and FRA class 6 track (0.2 s records, one batch per track and dtype).

The crest factor (one sample's peak over the RMS) is the most sensitive: with plain float32
accumulation of the state it came out 1.8 % off float64 (8 mm, 40 km/h, smooth track),
from the distance s drifting; the compensated accumulation of `RK4Substeps` keeps every
indicator within 1 % (measured)."""

import jax.numpy as jnp
import numpy as np
import pytest

from railgear_jax import ConstantSpeed, Vehicle
from railgear_jax.gear import Spall
from railgear_jax.signal import paper_indicators, relative_change
from railgear_jax.simulation import simulate

pytestmark = pytest.mark.slow  # four compilations of a batch of 12 (about 1 min each on 2 shared cores)

LENGTHS = np.array([0.0, 4e-3, 8e-3, 12e-3, 16e-3, 20e-3])  # healthy first: eq. (30)'s reference
SPEEDS = np.array([40 / 3.6, 70 / 3.6])
SETTLE = 0.05  # s: the start transient left out of the records


def indicators(track, dtype):
    """{indicator: (2 speeds, 6 lengths)} of gearbox_acc_z on wheelset 1, computed in float64."""
    L, V = np.meshgrid(LENGTHS, SPEEDS)
    ds = simulate(
        Vehicle(), ConstantSpeed(speed=jnp.asarray(V.ravel()), duration=0.2),
        Spall(length=jnp.asarray(L.ravel()), width=4e-3, depth=4e-3),
        track=track, seed=5, dtype=dtype, progress=False,
    )
    assert np.all(ds.status.values == 0)
    a = ds.gearbox_acc_z.sel(wheelset=1).where(ds.time >= SETTLE, drop=True).values.astype(np.float64)
    return {k: np.asarray(v).reshape(V.shape) for k, v in paper_indicators(jnp.asarray(a)).items()}


@pytest.mark.parametrize("track", [None, "fra6"])
def test_float32_indicators_within_one_percent(track):
    i64, i32 = indicators(track, jnp.float64), indicators(track, jnp.float32)
    for name in i64:
        rel = np.abs(i32[name] - i64[name]) / np.abs(i64[name])
        assert np.max(rel) <= 0.01, (name, np.max(rel))
        # eq. (30) in percent of the healthy value at the same speed: within 1 percentage point
        p64, p32 = relative_change(i64[name], axis=1), relative_change(i32[name], axis=1)
        assert np.max(np.abs(np.asarray(p32) - np.asarray(p64))) <= 1.0, (name, np.asarray(p32 - p64))
