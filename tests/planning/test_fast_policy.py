"""The compiled greedy semi-Lagrangian control equals the numpy reference path (autorot.dp.semilag.sl_bellman).

Oracle: ``sl_bellman`` is the independent, vectorised numpy implementation of the same scheme and search; the
kernel shares only the model's numba functions and the problem's cost forms with it, so the step, the crossing
logic, the train read, the transform and the search are checked.

Tolerance of the objective, 1e-10 relative: both paths run the same drift code (the model's numba functions)
and the same arithmetic in the same order except (i) the contraction of the function train, a BLAS matmul in
numpy and a loop here (a different summation order: <= r eps relative for these positive cores, ~1e-15) and
(ii) exp / expm1 from numpy's vector library vs libm (<= 1 ulp each); 1e-10 leaves room for the amplification
of those round-off differences through the discount and the transform, and is far below any modelling error.
Controls are equal, bit for bit, unless two candidates tie to round-off; then the compiled control must be a
minimiser of the numpy objective to the same 1e-10.
"""

import itertools
import re
from dataclasses import replace
from pathlib import Path

import numba
import numpy as np
import pytest

import autorot.model
from autorot.dp import Problem
from autorot.dp.bellman import ControlSearch
from autorot.dp.semilag import CONTINUE, FACE, GROUND, SemiLagrangian, sl_bellman, sl_q_values, sl_step
from autorot.dp.transform import TransformedValue, ValueTransform
from autorot.ft import FunctionTrain, Grid
from autorot.planning import _fast_policy
from autorot.planning._fast_policy import CompiledSLPolicy, compiled_policy_supported
from autorot.planning.cases import case_state
from autorot.planning.planner import plan
from autorot.planning.policy import ValuePolicy

RTOL = 1e-10  # see the module docstring


def _random_train(problem: Problem, seed: int, rank: int = 3, n: int = 5) -> FunctionTrain:
    """A random train on a non-uniform grid of n nodes per dimension, positive cores (no cancellation).

    Values ~rank^5 (1-30 at rank 3), scaled to ~10 for larger ranks.
    """
    rng = np.random.default_rng(seed)
    nodes = []
    for lo, hi in zip(problem.lower, problem.upper, strict=True):
        inner = np.sort(rng.uniform(0.05, 0.95, n - 2))
        nodes.append(lo + (hi - lo) * np.concatenate([[0.0], inner, [1.0]]))
    r = [1] + [rank] * 5 + [1]
    scale = (3.0 / rank) ** (5 / 6)
    cores = [scale * rng.uniform(0.2, 1.0, (r[k], n, r[k + 1])) for k in range(6)]
    return FunctionTrain(grid=Grid(nodes=nodes), cores=cores)


def _states(problem: Problem, rng: np.random.Generator, n: int = 200) -> np.ndarray:
    """Box states, a quarter near the ground (ground crossings), a quarter near a non-ground face, a few on it."""
    lo, hi = np.asarray(problem.lower), np.asarray(problem.upper)
    x = rng.uniform(lo, hi, (n, 6))
    q = n // 4
    x[:q, 0] = rng.uniform(0.95 * hi[0] + 0.05 * lo[0], hi[0], q)  # lowest 5 % of heights: the step hits ground
    dims = rng.integers(1, 6, q)
    side = rng.integers(0, 2, q)
    near = np.where(side == 1, hi[dims] - 0.03 * (hi - lo)[dims] * rng.uniform(0, 1, q),
                    lo[dims] + 0.03 * (hi - lo)[dims] * rng.uniform(0, 1, q))  # fmt: skip
    x[q : 2 * q][np.arange(q), dims] = near
    x[2 * q : 2 * q + 3, 0] = 0.0  # on the ground: psi, no control
    x[2 * q + 3, 1] = lo[1]  # exactly on a face
    x[2 * q + 4 : 2 * q + 12, 5] = lo[5] + 0.01 * (hi[5] - lo[5]) * rng.uniform(0, 1, 8)  # near the rotor floor
    return x


CASES = list(itertools.product(("identity", "log"), ("heun", "euler"), ("absorbing", "soft"), ("step", "exceedance")))
CASES += [("log", "heun", "clamped", "exceedance"), ("log", "heun", "soft", "exceedance-beyond"),
          ("log", "heun", "soft", "exceedance-depth"), ("identity", "heun", "absorbing", "step-depth")]


