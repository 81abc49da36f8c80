"""Figures (the paper's and ours). The only module that imports matplotlib (the ``[plot]`` extra)."""

from __future__ import annotations

import os
from pathlib import Path

from ._files import atomic_path

__all__ = [
    "plot_compare",
    "plot_convergence",
    "plot_hv",
    "plot_plans",
    "plot_sim6dof",
    "plot_sweep",
    "plot_tracking",
    "save_figure",
]


def _pyplot():
    try:
        import matplotlib
    except ImportError:  # pragma: no cover - depends on the installation
        raise ImportError("plotting needs matplotlib: pip install 'autorot[plot]'") from None
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig, path: str | os.PathLike) -> Path:
    """Save atomically (temporary file in the same folder, then rename) and close the figure."""
    path = Path(path)
    suffix = path.suffix or ".png"
    try:
        with atomic_path(path, suffix) as tmp:
            fig.savefig(tmp, dpi=120, format=suffix.lstrip("."))
    finally:
        _pyplot().close(fig)
    return path


def plot_sim6dof(result, path=None, *, title=None):
    """Time history of a 6-DOF run (``SimResult`` or ``TimeHistory``): 2 x 3 panels, edge units.

    Panels: height of the lowest wheel and descent rate; body velocities; attitude; rotor speed (hub and
    mean blade); controls; main-rotor thrust and power. Returns the figure; saves it to ``path`` if given.
    """
    plt = _pyplot()

    hist = getattr(result, "history", result)
    names, data = hist.table()
    col = {n: data[:, i] for i, n in enumerate(names)}
    t = col["t_s"]
    fig, ax = plt.subplots(2, 3, figsize=(13, 7), sharex=True, constrained_layout=True)
    a = ax[0, 0]
    a.plot(t, col["height_m"], "k-", label="height of lowest wheel")
    a.set_ylabel("height (m)")
    b = a.twinx()
    b.plot(t, col["vz_mps"], "C3--", label="descent rate")
    b.set_ylabel("descent rate $v_z$ (m/s)", color="C3")
    a.legend(loc="upper right", fontsize=8)
    a = ax[0, 1]
    for key, lab in (
        ("vxb_mps", "$v_{xb}$"),
        ("vyb_mps", "$v_{yb}$"),
        ("vzb_mps", "$v_{zb}$"),
        ("vx_mps", "$v_x$ earth"),
    ):
        a.plot(t, col[key], label=lab)
    a.set_ylabel("velocity (m/s)")
    a.legend(fontsize=8)
    a = ax[0, 2]
    for key, lab in (("phi_deg", r"$\phi$"), ("theta_deg", r"$\theta$")):
        a.plot(t, col[key], label=lab)
    a.set_ylabel("attitude (deg)")
    c = a.twinx()
    c.plot(t, col["psi_deg"], "C2:", label=r"$\psi$")
    c.set_ylabel(r"heading $\psi$ (deg)", color="C2")
    a.legend(fontsize=8, loc="upper left")
    a = ax[1, 0]
    a.plot(t, col["rotor_pct"], "k-", label="hub (tachometer)")
    a.plot(t, 100.0 * hist.blade_speed_fraction, "C1--", label="blades (mean)")
    a.axhline(75.0, color="0.6", lw=0.8, ls=":", label="75 % (paper sec. 5.2)")
    a.set_ylabel(r"rotor speed (% $\Omega_0$)")
    a.legend(fontsize=8)
    a = ax[1, 1]
    for key, lab in (
        ("collective_deg", r"$\theta_0$"),
        ("lateral_cyclic_deg", r"$\theta_{1c}$"),
        ("longitudinal_cyclic_deg", r"$\theta_{1s}$"),
        ("pedal_deg", r"$\theta_{TR}$"),
    ):
        a.plot(t, col[key], label=lab)
    a.set_ylabel("controls (deg)")
    a.legend(fontsize=8)
    a = ax[1, 2]
    a.plot(t, col["thrust_n"] / 1e3, "k-", label="thrust")
    a.set_ylabel("main-rotor thrust (kN)")
    d = a.twinx()
    d.plot(t, col["rotor_power_kw"], "C0--", label="power")
    d.set_ylabel("main-rotor power (kW)", color="C0")
    for a in ax[1]:
        a.set_xlabel("time after engine failure (s)")
    for a in ax.flat:
        a.grid(alpha=0.3)
    td = hist.touchdown
    if td is not None:
        for a in ax.flat:
            a.axvline(td.t, color="C3", lw=0.8)
    fig.suptitle(
        title
        or f"6-DOF {hist.vehicle_name}: open loop after engine failure "
        f"(status: {hist.status.name.lower()}, min rotor {100 * min(hist.rotor_fraction):.1f} %)"
    )
    if path is not None:
        save_figure(fig, path)
    return fig


