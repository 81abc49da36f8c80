"""``--problem FIELD=VALUES``: a benchmark's planning problem with some numbers of :class:`autorot.dp.Problem` changed.

A value file records only its problem's digest, so every script that solves, plans or flies a variant must be
given the same changes (the digest check then refuses a value file solved for another problem)::

    python benchmarks/studies/flare_value.py --recipe landing --problem landing_aim=1.0,2.0,0.1396,0.1396 \
        --out value-aim.npz
    python benchmarks/value_quality.py --value value-aim.npz --problem landing_aim=1.0,2.0,0.1396,0.1396
    python benchmarks/ft_landing.py --problem rotor_speed_range=0.6,1.15 --exact value-r60.npz   # the 60 % box

FIELD is a field of ``Problem`` holding a number or a tuple of numbers, VALUES its value(s) comma-separated, in
the field's own units (SI, angles in rad), or ``blade_loading_max``, the model's
:class:`autorot.model.ModelOptions` C_T/sigma limit.
"""

from __future__ import annotations

import argparse
import dataclasses

from autorot.dp import Problem
from autorot.model import ModelOptions, ModelParams


def numeric_fields() -> dict[str, object]:
    """The fields of ``Problem`` that hold a number or a tuple of numbers, with their defaults."""
    out = {}
    for f in dataclasses.fields(Problem):
        default = f.default
        if isinstance(default, bool):
            continue
        if isinstance(default, float | int) or (
            isinstance(default, tuple) and default and all(isinstance(v, float | int) for v in default)
        ):
            out[f.name] = default
    return out


MODEL_OPTIONS = {"blade_loading_max": 0.0}  # numeric ModelOptions fields --problem also takes (default: none)


def parse_change(text: str) -> tuple[str, object]:
    """``FIELD=VALUES`` -> (field, value), the value shaped as the field's default; ValueError with one line."""
    name, sep, values = text.partition("=")
    fields = {**numeric_fields(), **MODEL_OPTIONS}
    if not sep or name not in fields:
        raise ValueError(f"--problem {text!r}: expected FIELD=VALUES with FIELD one of {', '.join(sorted(fields))}")
    try:
        numbers = tuple(float(v) for v in values.split(","))
    except ValueError:
        raise ValueError(f"--problem {text!r}: VALUES must be comma-separated numbers") from None
    default = fields[name]
    if isinstance(default, tuple):
        if len(numbers) != len(default):
            raise ValueError(f"--problem {text!r}: {name} takes {len(default)} numbers, got {len(numbers)}")
        return name, numbers
    if len(numbers) != 1:
        raise ValueError(f"--problem {text!r}: {name} takes one number, got {len(numbers)}")
    return name, numbers[0]


def add_problem_option(ap: argparse.ArgumentParser) -> None:
    ap.add_argument("--problem", action="append", default=[], metavar="FIELD=VALUES",
                    help="change a number of the planning problem (repeatable; e.g. "
                         "landing_aim=1.0,2.0,0.1396,0.1396; SI units, angles in rad)")  # fmt: skip


def problem_from(ap: argparse.ArgumentParser, args: argparse.Namespace) -> Problem:
    """The problem of ``--touchdown`` (if the script has it) with the ``--problem`` changes; bad ones: ap.error."""
    try:
        changes = dict(parse_change(text) for text in args.problem)
        options = {k: changes.pop(k) for k in MODEL_OPTIONS if k in changes}
        if options:
            changes["model"] = ModelParams(options=ModelOptions(**options))
        return Problem.with_touchdown(getattr(args, "touchdown", "reference"), **changes)
    except ValueError as exc:
        ap.error(str(exc))  # exits


def problem_changes(args: argparse.Namespace) -> dict[str, object]:
    """The ``--problem`` changes as a dict (for a results file)."""
    return dict(parse_change(text) for text in args.problem)


def feedback_numeric_fields() -> dict[str, float]:
    """The numeric fields of :class:`autorot.tracking.feedback.FeedbackOptions`, with their defaults."""
    from autorot.tracking.feedback import FeedbackOptions

    return {f.name: f.default for f in dataclasses.fields(FeedbackOptions)
            if isinstance(f.default, float | int) and not isinstance(f.default, bool)}  # fmt: skip


def add_feedback_option(ap: argparse.ArgumentParser) -> None:
    ap.add_argument("--feedback-option", action="append", default=[], metavar="FIELD=VALUE",
                    help="change a number of the value-function feedback law (repeatable; e.g. reset_height=1.0; "
                         "SI units, angles in rad)")  # fmt: skip


def feedback_options_from(ap: argparse.ArgumentParser, args: argparse.Namespace):
    """``FeedbackOptions`` with the ``--feedback-option`` changes; a bad one: ap.error with one line."""
    from autorot.tracking.feedback import FeedbackOptions
    from autorot.tracking.tracker import TrackerError

    fields = feedback_numeric_fields()
    changes = {}
    for text in args.feedback_option:
        name, sep, value = text.partition("=")
        if not sep or name not in fields:
            ap.error(f"--feedback-option {text!r}: expected FIELD=VALUE with FIELD one of {', '.join(sorted(fields))}")
        try:
            changes[name] = float(value)
        except ValueError:
            ap.error(f"--feedback-option {text!r}: VALUE must be a number")
    try:
        return FeedbackOptions(**changes)
    except TrackerError as exc:
        ap.error(str(exc))