@pytest.mark.parametrize("reader", ["dense", "train"])
@pytest.mark.parametrize(("transform", "integrator", "faces", "penalty"), CASES)
def test_compiled_greedy_control_equals_the_numpy_path(transform, integrator, faces, penalty, reader, rng):
    # "-beyond": psi 11 times steeper past the limits (Problem.beyond_limit_slope); "-depth": the lowest wheel's
    # depth below the ground costs (Problem.wheel_depth_cost)
    beyond, depth = penalty.endswith("-beyond"), penalty.endswith("-depth")
    problem = Problem(faces=faces, landing_penalty=penalty.split("-")[0], beyond_limit_slope=10.0 * beyond,
                      wheel_depth_cost=100.0 * depth)  # fmt: skip
    train = _random_train(problem, seed=len(transform) + 10 * len(integrator) + 100 * len(faces) + len(penalty))
    value = TransformedValue(train, ValueTransform(kind=transform, scale=5.0)) if transform == "log" else train
    scheme = SemiLagrangian(integrator=integrator)
    x = _states(problem, rng)
    q_ref, u_ref, d_ref = sl_bellman(problem, x, value.evaluate, scheme=scheme)
    fast = CompiledSLPolicy(problem, value, scheme, reader=reader)
    assert fast.reader == reader
    q, u, d = fast.bellman(x)
    # the numpy path evaluates every candidate; the kernel integrates a zoom point on the previous level's grid
    # once (ControlSearch.reuse), and every candidate without reuse
    assert d < d_ref
    assert CompiledSLPolicy(problem, value, scheme, ControlSearch(reuse=False), reader=reader).bellman(x)[2] == d_ref
    np.testing.assert_allclose(q, q_ref, rtol=RTOL, atol=0.0)
    ground = x[:, 0] >= 0.0
    assert ground.sum() == 3 and np.all(np.isnan(u[ground])) and np.array_equal(q[ground], q_ref[ground])
    differ = np.flatnonzero(~ground & np.any(u != u_ref, axis=1))
    # ties to round-off: <= 2 with the train read (same contraction as numpy up to summation order), <= 4
    # measured with the dense read (another summation order); each must be a numpy minimiser (below)
    assert differ.size <= 6, f"controls differ at {differ.size} of {x.shape[0]} states"
    if differ.size:  # a tie to round-off: the compiled control is a numpy minimiser too
        q_at = sl_q_values(problem, x[differ], u[differ][:, None, :], value.evaluate, scheme)[:, 0]
        np.testing.assert_allclose(q_at, q_ref[differ], rtol=RTOL, atol=0.0)
    # the states exercise every branch of the step: continuing, ground crossings and face exits (absorbing
    # faces, and the soft faces' hard rotor floor), none with clamped faces
    coarse = ControlSearch().coarse_controls(np.asarray(problem.control_lower), np.asarray(problem.control_upper))
    air = x[~ground]
    st = sl_step(problem, air[:, None, :], np.broadcast_to(coarse, (air.shape[0],) + coarse.shape), scheme)
    events = set(np.unique(st.event).tolist())
    assert events == ({CONTINUE, GROUND} if faces == "clamped" else {CONTINUE, GROUND, FACE})


def test_several_starts_a_finer_search_and_a_larger_rank_match_too(rng):
    problem = Problem(faces="soft", landing_penalty="exceedance")
    value = _random_train(problem, seed=7, rank=9, n=8)  # rank > d: the kernel's buffers are sized by the rank
    scheme, search = SemiLagrangian(), ControlSearch(coarse=5, zoom=3, zooms=3, starts=3)
    x = _states(problem, rng, n=120)
    q_ref, u_ref, d_ref = sl_bellman(problem, x, value.evaluate, scheme=scheme, search=search)
    q, u, d = CompiledSLPolicy(problem, value, scheme, search).bellman(x)
    assert d < d_ref
    assert CompiledSLPolicy(problem, value, scheme, replace(search, reuse=False)).bellman(x)[2] == d_ref
    np.testing.assert_allclose(q, q_ref, rtol=RTOL, atol=0.0)
    same = np.all((u == u_ref) | (np.isnan(u) & np.isnan(u_ref)), axis=1)
    assert np.mean(same) >= 0.95  # measured 0.983: the rest are ties (three starts reach equal minima)
    differ = np.flatnonzero(~same)
    if differ.size:  # a tie to round-off: the compiled control is a numpy minimiser too
        q_at = sl_q_values(problem, x[differ], u[differ][:, None, :], value.evaluate, scheme)[:, 0]
        np.testing.assert_allclose(q_at, q_ref[differ], rtol=RTOL, atol=0.0)