def _landing_limits(problem=None) -> dict[str, float]:
    """The limits a landing figure draws, from ``problem`` (default ``Problem()``): eq 28's v_z and v_x at
    touchdown, m/s, and the flight box's rotor-speed floor (:meth:`~autorot.dp.problem.Problem.flight_box`: the
    verdict's 60 %, below the default box's 62 % reserve), % of the nominal speed."""
    from .dp import Problem
    from .model import State

    problem = Problem() if problem is None else problem
    floor = problem.flight_box()[0][State.OMEGA] / problem.model.vehicle.rotor_speed_nominal
    return {"vz": problem.landing_vz_max, "vx": problem.landing_vx_max, "rotor_pct": 100.0 * floor}


def _floor_line(ax, rotor_pct: float) -> None:
    ax.axhline(rotor_pct, color="C3", ls="--", lw=0.9, label=f"rotor floor {rotor_pct:g} %")


def plot_plans(results, path=None, *, labels=None, title=None, source=None, problem=None):
    """The paper's Fig. 4 / Fig. 6 layout for one or more planned landings (``PlanResult``), with the controls.

    Panels (3 x 2, against time after the engine failure): descent rate and forward speed with eq 28's touchdown
    limits (dotted), height, rotor speed with the flight box's rotor-speed floor (dashed; a plan is valid only
    above it), collective and longitudinal cyclic (the controls held over each 0.05 s step). ``source`` names the value
    function in the default title (e.g. "exact DP value", "FT-DP value"; default: no name); ``problem`` gives the
    limits (default ``Problem()``). Saves atomically when ``path`` is given; returns the figure.
    """
    import numpy as np

    plt = _pyplot()
    lim = _landing_limits(problem)
    fig, ax = plt.subplots(3, 2, figsize=(10, 9.5), sharex=True, constrained_layout=True)
    labels = labels or [f"plan {i + 1}" for i in range(len(results))]
    for k, (res, lab) in enumerate(zip(results, labels, strict=True)):
        tr, c = res.trajectory, f"C{k}"
        verdict = "safe" if res.landed_safely else "unsafe"
        ax[0, 0].plot(tr.t, tr.x[:, 2], c, label=f"{lab} ({verdict})")
        ax[0, 1].plot(tr.t, tr.x[:, 1], c, label=lab)
        ax[1, 0].plot(tr.t, -tr.x[:, 0], c, label=lab)
        ax[1, 1].plot(tr.t, 100.0 * tr.x[:, 5] / res.rotor_speed_nominal, c, label=lab)
        if len(tr.u):
            u = np.degrees(np.vstack([tr.u, tr.u[-1:]]))  # held from t_i to t_{i+1}: a step plot
            ax[2, 0].step(tr.t, u[:, 0], c, where="post", lw=1.0, label=lab)
            ax[2, 1].step(tr.t, u[:, 1], c, where="post", lw=1.0, label=lab)
    ax[0, 0].axhline(lim["vz"], color="0.5", ls=":", lw=0.9, label=f"touchdown limit {lim['vz']:g} m/s")
    for v in (lim["vx"], -lim["vx"]):
        label = f"touchdown limit +-{lim['vx']:g} m/s" if v > 0 else None
        ax[0, 1].axhline(v, color="0.5", ls=":", lw=0.9, label=label)
    _floor_line(ax[1, 1], lim["rotor_pct"])
    ylabels = ("descent rate $v_z$ (m/s)", "forward speed $v_x$ (m/s)", "height (m)", r"rotor speed (% $\Omega_0$)",
               r"collective $\theta_0$ (deg)", r"longitudinal cyclic $\theta_{1s}$ (deg)")  # fmt: skip
    for a, lab in zip(ax.flat, ylabels, strict=True):
        a.set_ylabel(lab)
        a.grid(alpha=0.3)
    for a in ax[2]:
        a.set_xlabel("time after engine failure (s)")
    ax[0, 0].legend(fontsize=8)
    ax[0, 1].legend(fontsize=8)
    ax[1, 1].legend(fontsize=8)
    what = f"planned from the {source}" if source else "planned from the value function"
    fig.suptitle(title or f"Landing trajectories {what}")
    if path is not None:
        save_figure(fig, path)
    return fig


