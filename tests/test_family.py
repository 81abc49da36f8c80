"""Value-function families over the steady wind and the mass (autorot.io.ValueFamily): members checked against
their problems, multilinear blending between members (exact at them), the problem at a wind and mass, and one
clear error for a wind or mass the family does not cover."""

import dataclasses

import numpy as np
import pytest

from autorot.dp import Problem
from autorot.ft import FunctionTrain, Grid
from autorot.io import (
    EXACT_SPEC,
    PACKAGED_VALUE,
    ValueFamily,
    ValueFile,
    ValueFileError,
    family_member_problem,
    load_value,
    save_value,
)

BASE = Problem()
GRID = Grid(nodes=[np.linspace(lo, hi, 4) for lo, hi in zip(BASE.lower, BASE.upper, strict=True)])


def _member(tmp_path, wind, mass, level, digest=None):
    rng = np.random.default_rng(int(10 * wind + 100 * mass))
    train = FunctionTrain.from_full(GRID, level + 0.1 * rng.standard_normal(GRID.shape))
    problem = family_member_problem(wind, mass)
    vf = ValueFile(value=train, problem_digest=digest or problem.digest, spec=EXACT_SPEC, status="converged",
                   level=0, history=(), complete=True)  # fmt: skip
    path = tmp_path / f"v{wind:+g}_{mass:g}.npz"
    save_value(path, vf)
    return path


@pytest.fixture(scope="module")
def family(tmp_path_factory):
    d = tmp_path_factory.mktemp("family")
    paths = {(w, m): _member(d, w, m, level) for (w, m), level in
             {(-5.0, 1.0): 1.0, (5.0, 1.0): 3.0, (-5.0, 1.1): 2.0, (5.0, 1.1): 5.0}.items()}  # fmt: skip
    return ValueFamily.load(paths)


def test_members_are_read_exactly_and_blended_multilinearly(family, rng):
    pts = rng.uniform(BASE.lower, BASE.upper, (200, 6))
    member = family.members[(5.0, 1.1)].value.evaluate(pts)
    np.testing.assert_array_equal(family.values(5.0, 1.1).train.evaluate(pts), member)
    # a quarter of the way in wind, half in mass: the bilinear weights of the four members
    w = {(-5.0, 1.0): 0.75 * 0.5, (5.0, 1.0): 0.25 * 0.5, (-5.0, 1.1): 0.75 * 0.5, (5.0, 1.1): 0.25 * 0.5}
    expected = sum(c * family.members[k].value.evaluate(pts) for k, c in w.items())
    np.testing.assert_allclose(family.values(-2.5, 1.05).train.evaluate(pts), expected, rtol=1e-12, atol=1e-12)


def test_the_problem_at_a_wind_and_mass_is_the_models(family):
    p = family.problem(-2.5, 1.05)
    assert p.model.wind_x == -2.5
    assert p.model.vehicle.mass == pytest.approx(1.05 * BASE.model.vehicle.mass, rel=1e-15)
    assert dataclasses.replace(p, model=BASE.model) == BASE  # nothing else of the problem changes
    assert family_member_problem(0.0, 1.0).digest == BASE.digest
    policy = family.policy(-2.5, 1.05)
    assert policy.problem == p and policy._fast is not None  # the compiled greedy search, with that wind


@pytest.mark.parametrize(
    ("wind", "mass", "match"),
    [
        (7.0, 1.0, r"wind_x = 7.0 m/s: the value functions cover \[-5, 5\] m/s \(members at -5, 5\)"),
        (0.0, 1.2, r"mass factor = 1.2: the value functions cover \[1, 1.1\]"),
        (float("nan"), 1.0, "wind_x = nan m/s"),
    ],
)
def test_a_wind_or_mass_outside_the_family_is_one_clear_error(family, wind, mass, match):
    with pytest.raises(ValueError, match=match) as err:
        family.policy(wind, mass)
    assert "\n" not in str(err.value)


