"""Gain set of the trajectory tracker: frozen, validated configuration and its TOML loader.

The tuned set lives in ``tracking/gains.toml``; each entry there is
``name = { value = ..., unit = "...", paper = ..., reason = "..." }`` so that the paper's starting value
(Wang et al. 2020, Appendix Tables 3-5, spec ``tracking_and_sixdof.md`` part A) and the reason for every
change stay next to the number. The loader converts ``deg`` and ``deg/s`` to radians, checks that each
field is present, known, finite and within its range, and returns a :class:`TrackerGains`.

Examples
--------
>>> g = load_gains()
>>> g.slow_landing.reset_height      # paper sec. 5.2: reset to the slow-landing mode at 1.0 m
1.0
>>> round(g.period, 4)
0.01
"""

from __future__ import annotations

import math
import os
import tomllib
from dataclasses import dataclass, field, fields
from importlib import resources
from pathlib import Path
from typing import Any

__all__ = [
    "AxisGains",
    "ChannelGains",
    "ControlLimits",
    "EnergyGains",
    "SlowLandingGains",
    "TrackerError",
    "TrackerGains",
    "GAINS_FORMAT",
    "load_gains",
]

GAINS_FORMAT = "autorot-tracker-gains/1"

# file unit -> (SI unit, factor)
_CONVERSIONS: dict[str, tuple[str, float]] = {
    "deg": ("rad", math.pi / 180.0),
    "deg/s": ("rad/s", math.pi / 180.0),
}


class TrackerError(ValueError):
    """A tracker configuration or input is invalid (the message names the value and the allowed range)."""


