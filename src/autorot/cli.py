"""The ``autorot`` command: a thin shell that parses, calls one public function, and formats the result.

Every subcommand prints human-readable text by default and one JSON object on stdout with ``--json``; progress
and logs go to stderr. Every input (counts, ranges, output paths, the size of a solve) is checked before the work
starts; bad input exits with status 2 and one line ``autorot <command>: error: ...`` on stderr, never a
traceback. Exit status (design.md; each command's ``--help`` lists its own): 0 done (plan, track, compare: a
safe landing), 3 done but the landing is not safe, 2 bad input, 130 interrupted.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import math
import os
import re
import sys
import threading
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager

import numpy as np

__all__ = ["EXIT_BAD_INPUT", "EXIT_INTERRUPTED", "EXIT_OK", "EXIT_UNSAFE", "main"]

EXIT_OK = 0  # done (plan, track, compare: the landing is safe)
EXIT_UNSAFE = 3  # done, but the landing is not safe
EXIT_BAD_INPUT = 2  # refused before any work (or an output could not be written), one line on stderr
EXIT_INTERRUPTED = 130  # Ctrl-C (autorot solve keeps a resumable checkpoint)


GAINS_HELP = ("tracker gain set, a TOML file in the format of the packaged autorot/tracking/gains.toml (default: "
              "the packaged set)")


class UserError(Exception):
    """An input problem to report as one line (exit status 2)."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, no usage dump
        raise UserError(f"{self.prog}: error: {message}")


class _Formatter(argparse.HelpFormatter):
    """argparse's wrapping, except that a text with line breaks (the exit-status epilog) keeps its lines."""

    def _fill_text(self, text: str, width: int, indent: str) -> str:
        if "\n" in text:
            return "\n".join(indent + line for line in text.splitlines())
        return super()._fill_text(text, width, indent)


def _epilog(*, verdict: bool = False, interrupted: str = "") -> str:
    """The exit-status table of a command's ``--help``."""
    done = ("0    a safe landing (the verdict of the command's model)\n  3    computed, but the landing is not safe"
            if verdict else "0    done")  # fmt: skip
    return (f"exit status:\n  {done}\n  2    bad input, refused before any work with one line on stderr "
            "('autorot <command>: error: ...'), or\n       an output file that could not be written (what was "
            f"computed is still printed)\n  130  interrupted (Ctrl-C){interrupted}")


def _subparser(sub, name: str, *, verdict: bool = False, interrupted: str = "", **kwargs) -> argparse.ArgumentParser:
    return sub.add_parser(name, formatter_class=_Formatter, epilog=_epilog(verdict=verdict, interrupted=interrupted),
                          **kwargs)  # fmt: skip


def _finite_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
    return value


