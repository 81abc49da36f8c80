"""Every input checked before the work starts: solve sizes, counts, output paths, exit codes, the API's value
argument, one error prefix, the CLI's units, negative list values; and garbage for any option never gives a
traceback (hypothesis)."""

from __future__ import annotations

import contextlib
import io
import json
import typing

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from autorot.cli import EXIT_BAD_INPUT, EXIT_INTERRUPTED, EXIT_OK, EXIT_UNSAFE, build_parser, main

COMMANDS = ("trim", "solve", "plan", "compare", "track", "sim", "hv", "sweep")


def run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def one_error_line(err: str, command: str) -> str:
    """The single stderr line of a refusal, checked for the one prefix and the CLI's units."""
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert err.startswith(f"autorot {command}: error: "), err
    assert "error: autorot" not in err and "rad/s" not in err, err
    return err.strip()


# ------------------------------------------------------------------------------------ solve size and time
def test_the_estimate_counts_the_landing_grid_nodes_and_grows_with_them():
    from autorot.dp import Problem
    from autorot.dp._budget import EXACT_BYTES_PER_NODE, EXACT_FIXED_BYTES
    from autorot.io import EXACT_SPEC

    est = EXACT_SPEC.estimate(Problem())
    assert est.nodes == 573_300 and est.shapes == ((13, 10, 10, 9, 7, 7),)  # planner.md sec. 7's grid
    assert est.peak_bytes == EXACT_FIXED_BYTES + EXACT_BYTES_PER_NODE * 573_300
    assert est.evaluations == EXACT_SPEC.iterations_per_level * 573_300
    from dataclasses import replace

    bigger = replace(EXACT_SPEC, levels=(20,)).estimate(Problem())
    assert bigger.nodes > est.nodes and bigger.peak_bytes > est.peak_bytes and bigger.seconds > est.seconds
    ft = replace(EXACT_SPEC, solver="ft", grid="uniform", levels=(8, 16), r_max=10).estimate(Problem())
    ft2 = replace(EXACT_SPEC, solver="ft", grid="uniform", levels=(8, 32), r_max=10).estimate(Problem())
    assert ft.shapes == ((8,) * 6, (16,) * 6) and ft2.seconds > ft.seconds and ft2.peak_bytes > ft.peak_bytes
    assert "573,300 nodes (13x10x10x9x7x7)" in est.describe() and "min" in est.describe()


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        # the cases: 5.2e8 nodes (killed at 24 GB before), 7.6e12 nodes (a numpy MemoryError traceback)
        (["--levels", "40", "--max-memory", "8G"], "exact DP on 520,938,880 nodes (40x31x31x28x22x22) needs ~"),
        (["--levels", "200"], "exact DP on 7,634,806,502,400 nodes"),
        (["--solver", "ft", "--levels", "500", "--max-memory", "1G"], "FT-DP on 15,625,000,000,000,000 nodes"),
        (["--levels", "13", "--max-memory", "100M"], "more than the 100 MB the limit given"),
    ],
)
def test_a_solve_that_does_not_fit_is_refused_with_one_line(capsys, tmp_path, argv, needle):
    out_file = tmp_path / "v.npz"
    code, out, err = run(capsys, "solve", *argv, "--out", str(out_file), "--json")
    assert code == EXIT_BAD_INPUT and out == ""
    line = one_error_line(err, "solve")
    assert needle in line and ("fewer levels" in line)
    assert list(tmp_path.iterdir()) == []  # nothing written, not even a checkpoint


def test_the_api_refuses_a_solve_that_does_not_fit_before_writing(tmp_path):
    from autorot.dp import Problem
    from autorot.dp._budget import SolveTooLargeError
    from autorot.io import SolveSpec, solve_to_file

    spec = SolveSpec(solver="exact", grid="landing", levels=(40,), r_max=10)
    with pytest.raises(SolveTooLargeError, match=r"520,938,880 nodes .* needs ~.* more than the 1 GB the limit"):
        solve_to_file(Problem(), tmp_path / "v.npz", spec, max_memory=2**30)
    assert list(tmp_path.iterdir()) == []


