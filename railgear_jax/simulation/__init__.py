"""Simulation layer: validation, batching, RK4 integration and labelled output."""

from .._defaults import DEFAULT_POINTS_PER_MESH as DEFAULT_POINTS_PER_MESH
from .._defaults import DEFAULT_SAMPLE_RATE as DEFAULT_SAMPLE_RATE
from .._defaults import DEFAULT_SOLVER as DEFAULT_SOLVER
from .._defaults import DEFAULT_STEP as DEFAULT_STEP
from .._defaults import RK4_STABILITY_LIMIT as RK4_STABILITY_LIMIT
from ._signals import SIGNALS as SIGNALS
from ._signals import Signal as Signal
from ._simulate import Prepared as Prepared
from ._simulate import build_case as build_case
from ._simulate import natural_frequencies as natural_frequencies
from ._simulate import prepare as prepare
from ._simulate import run as run
from ._simulate import simulate as simulate
from ._solvers import DEFAULT_INTEGRATOR as DEFAULT_INTEGRATOR
from ._solvers import Integrator as Integrator
from ._solvers import RK4Substeps as RK4Substeps
from ._solvers import default_adjoint as default_adjoint
from ._solvers import integrate as integrate
from ._validate import highest_natural_frequency as highest_natural_frequency
from ._validate import max_stable_step as max_stable_step
from ._validate import track_extent as track_extent
from ._validate import validate_inputs as validate_inputs