def plot_compare(comparison, path=None, *, label=None, title=None, source=None, problem=None):
    """The paper's Fig. 5: the value function's plan against the direct method from one initial state (a
    ``Comparison`` of :func:`autorot.analysis.compare.compare`).

    Panels (2 x 2, against time after the engine failure): descent rate, forward speed, height and rotor speed.
    Solid: the planner's rollout; dashed: the direct solution's controls flown on the model (its certificate),
    with the NLP's nodes as dots; dotted: eq 28's touchdown limits; dashed red: the flight box's rotor-speed floor.
    ``source`` names the value function (default "DP plan"; e.g. "FT-DP plan" for an FT-DP value). Saves
    atomically (:func:`save_figure`) when ``path`` is given; returns the figure.
    """
    plt = _pyplot()
    ft, direct = comparison.ftdp, comparison.direct
    om0 = ft.rotor_speed_nominal
    fly, nodes = direct.certificate.trajectory, direct.trajectory
    name = source or "DP plan"
    lim = _landing_limits(problem)
    ft_tag = f"{name} ({'safe' if ft.landed_safely else 'unsafe'}, J {comparison.ftdp_cost:.0f})"
    d_tag = f"direct {direct.solver} ({'safe' if direct.landed_safely else 'unsafe'}, J {comparison.direct_cost:.0f})"
    fig, ax = plt.subplots(2, 2, figsize=(10, 7), sharex=True, constrained_layout=True)
    panels = (
        (ax[0, 0], lambda x: x[:, 2], "descent rate $v_z$ (m/s)"),
        (ax[0, 1], lambda x: x[:, 1], "forward speed $v_x$ (m/s)"),
        (ax[1, 0], lambda x: -x[:, 0], "height (m)"),
        (ax[1, 1], lambda x: 100.0 * x[:, 5] / om0, r"rotor speed (% $\Omega_0$)"),
    )
    for a, f, ylabel in panels:
        a.plot(ft.trajectory.t, f(ft.trajectory.x), "C0-", lw=1.5, label=ft_tag)
        a.plot(fly.t, f(fly.x), "C3--", lw=1.3, label=d_tag)
        a.plot(nodes.t, f(nodes.x), "C3.", ms=4, label="direct: NLP nodes")
        a.set_ylabel(ylabel)
        a.grid(alpha=0.3)
    ax[0, 0].axhline(lim["vz"], color="0.5", ls=":", lw=0.8)
    for v in (lim["vx"], -lim["vx"]):
        ax[0, 1].axhline(v, color="0.5", ls=":", lw=0.8)
    _floor_line(ax[1, 1], lim["rotor_pct"])
    ax[1, 1].legend(fontsize=8)
    for a in ax[1]:
        a.set_xlabel("time after engine failure (s)")
    ax[0, 0].legend(fontsize=8)
    speed = comparison.speedup
    fig.suptitle(
        title
        or f"{name} vs direct method{f' ({label})' if label else ''}: plan {ft.plan_time_s:.2f} s, "
        f"direct solve {direct.solve_time_s:.2f} s (set-up {direct.setup_time_s:.1f} s)"
        + (f", speed-up {speed:.1f}x" if speed is not None else "")
    )
    if path is not None:
        save_figure(fig, path)
    return fig


