"""`python -m railgear_jax.cli`: the `railgear` command."""

import sys

from . import main

sys.exit(main())
