"""Objects the test modules share, built once per session (tests/ is on the path through
the root conftest): the default vehicle."""

import railgear_jax as rg

VEHICLE = rg.Vehicle()
"""`Vehicle()`: immutable, so every test may use the same one."""
