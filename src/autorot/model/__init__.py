"""3-DOF longitudinal autorotation model of the S-58 (spec model.md)."""

from ._params import ModelOptions as ModelOptions
from ._params import ModelParams as ModelParams
from ._params import Param as Param
from .longitudinal import Control as Control
from .longitudinal import Loads as Loads
from .longitudinal import State as State
from .longitudinal import denormalize_control as denormalize_control
from .longitudinal import denormalize_state as denormalize_state
from .longitudinal import derivatives_given_inflow as derivatives_given_inflow
from .longitudinal import induced_velocity as induced_velocity
from .longitudinal import loads as loads
from .longitudinal import normalize_control as normalize_control
from .longitudinal import normalize_state as normalize_state
from .longitudinal import normalized_rhs as normalized_rhs
from .longitudinal import rhs as rhs