def plot_convergence(histories, path=None, *, labels=None):
    """The paper's Fig. 3: value norm and relative change against iteration, one line per solve."""
    plt = _pyplot()
    fig, ax = plt.subplots(1, 2, figsize=(10, 4), constrained_layout=True)
    labels = labels or [f"solve {i + 1}" for i in range(len(histories))]
    for hist, lab in zip(histories, labels, strict=True):
        it = [h.iteration for h in hist]
        ax[0].plot(it, [h.value_norm for h in hist], label=lab)
        ax[1].semilogy(it, [h.rel_residual for h in hist], label=lab)
    ax[0].set_ylabel(r"$\|v_k\|$")
    ax[1].set_ylabel(r"$\|v_{k+1} - v_k\| / \|v_{k+1}\|$")
    for a in ax:
        a.set_xlabel("iteration k")
        a.grid(alpha=0.3)
        a.legend(fontsize=8)
    if path is not None:
        save_figure(fig, path)
    return fig


def plot_tracking(result, path=None, *, title=None, rotor_floor_pct=60.0):
    """The paper's Fig. 7 for a tracked 6-DOF landing (a ``TrackResult`` of :func:`autorot.tracking.tracker.track`).

    Panels (2 x 2, edge units, against time after the engine failure): Euler angles, rotor speed, body
    velocities, height of the lowest wheel. Black: the 6-DOF simulation; red: the references the controller
    tracks (height and the heading/attitude and body-velocity references); blue: the part flown after the
    reset to the slow-landing mode; dashed red: the verdict's rotor-speed floor. Saves atomically
    (:func:`save_figure`) when ``path`` is given.

    Parameters
    ----------
    result : TrackResult
    path : path-like, optional
    title : str, optional
    rotor_floor_pct : float
        The safe-landing verdict's rotor floor, % of the nominal speed (default 60, ``SafeLandingLimits``).

    Returns
    -------
    matplotlib.figure.Figure
    """
    import numpy as np

    from .sim6dof import State

    plt = _pyplot()
    hist, log = result.history, result.log
    t = hist.t
    eul = np.degrees(hist.euler)
    vb = hist.x[:, State.U : State.W + 1]  # body velocity (u, v, w)
    t_reset = log.reset_time
    after = t >= t_reset if t_reset is not None else np.zeros(t.shape, dtype=bool)
    la = log.t >= t_reset if t_reset is not None else np.zeros(log.t.shape, dtype=bool)

    def draw(ax, x, y, mask, yref=None, label=""):
        ax.plot(x[~mask], y[~mask], "k-", lw=1.2, label=f"{label} (6-DOF)" if label else "6-DOF")
        if mask.any():
            ax.plot(x[mask], y[mask], "b-", lw=1.6, label="after slow-landing reset" if label == "" else None)
        if yref is not None:
            ax.plot(log.t[~la], yref[~la], "r--", lw=1.0, label="reference" if label == "" else None)
            if la.any():
                ax.plot(log.t[la], yref[la], "r:", lw=1.0)

    fig, ax = plt.subplots(2, 2, figsize=(11, 7), sharex=True, constrained_layout=True)
    a = ax[0, 0]
    names = (r"$\phi$", r"$\theta$", r"$\psi$")
    styles = ("-", "--", ":")
    for k in range(3):
        a.plot(t, eul[:, k], "k" + styles[k], lw=1.2, label=names[k])
        a.plot(log.t, np.degrees(log.attitude_ref[:, k]), "r" + styles[k], lw=0.9, label=names[k] + " ref")
    if after.any():
        a.plot(t[after], eul[after, 1], "b--", lw=1.6)
    a.set_ylabel("Euler angles (deg)")
    a.legend(fontsize=7, ncol=2)
    a = ax[0, 1]
    draw(a, t, 100.0 * hist.rotor_fraction, after)
    _floor_line(a, rotor_floor_pct)
    a.set_ylabel(r"rotor speed (% $\Omega_0$)")
    a.legend(fontsize=7)
    a = ax[1, 0]
    comp = (r"$v_{xb}$", r"$v_{yb}$", r"$v_{zb}$")
    for k in range(3):
        a.plot(t, vb[:, k], "k" + styles[k], lw=1.2, label=comp[k])
        a.plot(log.t, log.vb_ref[:, k], "r" + styles[k], lw=0.9, label=comp[k] + " ref")
    if after.any():
        for k in range(3):
            a.plot(t[after], vb[after, k], "b" + styles[k], lw=1.6)
    a.set_ylabel("body velocity (m/s)")
    a.legend(fontsize=7, ncol=2)
    a = ax[1, 1]
    a.plot(t, hist.height, color="0.6", lw=0.9, label="lowest wheel")
    draw(a, log.t, log.height, la, log.ref_height)
    a.set_ylabel("height (m)")
    a.legend(fontsize=7)
    for a in ax[1]:
        a.set_xlabel("time after engine failure (s)")
    for a in ax.flat:
        a.grid(alpha=0.3)
        if t_reset is not None:
            a.axvline(t_reset, color="b", lw=0.8)
    d = result.to_dict()
    td = d["touchdown"]
    summary = (
        "no touchdown"
        if td is None
        else f"touchdown v_z {td['vz_mps']:.2f} m/s, v_xb {td['vxb_mps']:.2f} m/s, "
        f"θ {td['theta_deg']:.1f}°, φ {td['phi_deg']:.1f}°, Ω {td['rotor_pct']:.0f} %"
    )
    fig.suptitle(
        title
        or f"6-DOF {hist.vehicle_name} tracking a planned autorotation (ADRC): {summary}; "
        f"{'safe' if d['landed_safely'] else 'NOT safe'}, min rotor {d['min_rotor_pct']:.0f} %",
        fontsize=10,
    )
    if path is not None:
        save_figure(fig, path)
    return fig


