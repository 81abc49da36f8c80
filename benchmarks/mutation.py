"""Mutation testing of the 3-DOF model and the semi-Lagrangian step against their own package's unit tests.

Each target file is mutated one change at a time by mutmut (numbers, operators, comparisons, keywords,
assignments) in a scratch copy of the repository, and the unit tests of its own package are run on each mutant
with numba's JIT disabled (the kernels run as Python: no 20 s compile per mutant). A mutant is *killed* when
a test fails, *survived* when all pass. The suite selection leaves out the tests that are too slow without the
JIT (the 10^5-point box sweeps and the hypothesis box properties), so the kill rate is a lower bound for the
whole suite.

Needs mutmut 2 (its in-place mutation works with numba; mutmut 3's trampolines do not), kept out of the
package's dependencies, e.g. in its own environment::

    python -m venv /tmp/mutmut-env && /tmp/mutmut-env/bin/pip install "mutmut==2.5.1"
    python benchmarks/mutation.py --mutmut /tmp/mutmut-env/bin/mutmut --minutes 12 --target model
    python benchmarks/mutation.py --mutmut /tmp/mutmut-env/bin/mutmut --minutes 10 --target semilag

Prints one JSON object per target on stdout (killed, survived, timed out, not run within the time limit,
the surviving mutants' diffs) and writes it to ``benchmarks/results/mutation-<target>.json``. With
``--minutes`` the run stops at that wall time and reports the mutants not reached as not run.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

# tests of the model package that run in seconds with NUMBA_DISABLE_JIT=1
MODEL_TESTS = (
    "tests/model/test_magnitudes.py tests/model/test_rotor.py tests/model/test_longitudinal.py "
    "-k 'not 1e5 and not unique_root and not property_finite and not rhs_continuous and not bit_for_bit "
    "and not bookkeeping and not blend_is_continuous'"
)
TARGETS = {
    "model": ("src/autorot/model/rotor.py,src/autorot/model/longitudinal.py", "tests/model", MODEL_TESTS),
    "semilag": ("src/autorot/dp/semilag.py", "tests/dp", "tests/dp/test_semilag.py"),
}


def run_target(name: str, mutmut: str, minutes: float, python: str, work_dir: str | None = None) -> dict:
    paths, tests_dir, selection = TARGETS[name]
    with tempfile.TemporaryDirectory(prefix=f"mutation-{name}-", dir=work_dir) as tmp:
        tree = Path(tmp) / "tree"
        shutil.copytree(ROOT, tree, ignore=shutil.ignore_patterns(".git", "mutants", ".mutmut-cache", "*.nbi",
                                                                  "*.nbc", "__pycache__", ".venv"))  # fmt: skip
        runner = (f"env NUMBA_DISABLE_JIT=1 PYTHONPATH={tree / 'src'} {python} -m pytest -x -q -p no:cacheprovider "
                  f"-p no:randomly {selection}")  # fmt: skip
        cmd = [mutmut, "run", "--paths-to-mutate", paths, "--tests-dir", tests_dir, "--runner", runner,
               "--no-progress", "--simple-output", "-m", "3.0"]  # fmt: skip
        t0 = time.perf_counter()
        try:
            subprocess.run(cmd, cwd=tree, timeout=minutes * 60.0, stdout=subprocess.DEVNULL,
                           stderr=subprocess.DEVNULL, check=False)  # fmt: skip
            stopped = False
        except subprocess.TimeoutExpired:
            stopped = True
        wall = time.perf_counter() - t0
        out = subprocess.run([mutmut, "junitxml"], cwd=tree, capture_output=True, text=True, check=False).stdout
        result = _summary(out, tree, mutmut)
        result["mutmut_results"] = subprocess.run([mutmut, "results"], cwd=tree, capture_output=True, text=True,
                                                  check=False).stdout  # fmt: skip
        if work_dir is not None:  # keep mutmut's cache for `mutmut results` / `mutmut show`
            shutil.copy2(tree / ".mutmut-cache", Path(work_dir) / f"mutmut-cache-{name}")
    result.update(target=name, paths=paths.split(","), tests=selection, wall_time_s=round(wall, 1),
                  stopped_at_time_limit=stopped, time_limit_min=minutes)  # fmt: skip
    return result


def _summary(junit: str, tree: Path, mutmut: str) -> dict:
    import xml.etree.ElementTree as ET

    killed, survived, timeout, skipped = 0, [], 0, 0
    if junit.strip():
        for case in ET.fromstring(junit).iter("testcase"):
            failure = case.find("failure")
            error = case.find("error")
            skip = case.find("skipped")
            if skip is not None:
                skipped += 1
            elif failure is not None:  # mutmut reports a surviving mutant as a failure of the mutation test
                survived.append(case.get("name", ""))
            elif error is not None:
                timeout += 1
            else:
                killed += 1
    diffs = []
    for name in survived:
        mid = name.split(":")[-1].strip().split()[-1] if name else ""
        show = subprocess.run([mutmut, "show", mid], cwd=tree, capture_output=True, text=True, check=False).stdout
        diffs.append({"id": mid, "diff": "\n".join(line for line in show.splitlines() if line.startswith(("+", "-",
                                                                                                          "@@")))})
    tested = killed + len(survived) + timeout
    return {"killed": killed, "survived": len(survived), "timeout": timeout, "not_run": skipped,
            "tested": tested, "kill_rate": round((killed + timeout) / tested, 4) if tested else None,
            "surviving_mutants": diffs}  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mutmut", default=shutil.which("mutmut") or "mutmut", help="the mutmut 2 executable")
    ap.add_argument("--target", choices=sorted(TARGETS), action="append", help="default: all")
    ap.add_argument("--minutes", type=float, default=12.0, help="wall-time limit per target")
    ap.add_argument("--python", default=sys.executable, help="the interpreter that has autorot's dependencies")
    ap.add_argument("--work-dir", default=None, help="where the scratch copies go (default: the system's temp)")
    args = ap.parse_args(argv)
    out_dir = ROOT / "benchmarks" / "results"
    out_dir.mkdir(parents=True, exist_ok=True)
    for name in args.target or sorted(TARGETS):
        res = run_target(name, args.mutmut, args.minutes, args.python, args.work_dir)
        text = json.dumps(res, indent=1)
        tmp = out_dir / f".mutation-{name}.json.tmp"
        tmp.write_text(text + "\n")
        os.replace(tmp, out_dir / f"mutation-{name}.json")
        print(json.dumps({k: v for k, v in res.items() if k != "surviving_mutants"}))
        print(f"surviving mutants of {name}:", file=sys.stderr)
        for m in res["surviving_mutants"]:
            print(f"--- {m['id']}\n{m['diff']}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