def test_the_exact_engine_keeps_steps_only_in_the_memory_left():
    from autorot.dp import Problem
    from autorot.dp._engine import DEFAULT_ENGINE_CACHE_BYTES
    from autorot.io import EXACT_SPEC, solve_budget

    base = EXACT_SPEC.estimate(Problem())  # without kept steps
    est, cache = solve_budget(Problem(), EXACT_SPEC, max_memory=2**30)
    assert cache == 2**30 - base.peak_bytes and est.peak_bytes <= 2**30  # the engine's budget is what is left
    est, cache = solve_budget(Problem(), EXACT_SPEC, max_memory=2**40)
    assert cache == DEFAULT_ENGINE_CACHE_BYTES and est.peak_bytes > base.peak_bytes  # all 99 candidates kept


def test_the_estimate_is_printed_before_a_solve(capsys, tmp_path):
    code, out, err = run(capsys, "solve", "--solver", "ft", "--levels", "3", "--max-rank", "1", "--iterations", "1",
                         "--out", str(tmp_path / "v.npz"), "--no-progress", "--json")  # fmt: skip
    assert code == EXIT_OK, err
    first = err.splitlines()[0]
    assert first.startswith("autorot solve: FT-DP on 729 nodes (3x3x3x3x3x3): ~") and "nodes/s" in first
    assert json.loads(out)["iterations"] == 1


@pytest.mark.parametrize("value", ["1x", "-5G", "0", "10k", "nan", ""])
def test_bad_max_memory_is_one_line(capsys, value):
    code, out, err = run(capsys, "solve", f"--max-memory={value}")
    assert code == EXIT_BAD_INPUT and out == "" and "argument --max-memory" in one_error_line(err, "solve")


# ------------------------------------------------------------------------------- counts at parse time
@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        # the AssertionError tracebacks: --iterations 0 and -1, with either solver
        (["solve", "--levels", "5", "--iterations", "0"], "argument --iterations: 0 is out of range"),
        (["solve", "--levels", "5", "--iterations", "-1"], "argument --iterations: -1 is out of range"),
        (["solve", "--solver", "ft", "--levels", "5", "--iterations", "0"], "argument --iterations: 0 is out of range"),
        (["solve", "--max-rank", "0"], "argument --max-rank: 0 is out of range: the rank cap, an integer in [1, 200]"),
        (["solve", "--max-rank", "201"], "argument --max-rank: 201 is out of range"),
        (["solve", "--policy-sweeps", "-1"], "argument --policy-sweeps: -1 is out of range"),
        (["solve", "--levels", "2"], "argument --levels: 2 is out of range: nodes per dimension"),
        (["solve", "--levels", "4,x"], "is not a comma-separated list of integers"),
        (["solve", "--levels", "20,10"], "levels must increase"),
        (["solve", "--tol", "1"], "argument --tol: 1 is out of range: must be in (0, 1)"),
        (["solve", "--z-power", "9"], "argument --z-power: 9 is out of range"),
        (["solve", "--iterations", "2.5"], "argument --iterations: '2.5' is not an integer"),
        (["compare", "--case", "1", "--intervals", "3"], "argument --intervals: 3 is out of range"),
        (["sweep", "--runs", "-2"], "argument --runs: -2 is out of range"),
        (["sweep", "--runs", "2", "--seed", "-1"], "argument --seed: -1 is out of range"),
        (["sweep", "--runs", "2", "--workers", "-3"], "argument --workers: -3 is out of range"),
        (["hv", "--workers", "0"], "argument --workers: 0 is out of range: solver processes"),
    ],
)
def test_counts_are_range_checked_at_parse_time(capsys, argv, needle):
    # --value names no file: a refusal at parse time comes before any value function is read
    extra = ["--value", "/nonexistent/v.npz"] if argv[0] in ("compare", "hv", "sweep") else []
    code, out, err = run(capsys, *argv, *extra)
    assert code == EXIT_BAD_INPUT and out == ""
    assert needle in one_error_line(err, argv[0])


