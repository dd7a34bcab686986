"""The vehicle model: bodies, linear elements, nonlinear forces, scenarios, vector field."""

from ._dynamics import Case as Case
from ._dynamics import signals as signals
from ._dynamics import vector_field as vector_field
from ._equilibrium import equilibrium as equilibrium
from ._forces import NONLINEAR_FORCES as NONLINEAR_FORCES
from ._forces import NonlinearForce as NonlinearForce
from ._scenario import DEFAULT_START_SPEED as DEFAULT_START_SPEED
from ._scenario import SCENARIOS as SCENARIOS
from ._scenario import AbstractScenario as AbstractScenario
from ._scenario import ConstantSpeed as ConstantSpeed
from ._scenario import TractionRun as TractionRun
from ._bodies import BODY_GROUPS as BODY_GROUPS
from ._bodies import BodyGroup as BodyGroup
from ._linear_elements import LINEAR_ELEMENTS as LINEAR_ELEMENTS
from ._vehicle import Vehicle as Vehicle
from ._vehicle import mesh_frequency as mesh_frequency
