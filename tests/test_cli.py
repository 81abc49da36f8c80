"""The command-line contract of design.md: JSON keys and values, human output, one-line errors."""

import json
import subprocess
import sys

import pytest

from autorot.cli import main


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_trim_autorotation_json(capsys):
    code, out, _ = run(capsys, "trim", "--mode", "autorotation", "--speed", "20", "--json")
    r = json.loads(out)
    assert code == 0
    assert set(r) == {
        "mode",
        "speed_mps",
        "vz_mps",
        "theta_deg",
        "collective_deg",
        "cyclic_deg",
        "power_kw",
        "rotor_pct",
    }
    assert r["vz_mps"] == pytest.approx(10.4, abs=0.4)  # model.md sec. 5
    assert r["rotor_pct"] == pytest.approx(100.0, abs=1.0) and r["rotor_pct"] > 0
    assert r["power_kw"] == 0.0


def test_trim_level_json(capsys):
    code, out, _ = run(capsys, "trim", "--mode", "level", "--speed", "10", "--json")
    assert code == 0
    assert json.loads(out)["theta_deg"] == pytest.approx(-2.6, abs=0.3)


def test_trim_human_output(capsys):
    code, out, _ = run(capsys, "trim", "--mode", "level", "--speed", "0")
    assert code == 0 and "level flight" in out and "kW" in out


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["trim", "--mode", "hover", "--speed", "3"], "invalid choice: 'hover'"),
        (["trim", "--mode", "level", "--speed", "-3"], "--speed -3.0"),
        (["trim", "--mode", "level", "--speed", "nan"], "not a finite number"),
        (["trim", "--mode", "level", "--speed", "3", "--vehicle", "/nonexistent/v.toml"], "does not exist"),
        (["trim", "--mode", "level", "--speed", "3", "--vehicle", "bell47"], "unknown vehicle"),
    ],
)
def test_bad_input_is_one_line_and_nonzero(capsys, argv, needle):
    code, out, err = run(capsys, *argv)
    assert code != 0 and out == ""
    assert needle in err and err.count("\n") == 1 and "Traceback" not in err


def test_console_script_help():
    r = subprocess.run([sys.executable, "-m", "autorot.cli", "trim", "--help"], capture_output=True, text=True)
    assert r.returncode == 0 and "--mode" in r.stdout


def test_sim_json_keys_plot_and_csv(capsys, tmp_path):
    png, csv = tmp_path / "sim.png", tmp_path / "sim.csv"
    code, out, _ = run(capsys, "sim", "--speed", "20", "--duration", "0.5", "--json", "--plot", str(png),
                       "--csv", str(csv))  # fmt: skip
    assert code == 0
    r = json.loads(out)
    assert set(r) == {
        "speed_mps",
        "duration_s",
        "final_state",
        "touchdown",
        "min_rotor_pct",
        "sim_time_s",
        "wall_time_s",
    }
    assert r["touchdown"] is None and 80.0 < r["min_rotor_pct"] < 100.0  # 0.5 s after the cut: ~95 %
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "t_s" in csv.read_text()


def test_sim_bad_speed_is_one_line(capsys):
    code, out, err = run(capsys, "sim", "--speed", "90")
    assert code == 2 and out == "" and "[0, 60]" in err and err.count("\n") == 1


@pytest.mark.parametrize("solver, sweeps", [("ft", 2), ("exact", 2)])
def test_solve_json_keys(capsys, tmp_path, solver, sweeps):
    out = tmp_path / "v.npz"
    # ft: 2 sweeps; exact: 1 Bellman sweep and its 1 fixed-policy sweep (a landing grid of 4 heights)
    code, stdout, err = run(capsys, "solve", "--solver", solver, "--levels", "4", "--max-rank", "2", "--iterations",
                            "2" if solver == "ft" else "1", "--policy-sweeps", "1", "--out", str(out),
                            "--json")  # fmt: skip
    assert code == 0, err
    r = json.loads(stdout)
    for key in ("path", "levels", "iterations", "residuals", "ranks", "solve_time_s", "bellman_evaluations",
                "storage_bytes"):  # fmt: skip
        assert key in r
    assert r["levels"] == [4] and r["iterations"] == sweeps and out.is_file() and max(r["ranks"]) <= 2
    assert "iteration 1" in err  # progress on stderr when not a terminal
    from autorot.io import load_value

    assert load_value(out).spec.solver == solver


def test_solve_bad_levels(capsys):
    code, out, err = run(capsys, "solve", "--levels", "40,20")
    assert code == 2 and "levels" in err and err.count("\n") == 1


