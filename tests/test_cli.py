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
    r = subprocess.run(
        [sys.executable, "-m", "autorot.cli", "trim", "--help"], capture_output=True, text=True
    )
    assert r.returncode == 0 and "--mode" in r.stdout
