"""The autorotation SOC problem (planner.md §1, §7): fields, costs, validation, digest."""

import dataclasses
import math
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from autorot.dp import ControlProblem, Problem
from autorot.dp.toys import DoubleIntegrator, DoubleIntegratorLQ, LinearQuadratic1D, MinimumTime1D
from autorot.model import ModelOptions, ModelParams, normalized_rhs
from autorot.model.longitudinal import state_scale

P = Problem()
OM0 = P.model.vehicle.rotor_speed_nominal
# the step-penalty, absorbing-face variant of planner.md §7 (the defaults before the FT-DP tuning)
STEP = Problem.paper(unsafe_landing_cost=3000.0, face_cost=1e4, discount=0.01)


def si(z=0.0, vx=0.0, vz=0.0, theta_deg=0.0, q_degps=0.0, rotor=1.0):
    return np.array([z, vx, vz, math.radians(theta_deg), math.radians(q_degps), rotor * OM0])


def test_paper_set_and_default_changes():
    paper = Problem.paper()
    # eq 27 with the decimal points restored (planner.md §1)
    assert paper.stage_weights == (50.0, 12.5, 5.0, 1.0, 0.5, 10.0, 1.0, 1.0)
    assert paper.terminal_weights == (400.0, 0.25, 0.25, 0.2, 0.03)
    assert (paper.x2_glide, paper.start_height, paper.start_weights) == (5.0, 4.0, (15.0, 15.0, 20.0))
    assert (paper.unsafe_landing_cost, paper.face_cost, paper.discount) == (0.0, 0.0, 0.1)
    # the defaults differ from the paper exactly by the documented changes (Problem, Notes)
    diff = {f.name for f in dataclasses.fields(Problem) if getattr(P, f.name) != getattr(paper, f.name)}
    assert diff == {"stage_weights", "landing_penalty", "unsafe_landing_cost", "face_cost", "discount", "faces",
                    "theta_range", "rotor_speed_range"}  # fmt: skip
    assert (P.landing_penalty, P.unsafe_landing_cost, P.discount) == ("exceedance", 3000.0, 0.01)
    assert (P.faces, P.face_cost, P.face_layer, P.hard_faces) == ("soft", 2000.0, 0.10, ((5, -1),))
    np.testing.assert_allclose(P.stage_weights, 0.05 * np.array(paper.stage_weights), rtol=1e-15)
    assert Problem.paper(discount=0.0).discount == 0.0


def test_boxes_in_si_and_normalised_units():
    np.testing.assert_allclose(P.state_lower, [-120, -5, -5, math.radians(-45), -0.5, 0.62 * OM0])
    assert Problem.paper().rotor_speed_range == (0.6, 1.15)  # planner.md §1's box; 62 %: a reserve (docstring)
    np.testing.assert_allclose(P.state_upper, [0, 30, 25, math.radians(45), 0.5, 1.15 * OM0])
    np.testing.assert_allclose(P.lower, P.state_lower * state_scale(P.model))
    assert P.upper[0] == 0.0  # the ground is the top face
    np.testing.assert_allclose(P.control_lower, 10 * np.radians([-2.0, -10.0]))
    np.testing.assert_allclose(P.control_upper, 10 * np.radians([16.0, 10.0]))
    x = si(-55.0, 20.0, 3.0, -3.7, 2.0, 0.95)
    np.testing.assert_allclose(P.denormalize(P.normalize(x)), x, rtol=1e-15)


def test_drift_is_the_normalised_model(rng):
    x = rng.uniform(P.lower, P.upper, (50, 6))
    u = rng.uniform(P.control_lower, P.control_upper, (50, 2))
    np.testing.assert_array_equal(P.drift(x, u), normalized_rhs(x, u, P.model))
    assert P.drift(x[:, None, :], u[None, :3, :]).shape == (50, 3, 6)  # broadcasts over leading axes


