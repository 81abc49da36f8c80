"""A smooth semi-Lagrangian Bellman operator: the mellowmax of the candidate controls' objectives.

The hard Bellman minimum over ~100 candidate controls picks, among near-equal candidates, the one whose value
read off an approximate value function is most in error downwards; a DP adds those picks up over the steps to
the ground. The mellowmax (Asadi & Littman, ICML 2017) at temperature ``lambda`` (cost units),

    mm(q) = q_min - lambda log( (1/K) sum_i exp(-(q_i - q_min) / lambda) ),

lies between the minimum and the mean of the K candidates, is monotone and non-expansive in the sup norm (so
the DP still contracts), weighs near-equal candidates together instead of selecting one, and tends to the
minimum as ``lambda -> 0`` (it exceeds it by at most ``lambda log K``). The candidates are those the control
search of :class:`~autorot.dp.bellman.ControlSearch` evaluates (its coarse grid and zooms, and the incumbent):
the zooms cluster them near the minimum.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .bellman import ControlSearch
from .problem import ControlProblem
from .semilag import PointValues, SemiLagrangian, sl_bellman

__all__ = ["mellowmin", "sl_mellow_bellman"]

FloatArray = NDArray[np.float64]


def mellowmin(q: FloatArray, temperature: float) -> FloatArray:
    """Mellowmax minimum of each row of ``q`` (n, K) at ``temperature`` (0: the plain minimum); ``inf`` entries
    are not candidates (each row needs a finite one).

    >>> q = np.array([[1.0, 1.0], [0.0, 10.0]])
    >>> np.round(mellowmin(q, 1e-9), 6).tolist()  # above the minimum by at most lambda log K
    [1.0, 0.0]
    >>> bool(abs(mellowmin(q, 1e6)[1] - 5.0) < 1e-4)  # large temperature: the mean
    True
    """
    q = np.asarray(q, dtype=float)
    q_min = np.min(q, axis=1)
    if temperature == 0.0:
        return q_min
    if not (np.isfinite(temperature) and temperature > 0.0):
        raise ValueError(f"temperature = {temperature}: must be finite and >= 0")
    finite = np.isfinite(q)
    z = np.exp(-(np.where(finite, q, q_min[:, None]) - q_min[:, None]) / temperature) * finite
    return q_min - temperature * np.log(np.sum(z, axis=1) / np.sum(finite, axis=1))


def sl_mellow_bellman(
    problem: ControlProblem,
    points: FloatArray,
    values: PointValues,
    *,
    temperature: float,
    scheme: SemiLagrangian = SemiLagrangian(),  # noqa: B008 (frozen)
    search: ControlSearch = ControlSearch(),  # noqa: B008 (frozen)
    incumbent: FloatArray | None = None,
) -> tuple[FloatArray, FloatArray, int]:
    """As :func:`autorot.dp.semilag.sl_bellman`, with the value the mellowmax of every candidate the search
    evaluated (:func:`mellowmin`) instead of their minimum; the controls returned are the search's minimisers
    (the greedy policy). Temperature 0 gives ``sl_bellman``'s values."""
    if temperature == 0:
        return sl_bellman(problem, points, values, scheme=scheme, search=search, incumbent=incumbent)
    return sl_bellman(problem, points, values, scheme=scheme, search=search, incumbent=incumbent,
                      combine=lambda q_min, q_all: np.maximum(mellowmin(q_all, temperature), q_min))