# ------------------------------------------------------------------------------------------------ compare
@pytest.fixture(scope="module")
def tiny_value_file(tmp_path_factory):
    """A 4-node, rank-2 value function of the default problem (a plumbing test, not a landing)."""
    path = tmp_path_factory.mktemp("compare") / "v.npz"
    assert main(["solve", "--levels", "4", "--max-rank", "2", "--iterations", "2", "--out", str(path),
                 "--no-progress", "--json"]) == 0  # fmt: skip
    return path


def test_compare_json_keys_and_fig5(capsys, tmp_path, tiny_value_file):
    pytest.importorskip("casadi")
    pytest.importorskip("matplotlib")
    capsys.readouterr()
    png = tmp_path / "fig5.png"
    code, out, err = run(capsys, "compare", "--case", "1", "--value", str(tiny_value_file), "--intervals", "10",
                         "--json", "--plot", str(png))  # fmt: skip
    r = json.loads(out)
    assert code == (0 if r["ftdp"]["landed_safely"] else 3), err  # the exit status is the plan's verdict
    assert {"ftdp", "direct", "speedup"} <= set(r)
    assert {"initial_state", "touchdown", "landed_safely", "min_rotor_pct", "cost", "plan_time_s",
            "trajectory_points"} <= set(r["ftdp"])  # fmt: skip
    assert set(r["direct"]) == {"solver", "status", "setup_time_s", "solve_time_s", "iterations", "cost",
                                "landed_safely", "touchdown"}  # fmt: skip
    assert r["direct"]["solver"] == "ipopt" and r["direct"]["landed_safely"] is True  # case 1: certified
    assert r["speedup"] == pytest.approx(r["direct"]["solve_time_s"] / r["ftdp"]["plan_time_s"])
    assert r["ftdp"]["initial_state"]["z_m"] == -55.0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["--case", "9"], "invalid choice: '9'"),
        (["--state", "-40,15,22,-3,0,235"], "initial vz = 22 m/s: must be in [0, 19] m/s"),
        (["--state", "-200,15,2,-3,0,235"], "z = -200 m is outside the value function's box [-120, 0] m"),
        (["--state", "-40,15,2"], "need 6 comma-separated values"),
        (["--case", "1", "--intervals", "2"], "argument --intervals: 2 is out of range"),
        (["--case", "1", "--solver", "knitro"], "invalid choice: 'knitro'"),
    ],
)
def test_compare_bad_input_is_one_line(capsys, argv, needle):
    # all refused before a value function is loaded or solved (the file named here does not exist)
    pytest.importorskip("casadi")
    code, out, err = run(capsys, "compare", *argv, "--value", "/nonexistent/v.npz")
    assert code == 2 and out == ""
    assert needle in err and err.count("\n") == 1 and "Traceback" not in err


def test_compare_in_a_wind_plans_both_methods_on_the_windy_model(capsys):
    # --wind / --mass: the value family's blend and the direct method on the same model (the digest check of
    # analysis.compare would refuse two problems); a wind outside the family is one line
    pytest.importorskip("casadi")
    code, out, err = run(capsys, "compare", "--case", "6a", "--wind", "7")
    assert code == 2 and out == "" and err.count("\n") == 1
    assert "wind_x = 7.0 m/s: the value functions cover [-5, 5] m/s" in err
    code, out, err = run(capsys, "compare", "--case", "1", "--wind", "-5", "--mass", "4700", "--intervals", "20",
                         "--json")  # fmt: skip
    r = json.loads(out)
    assert code == (0 if r["ftdp"]["landed_safely"] else 3), err
    assert r["direct"]["status"] == "solved" and r["direct"]["landed_safely"] is True, r["direct"]