def test_the_api_checks_the_counts_too():
    from autorot.io import SolveSpec

    with pytest.raises(ValueError, match="iterations = 0: must be an integer >= 1"):
        SolveSpec(iterations_per_level=0)
    with pytest.raises(ValueError, match="policy sweeps = -1"):
        SolveSpec(policy_sweeps=-1)
    with pytest.raises(ValueError, match=r"levels = \(20000,\): need integers in \[3, 10000\]"):
        SolveSpec(levels=(20_000,))


# ------------------------------------------------------------------------------------------ output paths
BAD_OUTPUTS = [
    ("/proc/autorot-x{suffix}", "cannot create a file in /proc"),
    ("{tmp}/no-such-folder/x{suffix}", "the folder {tmp}/no-such-folder does not exist"),
    ("{tmp}/a-folder{suffix}", "is a folder, not a file name"),
    ("{tmp}/x.wrong", "the suffix must be"),
]
OUTPUT_OPTIONS = [  # (command and its minimal arguments, option, a suffix it writes)
    (["solve", "--levels", "4"], "--out", ".npz"),
    (["solve", "--levels", "4"], "--plot", ".png"),
    (["plan", "--case", "1"], "--csv", ".csv"),
    (["plan", "--case", "1"], "--plot", ".png"),
    (["compare", "--case", "1"], "--plot", ".png"),
    (["track", "--case", "1"], "--plot", ".svg"),
    (["sim", "--speed", "20"], "--csv", ".csv"),
    (["sim", "--speed", "20"], "--plot", ".pdf"),
    (["hv"], "--plot", ".png"),
    (["sweep", "--runs", "1"], "--out", ".nc"),
    (["sweep", "--runs", "1"], "--plot", ".png"),
]


@pytest.mark.parametrize(("base", "option", "suffix"), OUTPUT_OPTIONS)
@pytest.mark.parametrize(("path", "needle"), BAD_OUTPUTS)
def test_output_paths_are_checked_before_any_work(capsys, tmp_path, base, option, suffix, path, needle):
    pytest.importorskip("matplotlib")
    (tmp_path / f"a-folder{suffix}").mkdir()
    target = path.format(tmp=tmp_path, suffix=suffix)
    before = sorted(p.name for p in tmp_path.rglob("*"))
    code, out, err = run(capsys, *base, option, target)
    assert code == EXIT_BAD_INPUT and out == ""
    line = one_error_line(err, base[0])
    assert f"argument {option}" in line and target in line and needle.format(tmp=tmp_path) in line
    assert ".tmp" not in line and ".probe" not in line  # the user's path, never a temporary file's
    assert sorted(p.name for p in tmp_path.rglob("*")) == before  # nothing left behind


def test_an_atomic_write_that_fails_names_the_users_path_and_leaves_nothing(tmp_path):
    from autorot._files import OutputPathError, atomic_path
    from autorot.io import write_text_atomic

    with pytest.raises(OutputPathError, match=r"^cannot write .*/missing/x\.csv: No such file") as info:
        write_text_atomic(tmp_path / "missing" / "x.csv", "a")
    assert ".tmp" not in str(info.value)
    target = tmp_path / "x.csv"
    with pytest.raises(RuntimeError), atomic_path(target) as tmp:
        with open(tmp, "w") as fh:
            fh.write("half")
        raise RuntimeError("the writer failed midway")
    assert list(tmp_path.iterdir()) == []  # neither x.csv nor a temporary file


