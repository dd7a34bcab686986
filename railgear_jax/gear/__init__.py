"""Gear pair geometry, tooth spalls and the time-varying mesh stiffness (paper Section 3)."""

from .._defaults import DEFAULT_SPALL_SIZE as DEFAULT_SPALL_SIZE
from .._defaults import MIN_POINTS_PER_MESH as MIN_POINTS_PER_MESH
from ._geometry import contact_ratio as contact_ratio
from ._geometry import GearPair as GearPair
from ._geometry import ToothGeometry as ToothGeometry
from ._pem import PEMQuadrature as PEMQuadrature
from ._spall import checked_spalls as checked_spalls
from ._spall import Spall as Spall
from ._spall import spall_bounds as spall_bounds
from ._spall import validate_spalls as validate_spalls
from ._table import MeshStiffnessTable as MeshStiffnessTable
from ._tvms import mesh_state as mesh_state
from ._tvms import mesh_stiffness as mesh_stiffness
from ._tvms import stiffness_table as stiffness_table
from ._tvms import table_period_cycles as table_period_cycles
from ._tvms import tooth_compliance as tooth_compliance