def test_threaded_batches_equal_the_serial_kernel_bit_for_bit(rng):
    """Batches of PARALLEL_MIN_STATES or more go to the threaded kernel; one state at a time, the serial one."""
    problem = Problem(faces="soft", landing_penalty="exceedance")
    policy = CompiledSLPolicy(problem, _random_train(problem, seed=5, rank=4, n=6), SemiLagrangian(),
                              ControlSearch())  # fmt: skip
    x = _states(problem, rng, n=60)
    assert len(x) >= _fast_policy.PARALLEL_MIN_STATES
    q, u, d = policy.bellman(x)
    rows = [policy.bellman(x[k : k + 1]) for k in range(len(x))]
    assert np.array_equal(q, np.concatenate([r[0] for r in rows]))
    assert np.array_equal(u, np.concatenate([r[1] for r in rows]), equal_nan=True)
    assert d == sum(r[2] for r in rows)


def test_the_dense_reader_is_the_trains_multilinear_function_at_random_points(rng):
    # independent of the policy: the kernel's dense read against FunctionTrain.evaluate, in and beyond the box
    problem = Problem()
    train = _random_train(problem, seed=11, rank=4, n=6)
    values, strides, _ = _fast_policy._dense_arrays(train)
    nodes = np.concatenate(train.grid.nodes)
    starts = np.cumsum([0] + [len(a) for a in train.grid.nodes]).astype(np.int64)
    lo, hi = np.asarray(problem.lower), np.asarray(problem.upper)
    pts = rng.uniform(lo - 0.1 * (hi - lo), hi + 0.1 * (hi - lo), (500, 6))  # some clamped
    pts[:20] = np.stack([rng.choice(a, 20) for a in train.grid.nodes], axis=1)  # on nodes
    scratch = np.empty(6)
    got = np.array([_fast_policy._dense_value(p, nodes, starts, values, strides, scratch) for p in pts])
    np.testing.assert_allclose(got, train.evaluate(pts), rtol=1e-12, atol=0.0)


def test_reader_choice_and_its_errors():
    problem = Problem()
    train = _random_train(problem, seed=2)
    assert CompiledSLPolicy(problem, train, SemiLagrangian()).reader == "dense"  # 5^6 nodes <= DENSE_MAX_NODES
    assert _fast_policy._chosen_reader("auto", _fast_policy.DENSE_MAX_NODES + 1) == "train"
    with pytest.raises(ValueError, match="reader = 'tree': expected one of auto, dense, train"):
        CompiledSLPolicy(problem, train, SemiLagrangian(), reader="tree")
    with pytest.raises(ValueError, match="more than DENSE_MAX_NODES"):
        _fast_policy._chosen_reader("dense", _fast_policy.DENSE_MAX_NODES + 1)


