"""Bellman operator, control search, fixed-policy operator and greedy policy (planner.md §2, §4)."""

import numpy as np
import pytest

from autorot.dp import (
    ControlSearch,
    Problem,
    TensorGrid,
    apply_policy,
    bellman,
    greedy_controls,
    node_geometry,
    policy_for,
)
from autorot.dp.bellman import CountingDrift, coincident_index, q_values, search_controls, slot_values, subset
from autorot.dp.mca import chain, rates
from autorot.dp.toys import LinearQuadratic1D

P = Problem.paper(unsafe_landing_cost=3000.0, face_cost=1e4, discount=0.01)  # the step-penalty variant of §7
GRID = TensorGrid.uniform(lower=P.lower, upper=P.upper, shape=(8,) * 6)
X = np.stack(np.meshgrid(*GRID.nodes, indexing="ij"), axis=-1)
START = P.initial_value(X)  # eq 29 on the grid: jumps at the safe-landing limits, like the converged values


def tensor_values(v):
    def values_at(idx):
        return v[tuple(np.asarray(idx).T)]

    return values_at


def random_nodes(rng, n, *, active=True):
    idx = np.stack([rng.integers(0, k, 3 * n) for k in GRID.shape], axis=1)
    if active:
        idx = idx[idx[:, 0] < GRID.shape[0] - 1]
    return idx[:n]


def test_control_search_validation_and_cost():
    assert ControlSearch().evaluations(2) == 7 * 7 + 2 * 5 * 5
    assert ControlSearch(starts=2).evaluations(2) == 49 + 100
    with pytest.raises(ValueError, match=r"ControlSearch.zoom = 4: must be odd"):
        ControlSearch(zoom=4)
    with pytest.raises(ValueError, match=r"ControlSearch.coarse = 1: must be an integer >= 2"):
        ControlSearch(coarse=1)
    with pytest.raises(ValueError, match=r"ControlSearch.reuse = 1: must be True or False"):
        ControlSearch(reuse=1)


def test_coincident_index_finds_the_points_of_an_even_grid():
    # the points a + (c - a) m / 6 of [a, c] are found to REUSE_TOL spacings, nothing else is
    a, c = -0.2, 0.3
    for m in range(7):
        assert coincident_index(a + (c - a) * m / 6.0, a, c, 7) == m
        assert coincident_index(a + (c - a) * m / 6.0 + 1e-12, a, c, 7) == m  # round-off: the same point
    assert coincident_index(a + (c - a) * 0.5 / 6.0, a, c, 7) == -1  # between two points
    assert coincident_index(a + (c - a) * (1 + 1e-6) / 6.0, a, c, 7) == -1  # near but not on one
    assert coincident_index(c + (c - a) / 6.0, a, c, 7) == -1  # on the grid's lattice but outside the window
    assert coincident_index(a, a, a, 7) == -1  # an empty window
    # a first zoom's window about an interior coarse point, unclipped: its points 0, 2, 4 are coarse points
    search, lower, upper = ControlSearch(), np.array([-1.0]), np.array([1.0])
    coarse = search.coarse_controls(lower, upper)[:, 0]
    cand, _ = search.zoom_controls(coarse[[2]][:, None], (upper - lower)[None] / 6.0, lower, upper)
    assert [coincident_index(u, -1.0, 1.0, 7) for u in cand[0, :, 0]] == [1, -1, 2, -1, 3]


@pytest.mark.parametrize("starts", [1, 2])
def test_reusing_previous_level_points_is_the_full_search_to_round_off(rng, starts):
    # ControlSearch.reuse gives a zoom point on the previous level's grid that point's objective: the same
    # control to round-off, so the same minimum and control as evaluating every candidate
    idx = random_nodes(rng, 200)
    geo = node_geometry(P, GRID, idx)
    v = slot_values(geo, START[tuple(geo.neighbours.reshape(-1, 6).T)].reshape(len(idx), 13),
                    P.exit_cost(geo.points))  # fmt: skip
    inc = rng.uniform(P.control_lower, P.control_upper, (len(idx), 2))
    b_inc = P.drift(geo.points, inc)
    for incumbent in (None, (inc, b_inc)):
        u1, q1, b1 = search_controls(P, geo, v, ControlSearch(starts=starts), 1.0, CountingDrift(P, geo.points),
                                     incumbent=incumbent)  # fmt: skip
        u0, q0, b0 = search_controls(P, geo, v, ControlSearch(starts=starts, reuse=False), 1.0,
                                     CountingDrift(P, geo.points), incumbent=incumbent)  # fmt: skip
        np.testing.assert_allclose(q1, q0, rtol=1e-12, atol=0.0)
        np.testing.assert_allclose(u1, u0, rtol=0.0, atol=1e-12)
        np.testing.assert_allclose(b1, b0, rtol=1e-12, atol=1e-12)


