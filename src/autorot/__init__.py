"""autorot: helicopter autorotation landing planning by functional tensor-train dynamic programming."""

from .vehicle import Vehicle as Vehicle
from .vehicle import VehicleError as VehicleError
from .vehicle import load_vehicle as load_vehicle

__version__ = "0.1.0"