def test_results_are_still_printed_when_an_output_fails(capsys, tmp_path, monkeypatch):
    """An output that fails after the work (disk full, here simulated): the results are printed, the other outputs
    written, no file half-written, and one error line with exit 2."""
    pytest.importorskip("matplotlib")
    import autorot.plotting
    from autorot._files import OutputPathError

    png, csv = tmp_path / "sim.png", tmp_path / "sim.csv"

    def disk_full(*_args, **_kwargs):
        raise OutputPathError(28, f"cannot write {png}: No space left on device")

    monkeypatch.setattr(autorot.plotting, "plot_sim6dof", disk_full)
    code, out, err = run(capsys, "sim", "--speed", "20", "--duration", "0.3", "--csv", str(csv), "--plot", str(png),
                         "--json")  # fmt: skip
    assert code == EXIT_BAD_INPUT
    assert json.loads(out)["duration_s"] == pytest.approx(0.3)  # what was computed is printed
    line = one_error_line(err, "sim")
    assert line == f"autorot sim: error: --plot: cannot write {png}: No space left on device"
    assert "\nt_s," in csv.read_text() and not png.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sim.csv"]


def test_a_value_file_that_is_a_folder_or_not_an_archive_is_one_clear_line(capsys, tmp_path):
    code, out, err = run(capsys, "plan", "--case", "1", "--value", str(tmp_path))
    assert code == EXIT_BAD_INPUT and f"value file {tmp_path} is a folder" in one_error_line(err, "plan")
    text = tmp_path / "notes.npz"
    text.write_text("not a value function\n")
    code, out, err = run(capsys, "plan", "--case", "1", "--value", str(text))
    line = one_error_line(err, "plan")
    assert code == EXIT_BAD_INPUT and "not an npz archive" in line and "allow_pickle" not in line


# -------------------------------------------------------------------------------------------- exit codes
def test_every_help_documents_the_exit_codes(capsys):
    for command in (None, *COMMANDS):
        with pytest.raises(SystemExit) as info:
            main([command, "--help"] if command else ["--help"])
        assert info.value.code == 0
        text = capsys.readouterr().out
        assert "exit status:" in text and "  2    bad input" in text and "  130  interrupted" in text, command
        verdict = command in (None, "plan", "track", "compare")
        assert ("  3    computed, but the landing is not safe" in text) == verdict, command
        assert ("0    a safe landing" in text) == verdict and (verdict or "  0    done" in text), command


def test_plan_exit_status_is_the_landings_verdict(capsys):
    """The packaged value: case 1 lands safely; case 4's greedy plan without repair touches down pitched past
    the limit (tests/planning/test_repair.py), and a hover entry at 30 m with 95 % rotor speed leaves the box
    through the rotor-speed floor."""
    code, out, _ = run(capsys, "plan", "--case", "1", "--json")
    r = json.loads(out)
    assert code == EXIT_OK and r["landed_safely"] is True
    code, out, _ = run(capsys, "plan", "--case", "4", "--no-repair", "--json")
    r = json.loads(out)
    assert code == EXIT_UNSAFE and r["landed_safely"] is False
    # the JSON keeps design.md's keys; the one-time kernel load is reported beside plan_time_s
    assert {"initial_state", "touchdown", "landed_safely", "min_rotor_pct", "cost", "plan_time_s",
            "trajectory_points", "kernel_load_s"} <= set(r)  # fmt: skip
    # units as on the command line: the rotor speed in rpm, never the enum name and rad/s
    code, out, _ = run(capsys, "plan", "--state=-30,0,0,0,0,223", "--no-repair", "--json")
    r = json.loads(out)
    assert code == EXIT_UNSAFE and r["termination"] == "left_box"
    assert r["message"].startswith("left the state box in rotor speed = ") and " rpm at t = " in r["message"]
    assert "OMEGA" not in r["message"]


