"""Strict JAX settings for every test: float64 and no silent rank promotion; and two CPU
devices, as the CLI has on a 2-core machine, so that batches take the split path. Objects the
modules share (one `Vehicle()`) are in tests/_shared.py; argument lists of the CLI tests in
tests/_cli_args.py."""

import jax

jax.config.update("jax_enable_x64", True)
jax.config.update("jax_numpy_rank_promotion", "raise")
jax.config.update("jax_num_cpu_devices", 2)

