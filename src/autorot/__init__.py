"""autorot: helicopter autorotation landing planning by functional tensor-train dynamic programming."""

from .model import Control as Control
from .model import ModelOptions as ModelOptions
from .model import ModelParams as ModelParams
from .model import State as State
from .model import rhs as rhs
from .model.trim import TrimResult as TrimResult
from .model.trim import trim_autorotation as trim_autorotation
from .model.trim import trim_level as trim_level
from .vehicle import Vehicle as Vehicle
from .vehicle import VehicleError as VehicleError
from .vehicle import load_vehicle as load_vehicle

__version__ = "0.1.0"

__all__ = [
    "Control",
    "ModelOptions",
    "ModelParams",
    "State",
    "TrimResult",
    "Vehicle",
    "VehicleError",
    "load_vehicle",
    "rhs",
    "trim_autorotation",
    "trim_level",
]
