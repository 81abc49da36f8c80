"""Write docs/cli.md, the reference of the ``autorot`` command, from its argparse parser (autorot.cli.build_parser).

    python docs/gen_cli.py            # rewrite docs/cli.md
    python docs/gen_cli.py --check    # exit 1 if docs/cli.md differs from what the parser gives

tests/test_docs.py checks that docs/cli.md is this script's output, so the reference cannot drift from the code.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

CLI_MD = Path(__file__).with_name("cli.md")

HEADER = """# The `autorot` command

Generated from the command's parser by `python docs/gen_cli.py`; do not edit by hand.

Every command prints human-readable output by default and one JSON object on stdout with `--json` (progress and
logs go to stderr; the JSON keys carry their units: `_m`, `_mps`, `_deg`, `_degps`, `_pct`, `_s`). Exit status:
0 done (for `plan`, `track` and `compare`: a safe landing), 3 done but the landing is not safe, 2 bad input (one
line `autorot <command>: error: ...` on stderr naming the value and what is allowed), 130 interrupted (a solve
keeps a resumable checkpoint). Each command has a Python counterpart at the top of the package (`autorot.plan`,
`autorot.solve`, ...; `help(autorot)`).
"""


def _cell(text: str) -> str:
    return " ".join(text.split()).replace("|", "\\|")


def _value(action: argparse.Action) -> str:
    if action.nargs == 0:
        return ""
    if action.choices is not None:
        return "{" + ", ".join(str(c) for c in action.choices) + "}"
    return action.metavar or action.dest.upper()


def _help(action: argparse.Action) -> str:
    text = (action.help or "").replace("%%", "%")
    if action.required:
        text = f"required. {text}"
    return _cell(text)


def _command(name: str, parser: argparse.ArgumentParser) -> list[str]:
    lines = [f"## `autorot {name}`", "", _cell(parser.description or ""), ""]
    groups = {id(a): g for g in parser._mutually_exclusive_groups for a in g._group_actions}
    lines += ["| option | value | meaning |", "|---|---|---|"]
    for action in parser._actions:
        if isinstance(action, argparse._HelpAction):
            continue
        opts = ", ".join(f"`{o}`" for o in action.option_strings) or f"`{action.dest}`"
        text = _help(action)
        group = groups.get(id(action))
        if group is not None:
            others = [o for a in group._group_actions if a is not action for o in a.option_strings]
            kind = "exactly one of" if group.required else "at most one of"
            text = f"{kind} this and {', '.join(f'`{o}`' for o in others)}. {text}"
        value = _value(action)
        lines.append(f"| {opts} | {_cell(value) if value else ''} | {text} |")
    return lines + [""]


def render() -> str:
    from autorot.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    helps = {c.dest: c.help for c in sub._choices_actions}
    lines = [HEADER, "| command | what it does |", "|---|---|"]
    lines += [f"| [`autorot {n}`](#autorot-{n}) | {_cell(helps.get(n) or '')} |" for n in sub.choices]
    lines.append("")
    for name, p in sub.choices.items():
        lines += _command(name, p)
    return "\n".join(lines).rstrip() + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="compare with docs/cli.md instead of writing it")
    args = ap.parse_args(argv)
    text = render()
    if args.check:
        same = CLI_MD.is_file() and CLI_MD.read_text(encoding="utf-8") == text
        if not same:
            sys.stderr.write(f"{CLI_MD} is out of date: run python docs/gen_cli.py\n")
        return 0 if same else 1
    CLI_MD.write_text(text, encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