def test_a_family_needs_every_member_and_each_members_problem(tmp_path):
    paths = {(-5.0, 1.0): _member(tmp_path, -5.0, 1.0, 1.0), (5.0, 1.0): _member(tmp_path, 5.0, 1.0, 2.0),
             (5.0, 1.1): _member(tmp_path, 5.0, 1.1, 2.0)}  # fmt: skip
    with pytest.raises(ValueFileError, match=r"no member at \(wind, mass factor\) \(-5.0, 1.1\)"):
        ValueFamily.load(paths)
    wrong = {(-5.0, 1.0): _member(tmp_path, -5.0, 1.0, 1.0, digest=BASE.digest)}  # solved in still air
    with pytest.raises(ValueFileError, match="solved for another problem"):
        ValueFamily.load(wrong)
    with pytest.raises(ValueError, match=r"mass factor = 3: must be a number in \[0.5, 1.5\]"):
        family_member_problem(0.0, 3)


def test_the_packaged_family_at_still_air_is_the_packaged_value():
    fam = ValueFamily.packaged()
    assert fam.winds == (-5.0, 0.0, 5.0) and fam.mass_factors == (0.9, 1.0, 1.1)
    packaged = load_value(PACKAGED_VALUE, BASE)
    assert fam.values(0.0).train is fam.members[(0.0, 1.0)].value
    assert all(np.array_equal(a, b) for a, b in zip(fam.members[(0.0, 1.0)].value.cores, packaged.value.cores,
                                                    strict=True))  # fmt: skip
    for key, vf in fam.members.items():
        assert vf.complete and vf.spec == EXACT_SPEC and vf.status == "converged", key
    # each member was solved for its own wind and mass: load_value checked its digest against that problem
    assert fam.problem(5.0, 1.1).model.vehicle.mass == pytest.approx(1.1 * BASE.model.vehicle.mass, rel=1e-15)


def test_a_wind_aware_sweep_plans_each_run_at_its_along_track_wind(family):
    # the planner of run i is the family's at the run's north wind (the flight is northwards) and, the family
    # holding two masses, at the run's mass; a run outside the family is a plan error naming the range
    from autorot.analysis import montecarlo as mc

    planner = mc.FTDPPlanner(problem=BASE, value=family.policy(-5.0, 1.0), family=family)
    run = dataclasses.replace(mc.draw_run(mc.SweepConfig(runs=1, seed=0), 0),
                              wind=mc.WindField(steady=(3.0, -1.0, 0.0)), mass_factor=1.04)  # fmt: skip
    mine = planner.for_run(run)
    assert mine.family is None and mine.problem == family.problem(3.0, 1.04)
    assert mine.problem.model.wind_x == 3.0
    pts = np.random.default_rng(1).uniform(BASE.lower, BASE.upper, (50, 6))
    np.testing.assert_array_equal(mine.value.value.train.evaluate(pts), family.values(3.0, 1.04).train.evaluate(pts))
    assert "value_family" in planner.describe() and planner.describe()["value_sha256"] != mine.describe()[
        "value_sha256"]  # fmt: skip
    outside = dataclasses.replace(run, wind=mc.WindField(steady=(6.0, 0.0, 0.0)))
    out = mc.ClosedLoopFlight(planner=planner)(outside)
    assert out.cause == "plan_error" and "wind_x = 6.0 m/s: the value functions cover [-5, 5] m/s" in out.message


def test_plan_cli_at_a_mass_outside_the_family_is_one_line(capsys):
    from autorot.cli import main

    assert main(["plan", "--case", "1", "--mass", "5400"]) == 2
    err = capsys.readouterr().err.strip()
    assert err == "autorot plan: error: --mass 5400 kg: the value functions cover [4050, 4950] kg (members at " \
                  "4050, 4500, 4950 kg)"


def test_plan_cli_at_a_wind_outside_the_family_is_one_line(capsys):
    from autorot.cli import main

    assert main(["plan", "--case", "1", "--wind", "7"]) == 2
    err = capsys.readouterr().err.strip()
    assert err == ("autorot plan: error: wind_x = 7.0 m/s: the value functions cover [-5, 5] m/s (members at -5, "
                   "0, 5)")  # fmt: skip