def test_an_interrupt_exits_130(capsys, monkeypatch):
    import autorot.model.trim

    def interrupted(*_args, **_kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(autorot.model.trim, "trim", interrupted)
    code, out, err = run(capsys, "trim", "--mode", "level", "--speed", "10")
    assert code == EXIT_INTERRUPTED and out == "" and err == "autorot trim: interrupted\n"


# ----------------------------------------------------------------------------- the API's value argument
@pytest.fixture(scope="module")
def packaged():
    from autorot.dp import Problem
    from autorot.io import PACKAGED_VALUE, load_value

    problem = Problem()
    return problem, load_value(PACKAGED_VALUE, problem)


def test_plan_refuses_a_bare_train_with_one_type_error(packaged):
    from autorot.planning.cases import case_state
    from autorot.planning.planner import plan

    problem, vf = packaged
    x0 = case_state("1", problem.model.vehicle)
    with pytest.raises(TypeError, match="bare FunctionTrain") as info:
        plan(x0, problem, vf.value)  # the trap: the stored log transform read as v
    text = str(info.value)
    assert "\n" not in text and "ValueFile.policy(problem)" in text and "ValueFile.values()" in text
    with pytest.raises(TypeError, match="expected a ValuePolicy"):
        plan(x0, problem, np.zeros(3))  # type: ignore[arg-type]


def test_plan_takes_a_transformed_value_or_its_policy_alike(packaged):
    from autorot.dp.transform import TransformedValue
    from autorot.planning.cases import case_state
    from autorot.planning.planner import plan
    from autorot.planning.policy import ValuePolicy

    problem, vf = packaged
    x0 = case_state("3", problem.model.vehicle)  # its greedy plan lands (tests/planning/test_planner.py)
    policy = vf.policy(problem)
    first, again = plan(x0, problem, policy, repair_with=None), plan(x0, problem, policy, repair_with=None)
    by_value = plan(x0, problem, vf.values(), scheme=vf.spec.semi_lagrangian(), repair_with=None)
    np.testing.assert_array_equal(first.trajectory.x, by_value.trajectory.x)
    assert first.landed_safely and by_value.landed_safely
    # the kernel load is the policy's, reported by its first plan only and kept out of plan_time_s
    assert first.kernel_load_s == policy.kernel_load_s > 0.0 and again.kernel_load_s == 0.0
    hints = typing.get_type_hints(plan)["value"]
    assert set(typing.get_args(hints)) == {ValuePolicy, TransformedValue}


def test_the_first_compile_says_so_on_stderr(capsys, monkeypatch):
    import autorot.planning.policy

    monkeypatch.setattr(autorot.planning.policy, "kernels_cached", lambda: False)
    code, out, err = run(capsys, "plan", "--case", "1")
    assert code == EXIT_OK
    assert "autorot plan: compiling the planner's kernels once, ~20 s" in err


def test_kernels_cached_answers():
    from autorot.planning.policy import kernels_cached

    assert kernels_cached() in (True, False, None)


def test_the_sweep_says_its_worker_pool_takes_time_to_start(capsys, monkeypatch):
    import autorot.analysis.montecarlo as mc

    def stop(*_args, **_kwargs):
        raise KeyboardInterrupt  # before any process starts

    monkeypatch.setattr(mc, "sweep_executor", stop)
    code, out, err = run(capsys, "sweep", "--runs", "1", "--workers", "2", "--planner", "scheduled", "--out",
                         "/tmp/autorot-never-written.nc")  # fmt: skip
    assert code == EXIT_INTERRUPTED
    assert "autorot sweep: starting 2 worker processes; each loads the kernels once (~30 s)" in err


# ------------------------------------------------------------------------ one prefix, negative list values
@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["trim", "--mode", "hover", "--speed", "3"], "argument --mode: invalid choice"),  # argparse
        (["trim", "--mode", "level", "--speed", "-3"], "--speed -3.0: must be >= 0 m/s"),  # the CLI
        (["sim", "--speed", "90"], "[0, 60]"),  # the library (ValueError)
        (["hv", "--method", "direct", "--repair"], "--repair is for --method ftdp"),
        (["track", "--case", "1", "--vehicle", "/nonexistent/v.toml"], "does not exist"),
    ],
)
def test_one_error_prefix_whoever_raises(capsys, argv, needle):
    code, out, err = run(capsys, *argv)
    assert code == EXIT_BAD_INPUT and needle in one_error_line(err, argv[0])


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["hv", "--speeds", "-5,10"], "speed -5 m/s: must be in [0, 60] m/s"),  # was "expected one argument"
        (["hv", "--heights", "-5,10"], "height -5 m"),
        (["hv", "--delay", "-1"], "delay = -1.0 s"),
        (["solve", "--levels", "-5,10"], "argument --levels: -5 is out of range"),
        (["plan", "--state", "-55,20,0,-3.7,0,-235"], "is outside the value function's box"),
        (["track", "--state", "-500,20,0,-3.7,0,235"], "z = -500 m is outside the value function's box"),
        (["sweep", "--runs", "-1"], "argument --runs: -1 is out of range"),
        (["sim", "--speed", "-.5"], "speed -0.5 m/s"),
    ],
)
def test_negative_numbers_are_values_in_every_list_option(capsys, argv, needle):
    code, out, err = run(capsys, *argv)
    line = one_error_line(err, argv[0])
    assert code == EXIT_BAD_INPUT and needle in line and "expected one argument" not in line


