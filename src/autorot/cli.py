"""The ``autorot`` command: a thin shell that parses, calls one public function, and formats the result.

Every subcommand prints human-readable text by default and one JSON object on stdout with ``--json``; progress
and logs go to stderr. Bad input exits with status 2 and one line on stderr, never a traceback.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Callable, Sequence

import numpy as np

__all__ = ["main"]


class UserError(Exception):
    """An input problem to report as one line (exit status 2)."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, no usage dump
        raise UserError(f"{self.prog}: error: {message}")


def _finite_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
    return value


def _emit(result: dict, as_json: bool, human: Callable[[dict], str]) -> None:
    if as_json:
        sys.stdout.write(json.dumps(result, allow_nan=False) + "\n")
    else:
        sys.stdout.write(human(result) + "\n")


# ------------------------------------------------------------------------------------------------ trim
def _cmd_trim(args: argparse.Namespace) -> None:
    from .model import ModelParams
    from .model.trim import trim
    from .vehicle import load_vehicle

    params = ModelParams(vehicle=load_vehicle(args.vehicle))
    if args.speed < 0:
        raise UserError(f"--speed {args.speed}: must be >= 0 m/s (forward speed)")
    t = trim(args.mode, args.speed, params)
    result = {
        "mode": t.mode,
        "speed_mps": t.speed,
        "vz_mps": t.descent_rate,
        "theta_deg": math.degrees(t.theta),
        "collective_deg": math.degrees(t.collective),
        "cyclic_deg": math.degrees(t.cyclic),
        "power_kw": t.power / 1e3,
        "rotor_pct": 100.0 * t.rotor_speed / params.vehicle.rotor_speed_nominal,
    }

    def human(r: dict) -> str:
        title = "power-on level flight" if r["mode"] == "level" else "steady autorotation"
        return "\n".join(
            [
                f"{params.vehicle.name}: {title} at {r['speed_mps']:.1f} m/s forward speed",
                f"  descent rate     {r['vz_mps']:8.2f} m/s",
                f"  pitch attitude   {r['theta_deg']:8.2f} deg",
                f"  collective 0.75R {r['collective_deg']:8.2f} deg",
                f"  cyclic theta1s   {r['cyclic_deg']:8.2f} deg",
                f"  rotor power      {r['power_kw']:8.1f} kW",
                f"  rotor speed      {r['rotor_pct']:8.1f} %",
            ]
        )

    _emit(result, args.json, human)


def _add_trim(sub) -> None:
    p = sub.add_parser("trim", help="trim the 3-DOF model in level flight or steady autorotation",
                       description="Trim the 3-DOF S-58 model: power-on level flight or steady autorotation "
                                   "(collective, cyclic, attitude and descent rate or power).")  # fmt: skip
    p.add_argument("--mode", required=True, choices=["level", "autorotation"], help="flight condition")
    p.add_argument("--speed", required=True, type=_finite_float, help="forward speed, m/s (0-60)")
    p.add_argument("--vehicle", default="s58", help="vehicle name or TOML file (default s58)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_cmd_trim)


# ------------------------------------------------------------------------------------------------ sim
def _cmd_sim(args: argparse.Namespace) -> None:
    from .sim6dof import run_open_loop
    from .vehicle import load_vehicle

    result = run_open_loop(load_vehicle(args.vehicle), args.speed, args.duration, args.controls)
    if args.csv:
        result.to_csv(args.csv)
    if args.plot:
        from .plotting import plot_sim6dof

        plot_sim6dof(result, args.plot)
    r = result.to_dict()

    def human(r: dict) -> str:
        td = r["touchdown"]
        lines = [
            f"6-DOF open loop from level-flight trim at {r['speed_mps']:.1f} m/s, engine off at t = 0, "
            f"{args.controls} controls",
            f"  simulated {r['sim_time_s']:.2f} s in {r['wall_time_s']:.2f} s wall",
            f"  minimum rotor speed {r['min_rotor_pct']:.1f} %",
        ]
        if td is None:
            lines.append("  no touchdown within the run")
        else:
            lines.append(
                f"  touchdown at t = {td['t_s']:.2f} s: v_z {td['vz_mps']:.2f} m/s, theta {td['theta_deg']:.1f} deg"
            )
        return "\n".join(lines)

    _emit(r, args.json, human)


def _add_sim(sub) -> None:
    p = sub.add_parser("sim", help="open-loop 6-DOF run after an engine failure",
                       description="Trim the 6-DOF blade-element S-58 in power-on level flight, cut the engine "
                                   "at t = 0 and fly open loop.")  # fmt: skip
    p.add_argument("--speed", required=True, type=_finite_float, help="trim forward speed, m/s (0-60)")
    p.add_argument("--duration", type=_finite_float, default=10.0, help="simulated time, s (default 10)")
    p.add_argument("--controls", choices=["frozen"], default="frozen", help="control law (default frozen trim)")
    p.add_argument("--vehicle", default="s58", help="vehicle name or TOML file (default s58)")
    p.add_argument("--csv", help="write the time history to this CSV file")
    p.add_argument("--plot", help="write a figure (PNG) of the time history")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_cmd_sim)


