"""Objects the test modules share, built once per session (tests/ is on the path through
the root conftest): the default vehicle and a cheap record."""

import math

import numpy as np

import railgear_jax as rg

VEHICLE = rg.Vehicle()
"""`Vehicle()`: immutable, so every test may use the same one."""


def record(duration=0.5, fs=10_000.0, n_h=1, v=60.0 * rg.KMH):
    """A record of `n_h` housings: the default vehicle's mesh tone at speed `v` (m/s) in 10 %
    noise, sampled at `fs` Hz for `duration` s (vertical and longitudinal alike)."""
    t = np.arange(int(duration * fs)) / fs
    f_m = VEHICLE.gear.gear_teeth * v / (2 * math.pi * float(VEHICLE.wheel_radius))
    rng = np.random.default_rng(0)
    z = np.sin(2 * math.pi * f_m * t)[:, None] + 0.1 * rng.standard_normal((t.size, n_h))
    return rg.record_from_arrays(t, z, np.full(t.size, v), acc_x=z.copy())
