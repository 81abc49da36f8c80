"""The README works as written: its Python quickstart runs, every command it (and docs/) names parses, and it
stays short (issue 23's targets)."""

import re
import shlex
import subprocess
import sys
from functools import cache
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
PAGES = [README, *sorted((ROOT / "docs").glob("*.md"))]
VALUE = "src/autorot/data/value-s58.npz"  # the README's $VALUE
PLACEHOLDER = re.compile(r"^(--\w[\w-]*=)?([A-Z][A-Z0-9_]*|F)(\.\w+)?$")


def _text(path: Path) -> str:
    return path.read_text(encoding="utf-8")


def _code_blocks(text: str, lang: str) -> list[str]:
    return re.findall(rf"```{lang}\n(.*?)```", text, flags=re.S)


def _commands(text: str, prefix: str) -> list[str]:
    """Commands starting with ``prefix`` in inline code spans and in ```bash blocks (comments stripped)."""
    prose = re.sub(r"```.*?```", "", text, flags=re.S)  # fences first: their backticks would pair with spans
    spans = [" ".join(s.split()) for s in re.findall(r"`([^`]+)`", prose)]
    lines = [ln.split("#")[0].strip() for b in _code_blocks(text, "bash") for ln in b.splitlines()]
    found = [s for s in spans + lines if s.startswith(prefix)]
    return [c for cmd in found for c in cmd.split(" && ") if c.startswith(prefix)]


def test_readme_is_short():
    assert len(_text(README)) <= 12_000


def test_readme_names_the_two_setup_commands_and_ci_runs_the_test_command():
    text = _text(README)
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8").strip().splitlines()[-1]
    blocks = [b.strip() for b in _code_blocks(text, "bash")]
    assert ci in blocks, "the README's test command is not the one .ci/run runs"
    assert any("autorot plan" in b and "pip install" in b for b in blocks), "no one-line main job"


def test_readme_states_the_exit_codes_of_the_cli_contract():
    text = " ".join(_text(README).split())
    for code in ("0 done", "3 done but the landing is not safe", "2 bad input", "130 interrupted"):
        assert code in text, code


def test_readme_python_quickstart_runs():
    (block,) = [b for b in _code_blocks(_text(README), "python") if "import autorot" in b][:1]
    namespace: dict = {}
    exec(compile(block, "README.md", "exec"), namespace)  # noqa: S102 - the README's own code
    result, other = namespace["result"], namespace["other"]
    # independent facts about what it printed: both plans are trajectories of the 3-DOF state that start where
    # asked and, when they end on the ground, end at z = 0 with the touchdown object describing that last state
    assert result.trajectory.x[0, 0] == pytest.approx(-55.0)
    assert other.trajectory.x[0, 0] == pytest.approx(-70.0)
    for r in (result, other):
        td = r.touchdown()
        if td is not None:
            assert r.trajectory.x[-1, 0] == pytest.approx(0.0, abs=1e-6)
            assert td["t_s"] == pytest.approx(r.trajectory.t[-1])


def _glued(argv: list[str]) -> list[str]:
    """``--state -55,...`` as the autorot command passes it to argparse (autorot.cli.main)."""
    out = []
    for a in argv:
        if out and out[-1] == "--state":
            out[-1] = f"--state={a}"
        else:
            out.append(a)
    return out


def _options(command: str) -> set[str]:
    import argparse

    from autorot.cli import build_parser

    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    return {o for a in sub.choices[command]._actions for o in a.option_strings}


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.name)
def test_autorot_commands_parse(page):
    """The README's ``autorot`` commands parse as given; the docs' mentions (``autorot plan --json``) name options
    their command has."""
    from autorot.cli import build_parser

    for cmd in _commands(_text(page), "autorot "):
        argv = _glued(shlex.split(cmd.replace("[", "").replace("]", ""))[1:])
        if len(argv) < 2 or any(PLACEHOLDER.match(a) or "..." in a or "|" in a for a in argv):
            continue  # a command's bare name, or a synopsis with placeholders (C, FILE, F.toml, HZ)
        if page == README:
            build_parser().parse_args(argv)  # raises (UserError) on an unknown option or a bad value
        else:
            given = {a.split("=")[0] for a in argv[1:] if a.startswith("--")}
            unknown = given - _options(argv[0])
            assert not unknown, f"{page.name}: {cmd}: unknown options {sorted(unknown)}"


@cache
def _help(script: str) -> str:
    run = subprocess.run([sys.executable, script, "--help"], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, f"{script} --help failed: {run.stderr[-2000:]}"
    return run.stdout


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.name)
def test_benchmark_commands_exist_and_parse(page):
    """Each ``python benchmarks/...`` command exists, its ``--help`` parses, and every option the page gives it is
    one its parser defines."""
    commands = _commands(_text(page).replace("$VALUE", VALUE), "python benchmarks/")
    if page == README:
        assert commands, "the README names no benchmark command"
    for cmd in commands:
        argv = shlex.split(cmd)
        script = argv[1]
        assert (ROOT / script).is_file(), f"{page.name}: {script} does not exist"
        options = {a.split("=")[0] for a in argv[2:] if a.startswith("--")}
        if "add_argument" not in (ROOT / script).read_text(encoding="utf-8"):
            # a script without options (benchmarks/rhs.py): --help would run it; it must be named without any
            assert not argv[2:], f"{page.name}: {cmd}: {script} takes no arguments"
            continue
        defined = set(re.findall(r"--[a-z][a-z0-9-]*", _help(script)))
        assert options <= defined, f"{page.name}: {cmd}: unknown options {sorted(options - defined)}"