def _parse_int(text: str) -> int:
    try:
        return int(text.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None


def _int_in(lo: int, hi: int, what: str) -> Callable[[str], int]:
    """An argparse type: an integer in [lo, hi] (``what`` says what it counts, for the error line)."""

    def parse(text: str) -> int:
        value = _parse_int(text)
        if not lo <= value <= hi:
            raise argparse.ArgumentTypeError(f"{value} is out of range: {what}, an integer in [{lo}, {hi}]")
        return value

    return parse


def _float_in(lo: float, hi: float, unit: str, *, open_lo: bool = False,
              open_hi: bool = False) -> Callable[[str], float]:  # fmt: skip
    """An argparse type: a finite number in [lo, hi] in ``unit`` (``open_lo``, ``open_hi``: the end excluded)."""
    unit = f" {unit}" if unit else ""

    def parse(text: str) -> float:
        value = _finite_float(text)
        if not ((lo < value if open_lo else lo <= value) and (value < hi if open_hi else value <= hi)):
            raise argparse.ArgumentTypeError(f"{value:g}{unit} is out of range: must be in {'(' if open_lo else '['}"
                                             f"{lo:g}, {hi:g}{')' if open_hi else ']'}{unit}")  # fmt: skip
        return value

    return parse


_SIZE = re.compile(r"^\s*([0-9]*\.?[0-9]+(?:e[+-]?[0-9]+)?)\s*([kmgt]?)i?b?\s*$", re.IGNORECASE)


def _memory_size(text: str) -> int:
    """``--max-memory``: bytes, or with a suffix k, M, G, T (powers of 1024; ``8G``, ``500MB``, ``1.5GiB``)."""
    m = _SIZE.match(text)
    if m is None:
        raise argparse.ArgumentTypeError(f"{text!r} is not a memory size (bytes, or e.g. 500M, 8G)")
    unit = m.group(2).lower()
    value = float(m.group(1)) * (1024 ** ("kmgt".index(unit) + 1) if unit else 1)
    if not (math.isfinite(value) and value >= 2**20):
        raise argparse.ArgumentTypeError(f"{text!r}: must be at least 1M (1 MiB)")
    return int(value)


def _output(suffixes: tuple[str, ...], what: str, *, figure: bool = False) -> Callable[[str], str]:
    """An argparse type: an output file that can be written (checked now, before any work; nothing is left)."""

    def parse(text: str) -> str:
        from ._files import OutputPathError, check_output_path

        if figure and importlib.util.find_spec("matplotlib") is None:
            raise argparse.ArgumentTypeError(f"{text}: writing a figure needs matplotlib: pip install 'autorot[plot]'")
        try:
            check_output_path(text, suffixes, what=what)
        except OutputPathError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None
        return text

    return parse


_FIGURE = _output((".png", ".pdf", ".svg"), "figure", figure=True)
_CSV = _output((".csv",), "CSV file")


def _write_outputs(writes: Sequence[tuple[str, Callable[[], object]]]) -> list[str]:
    """Run each ``(option, write)``; return one line per failure (the others are still written, each write is
    atomic, so no file is left half-written)."""
    failed = []
    for option, write in writes:
        try:
            write()
        except (OSError, ValueError, ImportError) as exc:
            text = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            failed.append(f"{option}: {text}")
    return failed


def _fail_after_output(failed: list[str]) -> None:
    """After the results were printed: one error line for the first output that could not be written."""
    if failed:
        raise UserError(failed[0] + ("" if len(failed) == 1 else f" (and {len(failed) - 1} more)"))


@contextmanager
def _notice_if_slow(message: str, after_s: float = 3.0) -> Iterator[None]:
    """Write ``message`` to stderr if the block is still running after ``after_s`` seconds."""
    timer = threading.Timer(after_s, lambda: (sys.stderr.write(message + "\n"), sys.stderr.flush()))
    timer.daemon = True
    timer.start()
    try:
        yield
    finally:
        timer.cancel()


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
    p = _subparser(sub, "trim", help="trim the 3-DOF model in level flight or steady autorotation",
                       description="Trim the 3-DOF S-58 model: power-on level flight or steady autorotation "
                                   "(collective, cyclic, attitude and descent rate or power).")  # fmt: skip
    p.add_argument("--mode", required=True, choices=["level", "autorotation"], help="flight condition")
    p.add_argument("--speed", required=True, type=_finite_float, help="forward speed, m/s (0-60)")
    p.add_argument("--vehicle", default="s58", help="vehicle name or TOML file (default s58)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_cmd_trim)


# ------------------------------------------------------------------------------------------------ sim
GROUND_EFFECT_HELP = ("the paper's 6-DOF model: no ground effect on the main-rotor inflow (default: "
                      "Cheeseman-Bennett's, as in the 3-DOF planning model)")  # fmt: skip


def _model_6dof(vehicle, no_ground_effect: bool):
    """The 6-DOF model of ``vehicle`` with or without ground effect (``--no-ground-effect``)."""
    from .sim6dof import HelicopterModel, ModelConfig

    return HelicopterModel.from_vehicle(vehicle, ModelConfig(ground_effect=not no_ground_effect))


def _cmd_sim(args: argparse.Namespace) -> None:
    from .sim6dof import ModelConfig, run_open_loop
    from .vehicle import load_vehicle

    result = run_open_loop(load_vehicle(args.vehicle), args.speed, args.duration, args.controls,
                           model_config=ModelConfig(ground_effect=not args.no_ground_effect))  # fmt: skip
    writes = []
    if args.csv:
        writes.append(("--csv", lambda: result.to_csv(args.csv)))
    if args.plot:
        from .plotting import plot_sim6dof

        writes.append(("--plot", lambda: plot_sim6dof(result, args.plot)))
    failed = _write_outputs(writes)
    r = result.to_dict()

    def human(r: dict) -> str:
        td = r["touchdown"]
        lines = [
            f"6-DOF open loop from level-flight trim at {r['speed_mps']:.1f} m/s, engine off at t = 0, "
            f"{args.controls} controls" + (", no ground effect" if args.no_ground_effect else ""),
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
    _fail_after_output(failed)


def _add_sim(sub) -> None:
    p = _subparser(sub, "sim", help="open-loop 6-DOF run after an engine failure",
                       description="Trim the 6-DOF blade-element S-58 in power-on level flight, cut the engine "
                                   "at t = 0 and fly open loop.")  # fmt: skip
    p.add_argument("--speed", required=True, type=_finite_float, help="trim forward speed, m/s (0-60)")
    p.add_argument("--duration", type=_finite_float, default=10.0, help="simulated time, s (default 10)")
    p.add_argument("--controls", choices=["frozen"], default="frozen", help="control law (default frozen trim)")
    p.add_argument("--vehicle", default="s58", help="vehicle name or TOML file (default s58)")
    p.add_argument("--no-ground-effect", action="store_true", help=GROUND_EFFECT_HELP)
    p.add_argument("--csv", type=_CSV, help="write the time history to this CSV file (.csv)")
    p.add_argument("--plot", type=_FIGURE, help="write a figure of the time history (.png, .pdf or .svg)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_cmd_sim)


# ------------------------------------------------------------------------------------------------ solve
def _levels(text: str) -> tuple[int, ...]:
    from .io import MAX_LEVEL_NODES

    try:
        levels = tuple(int(t) for t in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a comma-separated list of integers") from None
    for n in levels:
        if not 3 <= n <= MAX_LEVEL_NODES:
            raise argparse.ArgumentTypeError(f"{n} is out of range: nodes per dimension, an integer in "
                                             f"[3, {MAX_LEVEL_NODES}]")  # fmt: skip
    if list(levels) != sorted(levels):
        raise argparse.ArgumentTypeError(f"{','.join(map(str, levels))}: levels must increase (one-way multigrid, "
                                         "coarse to fine)")  # fmt: skip
    return levels


TOUCHDOWN_HELP = ("what the planning model's height is the height of: the lowest wheel (the instant the aircraft "
                  "touches down) or the paper's reference point, the main wheels at level attitude (default: the "
                  "packaged value function's, %(default)s)")


def _add_touchdown(p) -> None:
    from .dp.problem import DEFAULT_TOUCHDOWN
    from .model._params import TOUCHDOWN_OPTIONS

    p.add_argument("--touchdown", choices=list(TOUCHDOWN_OPTIONS), default=DEFAULT_TOUCHDOWN, help=TOUCHDOWN_HELP)


WIND_HELP = ("steady wind along the track the planner is told of, m/s (tailwind positive; default 0): planned "
             "with the value-function family's blend at that wind (packaged members at -5, 0 and 5 m/s) or with "
             "--value, a file solved for it")
MASS_HELP = ("gross mass the planner is told of, kg (default: the vehicle's): planned with the family's blend at "
             "that mass (packaged members at 0.9, 1 and 1.1 times the vehicle's, 4050-4950 kg for the S-58) or "
             "with --value, a file solved for it")


def _add_air(p) -> None:
    p.add_argument("--wind", type=_finite_float, default=0.0, help=WIND_HELP)
    p.add_argument("--mass", type=_finite_float, help=MASS_HELP)


def _mass_factor(args: argparse.Namespace, problem) -> float:
    """``--mass`` (kg) as a fraction of the vehicle's mass (1 without it); a mass <= 0 is one line."""
    mass = problem.model.vehicle.mass if args.mass is None else args.mass
    if not mass > 0.0:
        raise UserError(f"--mass {args.mass:g} kg: must be positive")
    return mass / problem.model.vehicle.mass


def _air_problem(args: argparse.Namespace, base) -> tuple[object, float]:
    """``(problem, mass factor)``: ``base`` with ``--wind`` and ``--mass``. Without ``--value`` the packaged
    family is what will plan, so the mass is checked in kg against its members here, before any work (the
    wind is checked when the family is read)."""
    from .io import FAMILY_MASS_FACTORS, family_member_problem

    factor = _mass_factor(args, base)
    if args.value is None and (args.wind != 0.0 or factor != 1.0):
        kg = base.model.vehicle.mass
        lo, hi = FAMILY_MASS_FACTORS[0], FAMILY_MASS_FACTORS[-1]
        if not lo * (1 - 1e-12) <= factor <= hi * (1 + 1e-12):
            raise UserError(f"--mass {args.mass:g} kg: the value functions cover [{lo * kg:g}, {hi * kg:g}] kg "
                            f"(members at {', '.join(f'{m * kg:g}' for m in FAMILY_MASS_FACTORS)} kg)")  # fmt: skip
        factor = min(max(factor, lo), hi)  # a kg rounding at an end member
    return family_member_problem(args.wind, factor, base), factor


def _planning_policy(args: argparse.Namespace, base, air: tuple[object, float], command: str):
    """``(policy, method)`` for ``air = (problem, mass factor)`` of :func:`_air_problem` from ``base``: the
    default value (or ``--value``) in still air at the vehicle's mass or with ``--value``, else the packaged
    family's blend at ``--wind`` and that mass (exact DP members); ``method`` as :func:`_value_for`'s."""
    from .io import ValueFamily

    problem, factor = air
    if args.value is not None or (args.wind == 0.0 and factor == 1.0):
        return _value_for(problem, args.value, command)
    return ValueFamily.packaged(base).policy(args.wind, factor), "exact DP"


def _problem(vehicle: str, touchdown: str):
    from .dp import Problem
    from .model import ModelParams
    from .vehicle import load_vehicle

    return Problem.with_touchdown(touchdown, model=ModelParams(vehicle=load_vehicle(vehicle)))


def _cmd_solve(args: argparse.Namespace) -> None:
    from ._files import OutputPathError, check_output_path
    from .io import default_cache_dir, solve_budget, solve_to_file

    problem = _problem(args.vehicle, args.touchdown)
    spec = _solve_spec(args)
    out = args.out
    if out is None:  # the user cache: made if absent, then checked like a path given
        cache = default_cache_dir()
        try:
            cache.mkdir(parents=True, exist_ok=True)
            out = str(check_output_path(cache / f"value-{problem.digest[:16]}.npz", (".npz",), what="value file"))
        except OSError as exc:
            raise UserError(f"the cache folder {cache} is not writable ({exc}): give --out FILE") from None
    estimate, _ = solve_budget(problem, spec, args.max_memory)  # refused here if it does not fit
    sys.stderr.write(f"autorot solve: {estimate.describe()}\n")
    bar = None
    if sys.stderr.isatty() and not args.no_progress:
        from tqdm import tqdm

        exact = spec.solver == "exact"  # its bar counts Bellman sweeps, moved along inside each (minutes long)
        bar = tqdm(total=len(spec.levels) * spec.iterations_per_level, unit="sweep" if exact else "it",
                   desc="exact DP" if exact else "FT-DP", file=sys.stderr,
                   bar_format="{l_bar}{bar}| {n:.2f}/{total} [{elapsed}<{remaining}{postfix}]" if exact else None)
    bellman_done = [0]

    def sweep_progress(done: int, total: int) -> None:
        if bar is not None:
            bar.n = bellman_done[0] + done / total
            bar.refresh()

    def progress(rec) -> None:
        bellman_done[0] += rec.kind == "bellman"
        if bar is not None:
            if spec.solver == "exact":
                bar.n = bellman_done[0]
            else:
                bar.update(1)
            extra = {} if math.isnan(rec.holdout_residual) else {"holdout": f"{rec.holdout_residual:.1e}"}
            bar.set_postfix(N=spec.levels[rec.level], rel=f"{rec.rel_residual:.1e}", rank=max(rec.ranks), **extra)
        else:
            holdout = "" if math.isnan(rec.holdout_residual) else f"holdout residual {rec.holdout_residual:.3e}, "
            sys.stderr.write(
                f"iteration {rec.iteration} (N = {spec.levels[rec.level]}, {rec.kind}): relative "
                f"change {rec.rel_residual:.3e}, {holdout}max rank {max(rec.ranks)}, {rec.wall_time_s:.1f} s\n"
            )

    try:
        vf = solve_to_file(problem, out, spec, progress=progress, sweep_progress=sweep_progress,
                           max_memory=args.max_memory)  # fmt: skip
    except KeyboardInterrupt:
        if bar is not None:
            bar.close()
            bar = None
        sys.stderr.write(f"autorot solve: the checkpoint {out}.partial.npz is kept: run the same command again to "
                         "resume\n")  # fmt: skip
        raise
    except OutputPathError as exc:
        raise UserError(f"--out {out}: {exc}") from None
    finally:
        if bar is not None:
            bar.close()
    h = vf.history
    writes = []
    if args.plot:
        from .plotting import plot_convergence

        label = f"N = {','.join(map(str, spec.levels))}, r <= {spec.r_max}"
        writes.append(("--plot", lambda: plot_convergence([h], args.plot, labels=[label])))
    failed = _write_outputs(writes)
    r = {
        "path": str(out),
        "levels": list(spec.levels),
        "iterations": len(h),
        "residuals": [x.rel_residual for x in h],
        "holdout_residuals": [x.holdout_residual if math.isfinite(x.holdout_residual) else None for x in h],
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
    _fail_after_output(failed)


def _solver_specs():
    """The defaults of ``autorot solve`` per solver: FT-DP's (SolveSpec()) and the exact solver's (the
    packaged value function's recipe, io.EXACT_SPEC)."""
    from .io import EXACT_SPEC, SolveSpec

    return {"ft": SolveSpec(), "exact": EXACT_SPEC}


# options of `autorot solve` whose default depends on --solver (argparse default None, filled in _solve_spec)
_PER_SOLVER = ("levels", "r_max", "iterations_per_level", "tol", "policy_sweeps", "grid", "z_power")


def _solve_spec(args: argparse.Namespace):
    from dataclasses import replace

    base = _solver_specs()[args.solver]
    given = {k: getattr(args, k) for k in _PER_SOLVER if getattr(args, k) is not None}
    return replace(base, scheme=args.scheme, dt=args.dt, estimator=args.estimator, **given)


def _add_solve(sub) -> None:
    p = _subparser(sub, "solve", interrupted=": the checkpoint FILE.partial.npz is kept; the same command resumes",
                   help="compute the value function (exact DP on the landing grid, or FT-DP)",
                       description="Solve the autorotation problem by dynamic programming: the exact full-grid "
                                   "iteration on the landing grid, compressed to a function train (the default, "
                                   "the packaged value function's recipe), or functional tensor-train DP "
                                   "(--solver ft: one-way multigrid, modified policy iteration). Writes the value "
                                   "function atomically, with a checkpoint every iteration: run the same command "
                                   "again to resume an interrupted solve. Before it starts, the solve's nodes, "
                                   "memory and time are estimated (on stderr) and a solve that does not fit in the "
                                   "free memory (or --max-memory) is refused.")  # fmt: skip
    p.add_argument("--vehicle", default="s58", help="vehicle name or TOML file (default s58)")
    _add_touchdown(p)
    from .io import GRID_KINDS

    specs = _solver_specs()
    d, f = specs["exact"], specs["ft"]

    def both(name: str, show=str) -> str:
        return f"default {show(getattr(d, name))} (exact), {show(getattr(f, name))} (ft)"

    levels = lambda v: ",".join(map(str, v))  # noqa: E731
    p.add_argument("--solver", choices=["exact", "ft"], default="exact",
                   help="exact: full-grid iteration, compressed to the rank cap at the end (grids up to ~10^6 "
                        "nodes; --iterations counts Bellman sweeps); ft: FT-DP, the paper's method (default exact)")
    p.add_argument("--levels", type=_levels, dest="levels", default=None,
                   help=f"nodes per dimension (landing grid: heights) per level ({both('levels', levels)}; the "
                        "paper: 20,40)")  # fmt: skip
    p.add_argument("--max-rank", type=_int_in(1, 200, "the rank cap"), dest="r_max", default=None, metavar="R",
                   help=f"rank cap r_max, 1-200 ({both('r_max')}; the paper: 15)")
    p.add_argument("--iterations", type=_int_in(1, 100_000, "iterations per level"), dest="iterations_per_level",
                   default=None, metavar="N", help=f"iterations per level, >= 1 ({both('iterations_per_level')})")
    p.add_argument("--tol", type=_float_in(0.0, 1.0, "", open_lo=True, open_hi=True), default=None,
                   help=f"relative-change tolerance, in (0, 1) ({both('tol')})")
    p.add_argument(
        "--scheme",
        choices=["semi_lagrangian", "mca"],
        default=f.scheme,
        help=f"discretisation of the dynamics (default {f.scheme}; the paper's is mca)",
    )
    p.add_argument("--dt", type=_float_in(0.0, 10.0, "s", open_lo=True), default=f.dt,
                   help=f"semi-Lagrangian step, s (default {f.dt:g})")
    p.add_argument("--estimator", choices=["single", "double"], default=f.estimator,
                   help=f"FT-DP: Bellman minimum on one train or chosen on one and priced on a second (double, "
                        f"twice the work; less biased low) (default {f.estimator})")  # fmt: skip
    p.add_argument("--grid", choices=list(GRID_KINDS), default=None,
                   help=f"nodes of each level: LEVELS per dimension, or LEVELS heights and fewer nodes elsewhere, "
                        f"among them the safe-landing limits (13 -> 13x10x10x9x7x7), or flare: the landing grid "
                        f"with more nodes where the touchdown is decided (20 -> 20x13x13x11x9x9) "
                        f"({both('grid')})")  # fmt: skip
    p.add_argument("--policy-sweeps", type=_int_in(0, 1000, "fixed-policy sweeps"), default=None, metavar="N",
                   help=f"fixed-policy sweeps after each Bellman sweep ({both('policy_sweeps')})")
    p.add_argument("--z-power", type=_float_in(1.0, 4.0, ""), default=None, metavar="P",
                   help=f"height nodes clustered at the ground, z_k = z_min (1 - k/(N-1))^P ({both('z_power')})")
    p.add_argument("--out", type=_output((".npz",), "value file"),
                   help="value-function file, .npz (default: the user cache directory)")
    p.add_argument("--max-memory", type=_memory_size, default=None, metavar="SIZE",
                   help="refuse a solve whose estimated peak memory exceeds SIZE (bytes, or 500M, 8G; default: the "
                        "memory free now)")  # fmt: skip
    p.add_argument("--plot", type=_FIGURE, help="write the convergence history as the paper's Fig. 3 (.png, .pdf, "
                   ".svg)")  # fmt: skip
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


def _add_initial_state(p: argparse.ArgumentParser) -> None:
    """The ``--case | --state`` pair of the commands that start from one initial state."""
    from .planning.cases import CASES

    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--case", choices=list(CASES), help="one of the paper's initial states")
    g.add_argument("--state", type=_state_arg, help='"z_m,vx_mps,vz_mps,theta_deg,q_degps,rotor_rpm"')


def _initial_state(args: argparse.Namespace, vehicle):
    from .planning.cases import case_state, state_from_edge_units

    if args.case is not None:
        return case_state(args.case, vehicle)
    return state_from_edge_units(*args.state)


def _value_for(problem, path: str | None, command: str, progress_stream=None):
    """``(policy, name)``: the greedy policy (a ValuePolicy) of the value function in ``path``, or of the default
    one (the user's cache, the packaged file, or a solve with progress), and the name of the method that made it
    ("exact DP" or "FT-DP"). What takes long the first time (compiling the kernels, the first use of a value
    file) says so on stderr."""
    from .io import default_value, load_value
    from .planning.policy import kernels_cached

    stream = progress_stream or sys.stderr

    def say(msg: str) -> None:
        stream.write(msg + "\n")
        stream.flush()

    vf = load_value(path, problem) if path is not None else default_value(problem, progress=say)
    if kernels_cached() is False:
        say(f"autorot {command}: compiling the planner's kernels once, ~20 s (numba caches them for later runs)")
    with _notice_if_slow(f"autorot {command}: still loading the planner's kernels and the value function's tables "
                         "(the first use of the kernels or of a value file takes longer, later runs do not)"):
        policy = vf.policy(problem)
    return policy, ("FT-DP" if vf.spec.solver == "ft" else "exact DP")


def _cmd_plan(args: argparse.Namespace) -> int:
    from .planning.planner import check_initial_state, plan
    from .planning.repair import RolloutRepair

    base = _problem(args.vehicle, args.touchdown)
    air = _air_problem(args, base)
    problem = air[0]
    policy, _ = _planning_policy(args, base, air, "plan")
    x0 = check_initial_state(_initial_state(args, problem.model.vehicle), problem)
    result = plan(x0, problem, policy, repair_with=None if args.no_repair else RolloutRepair())
    writes = []
    if args.csv:
        from .io import write_text_atomic

        writes.append(("--csv", lambda: write_text_atomic(args.csv, result.trajectory.to_csv_text())))
    if args.plot:
        from .plotting import plot_plans

        writes.append(("--plot", lambda: plot_plans([result], args.plot,
                                                    labels=[f"case {args.case}" if args.case else "plan"])))
    failed = _write_outputs(writes)
    r = result.to_dict()

    def human(r: dict) -> str:
        td = r["touchdown"]
        head = "SAFE landing" if r["landed_safely"] else "NOT a safe landing"
        load = f" (+ {r['kernel_load_s']:.1f} s loading the kernels, once)" if r["kernel_load_s"] >= 0.5 else ""
        lines = [f"{head}: {r['message']}, {r['trajectory_points']} points, planned in "
                 f"{r['plan_time_s'] * 1e3:.0f} ms{load}"]  # fmt: skip
        if td is not None:
            lines.append(
                f"  touchdown v_z {td['vz_mps']:.2f} m/s, v_x {td['vx_mps']:.2f} m/s, theta {td['theta_deg']:.1f} "
                f"deg, q {td['q_degps']:.1f} deg/s, rotor {td['rotor_pct']:.1f} %"
            )
        line = f"  minimum rotor speed {r['min_rotor_pct']:.1f} %, cost {r['cost']:.1f}"
        if r["predicted_cost"] is not None:
            line += f" (the value function predicted {r['predicted_cost']:.1f})"
        lines.append(line)
        rep = r["repair"]
        if rep is not None:
            lines.append(f"  the greedy plan did not land ({rep['greedy_message']}, cost {rep['greedy_cost']:.1f}); "
                         + (f"repaired from t = {rep['branch_t_s']:.2f} s, holding collective "
                            f"{rep['held_control_deg'][0]:.1f} deg, cyclic {rep['held_control_deg'][1]:.1f} deg "
                            f"for {rep['hold_s']:.2f} s, then greedy" if rep["branch_t_s"] is not None
                            else "no repair found")
                         + f" ({rep['continuations']} continuations flown)")  # fmt: skip
        return "\n".join(lines)

    _emit(r, args.json, human)
    _fail_after_output(failed)
    return EXIT_OK if result.landed_safely else EXIT_UNSAFE


VALUE_HELP = ("value-function file (default: the cached one, else the packaged one: the exact full-grid "
              "semi-Lagrangian DP on the landing grid, compressed to a function train)")


def _add_plan(sub) -> None:
    p = _subparser(
        sub,
        "plan",
        verdict=True,
        help="plan a landing trajectory from an initial state",
        description="Greedy landing trajectory from a value function (planner.md sec. 5), repaired by rollout "
        "where the greedy plan does not land. The packaged value function is the exact full-grid semi-Lagrangian "
        "DP on the landing grid, compressed to a function train; `autorot solve --solver ft` makes an FT-DP one "
        "(the paper's method). plan_time_s excludes the one-time loading of the compiled kernels (kernel_load_s; "
        "the very first run compiles them, ~20 s).",
    )
    _add_initial_state(p)
    p.add_argument("--value", help=VALUE_HELP)
    p.add_argument("--vehicle", default="s58", help="vehicle name or TOML file (default s58)")
    _add_touchdown(p)
    _add_air(p)
    p.add_argument("--csv", type=_CSV, help="write the trajectory as CSV (.csv, units in the header)")
    p.add_argument("--plot", type=_FIGURE, help="write the paper's Fig. 4 panels for this trajectory (.png, .pdf, "
                   ".svg)")  # fmt: skip
    p.add_argument("--no-repair", action="store_true", help="the greedy plan alone (the paper's planner), without "
                   "the rollout repair of a greedy plan that does not land")  # fmt: skip
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_cmd_plan)


def _require_casadi(what: str) -> None:
    """One UserError line if CasADi (the ``direct`` extra) is missing; found without importing it."""
    if importlib.util.find_spec("casadi") is None:
        raise UserError(f"{what} needs CasADi: pip install 'autorot[direct]'")


# ------------------------------------------------------------------------------------------------ compare
def _cmd_compare(args: argparse.Namespace) -> int:
    _require_casadi("the direct method")
    from .analysis.compare import check_state, compare
    from .baselines.direct import DirectOptions, DirectSolver, SolverUnavailableError

    base = _problem(args.vehicle, args.touchdown)
    options = DirectOptions(solver=args.solver, intervals=args.intervals)
    x0 = check_state(_initial_state(args, base.model.vehicle), base, options)  # before any slow work
    air = _air_problem(args, base)  # both methods on the model with --wind / --mass
    problem = air[0]
    try:
        solver = DirectSolver(problem, options)
    except SolverUnavailableError as exc:
        raise UserError(f"--solver {args.solver}: {exc}") from None
    policy, method = _planning_policy(args, base, air, "compare")
    result = compare(x0, problem, policy, solver=solver, warm_start=args.warm_start)
    writes = []
    if args.plot:
        from .plotting import plot_compare

        writes.append(("--plot", lambda: plot_compare(result, args.plot,
                                                      label=f"case {args.case}" if args.case else None)))
    failed = _write_outputs(writes)
    r = result.to_dict()

    def human(r: dict) -> str:
        def row(name: str, d: dict, time_s: float) -> str:
            td = d["touchdown"]
            where = (
                "no touchdown"
                if td is None or td["t_s"] is None
                else f"t {td['t_s']:6.2f} s  v_z {td['vz_mps']:5.2f}  v_x {td['vx_mps']:6.2f}  "
                f"theta {td['theta_deg']:6.1f}  rotor {td['rotor_pct']:5.1f} %"
            )
            return (f"  {name:<18} {time_s:8.3f} s  cost {d['cost']:10.1f}  "
                    f"{'safe  ' if d['landed_safely'] else 'UNSAFE'}  {where}")  # fmt: skip

        ft, di = r["ftdp"], r["direct"]
        speed = "n/a" if r["speedup"] is None else f"{r['speedup']:.1f}x"
        ratio = "n/a" if r["cost_ratio"] is None else f"{r['cost_ratio']:.3f}"
        return "\n".join([
            f"the {method} value function's plan against the direct method (same model, same cost J; touchdown v "
            "in m/s, theta in deg)",
            row(f"{method} plan", ft, ft["plan_time_s"]),
            row(f"direct {di['solver']}", di, di["solve_time_s"]),
            f"  direct: {di['status']} after {di['iterations']} iterations, set-up {di['setup_time_s']:.2f} s"
            f"{' (warm start from the plan)' if r['warm_start'] else ''}",
            f"  speed-up (direct solve / plan) {speed}, cost ratio ({method} / direct) {ratio}",
        ])  # fmt: skip

    _emit(r, args.json, human)
    _fail_after_output(failed)
    return EXIT_OK if result.ftdp.landed_safely else EXIT_UNSAFE


def _add_compare(sub) -> None:
    p = _subparser(
        sub,
        "compare",
        verdict=True,
        help="plan one landing from the value function and by the direct method (CasADi), side by side",
        description="Plan a landing from one initial state with the value function (the packaged one: the exact "
        "full-grid DP compressed to a function train; FT-DP for a file from `autorot solve --solver ft`) and with "
        "the direct optimal-control baseline (CasADi; IPOPT by default, from cold guesses), in one process, on the "
        "same model; both trajectories are costed by the same J and judged by the same safe-landing limits. The "
        "JSON key 'ftdp' holds the value function's plan. The exit status is the value function's plan's verdict.",
    )
    _add_initial_state(p)
    p.add_argument("--value", help=VALUE_HELP)
    p.add_argument("--vehicle", default="s58", help="vehicle name or TOML file (default s58)")
    _add_touchdown(p)
    _add_air(p)
    p.add_argument("--solver", choices=["ipopt", "sqpmethod", "snopt"], default="ipopt",
                   help="NLP solver of the direct method (default ipopt; snopt needs its library)")  # fmt: skip
    p.add_argument("--intervals", type=_int_in(4, 1000, "shooting intervals of the direct method"), default=40,
                   help="shooting intervals of the direct method, 4-1000 (default 40)")  # fmt: skip
    p.add_argument("--warm-start", action="store_true", help="warm-start the direct method from the value "
                   "function's plan")  # fmt: skip
    p.add_argument("--plot", type=_FIGURE, help="write the paper's Fig. 5 (plan vs direct: v_z, v_x, height, rotor "
                   "speed), .png, .pdf or .svg")  # fmt: skip
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_cmd_compare)


# ------------------------------------------------------------------------------------------------ track
def _gains_for(path: str | None):
    """The tracker gains in ``path`` (the autorot-tracker-gains/1 TOML format), or None for the packaged set."""
    from .tracking.tracker import load_gains

    return None if path is None else load_gains(path)


def _cmd_track(args: argparse.Namespace) -> int:
    from .analysis.fly import plan_and_track
    from .planning.planner import check_initial_state

    base = _problem(args.vehicle, args.touchdown)
    x0 = check_initial_state(_initial_state(args, base.model.vehicle), base)  # before any slow work
    _check_replan_rate(args.replan_rate)
    limits = _limits_for(args.rotor_floor)
    # --wind / --mass: the planner is told them, and the 6-DOF model flies at that mass in that steady wind
    air = _air_problem(args, base)
    problem = air[0]
    if args.feedback:
        return _cmd_track_feedback(args, base, air, x0, limits)
    if args.replan_rate is not None and args.reference != "ftdp":
        raise UserError("--replan-rate is for --reference ftdp (a direct solve takes ~1 s)")
    if args.reference == "direct" and args.value is not None:
        raise UserError("--value is for --reference ftdp; the direct method needs no value function")
    if args.preset != "problem" and args.reference != "direct":
        raise UserError(f"--preset {args.preset} is for --reference direct")
    gains = _gains_for(args.gains)  # before any slow work
    value = _planning_policy(args, base, air, "track")[0] if args.reference == "ftdp" else None
    solver = None
    if args.preset != "problem":
        _require_casadi("reference 'direct'")
        from .baselines.direct import DirectOptions, DirectSolver

        solver = DirectSolver(problem, DirectOptions.for_6dof())
    model = _model_6dof(problem.model.vehicle, args.no_ground_effect)
    result = plan_and_track(x0, problem, reference=args.reference, value=value, direct_solver=solver,
                            gains=gains, model=model, replan_rate_hz=args.replan_rate, safe=limits)  # fmt: skip
    writes = []
    if args.plot:
        from .plotting import plot_tracking

        label = f"case {args.case}" if args.case else "state"
        writes.append(("--plot", lambda: plot_tracking(result.tracked, args.plot,
                                                       title=f"{label}, {args.reference} reference, 6-DOF + ADRC")))
    failed = _write_outputs(writes)
    r = result.to_dict()

    def human(r: dict) -> str:
        td = r["touchdown"]
        head = "SAFE landing" if r["landed_safely"] else "NOT a safe landing"
        ref = "safe" if r["reference_landed_safely"] else "NOT safe"
        ge = ", no ground effect" if args.no_ground_effect else ""
        lines = [f"{head} on the 6-DOF model{ge} ({r['reference']} reference, {ref} on the 3-DOF model; "
                 f"{r['sim_time_s']:.2f} s flown in {r['wall_time_s']:.1f} s)"]  # fmt: skip
        lines.append(_touchdown_line(td))
        e = r["rms_tracking_error"]
        lines.append(f"  minimum rotor speed {r['min_rotor_pct']:.1f} %; RMS tracking error: height "
                     f"{e['height_m']:.2f} m, v_x {e['vx_mps']:.2f}, v_y {e['vy_mps']:.2f}, v_z {e['vz_mps']:.2f} "
                     "m/s")  # fmt: skip
        if "replan" in r:
            rp = r["replan"]
            ms = rp["planner_ms_median"]
            lines.append(f"  replanned at {args.replan_rate:g} Hz: {rp['adopted']} plans adopted, {rp['refused']} "
                         f"refused" + ("" if ms is None else f"; planner median {ms:.0f} ms"))  # fmt: skip
        return "\n".join(lines)

    _emit(r, args.json, human)
    _fail_after_output(failed)
    return EXIT_OK if r["landed_safely"] else EXIT_UNSAFE


def _touchdown_line(td: dict | None) -> str:
    """The human line of a 6-DOF touchdown object (``autorot track``, with or without ``--feedback``)."""
    if td is None:
        return "  no touchdown within the run"
    return (f"  touchdown v_xb {td['vxb_mps']:.2f} m/s, v_yb {td['vyb_mps']:.2f} m/s, v_z {td['vz_mps']:.2f} m/s, "
            f"phi {td['phi_deg']:.2f} deg, theta {td['theta_deg']:.2f} deg, rotor {td['rotor_pct']:.1f} %")


def _limits_for(rotor_floor_pct: float):
    """The safe-landing criteria with the rotor floor ``rotor_floor_pct`` (percent of the nominal speed)."""
    from .tracking.tracker import SafeLandingLimits

    if not (math.isfinite(rotor_floor_pct) and 0.0 < rotor_floor_pct <= 100.0):
        raise UserError(f"--rotor-floor {rotor_floor_pct:g}: must be in (0, 100] % of the nominal rotor speed")
    return SafeLandingLimits(rotor=rotor_floor_pct / 100.0)


def _cmd_track_feedback(args: argparse.Namespace, base, air: tuple[object, float], x0, limits) -> int:
    """``autorot track --feedback``: the value function's greedy policy as feedback on the 6-DOF model, in the
    wind and at the mass of ``air`` (:func:`_air_problem`)."""
    problem = air[0]
    from .planning.planner import plan
    from .tracking.feedback import fly_feedback

    for flag, bad in (("--reference direct", args.reference != "ftdp"), ("--replan-rate", args.replan_rate is not None),
                      ("--preset", args.preset != "problem")):  # fmt: skip
        if bad:
            raise UserError(f"--feedback flies the value function itself; {flag} does not apply")
    gains = _gains_for(args.gains)  # before any slow work
    policy, _ = _planning_policy(args, base, air, "track")
    vehicle = problem.model.vehicle
    model = _model_6dof(vehicle, args.no_ground_effect)
    if problem.model.wind_x != 0.0:
        from .analysis.fly import FlyError, entry_in_wind

        try:
            trim, x6, wind = entry_in_wind(model, x0, problem.model.wind_x, vehicle.rotor_speed_nominal)
        except FlyError as exc:
            raise UserError(str(exc)) from None
        result = fly_feedback(policy, vehicle, x0=x6, trim=trim, wind=wind, gains=gains, safe=limits, model=model)
    else:
        result = fly_feedback(policy, vehicle, speed=float(x0[1]), height=-float(x0[0]), gains=gains, safe=limits,
                              rotor_fraction=float(x0[5]) / vehicle.rotor_speed_nominal, model=model)  # fmt: skip
    writes = []
    if args.plot:
        from .plotting import plot_feedback

        label = f"case {args.case}" if args.case else "state"
        writes.append(("--plot", lambda: plot_feedback(
            result, args.plot, plan=plan(x0, problem, policy).trajectory, rotor_floor_pct=args.rotor_floor,
            rotor_speed_nominal=problem.model.vehicle.rotor_speed_nominal,
            title=f"{label}: the value function's policy as feedback on the 6-DOF model")))  # fmt: skip
    failed = _write_outputs(writes)
    r = result.to_dict()

    def human(r: dict) -> str:
        td, fb = r["touchdown"], r["feedback"]
        head = "SAFE landing" if r["landed_safely"] else "NOT a safe landing"
        ge = ", no ground effect" if args.no_ground_effect else ""
        lines = [f"{head} on the 6-DOF model{ge} (value-function feedback every {1e3 * fb['policy_period_s']:.0f} ms; "
                 f"{r['sim_time_s']:.2f} s flown in {r['wall_time_s']:.1f} s)"]  # fmt: skip
        lines.append(_touchdown_line(td))
        ms = fb["policy_ms_mean"]
        lines.append(f"  minimum rotor speed {r['min_rotor_pct']:.1f} % (floor {args.rotor_floor:g} %); "
                     f"{fb['policy_calls']} policy calls" + ("" if ms is None else f", {ms:.2f} ms each")
                     + f", {fb['clamped_calls']} at a state clamped into the box")  # fmt: skip
        return "\n".join(lines)

    _emit(r, args.json, human)
    _fail_after_output(failed)
    return EXIT_OK if r["landed_safely"] else EXIT_UNSAFE


ROTOR_FLOOR_HELP = ("rotor-speed floor of the safe-landing verdict, %% of nominal (default 60; the planning box "
                    "ends at 62, a reserve; the paper's SQP used 70)")


def _add_track(sub) -> None:
    from .analysis.fly import REFERENCES

    p = _subparser(
        sub,
        "track",
        verdict=True,
        help="plan a landing, then fly it with the ADRC tracker on the 6-DOF model",
        description="Plan a landing (from the value function by default, or by the direct method) and fly it in "
        "closed loop with the ADRC tracker on the 6-DOF blade-element simulator: power-on level trim at the "
        "initial state, engine failure at t = 0 (paper sec. 5.2, Fig. 7). The exit status is the 6-DOF landing's "
        "verdict.",
    )
    _add_initial_state(p)
    p.add_argument("--reference", choices=list(REFERENCES), default=REFERENCES[0],
                   help="ftdp (default): the value function's plan (the paper's pipeline; the packaged value is the "
                        "exact DP's, FT-DP only for a file from `autorot solve --solver ft`); direct: the "
                        "CasADi/IPOPT baseline (needs autorot[direct])")  # fmt: skip
    p.add_argument("--value", help="value-function file for --reference ftdp (default: the cached one, else the "
                   "packaged one)")  # fmt: skip
    p.add_argument("--preset", choices=["problem", "6dof"], default="problem",
                   help="direct-method options for --reference direct: problem (default, the problem as specified, "
                        "as in autorot compare) or 6dof (DirectOptions.for_6dof: blade-loading limit 0.12 and "
                        "touchdown pitch <= 3 deg, for the 6-DOF rotor and tail wheel)")  # fmt: skip
    p.add_argument("--vehicle", default="s58", help="vehicle name or TOML file (default s58)")
    _add_touchdown(p)
    _add_air(p)
    p.add_argument("--replan-rate", type=_finite_float, metavar="HZ",
                   help="--reference ftdp: replan from the current 6-DOF state at this rate while tracking "
                        "(1-100 Hz; default: fly the first plan open loop)")  # fmt: skip
    p.add_argument("--feedback", action="store_true",
                   help="fly the value function's greedy policy as feedback instead of tracking a plan (replanning "
                        "every 0.05 s, the first step of each plan flown; autorot.tracking.feedback)")  # fmt: skip
    p.add_argument("--rotor-floor", type=_finite_float, default=60.0, metavar="PCT", help=ROTOR_FLOOR_HELP)
    p.add_argument("--no-ground-effect", action="store_true", help=GROUND_EFFECT_HELP)
    p.add_argument("--gains", help=GAINS_HELP)
    p.add_argument("--plot", type=_FIGURE, help="write the paper's Fig. 7 for the flight (.png, .pdf, .svg)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_cmd_track)


# ------------------------------------------------------------------------------------------------ hv
def _floats_arg(text: str) -> tuple[float, ...]:
    parts = [t for t in text.split(",") if t.strip()]
    if not parts:
        raise argparse.ArgumentTypeError(f"{text!r} is not a comma-separated list of numbers")
    return tuple(_finite_float(t) for t in parts)


def _cmd_hv(args: argparse.Namespace) -> None:
    from .analysis.hv import PLANNERS, check_hv_inputs, hv_diagram

    problem = _problem(args.vehicle, args.touchdown)
    speeds, heights = check_hv_inputs(problem, speeds=args.speeds, heights=args.heights, delay_s=args.delay,
                                      tol_m=args.tol)  # fmt: skip
    if args.repair is not None and args.method != "ftdp":
        raise UserError("--repair is for --method ftdp (the value function's planner), not the direct method")
    # the FT-DP default: the near-miss search (the repaired planner's diagram to 894 of 900 points, within the
    # issue's 60 s; README, H-V diagram); "none" is the greedy plans alone
    mode = (args.repair or "near-miss") if args.method == "ftdp" else None
    mode = None if mode == "none" else mode
    if args.method == "direct":
        _require_casadi("--method direct")
    value, method = _value_for(problem, args.value, "hv") if args.method == "ftdp" else (None, "")
    from .planning.repair import NearMissSearch, RolloutRepair

    result = hv_diagram(problem, value, speeds=speeds, heights=heights, delay_s=args.delay, tol_m=args.tol,
                        method=args.method, workers=args.workers,
                        repair=RolloutRepair() if mode == "full" else None,
                        search=NearMissSearch() if mode == "near-miss" else None)  # fmt: skip
    writes = []
    if args.plot:
        from .plotting import plot_hv

        label = {None: "", "full": ", repaired", "near-miss": ", near misses searched"}[mode]
        planner = f"{method} value function" if args.method == "ftdp" else PLANNERS[args.method]
        writes.append(("--plot", lambda: plot_hv(result, args.plot, planner=planner + label)))
    failed = _write_outputs(writes)
    r = result.to_dict()

    def human(r: dict) -> str:
        def fmt(x) -> str:
            return "   -  " if x is None else f"{x:6.1f}"

        planner = "the direct method (IPOPT, certified)"
        if args.method == "ftdp":
            planner = f"the {method} value function's plan" + {None: "", "full": ", repaired where it does not land",
                                          "near-miss": ", near misses searched for a landing"}[mode]
        lines = [f"H-V diagram ({r['delay_s']:g} s delay, frozen controls, then {planner}), "
                 f"{r['evaluations']} points in {r['compute_time_s']:.1f} s",
                 "  speed (m/s)   low (m)   high (m)"]  # fmt: skip
        for v, lo, hi in zip(r["speeds_mps"], r["low_boundary_m"], r["high_boundary_m"], strict=True):
            lines.append(f"  {v:10.1f}    {fmt(lo)}    {fmt(hi)}")
        knee = r["knee_speed_mps"]
        lines.append(f"  knee speed: {'the band does not close on this grid' if knee is None else f'{knee:.1f} m/s'}")
        if r["outside_box_points"]:
            lines.append(f"  {r['outside_box_points']} grid points outside the value function's box (not classified)")
        if "near_miss_search" in r:
            n = r["near_miss_search"]
            lines.append(f"  near-miss search: {n['searched']} greedy plans searched, {n['found']} landed "
                         f"({n['continuations']} continuations)")  # fmt: skip
        return "\n".join(lines)

    _emit(r, args.json, human)
    _fail_after_output(failed)


def _add_hv(sub) -> None:
    p = _subparser(sub, "hv", help="height-velocity (avoid) diagram from the value function's planner or the direct "
                   "method",
                   description="For each (height, speed): power-on level trim of the 3-DOF model, engine "
                               "failure, a delay with frozen controls, then the value function's plan (or the "
                               "direct method's); safe or unsafe by the planner's verdict, boundaries refined by "
                               "bisection in height.")  # fmt: skip
    p.add_argument("--delay", type=_finite_float, default=1.0, help="frozen-control delay after the failure, s "
                   "(0-10; default 1)")  # fmt: skip
    p.add_argument("--speeds", type=_floats_arg, help="forward speeds, m/s, comma-separated (default 30 from 0 to "
                   "the box's top)")  # fmt: skip
    p.add_argument("--heights", type=_floats_arg, help="coarse height grid, m, comma-separated (default 30 from 1 m "
                   "to the box's top)")  # fmt: skip
    p.add_argument("--tol", type=_finite_float, default=0.5, help="bisection tolerance in height, m (default 0.5)")
    p.add_argument("--method", choices=("ftdp", "direct"), default="ftdp", help="who plans each landing: the value "
                   "function's planner (ftdp, the default: milliseconds a point) or the direct method (IPOPT, several "
                   "guesses, seconds a "
                   "point; needs the [direct] extra)")  # fmt: skip
    p.add_argument("--workers", type=_int_in(1, 1024, "solver processes"), default=1,
                   help="--method direct: solver processes, 1-1024 (default 1)")
    p.add_argument("--repair", nargs="?", const="full", choices=("near-miss", "full", "none"), help="--method "
                   "ftdp: 'near-miss' (the default): only greedy plans that miss a safe landing narrowly are "
                   "searched, by a cut-down search that stops at the first landing (never safe where 'full' is "
                   "unsafe); 'full' (or bare --repair): repair greedy plans that do not land, as autorot plan does "
                   "(slower: seconds per unsafe point); 'none': the greedy plans alone")  # fmt: skip
    p.add_argument("--value", help=VALUE_HELP)
    p.add_argument("--vehicle", default="s58", help="vehicle name or TOML file (default s58)")
    _add_touchdown(p)
    p.add_argument("--plot", type=_FIGURE, help="write the H-V chart (.png, .pdf, .svg)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_cmd_hv)


# ------------------------------------------------------------------------------------------------ sweep
def _check_replan_rate(rate: float | None) -> None:
    from .tracking.replan import MAX_RATE_HZ, MIN_RATE_HZ

    if rate is not None and not (MIN_RATE_HZ <= rate <= MAX_RATE_HZ):
        raise UserError(f"--replan-rate {rate:g}: must be in [{MIN_RATE_HZ:g}, {MAX_RATE_HZ:g}] Hz")


def _cmd_sweep(args: argparse.Namespace) -> None:
    from ._files import OutputPathError, check_output_path
    from .analysis import montecarlo as mc

    config = mc.SweepConfig(runs=args.runs, seed=args.seed, vehicle=args.vehicle)
    _check_replan_rate(args.replan_rate)
    limits = _limits_for(args.rotor_floor)
    if args.feedback and (args.replan_rate is not None or args.planner != "ftdp"):
        raise UserError("--feedback flies the value function itself (--planner ftdp, no --replan-rate)")
    if args.wind_aware and args.planner != "ftdp":
        raise UserError("--wind-aware tells the value function's planner the wind and mass (--planner ftdp)")
    tag = "-feedback" if args.feedback else ("" if args.replan_rate is None else "-replan")
    tag += "-wind" if args.wind_aware else ""
    out = args.out or f"sweep-{config.digest[:12]}{tag}.nc"
    if args.out is None:  # the default name, in the current folder: checked as a given one
        try:
            check_output_path(out, (".nc",), what="results file")
        except OutputPathError as exc:
            raise UserError(f"{exc}: give --out FILE") from None
    if importlib.util.find_spec("xarray") is None:  # before any slow work
        raise UserError("writing the results needs xarray: pip install 'autorot[dist]'")
    if args.landability and importlib.util.find_spec("casadi") is None:
        raise UserError("--landability needs the direct method's CasADi: pip install 'autorot[direct]'")
    gains = _gains_for(args.gains)  # before any slow work
    problem = _problem(args.vehicle, args.touchdown)
    if args.planner == "ftdp":
        if args.wind_aware:
            if args.value is not None:
                raise UserError("--wind-aware plans with the packaged value-function family: no --value")
            from .io import ValueFamily

            planner = mc.FTDPPlanner.from_family(ValueFamily.packaged(problem))
        else:
            planner = mc.FTDPPlanner(problem=problem, value=_value_for(problem, args.value, "sweep")[0])
    else:
        planner = mc.ScheduledPlanner()
    landability = mc.LandabilityCheck(problem=problem, rotor_floor=limits.rotor) if args.landability else None
    from .tracking.feedback import FeedbackOptions

    flight = mc.ClosedLoopFlight(planner=planner, vehicle=args.vehicle, replan_rate_hz=args.replan_rate,
                                 gains=gains, limits=limits,
                                 feedback=FeedbackOptions() if args.feedback else None)  # fmt: skip
    if args.scheduler is None and args.workers != 0:
        n = args.workers or os.cpu_count() or 1
        sys.stderr.write(f"autorot sweep: starting {n} worker process{'es' if n > 1 else ''}; each loads the kernels "
                         "once (~30 s) before its first run\n")  # fmt: skip
    with mc.sweep_executor(args.scheduler, args.workers) as executor:
        result = mc.run_sweep(config, flight, executor=executor, landability=landability,
                              progress=not args.no_progress)  # fmt: skip
    writes = [("--out", lambda: result.write(out))]
    if args.plot:
        from .plotting import plot_sweep

        writes.append(("--plot", lambda: plot_sweep(result, args.plot)))
    failed = _write_outputs(writes)
    s = result.summary()
    written = not any(f.startswith("--out") for f in failed)
    r = {"runs": s.runs, "safe_rate": s.safe_rate, "ci95": list(s.ci95), "failures": s.failures,
         "path": str(out) if written else None, "wall_time_s": result.wall_time_s}  # fmt: skip
    if s.landability is not None:
        r.update(s.landability.to_dict())
    _emit(r, args.json, lambda r: f"{s.table()}\n  results: {r['path'] or 'NOT written'} ({r['wall_time_s']:.0f} s)")
    _fail_after_output(failed)


def _add_sweep(sub) -> None:
    p = _subparser(sub, "sweep", help="Monte-Carlo robustness of the closed loop (6-DOF + ADRC tracker)",
                       description="Seeded Monte-Carlo sweep of plan-then-track landings on the 6-DOF model over "
                                   "entry-state scatter, steady wind and 1-cosine gusts, mass +-10 % and entry "
                                   "delay 0-1.5 s; on a local process pool or a Dask cluster (--scheduler). "
                                   "Writes an xarray/netCDF results file.")  # fmt: skip
    p.add_argument("--runs", type=_int_in(1, 10_000_000, "the number of runs"), required=True,
                   help="number of runs, >= 1")
    p.add_argument("--seed", type=_int_in(0, 2**63 - 1, "the seed"), default=0,
                   help="seed, >= 0 (run i depends only on seed and i; default 0)")
    p.add_argument("--scheduler", help="dask.distributed scheduler address, e.g. tcp://host:8786")
    p.add_argument("--workers", type=_int_in(0, 1024, "local worker processes"),
                   help="local process-pool size, 0-1024 (default: CPU count; 0: this process)")
    p.add_argument("--planner", choices=["ftdp", "scheduled"], default="ftdp",
                   help="ftdp: the value function's plan (default); scheduled: the hand-scheduled 3-DOF law "
                        "(a baseline)")  # fmt: skip
    p.add_argument("--value", help="value-function file for --planner ftdp (default: the cached one, else the "
                   "packaged one)")  # fmt: skip
    p.add_argument("--replan-rate", type=_finite_float, metavar="HZ",
                   help="replan from the current 6-DOF state at this rate while tracking (1-100 Hz; default: "
                        "fly the first plan open loop)")  # fmt: skip
    p.add_argument("--feedback", action="store_true",
                   help="fly the value function's greedy policy as feedback instead of tracking a plan (see autorot "
                        "track --feedback)")  # fmt: skip
    p.add_argument("--wind-aware", action="store_true",
                   help="tell the planner each run's steady along-track wind and its mass: plan with the packaged "
                        "value-function family's blend at them (members at -5, 0 and 5 m/s and 0.9, 1 and 1.1 times "
                        "the mass; a run outside them is a plan error)")
    p.add_argument("--landability", action="store_true",
                   help="also check each run for a safe landing from the state the planner is handed: the direct "
                        "method on the 3-DOF model with the run's mass and along-track steady wind, certified by "
                        "re-simulation (~3-10 s a run; needs the [direct] extra); reports landable, safe / "
                        "landable and the landable runs lost")  # fmt: skip
    p.add_argument("--rotor-floor", type=_finite_float, default=60.0, metavar="PCT", help=ROTOR_FLOOR_HELP)
    p.add_argument("--vehicle", default="s58", help="vehicle name or TOML file (default s58)")
    _add_touchdown(p)
    p.add_argument("--gains", help=GAINS_HELP)
    p.add_argument("--out", type=_output((".nc",), "results file"),
                   help="results file, .nc (netCDF; default sweep-<config hash>[-replan|-feedback].nc)")
    p.add_argument("--plot", type=_FIGURE, help="write the touchdown scatter against the limits (.png, .pdf, .svg)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_cmd_sweep)


# ------------------------------------------------------------------------------------------------ main
_COMMANDS: list[Callable] = [_add_trim, _add_solve, _add_plan, _add_compare, _add_track, _add_sim, _add_hv,
                             _add_sweep]  # fmt: skip


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="autorot", formatter_class=_Formatter, epilog=_epilog(verdict=True) + "\n(0 and 3 as "
                     "plan, track and compare give them; the other commands exit 0 when done)",
                     description="Helicopter autorotation landing planner (dynamic programming on the S-58 model: "
                                 "the exact full-grid DP or FT-DP, a value function for the whole envelope, and "
                                 "plans from it in milliseconds).")  # fmt: skip
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for add in _COMMANDS:
        add(sub)
    return parser


def _expected_errors() -> tuple[type[BaseException], ...]:
    from .model.trim import TrimError
    from .vehicle import VehicleError

    return (UserError, VehicleError, TrimError, ValueError, OSError, ImportError)


_PREFIX = re.compile(r"^autorot(?: [a-z0-9]+)?:(?: error:)?\s*")
# a value that starts with '-' and is a number or a list of numbers: "-5,10", "-.5", "-55,20,0,...", "-inf"
_NEGATIVE_VALUE = re.compile(r"^-(?:[0-9.]|inf|nan)", re.IGNORECASE)


def _glue_negative_values(argv: list[str]) -> list[str]:
    """``--speeds -5,10`` -> ``--speeds=-5,10`` for every long option, so that argparse does not take a
    negative number (or a list of them) for an option of its own."""
    out: list[str] = []
    i = 0
    while i < len(argv):
        a = argv[i]
        if (a.startswith("--") and "=" not in a and len(a) > 2 and i + 1 < len(argv)
                and _NEGATIVE_VALUE.match(argv[i + 1])):  # fmt: skip
            out.append(f"{a}={argv[i + 1]}")
            i += 2
            continue
        out.append(a)
        i += 1
    return out


def _error_line(command: str | None, exc: BaseException) -> str:
    """``autorot <command>: error: <the first line of the message>`` (one prefix, whoever raised it)."""
    text = str(exc).strip()
    msg = text.splitlines()[0] if text else type(exc).__name__
    msg = _PREFIX.sub("", msg)
    return f"autorot {command}: error: {msg}" if command else f"autorot: error: {msg}"


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``autorot`` command; returns the exit status (0, 3, 2 or 130: see the module)."""
    np.seterr(all="ignore")  # numerics report failures explicitly; no stray warnings on the terminal
    argv = _glue_negative_values(list(sys.argv[1:] if argv is None else argv))
    names = {add.__name__.removeprefix("_add_") for add in _COMMANDS}
    command = argv[0] if argv and argv[0] in names else None
    try:
        args = build_parser().parse_args(argv)
        code = args.func(args)
    except _expected_errors() as exc:
        sys.stderr.write(_error_line(command, exc) + "\n")
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        sys.stderr.write(f"autorot{' ' + command if command else ''}: interrupted\n")
        return EXIT_INTERRUPTED
    return EXIT_OK if code is None else int(code)


if __name__ == "__main__":
    sys.exit(main())
