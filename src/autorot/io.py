"""Files: value functions (versioned, atomic, checked against the problem), checkpointed solves, trajectories.

A value-function file is an ``.npz`` (``allow_pickle=False``) holding the function train (``ft_*`` keys), the
format version, the problem's sha256 digest, the solver settings, the status and the per-iteration history.
Loading a file made for another problem, or a corrupt or truncated file, raises :class:`ValueFileError` with
one line naming the file. Every write goes to a temporary file in the same folder and is renamed into place.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import os
import zipfile
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from ._files import atomic_path
from .dp._budget import SolveEstimate, available_memory, check_fits, estimate_solve
from .dp._engine import DEFAULT_ENGINE_CACHE_BYTES, level_bytes
from .dp.bellman import ControlSearch
from .dp.exact import solve_exact
from .dp.ftsolve import FTIteration, FTResult, FTSettings, FTStatus, solve_ft
from .dp.problem import Problem
from .dp.semilag import SemiLagrangian
from .dp.transform import TransformedValue, ValueTransform
from .ft import FunctionTrain, Grid
from .planning.policy import ValuePolicy

__all__ = [
    "EXACT_SPEC",
    "FLARE_SPEC",
    "GRID_KINDS",
    "VALUE_FORMAT",
    "SolveSpec",
    "ValueFamily",
    "ValueFile",
    "ValueFileError",
    "family_member_problem",
    "default_cache_dir",
    "default_value",
    "load_value",
    "save_value",
    "solve_budget",
    "solve_to_file",
    "write_text_atomic",
]

GRID_KINDS = ("uniform", "landing", "aim", "aim-limits", "flare", "flare-band")  # the node layouts of problem_grid
# "flare-band": the heights (m) between which each height cell of the landing grid gets a node at its middle
FLARE_BAND_M = (3.0, 31.0)
VALUE_FORMAT = "autorot-value/2"  # 2: the solve spec records the scheme, the transform and the grid
MAX_LEVEL_NODES = 10_000  # nodes per dimension of a level, at most (a 6-D grid beyond is no solve's)


class ValueFileError(ValueError):
    """A value-function file is unreadable, truncated, of another format, or made for another problem."""


def write_text_atomic(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` to ``path`` via a temporary file in the same folder and a rename."""
    with atomic_path(path) as tmp, open(tmp, "w", encoding="utf-8") as fh:
        fh.write(text)
    return Path(path)


def default_cache_dir() -> Path:
    """``$XDG_CACHE_HOME/autorot`` (default ``~/.cache/autorot``)."""
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "autorot"


