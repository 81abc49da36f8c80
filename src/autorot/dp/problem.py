"""The stochastic optimal control problem of autorotation landing (spec planner.md §1, paper eqs 1-3, 19-21, 27-29).

:class:`Problem` holds everything that defines the MDP the dynamic programming solves: the 3-DOF model, the
diffusion, the stage, terminal and start costs, the safe-landing limits, the state and control boxes, the
discount and the treatment of the box faces. Its methods are vectorised pure functions of normalised states
(eq 18: ``xn = (z/10R, 100 v_x/Omega0 R, 100 v_z/Omega0 R, 10 theta, 1000 q/Omega0, Omega/Omega0)``) and
normalised controls (``un = 10 (theta0, theta1s)``); time is in seconds throughout.

Every solver of :mod:`autorot.dp` sees the problem only through the small interface :class:`ControlProblem`
(``drift``, ``diffusion``, ``stage_cost``, ``terminal_cost``, ``exit_cost``, ``absorbing``, ``initial_value``,
the boxes, ``discount`` and ``faces``), so that the known-solution problems of :mod:`autorot.dp.toys` run
through exactly the same Markov-chain, Bellman and iteration code.

Examples
--------
>>> import numpy as np
>>> p = Problem()
>>> p.discount, p.landing_penalty, p.unsafe_landing_cost, p.faces, p.face_cost
(0.01, 'exceedance', 3000.0, 'soft', 2000.0)
>>> x = np.array([[0.0, 1.0, 1.5, np.radians(5.0), 0.0, p.model.vehicle.rotor_speed_nominal]])  # on the ground
>>> bool(p.is_safe_landing(x)[0]), float(p.terminal_cost(p.normalize(x))[0])
(True, 0.0)
>>> Problem.paper().discount
0.1
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field, fields, replace
from functools import cached_property
from typing import Literal, Protocol, runtime_checkable

import numpy as np
from numba.extending import register_jitable
from numpy.typing import ArrayLike, NDArray

from ..model import ModelOptions, ModelParams, State, normalized_rhs
from ..model.longitudinal import control_scale, reference_point_z, state_scale, wheel_offset

__all__ = [
    "ControlProblem",
    "Faces",
    "PROBLEM_FORMAT",
    "Problem",
    "VERDICT_ROTOR_FLOOR",
    "exceedance_form",
    "face_penalty_form",
    "safe_landing_form",
    "stage_cost_form",
    "terminal_weight_form",
    "wheel_depth_penalty_form",
]

PROBLEM_FORMAT = "autorot-problem/1"  # part of the digest: bump when the meaning of a field changes

Faces = Literal["absorbing", "clamped", "soft"]
# what the default problem's height is the height of (autorot.model.ModelOptions ``touchdown``): the packaged
# value function's problem, and the default of every command's --touchdown
DEFAULT_TOUCHDOWN = "reference"
LandingPenalty = Literal["step", "exceedance"]
FloatArray = NDArray[np.float64]

# Paper eq 27 (decimal points restored, planner.md §1): W1..W8 of eq 19 and WT1..WT5 of eq 20.
PAPER_STAGE_WEIGHTS = (50.0, 12.5, 5.0, 1.0, 0.5, 10.0, 1.0, 1.0)
# The default: the paper's shape, scaled so that the landing cost dominates the flight (Problem, Notes).
TUNED_STAGE_WEIGHTS = tuple(0.05 * w for w in PAPER_STAGE_WEIGHTS)
PAPER_TERMINAL_WEIGHTS = (400.0, 0.25, 0.25, 0.2, 0.03)
# The rotor-speed floor of a safe landing, x Omega0 (planner.md §1's box floor; the verdict of the 3-DOF plans and of
# the 6-DOF flights). The default problem's box ends above it (a reserve): :meth:`Problem.flight_box`.
VERDICT_ROTOR_FLOOR = 0.60
# fields added to Problem after value files of their default were packaged: left out of the digest at their
# default value, so that those files still fit the problems they were solved for
_DIGEST_OMITS_AT_DEFAULT = frozenset({"beyond_limit_slope", "wheel_depth_cost"})
# A touchdown is "on the ground" when |z| is below this (m): grid nodes sit at z = 0 exactly, rollouts locate
# the crossing to round-off; anything larger is a state in the air.
GROUND_TOLERANCE = 1e-6


@runtime_checkable
class ControlProblem(Protocol):
    """What the MCA, the Bellman operator and the solvers need from a problem (all in DP coordinates).

    ``lower``/``upper`` (d,) bound the state box, ``control_lower``/``control_upper`` (m,) the control box;
    ``discount`` is beta (1/s); ``faces`` says what happens when the chain steps out of the box through a face
    that is not in the absorbing set: ``"absorbing"`` (the chain stops and pays :meth:`exit_cost`) or
    ``"clamped"`` (the step is cancelled: the chain stays, i.e. a reflecting face). The functions broadcast
    over leading axes: states ``(..., d)``, controls ``(..., m)``.
    """

    @property
    def lower(self) -> FloatArray: ...

    @property
    def upper(self) -> FloatArray: ...

    @property
    def control_lower(self) -> FloatArray: ...

    @property
    def control_upper(self) -> FloatArray: ...

    @property
    def discount(self) -> float: ...

    @property
    def faces(self) -> Faces: ...

    def drift(self, xn: ArrayLike, un: ArrayLike) -> FloatArray: ...

    def diffusion(self, xn: ArrayLike) -> FloatArray: ...

    def stage_cost(self, xn: ArrayLike, un: ArrayLike) -> FloatArray: ...

    def terminal_cost(self, xn: ArrayLike) -> FloatArray: ...

    def exit_cost(self, xn: ArrayLike) -> FloatArray: ...

    def absorbing(self, xn: ArrayLike) -> NDArray[np.bool_]: ...

    def initial_value(self, xn: ArrayLike) -> FloatArray: ...


# --------------------------------------------------------------------------------------------------------
# validation helpers: one line naming the field, the value and what is allowed
# --------------------------------------------------------------------------------------------------------
def _float(name: str, value: object, *, lo: float = -math.inf, hi: float = math.inf, open_lo: bool = False) -> float:
    try:
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise TypeError(f"{name} = {value!r}: expected a real number") from None
    lo_ok = v > lo if open_lo else v >= lo
    if not (math.isfinite(v) and lo_ok and v <= hi):
        left = "(" if open_lo else "["
        raise ValueError(f"{name} = {v!r}: must be finite and in {left}{lo:g}, {hi:g}]")
    return v


def _floats(name: str, value: object, n: int, *, lo: float = -math.inf, open_lo: bool = False) -> tuple[float, ...]:
    if isinstance(value, str) or not isinstance(value, Sequence | np.ndarray):
        raise TypeError(f"{name} = {value!r}: expected a sequence of {n} numbers")
    if len(value) != n:
        raise ValueError(f"{name} has {len(value)} entries: expected {n}")
    return tuple(_float(f"{name}[{i}]", v, lo=lo, open_lo=open_lo) for i, v in enumerate(value))


def _interval(name: str, value: object, unit: str) -> tuple[float, float]:
    lo, hi = _floats(name, value, 2)
    if not lo < hi:
        raise ValueError(f"{name} = ({lo:g}, {hi:g}) {unit}: the lower bound must be below the upper one")
    return lo, hi


@dataclass(frozen=True, kw_only=True)
class Problem:
    """Autorotation landing as a stochastic optimal control problem (planner.md §1).

    ``J = E[ int_0^tau e^{-beta s} g(x, u) ds + e^{-beta tau} psi(x(tau)) ]``, ``dx = b(x, u) dt + sigma dw``,
    with ``tau`` the first time the chain reaches the ground (z = 0) or, with ``faces="absorbing"``, leaves the
    box through another face. The defaults are the paper's weights with the changes planner.md §7 recommends;
    :meth:`paper` gives the paper's set as reconstructed.

    Parameters
    ----------
    model : ModelParams
        The 3-DOF model (vehicle and options); ``b`` is its normalised right-hand side (eq 8 in eq 18 units).
    diffusion : tuple of 6 float
        sigma per state dimension in normalised units per sqrt(s) (paper: 1e-9, deterministic in practice).
    stage_weights : tuple of 8 float
        W1..W8 of eq 19, ``g = sum_{i<=5} W_i x_i^2 + W6 (1 - x6)^2 + W7 u1^2 + W8 u2^2`` (per second).
    terminal_weights : tuple of 5 float
        WT1..WT5 of eq 20, ``WT1 x1^2 + WT2 (x2 - x2_glide)^2 + WT3 x3^2 + WT4 x4^2 + WT5 x5^2``.
    x2_glide : float
        Normalised glide speed of eq 20 (5.0 = 10.5 m/s).
    unsafe_landing_cost : float
        ``landing_penalty="step"``: added to psi whenever the landing is not safe (not in the paper; default
        3000, see Notes). ``"exceedance"``: the cost of exceeding the aimed-for touchdown by one true limit.
    landing_penalty : {"step", "exceedance"}
        The form of psi on the ground. ``"step"``: eq 20 as printed (0 if safe, else the WT form) plus
        ``unsafe_landing_cost``. ``"exceedance"`` (not in the paper): continuous, zero inside the aim and
        ``unsafe_landing_cost * sum_k max(0, y_k - aim_k) / limit_k`` outside, over y = (v_z, |v_x|, |theta|,
        |q|) and the safe-landing limits below; a smooth value function a low-rank train can hold, whose
        gradient points to the safe set (the step's jump does neither).
    beyond_limit_slope : float
        ``"exceedance"``: how many times steeper psi rises beyond each safe-landing limit than between the aim
        and the limit (``unsafe_landing_cost * beyond_limit_slope * max(0, y_k - limit_k) / limit_k`` added).
        0 (the default): one slope from the aim on, so the touchdown cost does not know where the limits are.
    wheel_depth_cost : float
        Stage cost per second of the lowest wheel's depth below the ground, squared (1/(s m^2)):
        ``wheel_depth_cost * max(0, z_ref + D(theta))^2`` with z_ref the reference point's z (down) and D the
        lowest wheel's offset below it (:func:`autorot.model.longitudinal.wheel_offset`). With the reference
        point's touchdown the 3-DOF model lets the tail wheel pass below the ground in a nose-up flare; this
        makes holding it there cost (0, the default: it is free, as in the paper).
    landing_aim : tuple of 4 float
        The touchdown aimed for by ``"exceedance"``: v_z (m/s), |v_x| (m/s), |theta| (rad), |q| (rad/s), each
        at most its limit (default: the direct method's margins, planner.md §8 pitfall 4).
    landing_vz_max, landing_vx_max : float
        Safe touchdown (eqs 21, 28): descent rate v_z <= landing_vz_max (m/s), |v_x| <= landing_vx_max (m/s).
    landing_theta_max, landing_q_max : float
        Safe touchdown: |theta| <= landing_theta_max (rad), |q| <= landing_q_max (rad/s; the paper leaves it
        unset, planner.md §1 and §8 use 10 deg/s).
    start_height : float
        h_p of the start cost (eq 29), m.
    start_weights : tuple of 3 float
        The weights (15, 15, 20) of x2^2, x3^2, x4^2 in the start cost (eq 29).
    z_range, vx_range, vz_range : tuple of 2 float
        State box in m, m/s, m/s. The upper end of ``z_range`` must be 0: the ground is the top face (z down).
    theta_range, q_range : tuple of 2 float
        State box in rad, rad/s.
    rotor_speed_range : tuple of 2 float
        State box of Omega as a fraction of the vehicle's nominal rotor speed Omega0 (x6 itself).
    collective_range, cyclic_range : tuple of 2 float
        Control box for theta0 (at 0.75 R) and theta1s, rad.
    discount : float
        beta, 1/s (the paper gives none).
    faces : {"absorbing", "clamped"}
        The non-ground faces of the box: ``"absorbing"`` stops the chain there at the cost
        ``psi(x) + face_cost`` (psi as an unsafe landing at the face node); ``"clamped"`` cancels the step
        out of the box (a reflecting face: the chain stays on the face); ``"soft"`` clamps like ``"clamped"``
        and adds ``face_cost * sum_k depth_k^2`` to the stage cost, ``depth_k`` in [0, 1] how far a state is
        into the layer of thickness ``face_layer`` inside a non-ground face (0 outside the layers): the box is
        a state constraint by a smooth penalty, so the value function has no wall at the faces for a low-rank
        train to hold, and energy beyond a clamped face is not free (planner.md §7).
    face_cost : float
        ``faces="absorbing"``: added to psi when the chain leaves through a non-ground face. ``"soft"``: the
        stage cost (per second) of a state on a non-ground face.
    hard_faces : tuple of (dimension, side)
        ``faces="soft"``: faces that are exits nonetheless, at ``psi + hard_face_cost`` (side +1 the upper face,
        -1 the lower). Default: rotor speed below its floor, where the rotor is lost; clamping it there would
        hand the flare rotor energy for free (measured: every case drained the rotor to 0.6 and kept pulling).
    hard_face_cost : float
        Added to psi on leaving through a hard face.
    face_layer : float
        ``faces="soft"``: the thickness of the penalised layer inside each non-ground face, as a fraction of
        the box width in that dimension.

    Notes
    -----
    Changes from the paper in the defaults (:meth:`paper` gives the paper's set). The first two are from the
    full-grid study of planner.md §7; the rest were measured on our FT-DP (docs/studies.md, "FT dynamic programming"):

    - ``discount = 0.01`` /s (the spec's example 0.1 in :meth:`paper`): discounting rewards spending energy
      early; at beta = 0.1 the study's rotor decayed to 60 % and fell without flare (v_z 14-15 m/s), at
      beta = 0.01 it flared (v_z 3.8 and 4.7 m/s from cases 1 and 2).
    - A landing cost that dominates the flight: with the paper's weights an unsafe 10 m/s touchdown costs
      psi ~ 6 while flight costs ~1300 per second at 20 m/s (W2 x2^2 alone ~1100 /s), so crashing early is the
      optimum. The stage weights are the paper's times 0.05 (``TUNED_STAGE_WEIGHTS``: ~60 /s in the descent,
      the same shape) and psi is the continuous ``"exceedance"`` form with 3000 per limit exceeded: a 0.5 m/s
      excess in v_z costs as much as 12 s of flight. The step form with 3000 (the §7 study's) made a crash cost
      2-3 s of flight and left the value function a jump at the safe set. 3000 rather than 1000 (measured
      with the exact solver): with 1000 the exact value's plans (on a hand-made grid of the landing grid's
      shape) touched down at v_z 0.9-1.3, v_x 1.6-2.5 m/s but pitched 12.0-14.1 deg (0 of 8 safe: a 4 deg
      excess cost only 333); with 3000 on the landing grid, 6 of 8 land safely (theta 10.9-12.0 deg).
    - ``theta_range = +-45 deg`` (planner.md §1: +-30) with ``face_layer = 0.10``: the optimal flare pitches to 30 deg
      (planner.md §8); inside a +-30 deg box the soft layer (15 % of the width) charged it from 21 deg on, and the
      flares stopped at 10-15 deg (every case touched down at v_x 6-11 m/s); with +-45 deg they reach 18-27 deg
      and two cases touch down at v_z 0.4 and 2.5 m/s (measured, N = 12, r 10).
    - ``faces = "soft"`` with ``face_cost = 2000`` /s and ``face_layer = 0.10``: clamped faces made energy beyond a
      face free (the §7 study drained the rotor below Omega = 0.6 and pitched past 30 deg); absorbing faces with
      a large exit cost (1e4, the study's fix) gave the value a wall at every face, 76 % of the nodes of an
      8^6 grid within a cell of one, and the FT iterations oscillated (relative change 0.5-0.8 per sweep,
      measured); the soft layer is a smooth state constraint (0.1-0.15 relative change, then converging).

    - ``rotor_speed_range`` from 62 % (planner.md §1: 60 %, the verdict's floor, which stays at 60 %): a rotor
      reserve. With the floor at 60 % the greedy policy let the rotor slip about 1 % below it before the hard
      face's exit cost showed in the interpolated value (the rotor nodes are 9 % apart); under 6-DOF feedback
      with the ground effect 4 of the 8 paper starts then ended at 58.3-59.7 %. With 62 %: 8 of 8, and the
      feedback sweep of 200 draws 104 safe against 86 (docs/dp.md, "A rotor reserve in the planning box").

    The start cost (eq 29) is the initial value function of the iterations; it does not change the fixed point.
    On the ground the value is psi itself (the ground nodes are absorbing).
    """

    model: ModelParams = field(default_factory=lambda: ModelParams(options=ModelOptions(touchdown=DEFAULT_TOUCHDOWN)))
    diffusion_sigma: tuple[float, ...] = (1e-9,) * 6
    stage_weights: tuple[float, ...] = TUNED_STAGE_WEIGHTS
    terminal_weights: tuple[float, ...] = PAPER_TERMINAL_WEIGHTS
    x2_glide: float = 5.0
    unsafe_landing_cost: float = 3000.0
    landing_penalty: LandingPenalty = "exceedance"
    landing_aim: tuple[float, ...] = (1.5, 2.5, math.radians(10.0), math.radians(8.0))
    beyond_limit_slope: float = 0.0
    wheel_depth_cost: float = 0.0
    landing_vz_max: float = 2.0
    landing_vx_max: float = 3.0
    landing_theta_max: float = math.radians(12.0)
    landing_q_max: float = math.radians(10.0)
    start_height: float = 4.0
    start_weights: tuple[float, ...] = (15.0, 15.0, 20.0)
    z_range: tuple[float, float] = (-120.0, 0.0)
    vx_range: tuple[float, float] = (-5.0, 30.0)
    vz_range: tuple[float, float] = (-5.0, 25.0)
    theta_range: tuple[float, float] = (math.radians(-45.0), math.radians(45.0))
    q_range: tuple[float, float] = (-0.5, 0.5)
    rotor_speed_range: tuple[float, float] = (0.62, 1.15)
    collective_range: tuple[float, float] = (math.radians(-2.0), math.radians(16.0))
    cyclic_range: tuple[float, float] = (math.radians(-10.0), math.radians(10.0))
    discount: float = 0.01
    faces: Faces = "soft"
    face_cost: float = 2000.0
    face_layer: float = 0.10
    hard_faces: tuple[tuple[int, int], ...] = ((int(State.OMEGA), -1),)
    hard_face_cost: float = 1e4

    def __post_init__(self) -> None:
        if not isinstance(self.model, ModelParams):
            raise TypeError(f"model = {self.model!r}: expected a ModelParams")
        put = object.__setattr__  # frozen: normalise sequences to tuples of floats so the problem hashes
        put(self, "diffusion_sigma", _floats("diffusion_sigma", self.diffusion_sigma, 6, lo=0.0))
        put(self, "stage_weights", _floats("stage_weights", self.stage_weights, 8, lo=0.0))
        put(self, "terminal_weights", _floats("terminal_weights", self.terminal_weights, 5, lo=0.0))
        put(self, "start_weights", _floats("start_weights", self.start_weights, 3, lo=0.0))
        put(self, "x2_glide", _float("x2_glide", self.x2_glide))
        put(self, "unsafe_landing_cost", _float("unsafe_landing_cost", self.unsafe_landing_cost, lo=0.0))
        put(self, "face_cost", _float("face_cost", self.face_cost, lo=0.0))
        put(self, "landing_aim", _floats("landing_aim", self.landing_aim, 4, lo=0.0))
        put(self, "beyond_limit_slope", _float("beyond_limit_slope", self.beyond_limit_slope, lo=0.0))
        put(self, "wheel_depth_cost", _float("wheel_depth_cost", self.wheel_depth_cost, lo=0.0))
        put(self, "hard_face_cost", _float("hard_face_cost", self.hard_face_cost, lo=0.0))
        hard = tuple((int(d), int(side)) for d, side in self.hard_faces)
        if any(not (1 <= d <= 5 and side in (1, -1)) for d, side in hard):
            raise ValueError(f"hard_faces = {self.hard_faces}: need (dimension 1..5, side +1 or -1) pairs")
        put(self, "hard_faces", hard)
        if self.landing_penalty not in ("step", "exceedance"):
            raise ValueError(f"landing_penalty = {self.landing_penalty!r}: expected 'step' or 'exceedance'")
        put(self, "discount", _float("discount", self.discount, lo=0.0))
        put(self, "landing_vz_max", _float("landing_vz_max (m/s)", self.landing_vz_max, lo=0.0, open_lo=True))
        put(self, "landing_vx_max", _float("landing_vx_max (m/s)", self.landing_vx_max, lo=0.0, open_lo=True))
        put(self, "landing_theta_max", _float("landing_theta_max (rad)", self.landing_theta_max, lo=0.0,
                                              hi=math.pi / 2, open_lo=True))  # fmt: skip
        put(self, "landing_q_max", _float("landing_q_max (rad/s)", self.landing_q_max, lo=0.0, open_lo=True))
        put(self, "start_height", _float("start_height (m)", self.start_height, lo=0.0, open_lo=True))
        for name, unit in (("z_range", "m"), ("vx_range", "m/s"), ("vz_range", "m/s"), ("theta_range", "rad"),
                           ("q_range", "rad/s"), ("rotor_speed_range", "x Omega0"), ("collective_range", "rad"),
                           ("cyclic_range", "rad")):  # fmt: skip
            put(self, name, _interval(name, getattr(self, name), unit))
        if self.z_range[1] != 0.0:
            raise ValueError(f"z_range = {self.z_range} m: the upper end must be 0 (the ground is the top face)")
        if not (-math.pi / 2 < self.theta_range[0] and self.theta_range[1] < math.pi / 2):
            raise ValueError(f"theta_range = {self.theta_range} rad: must lie inside (-pi/2, pi/2)")
        if self.rotor_speed_range[0] <= 0.0:
            raise ValueError(f"rotor_speed_range = {self.rotor_speed_range}: the lower end must be > 0 x Omega0")
        limits = (self.landing_vz_max, self.landing_vx_max, self.landing_theta_max, self.landing_q_max)
        for name, aim, lim in zip(("v_z", "v_x", "theta", "q"), self.landing_aim, limits, strict=True):
            if aim > lim:
                raise ValueError(f"landing_aim for {name} = {aim:g}: must not exceed its safe-landing limit {lim:g}")
        if self.faces not in ("absorbing", "clamped", "soft"):
            raise ValueError(f"faces = {self.faces!r}: expected 'absorbing', 'clamped' or 'soft'")
        if not (0.0 < self.face_layer <= 0.5):
            raise ValueError(f"face_layer = {self.face_layer}: must be in (0, 0.5] (a fraction of each box width)")

    @classmethod
    def paper(cls, **changes: object) -> Problem:
        """The paper's problem as reconstructed in planner.md §1 (which §7 found not to land safely).

        Weights of eq 27, no unsafe-landing cost, beta = 0.1 /s (the paper gives none; spec §1's example) and
        the non-ground faces absorbing with psi alone (``face_cost = 0``): the paper does not say, but WT1 x1^2
        is zero on the ground and only acts on such exits, so this is the reading under which eq 20 is
        complete. ``changes`` override fields (keywords of :class:`Problem`).
        """
        base: dict[str, object] = {"stage_weights": PAPER_STAGE_WEIGHTS, "landing_penalty": "step",
                                   "theta_range": (math.radians(-30.0), math.radians(30.0)),
                                   "rotor_speed_range": (0.6, 1.15),
                                   "unsafe_landing_cost": 0.0, "discount": 0.1, "faces": "absorbing",
                                   "face_cost": 0.0}  # fmt: skip
        base.update(changes)
        return cls(**base)  # type: ignore[arg-type]

    @classmethod
    def with_touchdown(cls, touchdown: str, **changes: object) -> Problem:
        """The default problem with its height that of the reference point (``"reference"``) or of the lowest
        wheel (``"wheel"``; :class:`autorot.model.ModelOptions` ``touchdown``); ``changes`` override fields."""
        model = changes.pop("model", None) or ModelParams()
        if not isinstance(model, ModelParams):
            raise TypeError(f"model = {model!r}: expected a ModelParams")
        options = replace(model.options, touchdown=touchdown)
        return cls(model=replace(model, options=options), **changes)  # type: ignore[arg-type]

    # ----------------------------------------------------------------------------------------------------
    # identity
    # ----------------------------------------------------------------------------------------------------
    @cached_property
    def digest(self) -> str:
        """Stable hex SHA-256 of every field (floats as exact hex, the model by its own digest)."""
        items: dict[str, object] = {"format": PROBLEM_FORMAT}
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name in _DIGEST_OMITS_AT_DEFAULT and v == f.default:
                continue  # a field added after value files were written: at its default, the digest of before
            if isinstance(v, ModelParams):
                items[f.name] = v.digest
            elif isinstance(v, float):
                items[f.name] = v.hex()
            elif isinstance(v, tuple):
                items[f.name] = [x.hex() if isinstance(x, float) else list(x) for x in v]
            else:
                items[f.name] = v
        return hashlib.sha256(json.dumps(items, sort_keys=True).encode()).hexdigest()

    def __hash__(self) -> int:
        return int(self.digest[:16], 16)

    # ----------------------------------------------------------------------------------------------------
    # boxes and units
    # ----------------------------------------------------------------------------------------------------
    @property
    def ndim(self) -> int:
        return 6

    @property
    def ncontrol(self) -> int:
        return 2

    @cached_property
    def state_lower(self) -> FloatArray:
        """Lower corner of the state box in SI units (m, m/s, m/s, rad, rad/s, rad/s), shape (6,)."""
        return self._box_si(0)

    @cached_property
    def state_upper(self) -> FloatArray:
        """Upper corner of the state box in SI units, shape (6,)."""
        return self._box_si(1)

    def flight_box(self, rotor_floor: float = VERDICT_ROTOR_FLOOR) -> tuple[FloatArray, FloatArray]:
        """SI corners of the box a flight under the value function's policy stays valid in: the state box with
        its rotor-speed floor lowered to ``rotor_floor`` (x Omega0) when that is lower (the default problem's
        62 % floor is a reserve above the verdict's 60 %). Between the two floors the policy is asked at the
        box's floor (:class:`autorot.planning.policy.ValuePolicy` clamps states into the box)."""
        if not (math.isfinite(rotor_floor) and 0.0 < rotor_floor <= 1.0):
            raise ValueError(f"rotor_floor = {rotor_floor!r}: must be in (0, 1] x Omega0")
        lo = np.array(self.state_lower)
        lo[State.OMEGA] = min(lo[State.OMEGA], rotor_floor * self.model.vehicle.rotor_speed_nominal)
        return lo, np.array(self.state_upper)

    def _box_si(self, k: int) -> FloatArray:
        om0 = self.model.vehicle.rotor_speed_nominal
        a = np.array([self.z_range[k], self.vx_range[k], self.vz_range[k], self.theta_range[k], self.q_range[k],
                      self.rotor_speed_range[k] * om0])  # fmt: skip
        a.setflags(write=False)
        return a

    @cached_property
    def lower(self) -> FloatArray:
        """Lower corner of the normalised state box (eq 18), shape (6,)."""
        return _readonly(self.normalize(self.state_lower))

    @cached_property
    def upper(self) -> FloatArray:
        """Upper corner of the normalised state box; ``upper[State.Z] == 0`` is the ground."""
        return _readonly(self.normalize(self.state_upper))

    @cached_property
    def control_lower(self) -> FloatArray:
        """Lower corner of the normalised control box (10 theta0, 10 theta1s), shape (2,)."""
        return _readonly(np.array([self.collective_range[0], self.cyclic_range[0]]) * control_scale(self.model))

    @cached_property
    def control_upper(self) -> FloatArray:
        """Upper corner of the normalised control box, shape (2,)."""
        return _readonly(np.array([self.collective_range[1], self.cyclic_range[1]]) * control_scale(self.model))

    def normalize(self, x: ArrayLike) -> FloatArray:
        """SI state (..., 6) -> normalised state (eq 18)."""
        return np.asarray(x, dtype=float) * state_scale(self.model)

    def denormalize(self, xn: ArrayLike) -> FloatArray:
        """Normalised state (..., 6) -> SI state."""
        return np.asarray(xn, dtype=float) / state_scale(self.model)

    def normalize_control(self, u: ArrayLike) -> FloatArray:
        """SI control (..., 2) in rad -> normalised control."""
        return np.asarray(u, dtype=float) * control_scale(self.model)

    def denormalize_control(self, un: ArrayLike) -> FloatArray:
        """Normalised control (..., 2) -> rad."""
        return np.asarray(un, dtype=float) / control_scale(self.model)

    @cached_property
    def _landing_limits_normalized(self) -> FloatArray:
        """(v_z max, |v_x| max, |theta| max, |q| max) in normalised units."""
        s = state_scale(self.model)
        limits = [self.landing_vz_max * s[State.VZ], self.landing_vx_max * s[State.VX],
                  self.landing_theta_max * s[State.THETA], self.landing_q_max * s[State.Q]]  # fmt: skip
        return _readonly(np.array(limits))

    # ----------------------------------------------------------------------------------------------------
    # the SOC of §1, vectorised over leading axes
    # ----------------------------------------------------------------------------------------------------
    def drift(self, xn: ArrayLike, un: ArrayLike) -> FloatArray:
        """b(xn, un): the normalised 3-DOF dynamics d xn/dt (1/s), shape broadcast(...)+(6,)."""
        return normalized_rhs(xn, un, self.model)

    def diffusion(self, xn: ArrayLike) -> FloatArray:
        """sigma per dimension (normalised units per sqrt(s)), shape (6,) (constant over the box)."""
        del xn
        return np.array(self.diffusion_sigma)

    def stage_cost(self, xn: ArrayLike, un: ArrayLike) -> FloatArray:
        """g(xn, un) of eq 19 (per second), shape broadcast(...)."""
        x = np.moveaxis(np.asarray(xn, dtype=float), -1, 0)
        u = np.moveaxis(np.asarray(un, dtype=float), -1, 0)
        g = stage_cost_form(x, u, self.stage_weights)
        if self.faces == "soft":
            g = g + face_penalty_form(x, self.lower, self.upper, self.face_layer, self.face_cost)
        if self.wheel_depth_cost > 0.0:
            g = g + wheel_depth_penalty_form(x, state_scale(self.model), self.model.vector, self.wheel_depth_cost)
        return g

    def face_penalty(self, xn: ArrayLike) -> FloatArray:
        """``face_cost * sum_k depth_k^2`` of ``faces="soft"`` (per second) at normalised states (0 elsewhere)."""
        x = np.moveaxis(np.asarray(xn, dtype=float), -1, 0)
        return face_penalty_form(x, self.lower, self.upper, self.face_layer, self.face_cost)

    @cached_property
    def ground_tolerance_normalized(self) -> float:
        """``GROUND_TOLERANCE`` (m) in the normalised height: |x1| below it is on the ground."""
        return GROUND_TOLERANCE * float(state_scale(self.model)[State.Z])

    def _terminal_form(self, x: FloatArray) -> FloatArray:
        return terminal_weight_form(np.moveaxis(x, -1, 0), self.terminal_weights, self.x2_glide)

    def _safe_normalized(self, x: FloatArray) -> NDArray[np.bool_]:
        return safe_landing_form(np.moveaxis(x, -1, 0), self._landing_limits_normalized,
                                 self.ground_tolerance_normalized)  # fmt: skip

    def is_safe_landing(self, x: ArrayLike) -> NDArray[np.bool_]:
        """Whether SI states (..., 6) are safe touchdowns (eqs 21, 28): on the ground and inside the limits.

        On the ground means |z| <= 1e-6 m; the limits are inclusive.
        """
        return self._safe_normalized(self.normalize(x))

    def terminal_cost(self, xn: ArrayLike) -> FloatArray:
        """psi at normalised states (see ``landing_penalty``): eq 20 + ``unsafe_landing_cost`` or the exceedance."""
        x = np.asarray(xn, dtype=float)
        if self.landing_penalty == "exceedance":
            return self._exceedance(x)
        return np.where(self._safe_normalized(x), 0.0, self._terminal_form(x) + self.unsafe_landing_cost)

    @cached_property
    def _landing_aim_normalized(self) -> FloatArray:
        s = state_scale(self.model)
        return _readonly(np.array(self.landing_aim) * s[[State.VZ, State.VX, State.THETA, State.Q]])

    def _exceedance(self, x: FloatArray) -> FloatArray:
        """``unsafe_landing_cost * sum_k [max(0, y_k - aim_k) + beyond_limit_slope max(0, y_k - limit_k)] / limit_k``
        (normalised; v_z signed, the rest |.|)."""
        total = exceedance_form(np.moveaxis(x, -1, 0), self._landing_aim_normalized, self._landing_limits_normalized,
                                self.beyond_limit_slope)  # fmt: skip
        return self.unsafe_landing_cost * np.asarray(total, dtype=float)

    def exit_cost(self, xn: ArrayLike) -> FloatArray:
        """Cost of leaving the box through a non-ground face at the face node ``xn``: psi + ``face_cost``.

        Such a node is in the air, so psi is the unsafe form (where WT1 x1^2 is not zero).
        """
        return self.terminal_cost(xn) + self.exit_surcharge

    @property
    def exit_surcharge(self) -> float:
        """What leaving through an exit face adds to psi: ``face_cost`` (absorbing faces), else ``hard_face_cost``."""
        return self.face_cost if self.faces == "absorbing" else self.hard_face_cost

    @property
    def absorbing_face(self) -> tuple[int, int]:
        """The ground as a face of the box: the upper face (+1) of the height (dimension 0)."""
        return (int(State.Z), 1)

    def absorbing(self, xn: ArrayLike) -> NDArray[np.bool_]:
        """The absorbing set: nodes on (or below) the ground, x1 >= 0."""
        return np.asarray(xn, dtype=float)[..., 0] >= 0.0

    def start_cost(self, xn: ArrayLike) -> FloatArray:
        """J_start of eq 29 (the initial value function): psi, plus a landing-attitude term below h_p.

        ``psi + (1 - |z|/h_p)^2 (15 x2^2 + 15 x3^2 + 20 x4^2)`` where ``|z| <= h_p``; with h_p in metres
        ``|z|`` is the consistent reading of the paper's ``|x1|/h_p`` (planner.md §1).
        """
        x = np.asarray(xn, dtype=float)
        height = np.abs(x[..., 0]) / state_scale(self.model)[State.Z]
        a, b, c = self.start_weights
        near = np.clip(1.0 - height / self.start_height, 0.0, None) ** 2
        return self.terminal_cost(x) + near * (a * x[..., 1] ** 2 + b * x[..., 2] ** 2 + c * x[..., 3] ** 2)

    def initial_value(self, xn: ArrayLike) -> FloatArray:
        """The value the iterations start from: :meth:`start_cost`."""
        return self.start_cost(xn)


# --------------------------------------------------------------------------------------------------------
# the cost forms, arithmetic only: one definition serves numpy arrays (the Problem methods pass the components
# along the first axis), numba scalars (register_jitable: the compiled planner of autorot.planning._fast_policy)
# and, for g, CasADi symbols (the direct method of autorot.baselines)
# --------------------------------------------------------------------------------------------------------
@register_jitable
def stage_cost_form(x: Sequence, u: Sequence, weights: Sequence[float]):
    """g of eq 19 from the components ``x[0..5]`` of a normalised state and ``u[0..1]`` of a normalised control.

    Arithmetic only, so that one definition serves numpy arrays (:meth:`Problem.stage_cost` passes the
    components along the first axis), numba scalars and CasADi symbols (the direct method of
    :mod:`autorot.baselines`). ``weights`` are W1..W8; the result is per second.
    """
    w = weights
    return (w[0] * x[0] ** 2 + w[1] * x[1] ** 2 + w[2] * x[2] ** 2 + w[3] * x[3] ** 2 + w[4] * x[4] ** 2
            + w[5] * (1.0 - x[5]) ** 2 + w[6] * u[0] ** 2 + w[7] * u[1] ** 2)  # fmt: skip


@register_jitable
def face_penalty_form(x, lower, upper, layer, cost):
    """``cost * sum_k depth_k^2`` of ``faces="soft"`` from the components ``x[0..5]`` (see :class:`Problem`).

    ``depth_k = clip(distance into the layer of thickness layer * (upper_k - lower_k) inside a face, 0, 1)``;
    the ground (the upper z face) is no face, so only the lowest heights are penalised in x1.
    """
    w0 = layer * (upper[0] - lower[0])
    d = np.minimum(np.maximum((lower[0] + w0 - x[0]) / w0, 0.0), 1.0)
    total = d * d
    for k in range(1, len(lower)):
        w = layer * (upper[k] - lower[k])
        d = np.maximum((x[k] - (upper[k] - w)) / w, ((lower[k] + w) - x[k]) / w)
        d = np.minimum(np.maximum(d, 0.0), 1.0)
        total = total + d * d
    return cost * total


@register_jitable
def wheel_depth_penalty_form(x, xscale, p, cost):
    """``cost * max(0, z_ref + D(theta))^2``: the lowest wheel's depth below the ground (m), squared, from the
    normalised components ``x`` (``xscale`` the normalisation of eq 18, ``p`` the model's vector)."""
    z, theta = x[0] / xscale[0], x[3] / xscale[3]
    depth = np.maximum(reference_point_z(z, theta, p) + wheel_offset(theta, p), 0.0)
    return cost * depth * depth


@register_jitable
def terminal_weight_form(x, weights, x2_glide):
    """The WT form of eq 20, ``WT1 x1^2 + WT2 (x2 - x2_glide)^2 + WT3 x3^2 + WT4 x4^2 + WT5 x5^2``."""
    wt = weights
    return (wt[0] * x[0] ** 2 + wt[1] * (x[1] - x2_glide) ** 2 + wt[2] * x[2] ** 2 + wt[3] * x[3] ** 2
            + wt[4] * x[4] ** 2)  # fmt: skip


@register_jitable
def safe_landing_form(x, limits, ground_tolerance):
    """Eqs 21, 28 on the components ``x[0..5]``: on the ground and within ``limits`` (v_z, |v_x|, |theta|, |q|).

    A climbing (v_z < 0) contact is not a hard landing, so v_z has only an upper limit; the limits are inclusive.
    """
    return ((np.abs(x[0]) <= ground_tolerance) & (x[2] <= limits[0]) & (np.abs(x[1]) <= limits[1])
            & (np.abs(x[3]) <= limits[2]) & (np.abs(x[4]) <= limits[3]))  # fmt: skip


@register_jitable
def exceedance_form(x, aim, limits, beyond):
    """``sum_k [max(0, y_k - aim_k) + beyond max(0, y_k - limit_k)] / limit_k`` over y = (v_z, |v_x|, |theta|,
    |q|) (v_z signed), normalised: zero inside the aim, one slope to the limit and ``1 + beyond`` times it past."""
    y0, y1, y2, y3 = x[2], np.abs(x[1]), np.abs(x[3]), np.abs(x[4])
    total = (np.maximum(y0 - aim[0], 0.0) + beyond * np.maximum(y0 - limits[0], 0.0)) / limits[0]
    total = total + (np.maximum(y1 - aim[1], 0.0) + beyond * np.maximum(y1 - limits[1], 0.0)) / limits[1]
    total = total + (np.maximum(y2 - aim[2], 0.0) + beyond * np.maximum(y2 - limits[2], 0.0)) / limits[2]
    return total + (np.maximum(y3 - aim[3], 0.0) + beyond * np.maximum(y3 - limits[3], 0.0)) / limits[3]


def _readonly(a: FloatArray) -> FloatArray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a