def _check(owner: str, name: str, value: Any, *, lo: float = 0.0, lo_open: bool = True, hi: float = math.inf) -> float:
    """Validate a finite float in ``(lo, hi]`` (or ``[lo, hi]``); return it as float."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise TrackerError(f"{owner}.{name} must be a number, got {value!r}") from None
    bad_lo = v <= lo if lo_open else v < lo
    if not math.isfinite(v) or bad_lo or v > hi:
        left = "(" if lo_open else "["
        raise TrackerError(f"{owner}.{name} = {value!r} is outside the allowed range {left}{lo:g}, {hi:g}]")
    return v


def _u(unit: str, *, lo: float = 0.0, lo_open: bool = True, hi: float = math.inf) -> dict:
    return {"unit": unit, "lo": lo, "lo_open": lo_open, "hi": hi}


def _validate(obj: Any) -> None:
    owner = type(obj).__name__
    for f in fields(obj):
        meta = f.metadata
        if "unit" in meta:
            v = _check(owner, f.name, getattr(obj, f.name), lo=meta["lo"], lo_open=meta["lo_open"], hi=meta["hi"])
            object.__setattr__(obj, f.name, v)


@dataclass(frozen=True, kw_only=True)
class ChannelGains:
    """One 3rd-order ADRC channel (vxb, vyb or vzb), linear bandwidth form (Gao 2003).

    The channel's control ``u`` is the second derivative of its command (pitch or roll attitude, or
    collective), so that ``y''' = b0 u + f`` with ``b0`` the command's effect on the acceleration.

    Parameters
    ----------
    b0 : float
        Input gain estimate ``|b0|``: acceleration per rad of the command, m/s²/rad (``g`` for the attitude
        channels, the heave control derivative ``|Z_θ0|`` for vzb).
    omega_c : float
        Controller bandwidth, rad/s: state-error feedback gains ``(ω³, 3ω², 3ω)`` (poles at ``−ω_c``).
    omega_o : float
        Observer bandwidth, rad/s: LESO gains ``(4ω, 6ω², 4ω³, ω⁴)``.
    td_r : float
        Speed factor of the channel's 3rd-order tracking differentiator (eq 23), m/s³.
    ref_r : float
        Speed factor of the 2nd-order TD that shapes the channel's reference first (paper Table 4,
        "TD speed v_xb,ref"), m/s³.
    """

    b0: float = field(metadata=_u("m/s^2/rad"))
    omega_c: float = field(metadata=_u("rad/s"))
    omega_o: float = field(metadata=_u("rad/s"))
    td_r: float = field(metadata=_u("m/s^3"))
    ref_r: float = field(metadata=_u("m/s^3"))

    def __post_init__(self) -> None:
        _validate(self)


@dataclass(frozen=True, kw_only=True)
class AxisGains:
    """Inner-loop axis: PI on the attitude error with damping on the body rate (paper Table 5 form).

    ``δ = s (K e + I ∫e dt − D ω)`` with ``e`` the attitude error (rad), ``ω`` the body rate (rad/s) and ``s``
    the sign of the control's effect on that rate.

    Parameters
    ----------
    k : float
        Proportional gain, rad of control per rad of attitude error.
    i : float
        Integral gain, rad of control per rad·s, 1/s.
    damping : float
        Rate damping, rad of control per rad/s, s.
    """

    k: float = field(metadata=_u("1", lo_open=False))
    i: float = field(metadata=_u("1/s", lo_open=False))
    damping: float = field(metadata=_u("s", lo_open=False))

    def __post_init__(self) -> None:
        _validate(self)


@dataclass(frozen=True, kw_only=True)
class ControlLimits:
    """Command and actuator limits (rad).

    Parameters
    ----------
    theta : float
        Largest pitch-attitude command ``|θ_ref|``, rad.
    phi : float
        Largest roll-attitude command ``|φ_ref|``, rad.
    collective_min, collective_max : float
        Collective range at 0.75 R, rad.
    cyclic : float
        Largest cyclic ``|θ_1c|``, ``|θ_1s|``, rad.
    pedal : float
        Largest tail-rotor collective ``|θ_TR|``, rad.
    attitude_rate : float
        Largest rate of the attitude references, rad/s.
    collective_rate : float
        Largest collective rate, rad/s.
    """

    theta: float = field(metadata=_u("rad", hi=math.pi / 2))
    phi: float = field(metadata=_u("rad", hi=math.pi / 2))
    collective_min: float = field(metadata=_u("rad", lo=-math.pi / 4, lo_open=False, hi=math.pi / 4))
    collective_max: float = field(metadata=_u("rad", lo=-math.pi / 4, lo_open=False, hi=math.pi / 4))
    cyclic: float = field(metadata=_u("rad", hi=math.pi / 4))
    pedal: float = field(metadata=_u("rad", hi=math.pi / 3))
    attitude_rate: float = field(metadata=_u("rad/s"))
    collective_rate: float = field(metadata=_u("rad/s"))

    def __post_init__(self) -> None:
        _validate(self)
        if self.collective_min >= self.collective_max:
            raise TrackerError(
                f"ControlLimits.collective_min = {self.collective_min!r} must be below "
                f"collective_max = {self.collective_max!r}"
            )


@dataclass(frozen=True, kw_only=True)
class SlowLandingGains:
    """Near-ground protection and the slow-landing mode the controller is reset to (paper sec. 5.2).

    Parameters
    ----------
    reset_height : float
        Height of the lowest wheel at which the slow-landing mode is entered (latched), m.
    descent_rate : float
        Descent-rate reference of the slow-landing mode, m/s (down positive); also the touchdown rate
        ``v_td`` of the descent-rate envelope.
    deceleration : float
        Deceleration ``a`` of the descent-rate envelope: in every mode the descent-rate reference is capped
        at ``sqrt(v_td² + 2 a h)`` (h the height of the lowest wheel), m/s².
    envelope_height : float
        Height below which the pitch-attitude limit shrinks linearly from ``limits.theta`` to ``theta_max``
        (reached at ``reset_height``), m.
    theta_max : float
        Largest ``|θ_ref|`` at and below ``reset_height``, rad.
    theta : float
        Pitch attitude the reference is brought to in the slow-landing mode, rad.
    attitude_rate : float
        Rate limit of the attitude references on the way to ``(0, theta)``, rad/s.
    forward_deceleration : float
        Deceleration ``a_x`` of the forward-speed envelope: in the tracking mode the forward-speed reference is
        capped at ``sqrt(forward_speed² + 2 a_x h)`` (h the height of the lowest wheel), m/s²; 0 disables it.
    forward_speed : float
        Touchdown forward speed of that envelope, m/s.
    tail_clearance : float
        Tail-wheel pitch limit: the pitch-attitude command is also limited so that every wheel aft of the CG
        stays ``tail_clearance`` above the ground at the CG height predicted ``pitch_lead_time`` ahead
        (:meth:`Tracker.tail_pitch_limit <autorot.tracking.tracker.Tracker.tail_pitch_limit>`), m; 0 disables it.
    pitch_lead_time : float
        Prediction time of that limit (the attitude loop's lag), s.
    landing_deceleration : float
        Descent-rate profile of the slow-landing mode: its reference is ``sqrt(v_td² + 2 a_l h)`` (h the lowest
        wheel's height, ``v_td = descent_rate``), m/s²; 0 keeps the constant ``descent_rate`` (paper sec. 5.2).
    floor_deceleration : float
        Descent-rate floor of the tracking mode below ``floor_height``: the reference is at least
        ``sqrt(v_td² + 2 a_f h)``, m/s² (a plan that ends in a slow final descent would cost rotor energy the
        6-DOF rotor does not have: the descent is kept on a late-cushion profile instead); 0 disables it.
    floor_height : float
        Lowest-wheel height below which the floor acts, m.
    """

    reset_height: float = field(metadata=_u("m"))
    descent_rate: float = field(metadata=_u("m/s", lo_open=False))
    deceleration: float = field(metadata=_u("m/s^2"))
    envelope_height: float = field(metadata=_u("m"))
    theta_max: float = field(metadata=_u("rad", hi=math.pi / 2))
    theta: float = field(metadata=_u("rad", lo=-math.pi / 4, lo_open=False, hi=math.pi / 4))
    attitude_rate: float = field(metadata=_u("rad/s"))
    forward_deceleration: float = field(metadata=_u("m/s^2", lo_open=False))
    forward_speed: float = field(metadata=_u("m/s", lo_open=False))
    tail_clearance: float = field(metadata=_u("m", lo_open=False))
    pitch_lead_time: float = field(metadata=_u("s", lo_open=False, hi=5.0))
    landing_deceleration: float = field(metadata=_u("m/s^2", lo_open=False))
    floor_deceleration: float = field(metadata=_u("m/s^2", lo_open=False))
    floor_height: float = field(metadata=_u("m", lo_open=False))

    def __post_init__(self) -> None:
        _validate(self)
        if self.envelope_height < self.reset_height:
            raise TrackerError(
                f"SlowLandingGains.envelope_height = {self.envelope_height!r} m must be >= "
                f"reset_height = {self.reset_height!r} m"
            )
        if abs(self.theta) > self.theta_max:
            raise TrackerError(f"SlowLandingGains.theta = {self.theta!r} rad must be within ±theta_max")


@dataclass(frozen=True, kw_only=True)
class EnergyGains:
    """Rotor-energy management near the ground: a collective limit scheduled on rotor speed.

    Above ``cushion_height`` (lowest wheel) the collective command may not exceed

        ``θ0,max(Ω) = collective_reserve + s (limits.collective_max − collective_reserve)``,
        ``s = clip((Ω/Ω_0 − rotor_reserve) / rotor_band, 0, 1)``,

    so that the collective authority shrinks as the rotor speed approaches ``rotor_reserve`` and the
    energy left is saved for the final cushion; at and below ``cushion_height`` the limit is
    ``limits.collective_max`` again (what a pilot does: flare, level, cushion at the very end).

    Parameters
    ----------
    rotor_reserve : float
        Rotor speed at which the collective limit reaches ``collective_reserve``, fraction of Ω_0.
    rotor_band : float
        Width of the rotor-speed band over which the limit shrinks, fraction of Ω_0; 0 disables the limiter.
    collective_reserve : float
        Collective limit at and below ``rotor_reserve``, rad.
    cushion_height : float
        Height of the lowest wheel at and below which the limiter is released, m.
    """

    rotor_reserve: float = field(metadata=_u("1", hi=1.5))
    rotor_band: float = field(metadata=_u("1", lo_open=False, hi=1.0))
    collective_reserve: float = field(metadata=_u("rad", lo=-math.pi / 4, lo_open=False, hi=math.pi / 4))
    cushion_height: float = field(metadata=_u("m", lo_open=False))

    def __post_init__(self) -> None:
        _validate(self)


@dataclass(frozen=True, kw_only=True)
class TrackerGains:
    """The whole gain set of the tracker (paper Fig. 1 structure).

    Parameters
    ----------
    period : float
        Controller step ``h``, s (rounded to a whole number of simulator steps by the closed loop).
    k_z : float
        Vertical factor ``K_z`` of eq 26: descent-rate correction per metre of height error, 1/s.
    z_correction_max : float
        Largest descent-rate correction ``|K_z (z_traj − z)|``, m/s (catching up a height error must not
        turn into a dive or a climb that costs rotor energy).
    clock_gain : float
        Height synchronisation of the reference clock: ``dτ/dt = 1 + clock_gain (h_ref(τ) − h)``, 1/(m); 0 flies
        the trajectory on the wall clock.
    clock_rate_min, clock_rate_max : float
        Bounds of ``dτ/dt``.
    k_y : float
        Lateral factor: lateral-velocity correction per metre of cross-track error, 1/s (``>= 0``).
    pitch_feedforward : float
        Scale on the plan's pitch attitude change (and pitch rate) added to the v_xb channel's pitch command
        while tracking (0: off, the ADRC alone; 1: the plan's whole change); the ESO is told it.
    collective_feedforward : float
        The same for the plan's collective (averaged over ``tracker.COLLECTIVE_WINDOW_S``), added to the v_zb
        channel's collective.
    vxb, vyb, vzb : ChannelGains
        ADRC channels (their outputs: pitch and roll attitude references, collective).
    roll, pitch, yaw : AxisGains
        Inner loop on (φ, p), (θ, q) and (ψ, r); the yaw axis is the PI heading stabiliser.
    limits : ControlLimits
    slow_landing : SlowLandingGains
    energy : EnergyGains
        Rotor-speed scheduled collective limit (rotor-energy management near the ground).
    """

    period: float = field(metadata=_u("s", hi=0.1))
    k_z: float = field(metadata=_u("1/s", lo_open=False))
    z_correction_max: float = field(metadata=_u("m/s", lo_open=False))
    clock_gain: float = field(metadata=_u("1/m", lo_open=False))
    clock_rate_min: float = field(metadata=_u("1", lo_open=False, hi=1.0))
    clock_rate_max: float = field(metadata=_u("1", lo=1.0, lo_open=False, hi=10.0))
    k_y: float = field(metadata=_u("1/s", lo_open=False))
    pitch_feedforward: float = field(metadata=_u("1", lo_open=False, hi=2.0))
    collective_feedforward: float = field(metadata=_u("1", lo_open=False, hi=2.0))
    vxb: ChannelGains
    vyb: ChannelGains
    vzb: ChannelGains
    roll: AxisGains
    pitch: AxisGains
    yaw: AxisGains
    limits: ControlLimits
    slow_landing: SlowLandingGains
    energy: EnergyGains

    def __post_init__(self) -> None:
        _validate(self)
        for name, kind in (("vxb", ChannelGains), ("vyb", ChannelGains), ("vzb", ChannelGains),
                           ("roll", AxisGains), ("pitch", AxisGains), ("yaw", AxisGains),
                           ("limits", ControlLimits), ("slow_landing", SlowLandingGains),
                           ("energy", EnergyGains)):  # fmt: skip
            if not isinstance(getattr(self, name), kind):
                raise TrackerError(f"TrackerGains.{name} must be a {kind.__name__}, got {getattr(self, name)!r}")


# ----------------------------------------------------------------------------------------------------------
# TOML loader
# ----------------------------------------------------------------------------------------------------------

_SECTIONS: dict[str, type] = {
    "adrc.vxb": ChannelGains,
    "adrc.vyb": ChannelGains,
    "adrc.vzb": ChannelGains,
    "inner.roll": AxisGains,
    "inner.pitch": AxisGains,
    "inner.yaw": AxisGains,
    "limits": ControlLimits,
    "slow_landing": SlowLandingGains,
    "energy": EnergyGains,
}


def default_gains_path() -> Path:
    """Path of the packaged, tuned gain set ``tracking/gains.toml``."""
    return Path(str(resources.files("autorot.tracking").joinpath("gains.toml")))


def _entry(where: str, name: str, raw: Any, unit: str) -> float:
    if not isinstance(raw, dict) or "value" not in raw or "unit" not in raw:
        raise TrackerError(f"gains file: {where}.{name} must be a table {{ value = ..., unit = ... }}, got {raw!r}")
    file_unit = str(raw["unit"])
    si, factor = _CONVERSIONS.get(file_unit, (file_unit, 1.0))
    if si != unit:
        raise TrackerError(f"gains file: {where}.{name} has unit {file_unit!r}; expected {unit!r}")
    value = raw["value"]
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise TrackerError(f"gains file: {where}.{name} value must be a number, got {value!r}")
    return float(value) * factor


def _table(data: dict, where: str, kind: type) -> Any:
    table = data
    for part in where.split("."):
        if not isinstance(table, dict) or part not in table:
            raise TrackerError(f"gains file: missing table [{where}]")
        table = table[part]
    names = {f.name: f.metadata["unit"] for f in fields(kind)}
    unknown = sorted(set(table) - set(names))
    if unknown:
        raise TrackerError(f"gains file: unknown field(s) {unknown} in [{where}]; expected {sorted(names)}")
    missing = sorted(set(names) - set(table))
    if missing:
        raise TrackerError(f"gains file: missing field(s) {missing} in [{where}]")
    return kind(**{n: _entry(where, n, table[n], u) for n, u in names.items()})


def load_gains(path: str | os.PathLike | None = None) -> TrackerGains:
    """Load a gain set (default: the packaged ``tracking/gains.toml``).

    Parameters
    ----------
    path : path-like, optional
        A TOML file in the ``autorot-tracker-gains/1`` format.

    Returns
    -------
    TrackerGains

    Raises
    ------
    TrackerError
        One line naming the missing, unknown or out-of-range field.
    """
    p = default_gains_path() if path is None else Path(path)
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise TrackerError(f"gains file {str(p)!r} not found") from None
    except tomllib.TOMLDecodeError as exc:
        raise TrackerError(f"gains file {str(p)!r} is not valid TOML: {exc}") from None
    if data.get("format") != GAINS_FORMAT:
        raise TrackerError(f"gains file {str(p)!r}: format {data.get('format')!r}, expected {GAINS_FORMAT!r}")
    sub = {key.split(".")[-1]: _table(data, key, kind) for key, kind in _SECTIONS.items()}
    top = {f.name: f.metadata["unit"] for f in fields(TrackerGains) if "unit" in f.metadata}
    outer = data.get("outer")
    if not isinstance(outer, dict):
        raise TrackerError("gains file: missing table [outer]")
    unknown = sorted(set(outer) - set(top))
    if unknown:
        raise TrackerError(f"gains file: unknown field(s) {unknown} in [outer]; expected {sorted(top)}")
    missing = sorted(set(top) - set(outer))
    if missing:
        raise TrackerError(f"gains file: missing field(s) {missing} in [outer]")
    scalars = {n: _entry("outer", n, outer[n], u) for n, u in top.items()}
    return TrackerGains(**scalars, **sub)