@dataclass(frozen=True, kw_only=True)
class SolveSpec:
    """How a value function is solved, and so how it is to be read.

    Parameters
    ----------
    levels : tuple of int
        Nodes per dimension of each one-way multigrid level.
    r_max, method, tol, iterations_per_level, policy_sweeps
        The FT solver's settings (:class:`autorot.dp.ftsolve.FTSettings`, :func:`solve_ft`).
    scheme : {"semi_lagrangian", "mca"}
        The discretisation of the dynamics: semi-Lagrangian steps of ``dt`` s (:mod:`autorot.dp.semilag`, the
        default) or the paper's Markov chain approximation.
    dt : float
        The semi-Lagrangian step aloft, s.
    transform : {"log", "identity"}
        What the train holds (:mod:`autorot.dp.transform`): ``log(1 + v / transform_scale)`` or v.
    transform_scale : float
        The value scale of the log transform.
    z_power : float
        Node clustering towards the ground: ``z_k = z_min (1 - k / (N - 1))^z_power`` (1: uniform).
    incremental : bool
        Cross the update ``T v - v`` rather than ``T v`` (:class:`~autorot.dp.ftsolve.FTSettings`).
    estimator : {"single", "double"}
        The Bellman minimum on one train, or chosen on one and priced on a second
        (:class:`~autorot.dp.ftsolve.FTSettings`; semi-Lagrangian only).
    grid : {"uniform", "landing", "flare"}
        The nodes of each level (:func:`problem_grid`): ``levels`` nodes per dimension, or the landing grid
        with ``levels`` heights and fewer nodes elsewhere, among them the safe-landing limits, or the flare
        grid: the landing grid with more nodes where the touchdown is decided.
    solver : {"ft", "exact"}
        FT-DP (:func:`~autorot.dp.ftsolve.solve_ft`), or the exact full-grid iteration compressed to ``r_max``
        at the end (:func:`~autorot.dp.exact.solve_exact`; semi-Lagrangian, policy iteration, single
        estimator). For ``"exact"``, ``iterations_per_level`` counts Bellman sweeps, each followed by up to
        ``policy_sweeps`` fixed-policy sweeps.
    """

    levels: tuple[int, ...] = (12,)
    r_max: int = 10
    method: str = "policy_iteration"
    tol: float = 1e-3
    iterations_per_level: int = 60
    policy_sweeps: int = 4
    scheme: str = "semi_lagrangian"
    dt: float = 0.5
    incremental: bool = True
    transform: str = "log"
    transform_scale: float = 100.0
    z_power: float = 2.0
    estimator: str = "single"
    grid: str = "uniform"
    solver: str = "ft"

    def __post_init__(self) -> None:
        if not self.levels or any((not isinstance(n, int)) or not 3 <= n <= MAX_LEVEL_NODES for n in self.levels):
            raise ValueError(f"levels = {self.levels}: need integers in [3, {MAX_LEVEL_NODES}] (nodes per dimension)")
        if list(self.levels) != sorted(self.levels):
            raise ValueError(f"levels = {self.levels}: must increase (one-way multigrid, coarse to fine)")
        if not (isinstance(self.r_max, int) and 1 <= self.r_max <= 200):
            raise ValueError(f"max rank = {self.r_max}: must be an integer in [1, 200]")
        if isinstance(self.iterations_per_level, bool) or not (isinstance(self.iterations_per_level, int)
                                                               and self.iterations_per_level >= 1):  # fmt: skip
            raise ValueError(f"iterations = {self.iterations_per_level}: must be an integer >= 1 (per level)")
        if isinstance(self.policy_sweeps, bool) or not (isinstance(self.policy_sweeps, int)
                                                        and self.policy_sweeps >= 0):  # fmt: skip
            raise ValueError(f"policy sweeps = {self.policy_sweeps}: must be an integer >= 0")
        if self.method not in ("value_iteration", "policy_iteration"):
            raise ValueError(f"method = {self.method!r}: expected 'value_iteration' or 'policy_iteration'")
        if not (0.0 < self.tol < 1.0):
            raise ValueError(f"tol = {self.tol}: must be in (0, 1)")
        if self.scheme not in ("semi_lagrangian", "mca"):
            raise ValueError(f"scheme = {self.scheme!r}: expected 'semi_lagrangian' or 'mca'")
        if not (isinstance(self.z_power, int | float) and 1.0 <= self.z_power <= 4.0):
            raise ValueError(f"z_power = {self.z_power}: must be in [1, 4]")
        if self.grid not in GRID_KINDS:
            raise ValueError(f"grid = {self.grid!r}: expected one of {', '.join(GRID_KINDS)}")
        if self.solver not in ("ft", "exact"):
            raise ValueError(f"solver = {self.solver!r}: expected 'ft' or 'exact'")
        if self.solver == "exact" and (self.scheme != "semi_lagrangian" or self.method != "policy_iteration"
                                       or self.estimator != "single"):  # fmt: skip
            raise ValueError(f"solver = 'exact' needs scheme 'semi_lagrangian', method 'policy_iteration' and "
                             f"estimator 'single' (got {self.scheme!r}, {self.method!r}, {self.estimator!r})")
        self.value_transform()  # validates transform and its scale
        self.semi_lagrangian()  # validates dt
        self.settings()  # validates the estimator with the scheme

    def level_grid(self, problem: Problem, n: int) -> Grid:
        """The grid of the level with ``n`` (height) nodes."""
        return problem_grid(problem, n, self.z_power, self.grid)

    def estimate(self, problem: Problem, cache_bytes: int = 0) -> SolveEstimate:
        """The expected nodes, peak memory and time of this solve (:func:`autorot.dp._budget.estimate_solve`),
        with ``cache_bytes`` for the exact engine's kept steps (0: the memory it needs without them)."""
        shapes = [self.level_grid(problem, n).shape for n in self.levels]
        return estimate_solve(shapes, solver=self.solver, r_max=self.r_max,
                              iterations_per_level=self.iterations_per_level, policy_sweeps=self.policy_sweeps,
                              double=self.estimator == "double", kept_bytes_per_node=_kept_bytes_per_node(problem),
                              cache_bytes=cache_bytes)  # fmt: skip

    def semi_lagrangian(self) -> SemiLagrangian | None:
        return SemiLagrangian(dt=self.dt, dt_min=min(0.05, self.dt)) if self.scheme == "semi_lagrangian" else None

    def value_transform(self) -> ValueTransform:
        return ValueTransform(kind=self.transform, scale=self.transform_scale)  # type: ignore[arg-type]

    def settings(self) -> FTSettings:
        return FTSettings(r_max=self.r_max, policy_sweeps=self.policy_sweeps, scheme=self.semi_lagrangian(),
                          transform=self.value_transform(), incremental=self.incremental,
                          estimator=self.estimator)  # fmt: skip