def plot_hv(result, path=None, *, title=None, planner="value-function plan"):
    """The H-V chart of an :class:`~autorot.analysis.hv.HVResult`, as in a flight manual: height against speed,
    the avoid region shaded between the low and high boundaries, the coarse-grid verdicts as dots.

    Saves atomically (:func:`save_figure`) when ``path`` is given; returns the figure.
    """
    import numpy as np

    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 6), constrained_layout=True)
    v, h = result.speeds_mps, result.heights_m
    colours = {"safe": "C2", "unsafe": "C3", "outside_box": "0.6"}
    for verdict, c in colours.items():
        pts = [(v[i], h[j]) for i in range(len(v)) for j in range(len(h)) if result.verdicts[i, j].value == verdict]
        if pts:
            a = np.array(pts)
            ax.plot(a[:, 0], a[:, 1], ".", color=c, ms=3, label=verdict.replace("_", " "))
    band = np.isfinite(result.low_m)
    top = np.where(np.isfinite(result.high_m), result.high_m, h[-1])
    if band.any():
        ax.fill_between(v, np.where(band, result.low_m, np.nan), np.where(band, top, np.nan), color="C3", alpha=0.3,
                        lw=0, label="avoid region")  # fmt: skip
        ax.plot(v[band], result.low_m[band], "k-", lw=1.5, label="low boundary")
        hi = band & np.isfinite(result.high_m)
        ax.plot(v[hi], result.high_m[hi], "k--", lw=1.5, label="high boundary")
    if result.knee_speed_mps is not None:
        ax.axvline(result.knee_speed_mps, color="0.3", ls=":", lw=1.0, label=f"knee {result.knee_speed_mps:.1f} m/s")
    ax.set_xlabel("forward speed (m/s)")
    ax.set_ylabel("height above ground (m)")
    ax.set_xlim(float(v[0]), float(v[-1]))
    ax.set_ylim(0.0, float(h[-1]) * 1.02)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper right")
    ax.set_title(title or f"H-V diagram: {planner} after a {result.delay_s:g} s frozen-control delay")
    if path is not None:
        save_figure(fig, path)
    return fig


