"""Feedback against the open-loop plan under model mismatch, on the 3-DOF model (the value function as a control law).

The value function's greedy control is a feedback law: asked at the state actually reached, it re-plans every
0.05 s step. A direct method's answer (or any plan) is a control sequence. Here the truth differs from the
planning model (vehicle mass +-10 %, blade profile drag +20 %, rotor inertia -10 %) and, from the seven paper
cases, the 6-DOF start and ``--states`` envelope states (``benchmarks/envelope.py``'s draws), each start is
flown on the truth model two ways:

* open loop: the greedy plan made on the planning model (``repair_with=None``), its controls replayed step by
  step (the last one held if the plan ends before the ground);
* feedback: the same greedy policy asked at every step at the truth's state (``rollout`` on the truth model);
* with ``--replan-rate HZ``, replanning: the planner (``plan``: the greedy plan, repaired where it does not land,
  both on the planning model) from the truth's state at that rate, each plan's controls replayed until the next.

A flight lands when it touches down safely by eqs 21/28 with every state inside the problem's flight box
(``planning.repair.lands``; the rotor never below 60 %). The feedback flights are greedy only; the replanning
flights' repairs simulate their continuations on the planning model, which is the mismatch under test. Writes
benchmarks/results/mismatch.json.

    python benchmarks/mismatch.py [--value FILE] [--states 50] [--seed 0] [--replan-rate 10] [--out FILE]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))

from envelope import envelope_states  # noqa: E402

from autorot.dp import Problem  # noqa: E402
from autorot.io import default_value, load_value, write_text_atomic  # noqa: E402
from autorot.model import ModelParams  # noqa: E402
from autorot.planning.cases import CASES, case_state  # noqa: E402
from autorot.planning.planner import plan  # noqa: E402
from autorot.planning.repair import failure_reason  # noqa: E402
from autorot.planning.rollout import Rollout, rollout  # noqa: E402

TRUTHS = {  # name: changes of the vehicle against the planning model's
    "mass +10 %": {"mass": 1.10},
    "mass -10 %": {"mass": 0.90},
    "profile drag +20 %": {"profile_drag": 1.20},
    "rotor inertia -10 %": {"rotor_inertia": 0.90},
}


def truth_model(nominal: ModelParams, factors: dict[str, float]) -> ModelParams:
    """The planning model with the vehicle's named fields scaled."""
    v = nominal.vehicle
    return dataclasses.replace(nominal, vehicle=dataclasses.replace(v, **{k: getattr(v, k) * f
                                                                          for k, f in factors.items()}))  # fmt: skip


def replay(controls: np.ndarray):
    """A policy that returns the plan's controls in order (the last one once they run out): an open-loop plan."""
    state = {"k": 0}

    def policy(_x: np.ndarray) -> np.ndarray:
        u = controls[min(state["k"], len(controls) - 1)]
        state["k"] += 1
        return u

    return policy


def replanner(problem: Problem, policy, every: int):
    """A policy that plans afresh (``plan``: greedy, repaired where it does not land, on the planning model)
    from the state reached every ``every`` steps and replays that plan's controls in between."""
    state: dict = {"k": 0, "u": None}

    def act(x: np.ndarray) -> np.ndarray:
        k = state["k"]
        if k % every == 0:
            state["u"], state["k0"] = plan(np.asarray(x, dtype=float), problem, policy).trajectory.u, k
        state["k"] += 1
        u = state["u"]
        return u[min(k - state["k0"], len(u) - 1)]

    return act


def flights(x0: np.ndarray, problem: Problem, policy, truth: ModelParams, replan_every: int | None = None
            ) -> dict[str, Rollout]:  # fmt: skip
    """The open-loop, feedback (and, with ``replan_every`` steps, replanning) flights of ``x0`` on ``truth``."""
    box = problem.flight_box()
    nominal = plan(x0, problem, policy, repair_with=None).trajectory
    runs = {"open_loop": rollout(x0, replay(nominal.u), truth, box=box),
            "feedback": rollout(x0, policy, truth, box=box)}  # fmt: skip
    if replan_every is not None:
        runs["replan"] = rollout(x0, replanner(problem, policy, replan_every), truth, box=box)
    return runs


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--value", help="value file (default: the default value function)")
    ap.add_argument("--states", type=int, default=50)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--replan-rate", type=float, metavar="HZ", help="also replan with the planner (greedy plan "
                    "repaired where it does not land) from the state reached at this rate, replaying each plan")
    ap.add_argument("--out", default=str(Path(__file__).parent / "results" / "mismatch.json"))
    args = ap.parse_args()
    every = None if args.replan_rate is None else max(1, round(1.0 / (args.replan_rate * 0.05)))
    problem = Problem()
    vf = load_value(args.value, problem) if args.value else default_value(problem, progress=print)
    policy = vf.policy(problem)
    starts = {f"case {c}": case_state(c, problem.model.vehicle) for c in CASES}
    omega0 = problem.model.vehicle.rotor_speed_nominal
    starts |= {f"env {i}": x for i, x in enumerate(envelope_states(args.states, args.seed, omega0))}
    t0 = time.perf_counter()
    rows, table = {}, []
    for name, factors in {"nominal": {}, **TRUTHS}.items():
        truth = truth_model(problem.model, factors)
        modes = ("open_loop", "feedback") if every is None else ("open_loop", "feedback", "replan")
        why = {mode: Counter() for mode in modes}
        per_start = {}
        for label, x0 in starts.items():
            runs = flights(x0, problem, policy, truth, every)
            per_start[label] = {}
            for mode, r in runs.items():
                reason = failure_reason(r, problem)
                why[mode][reason or "lands"] += 1
                per_start[label][mode] = reason or "lands"
        paper = [k for k in starts if k.startswith("case")]
        summary = {mode: {"lands": why[mode]["lands"], "of": len(starts),
                          "paper_lands": sum(per_start[k][mode] == "lands" for k in paper),
                          "failures": dict(why[mode] - Counter({"lands": why[mode]["lands"]}))}
                   for mode in why}  # fmt: skip
        only = {m: sum(per_start[k][m] == "lands" and per_start[k][o] != "lands" for k in starts)
                for m, o in (("open_loop", "feedback"), ("feedback", "open_loop"))}  # fmt: skip
        rows[name] = {"factors": factors, "summary": summary, "lands_only_this_way": only, "per_start": per_start}
        ol, fb = summary["open_loop"], summary["feedback"]
        table.append(f"{name:22s} open loop {ol['lands']:3d} / {len(starts)} (paper {ol['paper_lands']} / "
                     f"{len(paper)})   feedback {fb['lands']:3d} / {len(starts)} (paper {fb['paper_lands']} / "
                     f"{len(paper)})   only open loop {only['open_loop']}, only feedback {only['feedback']}")
        if every is not None:
            rp = summary["replan"]
            table[-1] += f"   replan {rp['lands']:3d} / {len(starts)} (paper {rp['paper_lands']} / {len(paper)})"
        print(table[-1], flush=True)
    out = {"meta": {"value": args.value or "default", "states": args.states, "seed": args.seed,
                    "replan_rate_hz": args.replan_rate,
                    "wall_time_s": time.perf_counter() - t0}, "truths": rows}  # fmt: skip
    write_text_atomic(Path(args.out), json.dumps(out, indent=1) + "\n")
    print(f"wrote {args.out} ({out['meta']['wall_time_s']:.0f} s)")


if __name__ == "__main__":
    main()