def _kept_bytes_per_node(problem: Problem) -> float:
    """Bytes a node of the exact engine's kept steps when every search level is kept (dp/_engine.py, double)."""
    return float(sum(level_bytes(ControlSearch(), np.asarray(problem.control_lower).size, "double")))


def solve_budget(problem: Problem, spec: SolveSpec, max_memory: int | None = None) -> tuple[SolveEstimate, int]:
    """The estimate of a solve and the exact engine's budget for kept steps, or one
    :class:`~autorot.dp._budget.SolveTooLargeError` line when even its arrays do not fit ``max_memory`` bytes
    (default: the memory available now). The engine keeps steps in what is left, up to
    ``DEFAULT_ENGINE_CACHE_BYTES`` (fewer kept steps: slower sweeps, not a failure)."""
    base = spec.estimate(problem)
    check_fits(base, max_memory)
    if spec.solver != "exact":
        return base, 0
    limit = max_memory if max_memory is not None else available_memory()
    cache = DEFAULT_ENGINE_CACHE_BYTES if limit is None else max(0, min(DEFAULT_ENGINE_CACHE_BYTES,
                                                                        limit - base.peak_bytes))  # fmt: skip
    return spec.estimate(problem, cache_bytes=cache), cache


# The recipe of the packaged value function and of `autorot solve`'s defaults (README, "The packaged value
# function and its plans"): the exact full-grid iteration on the landing grid at N = 13 (573,300 nodes; 7 Bellman
# sweeps, each followed by up to 20 fixed-policy sweeps: 375 s of sweeps, docs/dp.md), compressed by TT-SVD to rank
# 120. The rank was chosen on a first scan (teneva's SVD of the same solution: r 20 / 40 / 80 / 120 landed
# 0 / 3 / 4 / 7 of the 8 paper starts); with FunctionTrain.from_full, r 100 / 120 / 140 / 160 / 200 land
# 5 / 5 / 7 / 5 / 6 and the exact value 6: the plans sit on the limits, and the truncation decides cases.
# SolveSpec()'s own defaults stay FT-DP's.
EXACT_SPEC = SolveSpec(solver="exact", grid="landing", levels=(13,), r_max=120, tol=1e-3, iterations_per_level=12,
                       policy_sweeps=20)  # fmt: skip
# the flare grid (3.0 M nodes at N = 20, from N = 13) for the compiled engine (benchmarks/studies/flare_value.py);
# its fixed-policy sweeps only read kept steps, so many are cheap
FLARE_SPEC = SolveSpec(solver="exact", grid="flare", levels=(13, 20), r_max=200, tol=1e-3, iterations_per_level=12,
                       policy_sweeps=60)  # fmt: skip


@dataclass(frozen=True, kw_only=True)
class ValueFile:
    """A value function as stored: the train, the problem digest, the solve spec, status, level and history."""

    value: FunctionTrain
    problem_digest: str
    spec: SolveSpec
    status: str
    level: int
    history: tuple[FTIteration, ...]
    complete: bool

    def values(self) -> TransformedValue:
        """The value function v (the train read through the spec's transform)."""
        return TransformedValue(self.value, self.spec.value_transform())

    def policy(self, problem: Problem) -> ValuePolicy:
        """The greedy policy of this value function for ``problem`` (the scheme it was solved with)."""
        return ValuePolicy(problem, self.values(), scheme=self.spec.semi_lagrangian())


# nodes per dimension of a "landing" grid relative to the heights' N (the 13-10-10-9-7-7 grid at N = 13)
LANDING_GRID_SHARE = (1.0, 10 / 13, 10 / 13, 9 / 13, 7 / 13, 7 / 13)
# ... of an "aim-limits" grid (13 x 12 x 11 x 11 x 7 x 7 = 924,924 nodes at N = 13)
AIM_LIMITS_GRID_SHARE = (1.0, 12 / 13, 11 / 13, 11 / 13, 7 / 13, 7 / 13)
# ... of a "flare" grid (20 -> 20 x 13 x 13 x 11 x 9 x 9 = 3,011,580 nodes)
FLARE_GRID_SHARE = (1.0, 13 / 20, 13 / 20, 11 / 20, 9 / 20, 9 / 20)