# ------------------------------------------------------------------------------------------------ solve
def _levels(text: str) -> tuple[int, ...]:
    try:
        return tuple(int(t) for t in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a comma-separated list of integers") from None


def _problem(vehicle: str):
    from .dp import Problem
    from .model import ModelParams
    from .vehicle import load_vehicle

    return Problem(model=ModelParams(vehicle=load_vehicle(vehicle)))


def _cmd_solve(args: argparse.Namespace) -> None:
    from .io import SolveSpec, default_cache_dir, solve_to_file

    problem = _problem(args.vehicle)
    spec = SolveSpec(levels=args.levels, r_max=args.max_rank, tol=args.tol, iterations_per_level=args.iterations)
    out = args.out or str(default_cache_dir() / f"value-{problem.digest[:16]}.npz")
    bar = None
    if sys.stderr.isatty() and not args.no_progress:
        from tqdm import tqdm

        bar = tqdm(total=len(spec.levels) * spec.iterations_per_level, unit="it", desc="FT-DP", file=sys.stderr)

    def progress(rec) -> None:
        if bar is not None:
            bar.update(1)
            bar.set_postfix(N=spec.levels[rec.level], rel=f"{rec.rel_residual:.1e}", rank=max(rec.ranks))
        else:
            sys.stderr.write(
                f"iteration {rec.iteration} (N = {spec.levels[rec.level]}, {rec.kind}): relative "
                f"change {rec.rel_residual:.3e}, max rank {max(rec.ranks)}, {rec.wall_time_s:.1f} s\n"
            )

    try:
        vf = solve_to_file(problem, out, spec, progress=progress)
    finally:
        if bar is not None:
            bar.close()
    h = vf.history
    r = {
        "path": str(out),
        "levels": list(spec.levels),
        "iterations": len(h),
        "residuals": [x.rel_residual for x in h],
        "ranks": list(vf.value.ranks),
        "solve_time_s": sum(x.wall_time_s for x in h),
        "bellman_evaluations": sum(x.bellman_nodes for x in h),
        "storage_bytes": int(vf.value.nbytes),
        "status": vf.status,
    }

    def human(r: dict) -> str:
        last = r["residuals"][-1] if r["residuals"] else float("nan")
        return (
            f"value function written to {r['path']} ({r['storage_bytes'] / 1e3:.0f} kB, ranks {r['ranks']})\n"
            f"  {r['iterations']} iterations on levels {r['levels']}, last relative change {last:.2e}, "
            f"status {r['status']}, {r['solve_time_s']:.0f} s, {r['bellman_evaluations']:,} Bellman nodes"
        )

    _emit(r, args.json, human)


def _add_solve(sub) -> None:
    p = sub.add_parser("solve", help="compute the value function by FT dynamic programming",
                       description="Solve the autorotation problem by functional tensor-train dynamic "
                                   "programming (one-way multigrid, modified policy iteration). Writes the "
                                   "value function atomically, with a checkpoint every iteration: run the same "
                                   "command again to resume an interrupted solve.")  # fmt: skip
    p.add_argument("--vehicle", default="s58", help="vehicle name or TOML file (default s58)")
    p.add_argument("--levels", type=_levels, default=(20, 40), help="nodes per dimension per level (default 20,40)")
    p.add_argument("--max-rank", type=int, default=15, help="rank cap r_max (default 15)")
    p.add_argument("--iterations", type=int, default=100, help="iterations per level (default 100)")
    p.add_argument("--tol", type=_finite_float, default=1e-5, help="relative-change tolerance (default 1e-5)")
    p.add_argument("--out", help="value-function file (default: the user cache directory)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_cmd_solve)


# ------------------------------------------------------------------------------------------------ plan
def _state_arg(text: str) -> tuple[float, ...]:
    parts = text.split(",")
    if len(parts) != 6:
        raise argparse.ArgumentTypeError(
            f"{text!r}: need 6 comma-separated values z_m,vx_mps,vz_mps,theta_deg,q_degps,rotor_rpm"
        )
    return tuple(_finite_float(t) for t in parts)


def _initial_state(args: argparse.Namespace, vehicle):
    from .planning.cases import case_state, state_from_edge_units

    if args.case is not None:
        return case_state(args.case, vehicle)
    return state_from_edge_units(*args.state)


def _value_for(problem, path: str | None, progress_stream=sys.stderr):
    """The value function of ``path``, or the cached default one (solved first, with progress, if absent)."""
    from .io import SolveSpec, default_cache_dir, load_value, solve_to_file

    if path is not None:
        return load_value(path, problem).value
    default = default_cache_dir() / f"value-{problem.digest[:16]}.npz"
    if default.is_file():
        return load_value(default, problem).value
    spec = SolveSpec()
    progress_stream.write(
        f"autorot: no value function cached for this problem; solving it once "
        f"(levels {','.join(map(str, spec.levels))}, rank <= {spec.r_max}) into {default}\n"
    )
    return solve_to_file(
        problem,
        default,
        spec,
        progress=lambda rec: progress_stream.write(
            f"  iteration {rec.iteration}: relative change {rec.rel_residual:.2e}\n"
        ),
    ).value


def _cmd_plan(args: argparse.Namespace) -> None:
    from .planning.planner import check_initial_state, plan

    problem = _problem(args.vehicle)
    x0 = check_initial_state(_initial_state(args, problem.model.vehicle), problem)
    result = plan(x0, problem, _value_for(problem, args.value))
    if args.csv:
        from .io import write_text_atomic

        write_text_atomic(args.csv, result.trajectory.to_csv_text())
    if args.plot:
        from .plotting import plot_plans

        plot_plans([result], args.plot, labels=[f"case {args.case}" if args.case else "plan"])
    r = result.to_dict()

    def human(r: dict) -> str:
        td = r["touchdown"]
        head = "SAFE landing" if r["landed_safely"] else "NOT a safe landing"
        lines = [f"{head}: {r['message']}, {r['trajectory_points']} points, planned in {r['plan_time_s'] * 1e3:.0f} ms"]
        if td is not None:
            lines.append(
                f"  touchdown v_z {td['vz_mps']:.2f} m/s, v_x {td['vx_mps']:.2f} m/s, theta {td['theta_deg']:.1f} "
                f"deg, q {td['q_degps']:.1f} deg/s, rotor {td['rotor_pct']:.1f} %"
            )
        lines.append(f"  minimum rotor speed {r['min_rotor_pct']:.1f} %, cost {r['cost']:.1f}")
        return "\n".join(lines)

    _emit(r, args.json, human)


def _add_plan(sub) -> None:
    from .planning.cases import CASES

    p = sub.add_parser(
        "plan",
        help="plan a landing trajectory from an initial state",
        description="Greedy landing trajectory from the FT-DP value function (planner.md sec. 5).",
    )
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--case", choices=list(CASES), help="one of the paper's initial states")
    g.add_argument("--state", type=_state_arg, help='"z_m,vx_mps,vz_mps,theta_deg,q_degps,rotor_rpm"')
    p.add_argument("--value", help="value-function file (default: the cached one, solved first if absent)")
    p.add_argument("--vehicle", default="s58", help="vehicle name or TOML file (default s58)")
    p.add_argument("--csv", help="write the trajectory as CSV (units in the header)")
    p.add_argument("--plot", help="write the paper's Fig. 4 panels for this trajectory (PNG)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_cmd_plan)


# ------------------------------------------------------------------------------------------------ main
_COMMANDS: list[Callable] = [_add_trim, _add_solve, _add_plan, _add_sim]


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="autorot", description="Helicopter autorotation landing planner (FT-DP, S-58).")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for add in _COMMANDS:
        add(sub)
    return parser


def _expected_errors() -> tuple[type[BaseException], ...]:
    from .model.trim import TrimError
    from .vehicle import VehicleError

    return (UserError, VehicleError, TrimError, ValueError, FileNotFoundError, PermissionError, IsADirectoryError)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``autorot`` command; returns the exit status."""
    np.seterr(all="ignore")  # numerics report failures explicitly; no stray warnings on the terminal
    argv = list(sys.argv[1:] if argv is None else argv)
    # "--state -55,20,..." starts with '-', which argparse would take for an option: glue it to its flag
    for i in range(len(argv) - 1):
        if argv[i] == "--state":
            argv[i : i + 2] = [f"--state={argv[i + 1]}", ""]
    argv = [a for a in argv if a != ""]
    try:
        args = build_parser().parse_args(argv)
        args.func(args)
    except _expected_errors() as exc:
        msg = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        if not msg.startswith("autorot"):
            msg = f"autorot: error: {msg}"
        sys.stderr.write(msg + "\n")
        return 2
    except KeyboardInterrupt:
        sys.stderr.write("autorot: interrupted\n")
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
