"""Benchmark scripts run end to end on tiny settings, so that a change of the library's internals they call
(``autorot.cli._problem``'s signature broke ``benchmarks/hv.py`` and ``benchmarks/sweep.py`` unnoticed, since
tests/test_readme.py asks them for ``--help`` only) fails here and not in a full-size run.

Each script is run as the README runs it (``python benchmarks/NAME.py ...`` from the repository root) on the
packaged value; what is checked is that it finishes and writes results that say what was asked.
"""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from autorot.dp import Problem

ROOT = Path(__file__).resolve().parents[1]


def _run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, *args], cwd=ROOT, capture_output=True, text=True, timeout=600)


@pytest.mark.slow
def test_hv_benchmark_classifies_a_two_by_two_grid(tmp_path):
    out = tmp_path / "hv.json"
    r = _run("benchmarks/hv.py", "--n", "2", "--out", str(out))
    assert r.returncode == 0, r.stderr
    d = json.loads(out.read_text())
    assert d["speeds_mps"] == [0.0, 30.0] and len(d["heights_m"]) == 2
    assert sum(d["verdict_counts"].values()) == 4 and d["problem_digest"] == Problem().digest


@pytest.mark.slow
def test_sweep_benchmark_flies_one_feedback_run_and_landability_judges_its_entry(tmp_path):
    r = _run("benchmarks/sweep.py", "--runs", "1", "--workers", "0", "--feedback", "--no-open-loop",
             "--results", str(tmp_path))  # fmt: skip
    assert r.returncode == 0, r.stderr
    summary = json.loads((tmp_path / "sweep-ftdp-feedback-only.json").read_text())
    assert (tmp_path / "sweep-ftdp-feedback.nc").is_file()
    assert summary["runs"] == summary["config"]["runs"] == 1 and 0 <= summary["safe"] <= 1
    assert summary["flight"]["flight"] == "closed_loop_6dof_policy_feedback" and summary["rotor_floor_pct"] == 60.0
    # benchmarks/landability.py: the direct method's verdict from the entry state the file recorded
    ckpt, out, counts = tmp_path / "land.jsonl", tmp_path / "land.nc", tmp_path / "land.json"
    r = _run("benchmarks/landability.py", str(tmp_path / "sweep-ftdp-feedback.nc"), "--checkpoint", str(ckpt),
             "--out", str(out), "--json", str(counts))  # fmt: skip
    assert r.returncode == 0, r.stderr
    verdict = json.loads(ckpt.read_text().splitlines()[0])
    assert verdict["index"] == 0 and verdict["status"] in ("landable", "unsafe", "not_converged", "outside")
    d = json.loads(counts.read_text())
    assert d["runs"] == 1 and d["landable"] == int(verdict["landable"])
    assert d["sweeps"][0]["safe"] == summary["safe"]
    assert d["sweeps"][0]["safe_of_landable"] <= d["landable"]
    assert out.is_file()
    r = _run("benchmarks/landability.py", str(tmp_path / "sweep-ftdp-feedback.nc"), "--checkpoint", str(ckpt))
    assert r.returncode == 0 and "1 runs judged already, 0 to go" in r.stderr  # resumed, nothing made again