def problem_grid(problem: Problem, n: int, z_power: float = 1.0, kind: str = "uniform") -> Grid:
    """The grid of one multigrid level on the problem's (normalised) box.

    The heights are clustered towards the ground by ``z_k = z_min (1 - k / (n - 1))^z_power``. ``kind``:

    - ``"uniform"``: ``n`` nodes in every dimension, uniform in all but the height;
    - ``"landing"`` (planner.md sec. 7, "resolution where it matters"): ``round(n * LANDING_GRID_SHARE[k])``
      nodes in dimension k, among them the safe-landing limits (v_z = 0 and its limit, v_x = 0 and +-its limit,
      theta = +-its limit, q = 0 and +-its limit, the nominal rotor speed), the rest filling the widest gaps
      (:func:`nodes_with_breakpoints`), and never fewer nodes than those. At n = 13 it is planner.md sec. 7's
      573,300-node grid shape.
    - ``"aim"``: the landing grid's shape with the landing aim among the nodes instead of the limits (v_z = 0 and
      its aim, v_x = 0 and +-its aim, theta = +-its aim, q = 0 and +-its aim, the nominal rotor speed): the
      ``"exceedance"`` touchdown cost bends at the aim and is linear beyond it, so multilinear interpolation
      holds it exactly where the landing grid puts an artificial bend at each limit node, which draws the
      greedy touchdowns onto the limits (docs/dp.md, "Nodes at the aim").
    - ``"aim-limits"``: ``round(n * AIM_LIMITS_GRID_SHARE[k])`` nodes, among them the aim's values and the
      limits (but q's): the two bends of the exceedance cost when it rises faster past the limits
      (``Problem.beyond_limit_slope``); 924,924 nodes at n = 13 (13 x 12 x 11 x 11 x 7 x 7).
    - ``"flare"``: ``round(n * FLARE_GRID_SHARE[k])`` nodes, the landing grid's breakpoints and more where the
      touchdown is decided (:func:`_flare_breakpoints`: v_x 1.5 and 4.5 m/s, v_z 1 and 3 m/s, theta 0 and
      +-6 deg, q +-5 deg/s, rotor speed 65, 70 and 75 %); at n = 20 (heights clustered as the landing grid's,
      6 of them in the last 10 m) it has 3.0 M nodes.
    - ``"flare-band"``: the landing grid with a height node in the middle of each of its height cells within
      :data:`FLARE_BAND_M` (3-31 m), where the flare is decided, and none added below 3 m, where a finer height
      lets a plan skim the ground (docs/dp.md, "Finer grids"); at n = 13, 17 heights (749,700 nodes).

    Examples
    --------
    >>> import math
    >>> p = Problem()
    >>> g = problem_grid(p, 13, 2.0, "landing")
    >>> g.shape
    (13, 10, 10, 9, 7, 7)
    >>> vx = p.denormalize(np.stack([np.zeros(10), g.nodes[1], *[np.ones(10)] * 4], axis=1))[:, 1]
    >>> [round(float(v), 2) for v in vx]
    [-5.0, -3.0, 0.0, 3.0, 7.5, 12.0, 16.5, 21.0, 25.5, 30.0]
    """
    if kind not in GRID_KINDS:
        raise ValueError(f"grid kind = {kind!r}: expected one of {', '.join(GRID_KINDS)}")
    s = np.linspace(0.0, 1.0, n)
    nodes = [lo + (hi - lo) * s for lo, hi in zip(problem.lower, problem.upper, strict=True)]
    if kind != "uniform":
        scale = problem.normalize(np.ones(6))
        points, share = {"landing": (_landing_breakpoints(problem), LANDING_GRID_SHARE),
                         "aim": (_aim_breakpoints(problem), LANDING_GRID_SHARE),
                         "aim-limits": (_aim_limit_breakpoints(problem), AIM_LIMITS_GRID_SHARE),
                         "flare": (_flare_breakpoints(problem), FLARE_GRID_SHARE),
                         "flare-band": (_landing_breakpoints(problem), LANDING_GRID_SHARE)}[kind]
        for k, pts in points.items():
            lo, hi, inside = problem.lower[k], problem.upper[k], [b * scale[k] for b in pts]
            held = 2 + len({b for b in inside if lo < b < hi})  # a level holds at least the ends and breakpoints
            nodes[k] = nodes_with_breakpoints(lo, hi, inside, max(held, round(n * share[k])))
    nodes[0] = problem.lower[0] * (1.0 - s) ** z_power  # the ground (z = 0) is the upper end
    nodes[0][-1] = 0.0
    if kind == "flare-band":
        nodes[0] = _with_band_heights(nodes[0], scale[0])  # a kind other than "uniform": scale is set above
    return Grid(nodes=nodes)


def _with_band_heights(z: np.ndarray, scale: float) -> np.ndarray:
    """The height nodes ``z`` (normalised, increasing to the ground at 0) with the middle of each cell whose ends
    lie within :data:`FLARE_BAND_M` (heights ``-z / scale``, m) added."""
    lo, hi = FLARE_BAND_M
    height = -z / scale
    mids = [0.5 * (a + b) for a, b, ha, hb in zip(z[:-1], z[1:], height[:-1], height[1:], strict=True)
            if ha <= hi and hb >= lo]  # fmt: skip
    return np.sort(np.concatenate([z, mids]))