def test_stage_cost_eq19_by_hand():
    xn = np.array([-0.5, 6.0, 2.0, -0.3, 1.5, 0.9])
    un = np.array([1.2, -0.4])
    expect = 50 * 0.25 + 12.5 * 36 + 5 * 4 + 1 * 0.09 + 0.5 * 2.25 + 10 * 0.01 + 1.44 + 0.16
    assert Problem.paper().stage_cost(xn, un) == pytest.approx(expect, rel=1e-14)
    assert P.face_penalty(xn) == 0.0  # inside every soft layer's inner edge: the scaled weights alone
    assert P.stage_cost(xn, un) == pytest.approx(0.05 * expect, rel=1e-14)


def test_terminal_cost_safe_and_unsafe():
    s = state_scale(STEP.model)
    safe = si(0.0, 3.0, 2.0, 12.0, 10.0)  # every limit met with equality (inclusive, eqs 21, 28)
    assert STEP.is_safe_landing(safe) and STEP.terminal_cost(STEP.normalize(safe)) == 0.0
    assert STEP.is_safe_landing(si(0.0, -3.0, -4.0, -12.0, -10.0))  # climbing contact is not a hard landing
    for bad in (si(0.0, 3.01), si(0.0, vz=2.01), si(0.0, theta_deg=12.01), si(0.0, q_degps=-10.01), si(-0.5)):
        xn = STEP.normalize(bad)
        assert not STEP.is_safe_landing(bad)
        wt = (400 * xn[0] ** 2 + 0.25 * (xn[1] - 5.0) ** 2 + 0.25 * xn[2] ** 2 + 0.2 * xn[3] ** 2
              + 0.03 * xn[4] ** 2)  # fmt: skip
        assert STEP.terminal_cost(xn) == pytest.approx(wt + 3000.0, rel=1e-14)
    assert Problem.paper().terminal_cost(STEP.normalize(si(0.0, 10.0))) == pytest.approx(0.25 * (10 * s[1] - 5) ** 2)
    xn = STEP.normalize(si(-60.0, 10.0))
    assert STEP.exit_cost(xn) == STEP.terminal_cost(xn) + 1e4


def test_start_cost_eq29():
    def extra(x):
        xn = P.normalize(x)
        return P.start_cost(xn) - P.terminal_cost(xn), xn

    d, _ = extra(si(-4.5, 10.0, 5.0, 5.0))
    assert d == 0.0  # above h_p: psi alone
    d, xn = extra(si(-1.0, 10.0, 5.0, 5.0))
    assert d == pytest.approx((1 - 1.0 / 4.0) ** 2 * (15 * xn[1] ** 2 + 15 * xn[2] ** 2 + 20 * xn[3] ** 2))
    d, xn = extra(si(0.0, 10.0, 5.0, 5.0))
    assert d == pytest.approx(15 * xn[1] ** 2 + 15 * xn[2] ** 2 + 20 * xn[3] ** 2)
    np.testing.assert_array_equal(P.initial_value(xn), P.start_cost(xn))


def test_absorbing_set_is_the_ground():
    xn = P.normalize(np.stack([si(0.0), si(-1e-3), si(-100.0)]))
    assert P.absorbing(xn).tolist() == [True, False, False]


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"discount": -0.1}, r"discount = -0\.1: must be finite and in \[0, inf\]"),
        ({"discount": math.nan}, r"discount = nan"),
        ({"stage_weights": (50, 12.5, 5, 1, 0.5, 10, 1)}, r"stage_weights has 7 entries: expected 8"),
        ({"stage_weights": (50, 12.5, -5, 1, 0.5, 10, 1, 1)}, r"stage_weights\[2\] = -5\.0: must be .* \[0, inf\]"),
        ({"terminal_weights": "abc"}, r"terminal_weights = 'abc': expected a sequence of 5 numbers"),
        ({"diffusion_sigma": (1e-9,) * 5 + (-1.0,)}, r"diffusion_sigma\[5\] = -1\.0"),
        ({"z_range": (-120.0, -1.0)}, r"z_range = \(-120.0, -1.0\) m: the upper end must be 0"),
        ({"vx_range": (30.0, -5.0)}, r"vx_range = \(30, -5\) m/s: the lower bound must be below the upper one"),
        ({"theta_range": (-2.0, 1.0)}, r"theta_range = \(-2.0, 1.0\) rad: must lie inside \(-pi/2, pi/2\)"),
        ({"rotor_speed_range": (0.0, 1.1)}, r"rotor_speed_range = \(0.0, 1.1\): the lower end must be > 0"),
        ({"landing_vz_max": 0.0}, r"landing_vz_max \(m/s\) = 0\.0: must be finite and in \(0, inf\]"),
        ({"landing_theta_max": 2.0}, r"landing_theta_max \(rad\) = 2\.0: must be finite and in \(0, 1\.5708\]"),
        ({"faces": "reflect"}, r"faces = 'reflect': expected 'absorbing', 'clamped' or 'soft'"),
        ({"start_height": -4.0}, r"start_height \(m\) = -4\.0"),
        ({"model": "s58"}, r"model = 's58': expected a ModelParams"),
        ({"face_cost": "big"}, r"face_cost = 'big': expected a real number"),
    ],
)
def test_validation_errors_are_one_clear_line(change, message):
    with pytest.raises((ValueError, TypeError), match=message) as info:
        Problem(**change)
    assert "\n" not in str(info.value)


