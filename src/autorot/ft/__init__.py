"""Function trains: tensor trains of grid values with the multilinear hat basis (numpy only).

Public API: :class:`Grid` (tensor grid on a box), :class:`FunctionTrain` (the function), :func:`cross`
(rank-capped TT-cross of a black box on grid indices) with :class:`CrossResult`, :class:`CrossStatus` and
:class:`CrossPivots`, and :class:`FTFileError` for unreadable files. See planner.md §3.
"""

from ._cross import CrossPivots as CrossPivots
from ._cross import CrossResult as CrossResult
from ._cross import CrossStatus as CrossStatus
from ._cross import cross as cross
from ._grid import Grid as Grid
from ._grid import Stencil as Stencil
from ._io import FTFileError as FTFileError
from ._train import FunctionTrain as FunctionTrain

__all__ = [
    "CrossPivots",
    "CrossResult",
    "CrossStatus",
    "FTFileError",
    "FunctionTrain",
    "Grid",
    "Stencil",
    "cross",
]