def _landing_breakpoints(problem: Problem) -> dict[int, tuple[float, ...]]:
    """SI values each landing-grid dimension must hold as nodes (where they lie inside the box)."""
    limits = (problem.landing_vz_max, problem.landing_vx_max, problem.landing_theta_max, problem.landing_q_max)
    return _touchdown_breakpoints(problem, limits)


def _aim_breakpoints(problem: Problem) -> dict[int, tuple[float, ...]]:
    """SI values an aim-grid dimension must hold as nodes: where the exceedance touchdown cost bends."""
    return _touchdown_breakpoints(problem, problem.landing_aim)


def _touchdown_breakpoints(problem: Problem, bounds: Sequence[float]) -> dict[int, tuple[float, ...]]:
    """Nodes at a touchdown's bounds ``(v_z, |v_x|, |theta|, |q|)`` (the limits or the aim): v_z = 0 and its
    bound, v_x and q at 0 and +-theirs, theta at +-its, and the nominal rotor speed."""
    vz, vx, th, q = bounds
    return {1: (-vx, 0.0, vx), 2: (0.0, vz), 3: (-th, th), 4: (-q, 0.0, q),
            5: (problem.model.vehicle.rotor_speed_nominal,)}  # fmt: skip


def _aim_limit_breakpoints(problem: Problem) -> dict[int, tuple[float, ...]]:
    """The aim's and the limits' values: both bends of the exceedance cost with a ``beyond_limit_slope`` (but the
    pitch rate's limit, which the plans stay well inside: its seven nodes keep +-18 deg/s instead)."""
    aim, lim = _aim_breakpoints(problem), _landing_breakpoints(problem)
    return {k: tuple(sorted({*aim[k], *lim[k]})) if k != 4 else aim[k] for k in aim}


def _flare_breakpoints(problem: Problem) -> dict[int, tuple[float, ...]]:
    """The landing grid's breakpoints and more where the touchdown is decided (SI values)."""
    land = _landing_breakpoints(problem)
    deg, nominal = np.pi / 180.0, problem.model.vehicle.rotor_speed_nominal
    extra = {1: (1.5, 4.5), 2: (1.0, 3.0), 3: (-6.0 * deg, 0.0, 6.0 * deg), 4: (-5.0 * deg, 5.0 * deg),
             5: (0.65 * nominal, 0.70 * nominal, 0.75 * nominal)}  # fmt: skip
    return {k: tuple(sorted({*land[k], *extra[k]})) for k in land}


def nodes_with_breakpoints(lo: float, hi: float, breakpoints: Sequence[float], n: int) -> np.ndarray:
    """``n`` increasing nodes on [lo, hi]: the ends, every breakpoint strictly inside, and the others spread
    evenly inside the gaps between them, each next node to the gap whose spacing is then the widest (the first
    of equal ones; deterministic).

    >>> nodes_with_breakpoints(0.0, 8.0, [1.0], 5).tolist()
    [0.0, 1.0, 3.3333333333333335, 5.666666666666667, 8.0]
    """
    pts = sorted({float(lo), float(hi), *(float(b) for b in breakpoints if lo < b < hi)})
    if len(pts) > n:
        raise ValueError(f"{n} nodes cannot hold the {len(pts)} ends and breakpoints {pts}")
    gaps = np.diff(pts)
    extra = np.zeros(gaps.size, dtype=int)
    for _ in range(n - len(pts)):
        extra[int(np.argmax(gaps / (extra + 1)))] += 1
    out = [pts[0]]
    for a, b, k in zip(pts[:-1], pts[1:], extra, strict=True):
        out.extend(a + (b - a) * np.arange(1, k + 2) / (k + 1))
    return np.array(out)


def save_value(path: str | os.PathLike, vf: ValueFile) -> Path:
    """Write a value file atomically."""
    path = Path(path)
    arrays = dict(vf.value.to_arrays())
    meta = {
        "format": VALUE_FORMAT,
        "problem_digest": vf.problem_digest,
        "spec": asdict(vf.spec),
        "status": vf.status,
        "level": vf.level,
        "complete": vf.complete,
        "history": [asdict(h) for h in vf.history],
    }
    arrays["meta_json"] = np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)
    with atomic_path(path, ".npz") as tmp, open(tmp, "wb") as fh:
        np.savez(fh, **arrays)
    return path