def test_frozen_keyword_only_and_sequences_become_tuples():
    p = Problem(stage_weights=[0.05 * w for w in (50, 12.5, 5, 1, 0.5, 10, 1, 1)])
    assert p.stage_weights == P.stage_weights and isinstance(p.stage_weights, tuple)
    assert p == P and hash(p) == hash(P) and p.digest == P.digest
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.discount = 0.2  # type: ignore[misc]
    with pytest.raises(TypeError):
        Problem(ModelParams())  # type: ignore[misc]  # keyword-only


def test_digest_is_stable_across_processes():
    code = "from autorot.dp import Problem; print(Problem().digest, Problem.paper().digest)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out == [P.digest, Problem.paper().digest]
    assert len(P.digest) == 64 and P.digest != Problem.paper().digest


def _changed(name: str, value: object) -> object:
    if isinstance(value, ModelParams):
        return ModelParams(options=ModelOptions(ground_effect=False))
    if name == "faces":
        return "clamped"
    if name == "landing_penalty":
        return "step"
    if name == "hard_faces":
        return ((2, 1),)
    if name == "z_range":
        return (-100.0, 0.0)
    if isinstance(value, tuple):  # every tuple field accepts a smaller first entry
        return (value[0] * 0.5 - 1e-3 if value[0] < 0 else value[0] * 0.5,) + value[1:]
    return value * 1.5 + 1e-3  # type: ignore[operator]


@pytest.mark.parametrize("name", [f.name for f in dataclasses.fields(Problem)])
def test_digest_changes_when_any_field_changes(name):
    other = dataclasses.replace(P, **{name: _changed(name, getattr(P, name))})
    assert other.digest != P.digest and other != P


def test_all_problems_implement_the_solver_interface():
    for p in (P, MinimumTime1D(), LinearQuadratic1D(), DoubleIntegrator(), DoubleIntegratorLQ()):
        assert isinstance(p, ControlProblem)


def test_toy_validation():
    with pytest.raises(ValueError, match=r"control_bound = 0\.1: must be >= P bound / r = 0\.618034"):
        LinearQuadratic1D(control_bound=0.1)
    with pytest.raises(ValueError, match=r"length = -1"):
        MinimumTime1D(length=-1.0)


UNIT = st.floats(0.0, 1.0)


@settings(max_examples=100)
@given(hnp.arrays(np.float64, (6,), elements=UNIT), hnp.arrays(np.float64, (2,), elements=UNIT))
def test_costs_are_finite_and_nonnegative_in_the_box(s, t):
    xn = P.lower + s * (P.upper - P.lower)
    un = P.control_lower + t * (P.control_upper - P.control_lower)
    for c in (P.stage_cost(xn, un), P.terminal_cost(xn), P.start_cost(xn), P.exit_cost(xn)):
        assert np.isfinite(c) and c >= 0.0
    assert np.all(np.isfinite(P.drift(xn, un)))
