"""autorot: helicopter autorotation (engine-out) landing planning by dynamic programming.

A value function for the whole flight envelope, computed once and stored as a function train, gives a landing
trajectory from any initial state in milliseconds and is itself a feedback law; a 6-DOF blade-element simulator
with an ADRC tracker flies the result, and a direct optimal-control method (CasADi + IPOPT) is the baseline.

The functions of the ``autorot`` command (each returns a typed result with ``to_dict()``, the command's JSON):

- :func:`load_value` -- read a value-function file, or the default one (the user's cache, else the packaged one).
- :func:`solve` -- compute a value function (exact DP on the landing grid, or FT-DP) into a file.
- :func:`plan` -- a landing trajectory from a paper case or an SI state (``PlanResult``).
- :func:`compare` -- the same start planned by the direct method too (``Comparison``; needs ``[direct]``).
- :func:`track` -- the landing flown on the 6-DOF model, by the ADRC tracker or as value-function feedback.
- :func:`simulate` -- open-loop 6-DOF flight after an engine failure (``SimResult``).
- :func:`hv_diagram` -- the height-velocity diagram (``HVResult``).
- :func:`sweep` -- a seeded Monte-Carlo sweep of 6-DOF landings (``SweepResult``).

The 3-DOF model: :class:`ModelParams`, :func:`rhs`, :class:`State`, :class:`Control`, :func:`trim_level`,
:func:`trim_autorotation`; the vehicle: :func:`load_vehicle`. Deeper layers: ``autorot.dp`` (the problem and
solvers), ``autorot.ft`` (function trains), ``autorot.planning``, ``autorot.sim6dof``, ``autorot.tracking``,
``autorot.analysis``, ``autorot.io`` (files), ``autorot.plotting`` (figures, needs ``[plot]``).

Examples
--------
>>> import autorot
>>> round(autorot.trim_autorotation(20.0, autorot.ModelParams()).descent_rate, 1)  # at 20 m/s, m/s
10.4
"""

from ._api import compare as compare
from ._api import hv_diagram as hv_diagram
from ._api import load_value as load_value
from ._api import plan as plan
from ._api import simulate as simulate
from ._api import solve as solve
from ._api import sweep as sweep
from ._api import track as track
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
    "compare",
    "hv_diagram",
    "load_value",
    "load_vehicle",
    "plan",
    "rhs",
    "simulate",
    "solve",
    "sweep",
    "track",
    "trim_autorotation",
    "trim_level",
]
