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


def test_solve_json_keys(capsys, tmp_path):
    out = tmp_path / "v.npz"
    code, stdout, err = run(capsys, "solve", "--levels", "4", "--max-rank", "2", "--iterations", "2", "--out",
                            str(out), "--json")  # fmt: skip
    assert code == 0, err
    r = json.loads(stdout)
    for key in ("path", "levels", "iterations", "residuals", "ranks", "solve_time_s", "bellman_evaluations",
                "storage_bytes"):  # fmt: skip
        assert key in r
    assert r["levels"] == [4] and r["iterations"] == 2 and out.is_file() and max(r["ranks"]) <= 2
    assert "iteration 1" in err  # progress on stderr when not a terminal


def test_solve_bad_levels(capsys):
    code, out, err = run(capsys, "solve", "--levels", "40,20")
    assert code == 2 and "levels" in err and err.count("\n") == 1