def load_value(path: str | os.PathLike, problem: Problem | None = None) -> ValueFile:
    """Read a value file; with ``problem``, reject a file made for another problem (digest mismatch)."""
    path = Path(path)
    if path.is_dir():
        raise ValueFileError(f"value file {path} is a folder, not a value file")
    if not path.is_file():
        raise FileNotFoundError(f"value file {path} does not exist")
    if not zipfile.is_zipfile(path):
        raise ValueFileError(f"value file {path} is corrupt or truncated, or not a value file: not an npz archive "
                             "(`autorot solve` writes them)")  # fmt: skip
    try:
        with open(path, "rb") as fh, np.load(fh, allow_pickle=False) as z:  # our handle: closed on any error
            arrays = {k: z[k] for k in z.files}
        meta = json.loads(arrays.pop("meta_json").tobytes().decode())
        value = FunctionTrain.from_arrays(arrays)
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile, json.JSONDecodeError, UnicodeDecodeError) as e:
        raise ValueFileError(f"value file {path} is corrupt or truncated ({type(e).__name__}: {e})") from None
    if meta.get("format") != VALUE_FORMAT:
        raise ValueFileError(f"value file {path}: format {meta.get('format')!r}, expected {VALUE_FORMAT!r}")
    if problem is not None and meta["problem_digest"] != problem.digest:
        raise ValueFileError(
            f"value file {path} was solved for another problem (digest {meta['problem_digest'][:12]}, "
            f"this problem {problem.digest[:12]}): solve again or pass the matching file"
        )
    spec = SolveSpec(**{k: tuple(v) if k == "levels" else v for k, v in meta["spec"].items()})
    history = tuple(FTIteration(**{**h, "ranks": tuple(h["ranks"])}) for h in meta["history"])
    return ValueFile(value=value, problem_digest=meta["problem_digest"], spec=spec, status=meta["status"],
                     level=int(meta["level"]), history=history, complete=bool(meta["complete"]))  # fmt: skip


PACKAGED_VALUE = Path(__file__).parent / "data" / "value-s58.npz"


# ------------------------------------------------------------------------------------------------ families
#: The packaged value functions of the default problem at other steady along-track winds (m/s, tailwind
#: positive) and gross masses (fraction of the vehicle's): with the packaged file they are the members of
#: :meth:`ValueFamily.packaged` (benchmarks/studies/wind_family.py solves them, EXACT_SPEC each).
FAMILY_WINDS = (-5.0, 0.0, 5.0)
FAMILY_MASS_FACTORS = (0.9, 1.0, 1.1)


def family_member_path(wind_x: float, mass_factor: float = 1.0) -> Path:
    """Where the packaged family member of ``(wind_x, mass_factor)`` lives (the packaged file at (0, 1))."""
    if wind_x == 0.0 and mass_factor == 1.0:
        return PACKAGED_VALUE
    mass = "" if mass_factor == 1.0 else f"-mass{mass_factor:.2f}"
    wind = "" if wind_x == 0.0 else f"-wind{wind_x:+g}"
    return PACKAGED_VALUE.with_name(f"value-s58{wind}{mass}.npz")


def family_member_problem(wind_x: float = 0.0, mass_factor: float = 1.0, problem: Problem | None = None) -> Problem:
    """``problem`` (default ``Problem()``) with the model's steady along-track wind ``wind_x`` (m/s) and its
    vehicle's gross mass scaled by ``mass_factor``: the problem of one member of a :class:`ValueFamily`."""
    base = Problem() if problem is None else problem
    if isinstance(mass_factor, bool) or not (isinstance(mass_factor, int | float) and 0.5 <= mass_factor <= 1.5):
        raise ValueError(f"mass factor = {mass_factor!r}: must be a number in [0.5, 1.5] (gross mass / the "
                         "vehicle's)")  # fmt: skip
    vehicle = base.model.vehicle
    if mass_factor != 1.0:
        vehicle = dataclasses.replace(vehicle, mass=vehicle.mass * float(mass_factor))
    return dataclasses.replace(base, model=dataclasses.replace(base.model, vehicle=vehicle, wind_x=wind_x))


