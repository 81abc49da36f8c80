"""6-DOF blade-element S-58 simulator with Pitt-Peters inflow (spec tracking_and_sixdof.md part B).

Public API (everything else is internal):

* :func:`run_open_loop` -- power-on trim, engine failure at t = 0, open-loop flight (``autorot sim``);
  returns a :class:`SimResult` (``to_dict()`` for the JSON contract, ``to_csv(path)``).
* :class:`HelicopterModel` / :class:`ModelConfig` -- the model built from a vehicle file.
* :func:`trim_level_flight` / :class:`TrimConfig` / :class:`TrimResult` / :class:`TrimStatus`.
* :class:`Simulator` / :class:`SimConfig` / :class:`TimeHistory` / :class:`SimStatus`,
  controllers :class:`FrozenControls` and :class:`ControlSchedule`, :class:`TouchdownState`.
* State helpers :func:`euler_angles`, :func:`earth_velocity`, :func:`lowest_wheel_height`.
* Named indices :class:`State`, :class:`Control`, :class:`Output`, :class:`Mode`, :class:`StateLayout`.
* :func:`load_naca0012` -- the airfoil table.
"""

from pathlib import Path as _Path

from .. import _jitcache

# modules with compiled functions, or whose constants (IntEnum indices) compiled code bakes in
COMPILED_SOURCES = (
    "airfoil.py", "airframe.py", "blades.py", "dynamics.py", "helicopter.py", "inflow.py", "multibody.py",
    "rigid_body.py", "state.py", "tail_rotor.py", "../_ground_effect.py",
)  # fmt: skip
_jitcache.refresh(_Path(__file__).parent, COMPILED_SOURCES)

from .airfoil import AirfoilTable as AirfoilTable  # noqa: E402
from .airfoil import load_naca0012 as load_naca0012  # noqa: E402
from .helicopter import HelicopterModel as HelicopterModel  # noqa: E402
from .helicopter import ModelConfig as ModelConfig  # noqa: E402
from .run import SimResult as SimResult  # noqa: E402
from .run import initial_state as initial_state  # noqa: E402
from .run import run_open_loop as run_open_loop  # noqa: E402
from .simulator import ControlSchedule as ControlSchedule  # noqa: E402
from .simulator import FrozenControls as FrozenControls  # noqa: E402
from .simulator import SimConfig as SimConfig  # noqa: E402
from .simulator import SimStatus as SimStatus  # noqa: E402
from .simulator import Simulator as Simulator  # noqa: E402
from .simulator import TimeHistory as TimeHistory  # noqa: E402
from .simulator import TouchdownState as TouchdownState  # noqa: E402
from .simulator import earth_velocity as earth_velocity  # noqa: E402
from .simulator import euler_angles as euler_angles  # noqa: E402
from .simulator import lowest_wheel_height as lowest_wheel_height  # noqa: E402
from .state import Control as Control  # noqa: E402
from .state import Mode as Mode  # noqa: E402
from .state import Output as Output  # noqa: E402
from .state import State as State  # noqa: E402
from .state import StateLayout as StateLayout  # noqa: E402
from .trim import TrimConfig as TrimConfig  # noqa: E402
from .trim import TrimResult as TrimResult  # noqa: E402
from .trim import TrimStatus as TrimStatus  # noqa: E402
from .trim import trim_level_flight as trim_level_flight  # noqa: E402

__all__ = [
    "AirfoilTable",
    "ControlSchedule",
    "Control",
    "FrozenControls",
    "HelicopterModel",
    "Mode",
    "ModelConfig",
    "Output",
    "SimConfig",
    "SimResult",
    "SimStatus",
    "Simulator",
    "State",
    "StateLayout",
    "TimeHistory",
    "TouchdownState",
    "TrimConfig",
    "TrimResult",
    "TrimStatus",
    "earth_velocity",
    "euler_angles",
    "initial_state",
    "load_naca0012",
    "lowest_wheel_height",
    "run_open_loop",
    "trim_level_flight",
]