def plot_sweep(result, path=None, *, title=None):
    """Touchdown scatter of a Monte-Carlo sweep (:class:`~autorot.analysis.montecarlo.SweepResult`) against the
    safe-landing limits: descent rate against forward speed, and pitch against roll; safe runs green, unsafe red.

    Saves atomically (:func:`save_figure`) when ``path`` is given; returns the figure.
    """
    import math

    from .tracking.tracker import SafeLandingLimits

    plt = _pyplot()
    limits = SafeLandingLimits()
    o = [x for x in result.outcomes if math.isfinite(x.vz)]
    fig, ax = plt.subplots(1, 2, figsize=(11, 5), constrained_layout=True)
    for ok, c, lab in ((True, "C2", "safe"), (False, "C3", "unsafe")):
        sel = [x for x in o if x.landed_safely == ok]
        if sel:
            ax[0].plot([x.vxb for x in sel], [x.vz for x in sel], "o", color=c, ms=4, alpha=0.7, label=lab)
            ax[1].plot([math.degrees(x.phi) for x in sel], [math.degrees(x.theta) for x in sel], "o", color=c, ms=4,
                       alpha=0.7, label=lab)  # fmt: skip
    vx, vz = limits.vx, limits.vz
    ax[0].plot([-vx, -vx, vx, vx], [0.0, vz, vz, 0.0], "k--", lw=1.0, label="limits")
    ax[0].set_xlabel("touchdown forward speed $v_{xb}$ (m/s)")
    ax[0].set_ylabel("touchdown descent rate $v_z$ (m/s)")
    ph, th = math.degrees(limits.phi), math.degrees(limits.theta)
    ax[1].plot([-ph, -ph, ph, ph, -ph], [-th, th, th, -th, -th], "k--", lw=1.0, label="limits")
    ax[1].set_xlabel(r"touchdown roll $\phi$ (deg)")
    ax[1].set_ylabel(r"touchdown pitch $\theta$ (deg)")
    for a in ax:
        a.grid(alpha=0.3)
        a.legend(fontsize=8)
    s = result.summary()
    no_td = len(result.outcomes) - len(o)
    fig.suptitle(
        title
        or f"Monte-Carlo sweep, {s.runs} runs: {100 * s.safe_rate:.1f} % safe (95 % CI {100 * s.ci95[0]:.1f}-"
        f"{100 * s.ci95[1]:.1f} %)"
        + (f"; {no_td} without touchdown (not shown)" if no_td else ""),
        fontsize=10,
    )
    if path is not None:
        save_figure(fig, path)
    return fig


