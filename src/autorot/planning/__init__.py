"""Trajectory generation from a value function: rollout, smoothing, the trajectory type (planner.md sec. 5)."""

from .rollout import Rollout as Rollout
from .rollout import Termination as Termination
from .rollout import rollout as rollout
from .smoothing import SmoothReference as SmoothReference
from .smoothing import smooth_reference as smooth_reference
from .trajectory import Trajectory as Trajectory
from .trajectory import trajectory_from_rollout as trajectory_from_rollout
