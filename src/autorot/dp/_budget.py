"""What a solve will cost, estimated before it starts: nodes, peak memory and wall time.

A solve too big for the machine must be refused with one line before it allocates anything (the exact solver's
arrays grow with N^6: the landing grid at N = 40 has 5.2e8 nodes), and a long one must say how long before the
user waits. The estimates are linear models whose constants were measured by ``benchmarks/solve_budget.py``
(peak resident memory of a fresh process above its state after imports, and the history's wall times, at two
grid sizes); they are estimates ("~"), good to a factor of about two, and are to be measured again when an
engine changes.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass

__all__ = [
    "EXACT_BELLMAN_NODES_PER_S",
    "EXACT_BYTES_PER_NODE",
    "EXACT_FIXED_BYTES",
    "EXACT_POLICY_NODES_PER_S",
    "FT_BYTES_PER_BATCH_NODE",
    "FT_FIXED_BYTES",
    "FT_NODES_PER_S",
    "FT_SAMPLES_PER_CORE_ENTRY",
    "SolveEstimate",
    "SolveTooLargeError",
    "available_memory",
    "check_fits",
    "estimate_solve",
    "format_bytes",
    "format_duration",
]

# --- the exact full-grid solver (dp/exact.py, dp/fullgrid.py: solve_sl_policy_iteration) -----------------------
# Peak memory = fixed + per node + the compiled engine's kept steps (dp/_engine.py: the candidates' stencils,
# stencil_bytes each, whole search levels kept while they fit its cache_bytes budget; estimate_solve takes the
# per-node need and the budget). The per-node and fixed shares were measured with the numpy sweeps, before the
# compiled engine. Per node: the node table built at once (multi-indices and points, int64 and float64 x 6: a
# transient peak of 144 B/node measured by tracemalloc at the landing grid's N = 10 and 13, equal to 0.01 %),
# after which 88 B/node stay (points, values, controls, iterate) and the checkpoint's full-rank train and file
# copy come on top: 150 B/node. Fixed: the operators' chunk temporaries (DEFAULT_CHUNK nodes x ~100 control
# candidates), ~110 MB of peak resident memory above the process's at N = 7, 8 and 10
# (benchmarks/solve_budget.py: 107, 109 and 115 MB for 17,500, 34,560 and 112,000 nodes).
EXACT_BYTES_PER_NODE = 150
EXACT_FIXED_BYTES = 110 * 2**20
# Bellman sweep, grid nodes per second, of the compiled engine on two threads, averaged over a solve (its first
# sweep integrates and keeps every step, later ones re-integrate only moved zoom windows): `autorot solve` with
# its defaults (573,300 nodes) made 7 Bellman sweeps in 353 s (85 s the first: 6,700 nodes/s; 23-59 s the
# others) and 120 fixed-policy sweeps, which only read kept steps, in 22 s (3.1e6 nodes/s); the history in the
# file it writes. The numpy sweeps measured 1,300-3,200 nodes/s on one core (benchmarks/solve_budget.py).
EXACT_BELLMAN_NODES_PER_S = 10_000.0
EXACT_POLICY_NODES_PER_S = 3_000_000.0

# --- FT-DP (dp/ftsolve.py: solve_ft) ------------------------------------------------------------------------
# Each iteration crosses the operator's image: its sample nodes are ~FT_SAMPLES_PER_CORE_ENTRY x sum_k r_{k-1}
# n_k r_k (the cores' entries at the cross's ranks, r <= r_max + 2): benchmarks/solve_budget.py measured 1.5 and
# 1.9 at N = 8 and 12, rank 10 (uniform grid), at 900-1,500 nodes/s (the Bellman operator at a node reads the
# train at each candidate step). Memory: the largest sample batch (r^2 n nodes) with the operator's temporaries,
# ~20 kB per node (the slope of the peak resident memory between the same two runs, 35 and 47 MB), the policy
# cache (~120 B per distinct node: PolicyCache.nbytes) and a fixed share (the intercept).
FT_SAMPLES_PER_CORE_ENTRY = 2.0
FT_NODES_PER_S = 1_000.0
FT_BYTES_PER_BATCH_NODE = 20_000
FT_CACHE_BYTES_PER_NODE = 120
FT_FIXED_BYTES = 15 * 2**20
FT_KICK_RANK = 2  # the cross's extra pivots above its rank (autorot.ft.cross, dr_max)


class SolveTooLargeError(ValueError):
    """A solve would need more memory than the machine has free (or than the limit given)."""


@dataclass(frozen=True, kw_only=True)
class SolveEstimate:
    """The expected size and duration of a solve (see the module's constants for how they were measured).

    Attributes
    ----------
    solver : {"exact", "ft"}
    shapes : tuple of tuple of int
        The grid shape of each level.
    nodes : int
        Nodes of the finest level.
    peak_bytes : int
        Expected peak memory, bytes.
    seconds : float
        Expected wall time if every iteration allowed runs (a converged solve stops earlier), s.
    evaluations : int
        Bellman operator evaluations (nodes) in that time.
    """

    solver: str
    shapes: tuple[tuple[int, ...], ...]
    nodes: int
    peak_bytes: int
    seconds: float
    evaluations: int

    def describe(self) -> str:
        """One line: what is solved, the memory and the time, e.g. for stderr before a solve starts."""
        shape = "x".join(map(str, self.shapes[-1]))
        what = "exact DP" if self.solver == "exact" else "FT-DP"
        levels = f"{len(self.shapes)} levels, finest " if len(self.shapes) > 1 else ""
        return (f"{what} on {levels}{self.nodes:,} nodes ({shape}): ~{format_bytes(self.peak_bytes)} of memory, "
                f"up to ~{format_duration(self.seconds)} ({self.evaluations:,} Bellman node evaluations at "
                f"~{_rate(self.solver):,.0f} nodes/s)")  # fmt: skip


def _rate(solver: str) -> float:
    return EXACT_BELLMAN_NODES_PER_S if solver == "exact" else FT_NODES_PER_S


def format_bytes(n: float) -> str:
    """``1.5 GB``-style (powers of 1024, as free memory is reported)."""
    for unit, size in (("TB", 2**40), ("GB", 2**30), ("MB", 2**20), ("kB", 2**10)):
        if n >= size:
            return f"{n / size:.3g} {unit}"
    return f"{int(n)} B"


def format_duration(s: float) -> str:
    """``40 s``, ``12 min``, ``3.5 h``, ``20 days``-style."""
    if s < 90:
        return f"{max(s, 1):.0f} s"
    if s < 5400:
        return f"{s / 60:.0f} min"
    if s < 2 * 86400:
        return f"{s / 3600:.2g} h"
    return f"{s / 86400:.3g} days"


def _cross_ranks(shape: Sequence[int], r: int) -> list[int]:
    """Bond ranks of a rank-``r`` train on ``shape``: ``r`` capped by the full ranks, 1 at the ends."""
    inner = [min(r, math.prod(shape[: k + 1]), math.prod(shape[k + 1 :])) for k in range(len(shape) - 1)]
    return [1, *inner, 1]


def estimate_solve(
    shapes: Sequence[Sequence[int]],
    *,
    solver: str,
    r_max: int,
    iterations_per_level: int,
    policy_sweeps: int,
    double: bool = False,
    kept_bytes_per_node: float = 0.0,
    cache_bytes: int = 0,
) -> SolveEstimate:
    """The estimate for a multilevel solve on grids of ``shapes`` (coarse to fine), at most
    ``iterations_per_level`` iterations per level (the exact solver's: Bellman sweeps, each followed by up to
    ``policy_sweeps`` fixed-policy sweeps). ``double``: FT-DP's double estimator (twice the work).
    ``kept_bytes_per_node``, ``cache_bytes``: the exact engine's kept steps, bytes a node if all are kept, and
    its budget for them (the estimate counts ``min(cache_bytes, kept_bytes_per_node x nodes)``).

    >>> e = estimate_solve([(13, 10, 10, 9, 7, 7)], solver="exact", r_max=120, iterations_per_level=12,
    ...                    policy_sweeps=20)
    >>> e.nodes, e.evaluations
    (573300, 6879600)
    """
    if solver not in ("exact", "ft"):
        raise ValueError(f"solver = {solver!r}: expected 'exact' or 'ft'")
    shapes = tuple(tuple(int(n) for n in s) for s in shapes)
    if not shapes:
        raise ValueError("no levels to estimate")
    sizes = [math.prod(s) for s in shapes]
    if solver == "exact":
        kept = min(cache_bytes, kept_bytes_per_node * max(sizes))
        peak = EXACT_FIXED_BYTES + EXACT_BYTES_PER_NODE * max(sizes) + kept
        evaluations = iterations_per_level * sum(sizes)
        seconds = evaluations / EXACT_BELLMAN_NODES_PER_S
        seconds += iterations_per_level * policy_sweeps * sum(sizes) / EXACT_POLICY_NODES_PER_S
    else:
        per_iteration, batch = [], 0
        for s in shapes:
            r = _cross_ranks(s, r_max + FT_KICK_RANK)
            per_iteration.append(FT_SAMPLES_PER_CORE_ENTRY * sum(r[k] * s[k] * r[k + 1] for k in range(len(s))))
            batch = max(batch, max(r[k] * s[k] * r[k + 1] for k in range(len(s))))
        factor = 2 if double else 1
        evaluations = int(factor * iterations_per_level * sum(per_iteration))
        seconds = evaluations / FT_NODES_PER_S
        cached = min(evaluations, max(sizes))
        peak = FT_FIXED_BYTES + FT_BYTES_PER_BATCH_NODE * batch + factor * FT_CACHE_BYTES_PER_NODE * cached
    return SolveEstimate(solver=solver, shapes=shapes, nodes=max(sizes), peak_bytes=int(peak), seconds=seconds,
                         evaluations=int(evaluations))  # fmt: skip


def available_memory() -> int | None:
    """Memory the system can give a new allocation now, bytes (Linux ``MemAvailable``; elsewhere the free
    physical pages); None if the system does not say."""
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return int(os.sysconf("SC_AVPHYS_PAGES")) * int(os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):
        return None


def check_fits(estimate: SolveEstimate, max_memory: int | None = None) -> None:
    """Raise :class:`SolveTooLargeError` (one line: nodes, bytes, the limit and what to do) when the estimate's
    peak memory exceeds ``max_memory`` bytes or, without it, the memory available now."""
    limit, source = max_memory, "the limit given"
    if limit is None:
        limit, source = available_memory(), "free on this machine"
    if limit is None or estimate.peak_bytes <= limit:
        return
    what = "exact DP" if estimate.solver == "exact" else "FT-DP"
    hint = ("fewer levels (nodes grow with N^6), or --solver ft" if estimate.solver == "exact"
            else "fewer levels or a lower --max-rank")  # fmt: skip
    raise SolveTooLargeError(f"{what} on {estimate.nodes:,} nodes ({'x'.join(map(str, estimate.shapes[-1]))}) "
                             f"needs ~{format_bytes(estimate.peak_bytes)}, more than the {format_bytes(limit)} "
                             f"{source}: use {hint}")  # fmt: skip