# ----------------------------------------------------------------------- property: garbage never a traceback
class _Reached(BaseException):
    """Raised by the stand-ins of the commands' work: the input passed every check."""


def _stop(*_args, **_kwargs):
    raise _Reached


# the work each command calls once its inputs are checked (the stand-ins keep the property test fast)
WORK = ["autorot.model.trim.trim", "autorot.sim6dof.run_open_loop", "autorot.io.solve_to_file",
        "autorot.io.load_value", "autorot.io.default_value", "autorot.analysis.fly.plan_and_track",
        "autorot.analysis.compare.compare", "autorot.baselines.direct.DirectSolver", "autorot.analysis.hv.hv_diagram",
        "autorot.analysis.montecarlo.run_sweep", "autorot.analysis.montecarlo.sweep_executor"]  # fmt: skip
BASE = {"trim": ["--mode", "level", "--speed", "10"], "solve": ["--levels", "4"], "plan": ["--case", "1"],
        "compare": ["--case", "1"], "track": ["--case", "1"], "sim": ["--speed", "10"], "hv": [],
        "sweep": ["--runs", "1", "--workers", "0"]}  # fmt: skip


def _options() -> list[tuple[str, str]]:
    sub = build_parser()._subparsers._group_actions[0]  # the subcommands' action
    return [(name, opt) for name, p in sub.choices.items() for a in p._actions for opt in a.option_strings
            if opt.startswith("--") and opt != "--help"]  # fmt: skip


OPTIONS = _options()
GARBAGE = st.one_of(
    st.text(max_size=16),
    st.from_regex(r"\A-?[0-9.,e+-]{0,10}\Z"),
    st.sampled_from(["nan", "inf", "-inf", "1e999", "-1e999", "0", "-1", "", " ", ",", "-", "1,,2", "x.png",
                     "/", "/proc/x.nc", "..", "1e9", "9" * 30, "-5,10", "\x00", "~/x.npz"]),
)


def test_every_option_is_in_the_property_test():
    assert len(OPTIONS) > 60 and ("hv", "--speeds") in OPTIONS and ("solve", "--max-memory") in OPTIONS


@settings(max_examples=400)
@given(st.sampled_from(OPTIONS), GARBAGE)
def test_garbage_for_any_option_never_gives_a_traceback(tmp_path_factory, option, garbage):
    command, flag = option
    argv = [command, *BASE[command], flag, garbage]
    stdout, stderr = io.StringIO(), io.StringIO()
    reached = False
    with pytest.MonkeyPatch.context() as mp, contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):
        mp.chdir(tmp_path_factory.getbasetemp())
        for target in WORK:
            mp.setattr(target, _stop)
        try:
            code = main(argv)
        except _Reached:
            reached = True  # every check passed and the work was called
        except SystemExit as exc:  # a garbage value that is "--help" or "-h"
            assert exc.code == 0 and garbage in ("-h", "--help")
            return
    if reached:
        return
    err = stderr.getvalue()
    assert code == EXIT_BAD_INPUT, (argv, code, err)
    assert stdout.getvalue() == ""
    one_error_line(err, command)