@dataclass(frozen=True)
class ValueFamily:
    """Value functions of one problem at a grid of steady along-track winds and gross masses, read at any wind
    and mass between them: the members' stored trains (same grid, same transform) are blended multilinearly in
    (wind, mass) and read through the transform, and the greedy policy is that of the problem with that wind
    and mass (its dynamics, its touchdown limits, which stay ground-relative).

    ``members[(wind_x, mass_factor)]`` for every pair of ``winds`` x ``mass_factors`` (each sorted); a wind or
    mass outside them is refused (one line), never extrapolated.
    """

    base: Problem
    winds: tuple[float, ...]
    mass_factors: tuple[float, ...]
    members: dict[tuple[float, float], ValueFile]

    @classmethod
    def load(cls, paths: dict[tuple[float, float], str | os.PathLike], base: Problem | None = None) -> ValueFamily:
        """Read the members (each checked against its problem's digest) from ``{(wind_x, mass_factor): path}``."""
        base = Problem() if base is None else base
        members = {(float(w), float(m)): load_value(path, family_member_problem(w, m, base))
                   for (w, m), path in paths.items()}  # fmt: skip
        winds = tuple(sorted({w for w, _ in members}))
        masses = tuple(sorted({m for _, m in members}))
        missing = [(w, m) for w in winds for m in masses if (w, m) not in members]
        if missing:
            raise ValueFileError(f"value family: no member at (wind, mass factor) {missing[0]}; a family needs "
                                 "every pair of its winds and masses")  # fmt: skip
        first = next(iter(members.values()))
        for key, vf in members.items():
            if vf.value.grid != first.value.grid or vf.spec.value_transform() != first.spec.value_transform():
                raise ValueFileError(f"value family: the member at {key} has another grid or transform")
        return cls(base=base, winds=winds, mass_factors=masses, members=members)

    @classmethod
    def packaged(cls, base: Problem | None = None) -> ValueFamily:
        """The family shipped with the package: :data:`FAMILY_WINDS` x :data:`FAMILY_MASS_FACTORS` of the default
        problem (a ``base`` problem of another vehicle or cost is refused: its members were not solved)."""
        return cls.load({(w, m): family_member_path(w, m) for w in FAMILY_WINDS for m in FAMILY_MASS_FACTORS}, base)

    def _weights(self, name: str, value: float, nodes: tuple[float, ...], unit: str) -> list[tuple[float, float]]:
        if isinstance(value, bool) or not (isinstance(value, int | float) and nodes[0] <= value <= nodes[-1]):
            raise ValueError(f"{name} = {value!r}{unit}: the value functions cover [{nodes[0]:g}, {nodes[-1]:g}]"
                             f"{unit} (members at {', '.join(f'{n:g}' for n in nodes)})")  # fmt: skip
        if len(nodes) == 1:
            return [(nodes[0], 1.0)]
        k = min(int(np.searchsorted(nodes, value, side="right")) - 1, len(nodes) - 2)
        t = (float(value) - nodes[k]) / (nodes[k + 1] - nodes[k])
        return [(nodes[k], 1.0 - t), (nodes[k + 1], t)]

    def problem(self, wind_x: float = 0.0, mass_factor: float = 1.0) -> Problem:
        """The problem at ``wind_x`` (m/s) and ``mass_factor``, checked against what the family covers."""
        self._weights("wind_x", wind_x, self.winds, " m/s")
        self._weights("mass factor", mass_factor, self.mass_factors, "")
        return family_member_problem(wind_x, mass_factor, self.base)

    def values(self, wind_x: float = 0.0, mass_factor: float = 1.0) -> TransformedValue:
        """The blended value function at ``(wind_x, mass_factor)``: a member's own at its node."""
        terms = [(self.members[(w, m)].value, a * b)
                 for w, a in self._weights("wind_x", wind_x, self.winds, " m/s")
                 for m, b in self._weights("mass factor", mass_factor, self.mass_factors, "") if a * b > 0.0]
        train = terms[0][0] if len(terms) == 1 else functools.reduce(
            lambda acc, tw: acc + tw[0] * tw[1], terms[1:], terms[0][0] * terms[0][1])  # fmt: skip
        spec = next(iter(self.members.values())).spec
        return TransformedValue(train, spec.value_transform())

    def policy(self, wind_x: float = 0.0, mass_factor: float = 1.0) -> ValuePolicy:
        """The greedy policy at ``(wind_x, mass_factor)``: the blended value, the problem's dynamics there."""
        spec = next(iter(self.members.values())).spec
        return ValuePolicy(self.problem(wind_x, mass_factor), self.values(wind_x, mass_factor),
                           scheme=spec.semi_lagrangian())  # fmt: skip


def default_value(
    problem: Problem,
    *,
    progress: Callable[[str], None] | None = None,
    packaged: Path = PACKAGED_VALUE,
    spec: SolveSpec | None = None,
) -> ValueFile:
    """The value function of ``problem`` without a file name: the user's cache, the one shipped with the
    package (``autorot solve`` output, checked against the problem's digest), or a fresh solve into the cache.

    ``progress`` receives one-line messages (what is used, why a file is not, each solve iteration); ``spec``
    is the solve's (default :data:`EXACT_SPEC`, the packaged file's).
    """
    say = progress or (lambda _msg: None)
    cached = default_cache_dir() / f"value-{problem.digest[:16]}.npz"
    if cached.is_file():
        return load_value(cached, problem)
    if packaged.is_file():
        try:
            return load_value(packaged, problem)
        except ValueFileError as e:
            say(f"autorot: the packaged value function does not fit this problem ({e}); solving a new one")
    spec = spec or EXACT_SPEC
    say(f"autorot: no value function for this problem yet; solving it once (levels "
        f"{','.join(map(str, spec.levels))}, rank <= {spec.r_max}) into {cached}")  # fmt: skip
    say(f"autorot: {solve_budget(problem, spec)[0].describe()}")
    return solve_to_file(problem, cached, spec, progress=lambda rec: say(
        f"  iteration {rec.iteration} ({rec.kind}): relative change {rec.rel_residual:.2e}, "
        f"holdout residual {rec.holdout_residual:.2e}"))  # fmt: skip