def test_compare_missing_snopt_is_one_line(capsys):
    pytest.importorskip("casadi")
    from autorot.baselines.direct import snopt_status

    if snopt_status()[0]:
        pytest.skip("SNOPT is installed here")
    code, out, err = run(capsys, "compare", "--case", "1", "--solver", "snopt", "--value", "/nonexistent/v.npz")
    assert code == 2 and out == "" and err.count("\n") == 1
    assert "--solver snopt: SNOPT unavailable" in err and "ipopt" in err


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["sweep", "--runs", "0"], "argument --runs: 0 is out of range: the number of runs, an integer in [1, "),
        (["sweep", "--runs", "2", "--workers", "-1"], "argument --workers: -1 is out of range"),
        (["sweep", "--runs", "2", "--planner", "magic"], "invalid choice: 'magic'"),
        (["sweep", "--runs", "2", "--feedback", "--planner", "scheduled"], "--feedback flies the value function"),
        (["sweep", "--runs", "2", "--rotor-floor", "120"], "--rotor-floor 120: must be in (0, 100]"),
        (["hv", "--delay", "-1"], "delay = -1.0 s"),
        (["hv", "--speeds", "70"], "speed 70 m/s"),
        (["hv", "--speeds", "5,x"], "'x' is not a number"),
        (["hv", "--heights", "50,10"], "increasing"),
        (["hv", "--method", "direct", "--workers", "0"], "argument --workers: 0 is out of range"),
        (["hv", "--method", "direct", "--repair"], "--repair is for --method ftdp"),
    ],
)
def test_sweep_and_hv_bad_input_is_one_line(capsys, argv, needle):
    code, out, err = run(capsys, *argv)
    assert code == 2 and out == ""
    assert needle in err and err.count("\n") == 1 and "Traceback" not in err


def test_hv_json_keys_and_plot(capsys, tmp_path, tiny_value_file):
    png = tmp_path / "hv.png"
    code, out, err = run(capsys, "hv", "--value", str(tiny_value_file), "--speeds", "0,20", "--heights", "5,60",
                         "--delay", "0.5", "--plot", str(png), "--json")  # fmt: skip
    assert code == 0, err
    r = json.loads(out)
    assert {"speeds_mps", "low_boundary_m", "high_boundary_m", "knee_speed_mps", "delay_s", "compute_time_s"} <= set(r)
    assert r["speeds_mps"] == [0.0, 20.0] and r["delay_s"] == 0.5 and len(r["low_boundary_m"]) == 2
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_sweep_json_keys_file_and_plot(capsys, tmp_path):
    nc, png = tmp_path / "s.nc", tmp_path / "s.png"
    code, out, err = run(capsys, "sweep", "--runs", "1", "--workers", "0", "--planner", "scheduled", "--out", str(nc),
                         "--plot", str(png), "--seed", "3", "--json")  # fmt: skip
    assert code == 0, err
    r = json.loads(out)
    assert set(r) == {"runs", "safe_rate", "ci95", "failures", "path", "wall_time_s"}
    assert r["runs"] == 1 and r["path"] == str(nc) and 0.0 <= r["ci95"][0] <= r["safe_rate"] <= r["ci95"][1] <= 1.0
    assert sum(r["failures"].values()) == round(1 - r["safe_rate"])
    from autorot.analysis.montecarlo import SweepConfig, load_sweep

    assert load_sweep(nc).attrs["config_hash"] == SweepConfig(runs=1, seed=3).digest
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "sweep" in err  # the progress bar is on stderr


def test_sweep_feedback_writes_the_feedback_flight(capsys, tmp_path):
    """``autorot sweep --feedback``: one run under the value function's feedback; its kind and options are recorded."""
    nc = tmp_path / "f.nc"
    code, out, err = run(capsys, "sweep", "--runs", "1", "--workers", "0", "--feedback", "--rotor-floor", "65",
                         "--out", str(nc), "--seed", "3", "--no-progress", "--json")  # fmt: skip
    assert code == 0, err
    r = json.loads(out)
    assert r["runs"] == 1 and r["path"] == str(nc)
    from autorot.analysis.montecarlo import load_sweep

    ds = load_sweep(nc)
    flight = json.loads(ds.attrs["flight"])
    assert flight["flight"] == "closed_loop_6dof_policy_feedback" and flight["feedback_reset_height"] == 2.0
    assert int(ds["replans"].values[0]) > 50  # policy calls
    # the verdict used the floor given on the command line (the rotor is the first criterion checked)
    below = float(ds["min_rotor_pct"].values[0]) < 65.0
    assert (str(ds["cause"].values[0]) == "rotor") == below