def test_q_values_kernel_matches_the_chain(rng):
    idx = random_nodes(rng, 30)
    geo = node_geometry(P, GRID, idx)
    u = rng.uniform(P.control_lower, P.control_upper, (30, 4, 2))
    b = P.drift(geo.points[:, None], u)
    v = slot_values(geo, START[tuple(geo.neighbours.reshape(-1, 6).T)].reshape(30, 13), P.exit_cost(geo.points))
    dt, p = chain(b, P.diffusion(None), geo)
    g = P.stage_cost(geo.points[:, None], u)
    expect = g * dt + np.exp(-P.discount * dt) * np.einsum("nks,ns->nk", p, v)
    np.testing.assert_allclose(q_values(b, g, v, P.diffusion(None), geo, P.discount, 1.0), expect, rtol=1e-13)
    assert rates(b, P.diffusion(None), geo)[0].shape == (30, 4, 6)


def test_refined_search_against_brute_force(rng):
    """The 7x7 + two 5x5 zooms search against a 201 x 201 brute-force grid (40401 controls) at 40 nodes.

    Tolerance, as measured: the minima coincide (relative difference 0) at most nodes, where the optimum is a
    box corner or a smooth interior point; where the optimum is a kink of the upwind scheme next to a face with
    a large exit cost (drift component crossing zero, e.g. v_z' = 0 on the v_z face), the refined grid resolves
    it only to 1/24 of the box: 0.6 % worst over these nodes (1.3e-3 on a converged N = 6 value function; 7e-4
    with ``starts=2``).
    """
    idx = random_nodes(rng, 40)
    geo = node_geometry(P, GRID, idx)
    v = slot_values(geo, START[tuple(geo.neighbours.reshape(-1, 6).T)].reshape(len(idx), 13),
                    P.exit_cost(geo.points))  # fmt: skip
    axes = [np.linspace(lo, hi, 201) for lo, hi in zip(P.control_lower, P.control_upper, strict=True)]
    fine = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 2)
    brute = np.empty(len(idx))
    for i in range(len(idx)):
        one = subset(geo, np.array([i]))
        b = P.drift(one.points[:, None], fine[None])
        brute[i] = q_values(b, P.stage_cost(one.points[:, None], fine[None]), v[i : i + 1], P.diffusion(None), one,
                            P.discount, 1.0).min()  # fmt: skip
    u, q, _ = search_controls(P, geo, v, ControlSearch(), 1.0, CountingDrift(P, geo.points))
    rel = (q - brute) / brute
    assert rel.max() <= 1e-2
    assert np.mean(rel <= 1e-3) >= 0.9
    assert rel.min() >= -1e-3  # it may beat the brute-force grid a little (off-grid points), never by much
    assert np.all((u >= P.control_lower) & (u <= P.control_upper))
    u2, q2, _ = search_controls(P, geo, v, ControlSearch(starts=2), 1.0, CountingDrift(P, geo.points))
    assert np.all(q2 <= q)  # a second start never hurts