def plot_feedback(result, path=None, *, plan=None, rotor_speed_nominal=None, rotor_floor_pct=60.0, title=None):
    """A 6-DOF flight under the value function's feedback (:func:`autorot.tracking.feedback.fly_feedback`).

    Panels (2 x 2, edge units, against time after the engine failure): height of the lowest wheel; earth
    velocities v_x (forward) and v_z (down); pitch attitude and collective; rotor speed with the verdict's floor.
    Black: the 6-DOF flight; red dashed: ``plan`` (a :class:`~autorot.planning.Trajectory`, e.g. the 3-DOF plan
    from the same start), for comparison, its rotor speed in percent of ``rotor_speed_nominal`` (rad/s; needed to
    draw it); a blue line at the slow-landing reset; grey: the verdict's rotor floor ``rotor_floor_pct``. Saves
    atomically when ``path`` is given.

    Returns
    -------
    matplotlib.figure.Figure
    """
    import numpy as np

    from .sim6dof import Control

    plt = _pyplot()
    hist = result.history
    t = hist.t
    v = hist.earth_velocity
    fig, ax = plt.subplots(2, 2, figsize=(11, 7), sharex=True, constrained_layout=True)
    a = ax[0, 0]
    a.plot(t, hist.height, "k-", lw=1.2, label="6-DOF, lowest wheel")
    if plan is not None:
        a.plot(plan.t, -plan.x[:, 0], "r--", lw=1.0, label="3-DOF plan from the start")
    a.set_ylabel("height (m)")
    a = ax[0, 1]
    a.plot(t, v[:, 0], "k-", lw=1.2, label=r"$v_x$ (6-DOF)")
    a.plot(t, v[:, 2], "k--", lw=1.2, label=r"$v_z$ (6-DOF)")
    if plan is not None:
        a.plot(plan.t, plan.x[:, 1], "r-", lw=0.9, label=r"$v_x$ plan")
        a.plot(plan.t, plan.x[:, 2], "r--", lw=0.9, label=r"$v_z$ plan")
    a.set_ylabel("earth velocity (m/s)")
    a = ax[1, 0]
    a.plot(t, np.degrees(hist.euler[:, 1]), "k-", lw=1.2, label=r"$\theta$ (6-DOF)")
    a.plot(t, np.degrees(hist.u[:, Control.COLLECTIVE]), "k:", lw=1.2, label=r"collective $\theta_0$ (6-DOF)")
    if plan is not None:
        a.plot(plan.t, np.degrees(plan.x[:, 3]), "r-", lw=0.9, label=r"$\theta$ plan")
        a.plot(plan.t[: len(plan.u)], np.degrees(plan.u[:, 0]), "r:", lw=0.9, label=r"$\theta_0$ plan (3-DOF)")
    a.set_ylabel("angle (deg)")
    a = ax[1, 1]
    a.plot(t, 100.0 * hist.rotor_fraction, "k-", lw=1.2, label="6-DOF")
    if plan is not None and rotor_speed_nominal:
        a.plot(plan.t, 100.0 * plan.x[:, 5] / rotor_speed_nominal, "r--", lw=1.0, label="plan")
    a.axhline(rotor_floor_pct, color="0.6", lw=0.8, ls=":", label="verdict's floor")
    a.set_ylabel(r"rotor speed (% $\Omega_0$)")
    for a in ax[1]:
        a.set_xlabel("time after engine failure (s)")
    for a in ax.flat:
        a.grid(alpha=0.3)
        a.legend(fontsize=7)
        if result.reset_time is not None:
            a.axvline(result.reset_time, color="b", lw=0.8)
    d = result.to_dict()
    td = d["touchdown"]
    summary = ("no touchdown" if td is None else f"touchdown v_z {td['vz_mps']:.2f} m/s, v_xb {td['vxb_mps']:.2f} m/s, "
               f"θ {td['theta_deg']:.1f}°, φ {td['phi_deg']:.1f}°")  # fmt: skip
    fig.suptitle(f"{title or '6-DOF flight under value-function feedback'}: {summary}; "
                 f"{'safe' if d['landed_safely'] else 'NOT safe'}, min rotor {d['min_rotor_pct']:.0f} %", fontsize=10)
    if path is not None:
        save_figure(fig, path)
    return fig