def test_planned_trajectory_with_the_compiled_policy_equals_the_numpy_one():
    problem = Problem(faces="soft", landing_penalty="exceedance")
    value = TransformedValue(_random_train(problem, seed=3), ValueTransform(kind="log", scale=5.0))
    scheme = SemiLagrangian()
    x0 = case_state("1", problem.model.vehicle)
    fast = ValuePolicy(problem, value, scheme=scheme)
    slow = ValuePolicy(problem, value, scheme=scheme, compiled=False)
    assert fast._fast is not None and slow._fast is None
    a = plan(x0, problem, fast, t_max=2.0)  # 40 steps: enough to compare, short for the numpy path
    b = plan(x0, problem, slow, t_max=2.0)
    assert a.trajectory.termination == b.trajectory.termination
    assert len(a.trajectory.t) == len(b.trajectory.t) > 10
    # the same controls give the same RK4 states bit for bit; allow round-off in case of a tie
    np.testing.assert_allclose(a.trajectory.x, b.trajectory.x, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(a.trajectory.u, b.trajectory.u, rtol=1e-12, atol=1e-12)
    assert 0 < fast.drift_evaluations < slow.drift_evaluations  # the kernel integrates reused zoom points once


def test_dispatch_falls_back_to_numpy_outside_the_kernels_scope():
    problem = Problem()
    train = _random_train(problem, seed=1)
    assert compiled_policy_supported(problem, train, ControlSearch())
    assert compiled_policy_supported(problem, TransformedValue(train), ControlSearch())
    assert not compiled_policy_supported(object(), train, ControlSearch())  # e.g. a toy ControlProblem
    assert not compiled_policy_supported(problem, train.evaluate, ControlSearch())  # a bare callable
    assert ValuePolicy(problem, train)._fast is None  # the MCA policy has no compiled form here
    with pytest.raises(TypeError, match="scheme = None: expected a SemiLagrangian"):
        CompiledSLPolicy(problem, train, None)  # type: ignore[arg-type]


def test_jit_cache_guard_covers_the_inlined_modules():
    # numba re-validates a cache against the kernel's own file only (tests/test_jitcache.py)
    pkg = Path(_fast_policy.__file__).parent
    sources = set(_fast_policy.COMPILED_SOURCES)
    pattern = re.compile(r"^(@njit|@numba\.njit|@register_jitable|class \w+\(IntEnum\))", re.MULTILINE)
    compiled = {p.name for p in pkg.glob("*.py") if pattern.search(p.read_text())}
    assert "_fast_policy.py" in compiled
    assert compiled <= sources
    assert {f"../model/{n}" for n in autorot.model.COMPILED_SOURCES} <= sources
    assert {"../dp/problem.py", "../dp/semilag.py"} <= sources
    assert all((pkg / s).is_file() for s in sources)


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs two numba threads")
def test_candidates_on_threads_equal_the_serial_search_bit_for_bit(rng):
    """With more than one numba thread a single state's search (a plan's step, a feedback call) shares each
    level's candidates among the threads; the values, controls, drift counts and whole plans must be those of
    the search on one thread, bit for bit (train and dense readers, several starts)."""
    problem = Problem(faces="soft", landing_penalty="exceedance")
    x = _states(problem, rng, n=30)
    before = numba.get_num_threads()
    try:
        for reader, search in (("train", ControlSearch()), ("dense", ControlSearch(starts=3))):
            policy = CompiledSLPolicy(problem, _random_train(problem, seed=7, rank=4, n=6), SemiLagrangian(),
                                      search, reader=reader)  # fmt: skip
            value = TransformedValue(_random_train(problem, seed=5), ValueTransform(kind="log", scale=5.0))
            planner = ValuePolicy(problem, value, scheme=SemiLagrangian(), search=search, reader=reader)
            x0 = case_state("1", problem.model.vehicle)
            runs = {}
            for threads in (1, 2):
                numba.set_num_threads(threads)
                assert _fast_policy._candidates_in_parallel() == (threads > 1)
                rows = [policy.bellman(x[k : k + 1]) for k in range(len(x))]
                runs[threads] = (rows, planner.rollout(x0, t_max=3.0))
            for (q1, u1, d1), (q2, u2, d2) in zip(runs[1][0], runs[2][0], strict=True):
                assert np.array_equal(q1, q2) and np.array_equal(u1, u2, equal_nan=True) and d1 == d2
            a, b = runs[1][1], runs[2][1]
            assert np.array_equal(a.x, b.x) and np.array_equal(a.u, b.u) and len(a.t) > 10
    finally:
        numba.set_num_threads(before)


def test_compiled_rollout_flies_the_step_by_step_rollout_bit_for_bit():
    """ValuePolicy.rollout runs the whole closed loop in one kernel; it must be rollout(x0, policy) exactly:
    the same controls, the same RK4 states, the same located touchdown, box exit and time limit."""
    from autorot.model import State
    from autorot.planning.rollout import Termination, rollout

    problem = Problem()
    value = TransformedValue(_random_train(problem, seed=5), ValueTransform(kind="log", scale=5.0))
    policy = ValuePolicy(problem, value, scheme=SemiLagrangian())
    box = (problem.state_lower, problem.state_upper)
    low = case_state("1", problem.model.vehicle).copy()
    low[State.Z] = -4.0
    edge = low.copy()
    edge[State.Z], edge[State.Q] = -30.0, box[1][State.Q] - 1e-3  # pitching up out of the box
    seen = set()
    for x0, t_max, b in ((low, 10.0, box), (edge, 10.0, box), (case_state("1", problem.model.vehicle), 1.0, box),
                         (low, 10.0, None)):  # fmt: skip
        before = policy.drift_evaluations
        a = policy.rollout(x0, t_max=t_max, box=b)
        compiled = policy.drift_evaluations - before
        b_run = rollout(x0, policy, problem.model, t_max=t_max, box=b)
        assert a.termination == b_run.termination and a.message == b_run.message
        for got, want in ((a.t, b_run.t), (a.x, b_run.x), (a.u, b_run.u)):
            assert np.array_equal(got, want)
        assert compiled == policy.drift_evaluations - before - compiled > 0
        seen.add(a.termination)
    assert seen == {Termination.TOUCHDOWN, Termination.LEFT_BOX, Termination.TIME_LIMIT}


def test_a_plan_compiles_nothing_after_the_policy_is_built():
    """Every kernel a plan calls is compiled when the policy is built, for the argument types a plan passes
    (a read-only box, say, is another numba signature): a fresh install's first plan reports plan time, not
    compilation (README main job)."""
    problem = Problem()
    policy = ValuePolicy(problem, TransformedValue(_random_train(problem, seed=2), ValueTransform(kind="log")),
                         scheme=SemiLagrangian())  # fmt: skip
    kernels = [getattr(_fast_policy, n) for n in dir(_fast_policy) if hasattr(getattr(_fast_policy, n), "signatures")]
    kernels += [autorot.model.longitudinal._rk4_batch]
    before = {k: len(k.signatures) for k in kernels}
    plan(case_state("1", problem.model.vehicle), problem, policy, t_max=2.0, repair_with=None)
    assert {k: len(k.signatures) for k in kernels} == before
    # the closed loop's one caller (CompiledSLPolicy.fly) passes one set of types, whatever ran before
    assert len(_fast_policy._greedy_rollout.signatures) == 1


def test_compiled_rollout_equals_the_step_by_step_one_over_the_box(rng):
    """Property check over the whole state box (40 uniform states, 1 s flights; heights in the box's lowest
    tenth for touchdowns): the one-kernel closed loop is the step-by-step rollout, bit for bit."""
    from autorot.model import State
    from autorot.planning.rollout import rollout

    problem = Problem()
    policy = ValuePolicy(problem, TransformedValue(_random_train(problem, seed=11), ValueTransform(kind="log")),
                         scheme=SemiLagrangian())  # fmt: skip
    lo, hi = np.asarray(problem.state_lower), np.asarray(problem.state_upper)
    box = (lo, hi)
    x = rng.uniform(lo, hi, (40, 6))
    x[:10, State.Z] = rng.uniform(0.9 * hi[State.Z] + 0.1 * lo[State.Z], 0.999 * hi[State.Z], 10)  # near the ground
    x[:, State.Z] = np.minimum(x[:, State.Z], -0.05)  # airborne
    for x0 in x:
        a = policy.rollout(x0, t_max=1.0, box=box)
        b = rollout(x0, policy, problem.model, t_max=1.0, box=box)
        assert a.termination == b.termination and a.message == b.message
        assert np.array_equal(a.t, b.t) and np.array_equal(a.x, b.x) and np.array_equal(a.u, b.u)


def test_in_the_rotor_reserve_the_policy_is_asked_at_the_box_floor_on_both_paths():
    """Between the verdict's 60 % floor and the box's 62 % (Problem.flight_box) the greedy control is the one
    at the box's floor, compiled and numpy alike, and the one-kernel closed loop flown from there is the
    step-by-step rollout in the flight box, bit for bit."""
    from autorot.model import State
    from autorot.planning.rollout import rollout

    problem = Problem()
    om0 = problem.model.vehicle.rotor_speed_nominal
    lo, hi = problem.flight_box()
    assert lo[State.OMEGA] == pytest.approx(0.60 * om0, rel=1e-15) and problem.state_lower[State.OMEGA] > lo[5]
    np.testing.assert_array_equal(np.delete(lo, State.OMEGA), np.delete(problem.state_lower, State.OMEGA))
    np.testing.assert_array_equal(hi, problem.state_upper)
    paper_lo, _ = Problem.paper().flight_box()
    np.testing.assert_array_equal(paper_lo, Problem.paper().state_lower)  # its box floor is the verdict's
    value = TransformedValue(_random_train(problem, seed=7), ValueTransform(kind="log", scale=5.0))
    fast = ValuePolicy(problem, value, scheme=SemiLagrangian())
    slow = ValuePolicy(problem, value, scheme=SemiLagrangian(), compiled=False)
    x = case_state("1", problem.model.vehicle).copy()
    x[State.Z], x[State.OMEGA] = -20.0, 0.61 * om0
    at_floor = x.copy()
    at_floor[State.OMEGA] = problem.state_lower[State.OMEGA]
    for policy in (fast, slow):
        np.testing.assert_array_equal(policy(x), policy(at_floor))
    np.testing.assert_allclose(fast(x), slow(x), rtol=RTOL, atol=0.0)
    a = fast.rollout(x, t_max=3.0, box=(lo, hi))
    b = rollout(x, fast, problem.model, t_max=3.0, box=(lo, hi))
    assert a.termination == b.termination and a.message == b.message
    assert np.array_equal(a.x, b.x) and np.array_equal(a.u, b.u)
    assert np.min(a.x[:, State.OMEGA]) < problem.state_lower[State.OMEGA]  # it flew in the reserve


def test_a_flight_boxs_rotor_floor_out_of_range_is_one_line():
    with pytest.raises(ValueError, match=r"rotor_floor = 1.5: must be in \(0, 1\] x Omega0") as err:
        Problem().flight_box(1.5)
    assert "\n" not in str(err.value)