def _partial_path(path: Path) -> Path:
    return path.with_name(path.name + ".partial.npz")


def solve_to_file(
    problem: Problem,
    path: str | os.PathLike,
    spec: SolveSpec = SolveSpec(),  # noqa: B008 (frozen)
    *,
    progress: Callable[[FTIteration], None] | None = None,
    sweep_progress: Callable[[int, int], None] | None = None,
    max_memory: int | None = None,
) -> ValueFile:
    """Multilevel solve (``spec.solver``: FT-DP or the exact full-grid iteration) written to ``path``, with a
    checkpoint after every iteration (the exact solver's: after every outer iteration).

    The checkpoint ``<path>.partial.npz`` holds the latest value function, its level and history; if it exists
    for the same problem and spec, the solve resumes from it (an interruption loses at most the iteration
    in progress; the policy cache is rebuilt on resume). On completion the final file is written atomically
    and the checkpoint removed. Ctrl-C leaves the checkpoint and re-raises KeyboardInterrupt.
    ``sweep_progress(done_nodes, total_nodes)`` follows the exact solver's Bellman sweeps (FT-DP: unused).

    Before anything is allocated or written, :meth:`SolveSpec.estimate` is checked against ``max_memory`` bytes
    (default: the memory available now): a solve that does not fit raises
    :class:`~autorot.dp._budget.SolveTooLargeError` (a ValueError, one line); the exact engine keeps steps in
    what is left (:func:`solve_budget`).
    """
    _, cache_bytes = solve_budget(problem, spec, max_memory)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = _partial_path(path)
    history: list[FTIteration] = []
    level0, value = 0, None
    if partial.is_file():
        try:
            ck = load_value(partial, problem)
        except ValueFileError:
            ck = None  # a checkpoint of another problem or a broken one: start afresh
        if ck is not None and ck.spec == spec:
            history, level0, value = list(ck.history), ck.level, ck.value
    grids = [spec.level_grid(problem, n) for n in spec.levels]
    result: FTResult | None = None
    for level in range(level0, len(grids)):
        grid = grids[level]
        start = None if value is None else (value if value.grid == grid else value.prolong(grid))
        done_here = sum(1 for h in history if h.level == level and (spec.solver == "ft" or h.kind == "bellman"))
        left = spec.iterations_per_level - done_here
        if left <= 0:
            value = start
            continue

        def checkpoint(rec: FTIteration, v: FunctionTrain, level: int = level) -> None:
            history.append(rec)
            save_value(partial, ValueFile(value=v, problem_digest=problem.digest, spec=spec, status="in_progress",
                                          level=level, history=tuple(history), complete=False))  # fmt: skip
            if progress is not None:
                progress(rec)

        if spec.solver == "exact":
            result = solve_exact(problem, grid, settings=spec.settings(), tol=spec.tol, max_iterations=left,
                                 policy_sweeps=spec.policy_sweeps, initial=start, level=level,
                                 first_iteration=len(history) + 1, callback=checkpoint,
                                 sweep_progress=sweep_progress, cache_bytes=cache_bytes)  # fmt: skip
        else:
            result = solve_ft(problem, grid, method=spec.method, tol=spec.tol, max_iterations=left,
                              settings=spec.settings(), initial=start, level=level,
                              first_iteration=len(history) + 1, callback=checkpoint)  # fmt: skip
        value = result.value
        if result.status is FTStatus.INTERRUPTED:
            raise KeyboardInterrupt
        if result.status is FTStatus.NOT_FINITE:
            break
    if value is None:  # SolveSpec requires iterations_per_level >= 1, so every level runs at least once
        raise ValueError(f"solve of {path}: no level was solved (levels {spec.levels})")
    status = result.status.name.lower() if result is not None else "converged"
    final = ValueFile(value=value, problem_digest=problem.digest, spec=spec, status=status,
                      level=len(grids) - 1, history=tuple(history), complete=True)  # fmt: skip
    save_value(path, final)
    partial.unlink(missing_ok=True)
    return final


def history_arrays(history: Sequence[FTIteration]) -> dict[str, list]:
    """Columns of a history for JSON output and figures."""
    return {k: [getattr(h, k) for h in history] for k in FTIteration.__dataclass_fields__}
