"""Dynamic programming for the autorotation landing problem (spec planner.md §1, §2, §4).

Public API:

- :class:`Problem` -- the stochastic optimal control problem (frozen, validated, with a stable ``digest``);
  :class:`ControlProblem` -- the interface every solver uses (the toys of :mod:`autorot.dp.toys` implement it).
- :class:`TensorGrid` -- a tensor grid, uniform or not (same interface as :class:`autorot.ft.Grid`).
- Markov chain approximation: :func:`transitions` (dt, probabilities, neighbours, cost), :func:`node_geometry`,
  :func:`chain`, with :class:`Transitions` and :class:`NodeGeometry`.
- Bellman operator: :func:`bellman` on a batch of nodes with a ``values_at`` callback, :class:`ControlSearch`,
  greedy policy extraction :func:`greedy_controls`, the fixed-policy operator :func:`apply_policy` on a cached
  :class:`PolicyBatch` (from :func:`bellman` or :func:`policy_for`).
- Full-grid reference: :func:`solve_value_iteration`, :func:`solve_policy_iteration` returning a :class:`Result`
  with a :class:`Status`, per-sweep :class:`IterationRecord` history and :class:`MemoryUse`.
"""

from .bellman import BellmanBatch as BellmanBatch
from .bellman import ControlSearch as ControlSearch
from .bellman import PolicyBatch as PolicyBatch
from .bellman import apply_policy as apply_policy
from .bellman import bellman as bellman
from .bellman import greedy_controls as greedy_controls
from .bellman import policy_for as policy_for
from .fullgrid import IterationRecord as IterationRecord
from .fullgrid import MemoryUse as MemoryUse
from .fullgrid import Result as Result
from .fullgrid import Status as Status
from .fullgrid import solve_policy_iteration as solve_policy_iteration
from .fullgrid import solve_value_iteration as solve_value_iteration
from .grid import TensorGrid as TensorGrid
from .mca import NodeGeometry as NodeGeometry
from .mca import Transitions as Transitions
from .mca import chain as chain
from .mca import node_geometry as node_geometry
from .mca import transitions as transitions
from .problem import ControlProblem as ControlProblem
from .problem import Problem as Problem

__all__ = [
    "BellmanBatch",
    "ControlProblem",
    "ControlSearch",
    "IterationRecord",
    "MemoryUse",
    "NodeGeometry",
    "PolicyBatch",
    "Problem",
    "Result",
    "Status",
    "TensorGrid",
    "Transitions",
    "apply_policy",
    "bellman",
    "chain",
    "greedy_controls",
    "node_geometry",
    "policy_for",
    "solve_policy_iteration",
    "solve_value_iteration",
    "transitions",
]