# ------------------------------------------------------------------------------------------------ track
def test_track_help_names_the_reference_sources():
    r = subprocess.run([sys.executable, "-m", "autorot.cli", "track", "--help"], capture_output=True, text=True)
    assert r.returncode == 0
    assert "--reference {ftdp,direct}" in r.stdout and "--value" in r.stdout and "--plot" in r.stdout


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["track", "--case", "9"], "invalid choice: '9'"),
        (["track", "--case", "1", "--reference", "rrt"], "invalid choice: 'rrt'"),
        (["track", "--state", "-55,45,0,-0.7,0,235", "--reference", "direct"], "v_x = 45 m/s is outside"),
        (["track", "--case", "6dof", "--reference", "direct", "--value", "v.npz"], "--value is for --reference ftdp"),
        (["track", "--case", "1", "--value", "/nonexistent/v.npz"], "does not exist"),
        (["track"], "one of the arguments --case --state is required"),
        (["track", "--case", "1", "--gains", "/nonexistent/gains.toml"], "gains file '/nonexistent/gains.toml' not"),
        (["track", "--case", "1", "--feedback", "--replan-rate", "10"], "--replan-rate does not apply"),
        (["track", "--case", "1", "--feedback", "--reference", "direct"], "--reference direct does not apply"),
        (["track", "--case", "1", "--rotor-floor", "0"], "--rotor-floor 0: must be in (0, 100]"),
        (["track", "--case", "1", "--rotor-floor", "nan"], "nan"),
        (["track", "--case", "1", "--wind", "7"], "wind_x = 7.0 m/s: the value functions cover [-5, 5] m/s"),
        (["track", "--case", "1", "--feedback", "--mass", "5400"], "--mass 5400 kg: the value functions cover"),
        (["track", "--case", "1", "--mass", "-1"], "--mass -1 kg: must be positive"),
    ],
)
def test_track_bad_input_is_one_line_and_nonzero(capsys, argv, needle):
    code, out, err = run(capsys, *argv)
    assert code == 2 and out == ""
    assert needle in err and err.count("\n") == 1 and "Traceback" not in err


@pytest.mark.slow
def test_track_feedback_lands_case_6a_json_and_plot(capsys, tmp_path):
    """The value function as feedback on the 6-DOF model (autorot.tracking.feedback; tests/tracking/test_feedback)."""
    png = tmp_path / "fb.png"
    code, out, err = run(capsys, "track", "--case", "6a", "--feedback", "--plot", str(png), "--json")
    assert code == 0, err
    r = json.loads(out)
    assert {"touchdown", "landed_safely", "min_rotor_pct", "sim_time_s", "wall_time_s", "feedback"} <= set(r)
    assert r["landed_safely"] is True and r["feedback"]["policy_calls"] > 100
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    code, out, err = run(capsys, "track", "--case", "6a", "--feedback", "--rotor-floor", "70")
    assert code == 3, err  # computed, but not a safe landing
    assert out.startswith("NOT a safe landing") and "(floor 70 %)" in out  # the rotor ends near 61 %


def test_track_in_a_wind_flies_the_6dof_model_in_it(capsys):
    # --wind / --mass: the family's value told the wind and mass, the 6-DOF model at that mass in that wind
    # (the entry's physics: tests/analysis/test_fly.py); a headwind changes the flight, ADRC and feedback both
    flights = {}
    for extra in ([], ["--wind", "-5", "--mass", "4700"]):
        for mode in ([], ["--feedback"]):
            code, out, err = run(capsys, "track", "--case", "6a", *mode, *extra, "--json")
            r = json.loads(out)
            assert code == (0 if r["landed_safely"] else 3), err
            assert r["touchdown"] is not None
            flights[(bool(extra), bool(mode))] = r
    for mode in (False, True):
        assert flights[(True, mode)]["touchdown"] != flights[(False, mode)]["touchdown"]
        assert flights[(True, mode)]["sim_time_s"] != flights[(False, mode)]["sim_time_s"]


def test_hv_by_the_direct_method(capsys):
    """Two heights at 25 m/s (right of the knee of the direct method's diagram, README): both safe."""
    pytest.importorskip("casadi")
    code, out, err = run(capsys, "hv", "--method", "direct", "--speeds", "25", "--heights", "10,20", "--delay", "0.5",
                         "--json")  # fmt: skip
    assert code == 0, err
    r = json.loads(out)
    assert r["verdicts"] == [["safe", "safe"]] and r["low_boundary_m"] == [None] and r["knee_speed_mps"] is None


@pytest.mark.parametrize(("argv", "needle"), [
    (("track", "--case", "6dof", "--replan-rate", "0.5"), "--replan-rate 0.5: must be in [1, 100] Hz"),
    (("track", "--case", "6dof", "--reference", "direct", "--replan-rate", "10"),
     "--replan-rate is for --reference ftdp"),
    (("sweep", "--runs", "2", "--replan-rate", "500"), "--replan-rate 500: must be in [1, 100] Hz"),
])  # fmt: skip
def test_replan_rate_errors_are_one_line(capsys, argv, needle):
    code, out, err = run(capsys, *argv)
    assert code == 2 and out == "" and needle in err and err.count("\n") == 1
