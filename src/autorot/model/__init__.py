"""3-DOF longitudinal autorotation model of the S-58 (spec model.md)."""

from pathlib import Path as _Path

from .. import _jitcache

# modules whose functions numba compiles (njit or register_jitable) or whose IntEnum constants it bakes in
COMPILED_SOURCES = ("_inflow.py", "_params.py", "longitudinal.py", "rotor.py")
_jitcache.refresh(_Path(__file__).parent, COMPILED_SOURCES)

from ._params import ModelOptions as ModelOptions  # noqa: E402
from ._params import ModelParams as ModelParams  # noqa: E402
from ._params import Param as Param  # noqa: E402
from .longitudinal import Control as Control  # noqa: E402
from .longitudinal import Loads as Loads  # noqa: E402
from .longitudinal import State as State  # noqa: E402
from .longitudinal import denormalize_control as denormalize_control  # noqa: E402
from .longitudinal import denormalize_state as denormalize_state  # noqa: E402
from .longitudinal import derivatives_given_inflow as derivatives_given_inflow  # noqa: E402
from .longitudinal import induced_velocity as induced_velocity  # noqa: E402
from .longitudinal import loads as loads  # noqa: E402
from .longitudinal import normalize_control as normalize_control  # noqa: E402
from .longitudinal import normalize_state as normalize_state  # noqa: E402
from .longitudinal import normalized_rhs as normalized_rhs  # noqa: E402
from .longitudinal import rhs as rhs  # noqa: E402