def test_bellman_reads_the_neighbours_once_and_matches_its_policy(rng):
    idx = random_nodes(rng, 300, active=False)
    calls = []

    def values_at(i):
        calls.append(i.shape)
        return START[tuple(i.T)]

    out = bellman(P, GRID, idx, values_at, policy=True, chunk=64)
    assert calls == [(300 * 13, 6)]  # one read per batch, all slots of all nodes (independent of u)
    ground = idx[:, 0] == GRID.shape[0] - 1
    assert ground.any()
    np.testing.assert_array_equal(out.values[ground], P.terminal_cost(GRID.points(idx[ground])))
    assert np.isnan(out.controls[ground]).all() and not np.isnan(out.controls[~ground]).any()
    assert out.drift_evaluations == (~ground).sum() * 99
    # T_pi at the greedy policy is the Bellman value (same chain, summed in another order)
    pol = out.policy
    np.testing.assert_allclose(apply_policy(pol, tensor_values(START)), out.values, rtol=1e-12)
    np.testing.assert_allclose(pol.probabilities.sum(1)[~ground] + _exit_p(pol, idx)[~ground], 1.0, atol=1e-14)
    # the same policy rebuilt from its controls
    again = policy_for(P, GRID, idx, out.controls)
    for name in ("dt", "probabilities", "cost", "decay"):
        np.testing.assert_allclose(getattr(again, name), getattr(pol, name), rtol=1e-14, atol=1e-300)
    np.testing.assert_array_equal(greedy_controls(P, GRID, idx, tensor_values(START)), out.controls)
    # chunking does not change anything, bit for bit
    again = bellman(P, GRID, idx, tensor_values(START), chunk=1000)
    np.testing.assert_array_equal(again.values, out.values)
    np.testing.assert_array_equal(again.controls, out.controls)


def _exit_p(pol, idx):
    """Probability mass the policy sends out through absorbing faces (folded into its cost)."""
    geo = node_geometry(P, GRID, idx)
    b = P.drift(geo.points, np.where(np.isnan(pol.controls), 0.0, pol.controls))
    _, p = chain(b[:, None], P.diffusion(None), geo)
    return np.where(geo.exits, p[:, 0], 0.0).sum(1)


def test_incumbent_is_kept_on_ties_and_left_only_for_better(rng):
    idx = random_nodes(rng, 100)
    first = bellman(P, GRID, idx, tensor_values(START))
    # the greedy controls as incumbents: the zooms now start from them, so a control may still move, but only
    # to a strictly better one (a policy changes only for the better)
    again = bellman(P, GRID, idx, tensor_values(START), incumbent=first.controls)
    moved = np.any(again.controls != first.controls, axis=1)
    assert np.all(again.values[moved] < first.values[moved])
    np.testing.assert_array_equal(again.values[~moved], first.values[~moved])
    assert moved.mean() < 0.1
    # a bad incumbent is left; a random one never makes the result worse
    worst = np.tile(P.control_upper, (len(idx), 1))
    rnd = rng.uniform(P.control_lower, P.control_upper, (len(idx), 2))
    rnd[::7] = np.nan  # rows without an incumbent
    for inc in (worst, rnd):
        out = bellman(P, GRID, idx, tensor_values(START), incumbent=inc)
        assert np.all(out.values <= first.values + 1e-9 * np.abs(first.values))
    with pytest.raises(ValueError, match="incumbent must have shape"):
        bellman(P, GRID, idx, tensor_values(START), incumbent=worst[:3])


def test_lq_exact_value_is_a_fixed_point_up_to_the_consistency_error():
    """One Bellman step from the exact V = P x^2: the residual is dt x O(h) = O(h^2) per step (measured
    orders 1.9-2.0 for N = 21..321) and the greedy control approaches -P x / r at first order (0.8-0.9)."""
    toy = LinearQuadratic1D()
    res, err = [], []
    for n in (41, 81, 161):
        g = TensorGrid.uniform(lower=[-1.0], upper=[1.0], shape=[n])
        v = toy.exact_value(g.nodes[0][:, None])
        out = bellman(toy, g, np.arange(n)[:, None], tensor_values(v), search=ControlSearch(coarse=9, zooms=6))
        res.append(np.abs(out.values - v)[1:-1].max())
        err.append(np.abs(out.controls[1:-1, 0] + toy.gain * g.nodes[0][1:-1]).max())
    assert np.all(np.log2(np.array(res[:-1]) / res[1:]) > 1.8)
    assert np.all(np.log2(np.array(err[:-1]) / err[1:]) > 0.7)
