"""FunctionTrain: exactness of its algebra, evaluation, rounding and prolongation against dense oracles."""

import dataclasses
import itertools
import pickle

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.interpolate import RegularGridInterpolator

from autorot.ft import FunctionTrain, Grid

# float64 round-off after O(d) products of O(1) numbers: a few hundred ulps, well above 1e-16
EXACT = 1e-12


def random_train(grid: Grid, rank: int, rng: np.random.Generator) -> FunctionTrain:
    d = grid.ndim
    ranks = [1] + [rank] * (d - 1) + [1]
    cores = [rng.standard_normal((ranks[k], n, ranks[k + 1])) for k, n in enumerate(grid.shape)]
    return FunctionTrain(grid=grid, cores=tuple(cores))


def all_indices(grid: Grid) -> np.ndarray:
    return np.indices(grid.shape).reshape(grid.ndim, -1).T


@pytest.fixture
def grid3() -> Grid:
    return Grid(nodes=([0.0, 0.1, 0.5, 1.0], [-2.0, 0.0, 1.0, 1.5, 4.0], [0.0, 1.0, 10.0]))


# --- construction and validation ------------------------------------------------------------------------
def test_validation(grid3):
    good = random_train(grid3, 2, np.random.default_rng(0)).cores
    with pytest.raises(ValueError, match="2 cores for a 3-D grid"):
        FunctionTrain(grid=grid3, cores=good[:2])
    with pytest.raises(ValueError, match="core 1 has shape"):
        FunctionTrain(grid=grid3, cores=(good[0], good[1][:, :2], good[2]))
    with pytest.raises(ValueError, match="non-finite"):
        FunctionTrain(grid=grid3, cores=(good[0], good[1] * np.nan, good[2]))
    with pytest.raises(ValueError, match="end with rank 1"):
        FunctionTrain(grid=grid3, cores=(good[0], good[1], np.ones((2, 3, 2))))
    with pytest.raises(TypeError, match="Grid"):
        FunctionTrain(grid=None, cores=good)  # type: ignore[arg-type]


def test_pickle_round_trip(grid3, rng):
    # trains are sent to worker processes (analysis layer): they must pickle
    f = random_train(grid3, 2, rng)
    g = pickle.loads(pickle.dumps(f))
    assert g.grid == f.grid and hash(g.grid) == hash(f.grid)
    for a, b in zip(g.cores, f.cores, strict=True):
        np.testing.assert_array_equal(a, b)


def test_frozen_and_read_only(grid3, rng):
    f = random_train(grid3, 2, rng)
    with pytest.raises(dataclasses.FrozenInstanceError):
        f.cores = ()  # type: ignore[misc]
    with pytest.raises(ValueError, match="read-only"):
        f.cores[0][0, 0, 0] = 1.0


def test_sizes_and_ranks(grid3, rng):
    f = random_train(grid3, 2, rng)
    assert f.ranks == (2, 2) and f.max_rank == 2 and f.ndim == 3 and f.shape == (4, 5, 3)
    assert f.size == 4 * 2 + 2 * 5 * 2 + 2 * 3 and f.nbytes == 8 * f.size


def test_tt_svd_round_trip(grid3, rng):
    a = rng.standard_normal(grid3.shape)
    f = FunctionTrain.from_full(grid3, a)
    # a generic 4x5x3 tensor has full TT ranks min(4, 15) = 4 and min(20, 3) = 3
    assert f.ranks == (4, 3)
    np.testing.assert_allclose(f.to_full(), a, rtol=0, atol=EXACT)


def test_from_full_respects_tolerance_and_cap(grid3, rng):
    a = rng.standard_normal(grid3.shape)
    f = FunctionTrain.from_full(grid3, a, tol=0.3)
    assert np.linalg.norm(f.to_full() - a) <= 0.3 * np.linalg.norm(a)
    assert FunctionTrain.from_full(grid3, a, r_max=2).max_rank == 2
    with pytest.raises(ValueError, match="shape"):
        FunctionTrain.from_full(grid3, a[:2])


def test_constant_and_from_function(grid3):
    c = FunctionTrain.constant(grid3, 2.5)
    assert c.ranks == (1, 1)
    np.testing.assert_array_equal(c.to_full(), np.full(grid3.shape, 2.5))
    f = FunctionTrain.from_function(grid3, lambda x: x[:, 0] + x[:, 1] * x[:, 2])
    assert f.ranks == (2, 2)


def test_to_full_refuses_large_tensors(grid3, rng):
    with pytest.raises(ValueError, match="max_elements"):
        random_train(grid3, 2, rng).to_full(max_elements=10)


# --- evaluation -----------------------------------------------------------------------------------------
@given(st.data())
def test_evaluate_indices_equals_full_entries(data):
    shape = data.draw(st.lists(st.integers(2, 4), min_size=1, max_size=4), label="shape")
    rank = data.draw(st.integers(1, 3), label="rank")
    seed = data.draw(st.integers(0, 2**32 - 1), label="seed")
    rng = np.random.default_rng(seed)
    grid = Grid(nodes=tuple(np.cumsum(rng.uniform(0.1, 1.0, n)) for n in shape))
    f = random_train(grid, rank, rng)
    full = f.to_full()
    idx = np.stack([rng.integers(0, n, size=7) for n in shape], axis=1)
    np.testing.assert_allclose(f.evaluate_indices(idx), full[tuple(idx.T)], rtol=0, atol=EXACT)
    # at the nodes, off-grid evaluation is the same thing
    np.testing.assert_allclose(f.evaluate(grid.points(idx)), full[tuple(idx.T)], rtol=0, atol=EXACT)


def test_evaluate_indices_in_chunks(rng):
    # more points than one evaluation chunk (8192), to exercise the chunk loop
    g = Grid.uniform(lower=(0, 0, 0), upper=(1, 1, 1), shape=(30, 30, 30))
    f = random_train(g, 3, rng)
    idx = all_indices(g)
    np.testing.assert_allclose(f.evaluate_indices(idx), f.to_full().ravel(), rtol=0, atol=EXACT)


def test_evaluate_is_multilinear_interpolation_of_the_full_tensor(grid3, rng):
    f = random_train(grid3, 3, rng)
    oracle = RegularGridInterpolator(grid3.nodes, f.to_full(), method="linear")
    x = rng.uniform(grid3.lower, grid3.upper, size=(400, 3))
    np.testing.assert_allclose(f.evaluate(x), oracle(x), rtol=0, atol=EXACT)


def test_evaluate_clamps_to_the_box(grid3, rng):
    f = random_train(grid3, 2, rng)
    x = rng.uniform(grid3.lower - 5.0, grid3.upper + 5.0, size=(200, 3))
    assert not grid3.contains(x).all()
    np.testing.assert_array_equal(f.evaluate(x), f.evaluate(np.clip(x, grid3.lower, grid3.upper)))
    corner = np.array([[-1e9, 1e9, -1e9]])
    assert f.evaluate(corner)[0] == pytest.approx(f.to_full()[0, -1, 0], abs=EXACT)


def test_evaluate_with_stencil_is_consistent(grid3, rng):
    f = random_train(grid3, 2, rng)
    x = rng.uniform(grid3.lower - 1.0, grid3.upper + 1.0, size=(64, 3))
    values, corner, weights, indices = f.evaluate_with_stencil(x)
    np.testing.assert_allclose(values, f.evaluate(x), rtol=0, atol=EXACT)
    np.testing.assert_allclose(corner, f.to_full()[tuple(np.moveaxis(indices, -1, 0))], rtol=0, atol=EXACT)
    assert weights.shape == (64, 8)


# --- algebra --------------------------------------------------------------------------------------------
def test_linear_combinations_inner_and_norms(grid3, rng):
    a, b = random_train(grid3, 2, rng), random_train(grid3, 3, rng)
    fa, fb = a.to_full(), b.to_full()
    np.testing.assert_allclose((a + b).to_full(), fa + fb, rtol=0, atol=EXACT)
    np.testing.assert_allclose((a - b).to_full(), fa - fb, rtol=0, atol=EXACT)
    np.testing.assert_allclose((-a).to_full(), -fa, rtol=0, atol=EXACT)
    np.testing.assert_allclose((2 * a * 1.5 / 3).to_full(), fa, rtol=0, atol=EXACT)
    assert (a + b).ranks == (5, 5)
    assert a.inner(b) == pytest.approx(float(np.sum(fa * fb)), rel=EXACT)
    assert a.norm() == pytest.approx(float(np.linalg.norm(fa)), rel=EXACT)


def test_norm_of_a_vanishing_difference_is_round_off(grid3, rng):
    # the QR-based norm keeps ~eps relative accuracy where sqrt(<d, d>) would give only ~sqrt(eps)
    a = random_train(grid3, 3, rng)
    assert (a - a).norm() <= 1e-14 * a.norm()


def test_algebra_refuses_other_grids(grid3, rng):
    other = Grid(nodes=([0.0, 0.1, 0.5, 2.0], [-2.0, 0.0, 1.0, 1.5, 4.0], [0.0, 1.0, 10.0]))
    with pytest.raises(ValueError, match="different grids"):
        random_train(grid3, 1, rng) + random_train(other, 1, rng)
    with pytest.raises(TypeError):
        random_train(grid3, 1, rng) + 1.0  # type: ignore[operator]


def test_l2_norms_over_the_box():
    g = Grid(nodes=([0.0, 0.25, 1.0], [0.0, 0.5, 1.2, 2.0]))
    f = FunctionTrain.from_function(g, lambda x: x[:, 0] * x[:, 1])
    w0, w1 = g.trapezoid_weights()
    lumped = np.sqrt(np.sum(np.outer(w0, w1) * f.to_full() ** 2))
    assert f.l2_norm() == pytest.approx(lumped, rel=EXACT)
    # x*y is bilinear, so it equals its interpolant: integral of x^2 y^2 over [0,1]x[0,2] = 1/3 * 8/3
    assert f.l2_norm(mass="consistent") == pytest.approx(np.sqrt(8.0 / 9.0), rel=EXACT)
    with pytest.raises(ValueError, match="mass"):
        f.l2_norm(mass="exact")  # type: ignore[arg-type]


# --- rounding -------------------------------------------------------------------------------------------
def test_rounding_a_plus_a_gives_rank_of_a_and_2a(rng):
    g = Grid.uniform(lower=(0,) * 5, upper=(1,) * 5, shape=(6, 5, 7, 5, 6))
    a = random_train(g, 3, rng)
    s = (a + a).round(tol=1e-10)
    assert (a + a).ranks == (6, 6, 6, 6) and s.ranks == a.ranks
    # rounding is orthogonal transformations plus dropping exact zeros: error at round-off of ||2A||
    np.testing.assert_allclose(s.to_full(), 2 * a.to_full(), rtol=0, atol=EXACT * a.norm())


def test_rounding_error_bound_and_cap(grid3, rng):
    a = FunctionTrain.from_full(grid3, rng.standard_normal(grid3.shape))
    for tol in (0.05, 0.2, 0.5):
        r = a.round(tol)
        # the TT-SVD bound is exact in exact arithmetic; 1e-12 allows for round-off in the norms
        assert (r - a).norm() <= tol * a.norm() * (1 + 1e-12)
    assert a.round(1e-14, r_max=2).max_rank == 2
    with pytest.raises(ValueError, match="tol"):
        a.round(-1.0)
    with pytest.raises(ValueError, match="r_max"):
        a.round(0.1, r_max=0)


def test_rounding_zero_and_one_dimensional_trains():
    g1 = Grid(nodes=([0.0, 1.0, 2.0],))
    np.testing.assert_array_equal(FunctionTrain.constant(g1, 3.0).round().to_full(), [3.0, 3.0, 3.0])
    g2 = Grid.uniform(lower=(0, 0), upper=(1, 1), shape=(3, 3))
    z = FunctionTrain.constant(g2, 0.0)
    assert (z + z).round().ranks == (1,) and z.norm() == 0.0


# --- prolongation ---------------------------------------------------------------------------------------
def multilinear(x: np.ndarray) -> np.ndarray:
    """Linear in each variable separately (with cross terms): reproduced exactly by the hat basis."""
    return 1.0 + 2.0 * x[:, 0] - x[:, 1] + 0.5 * x[:, 0] * x[:, 1] * x[:, 2] + 3.0 * x[:, 1] * x[:, 2]


def test_prolongation_is_exact_on_multilinear_functions(rng):
    coarse = Grid(nodes=([0.0, 0.4, 1.0], [-1.0, 0.5, 2.0], [0.0, 3.0]))
    fine = Grid(nodes=tuple(np.sort(np.r_[a[0], rng.uniform(a[0], a[-1], 6), a[-1]]) for a in coarse.nodes))
    f = FunctionTrain.from_function(coarse, multilinear)
    p = f.prolong(fine)
    assert p.ranks == f.ranks and p.grid == fine
    np.testing.assert_allclose(p.to_full().ravel(), multilinear(fine.points(all_indices(fine))), atol=EXACT)


def test_prolongation_to_a_nested_grid_keeps_the_function(rng):
    coarse = Grid(nodes=([0.0, 0.3, 1.0], [0.0, 1.0, 1.5, 4.0]))
    fine = Grid(nodes=tuple(np.union1d(a, 0.5 * (a[1:] + a[:-1])) for a in coarse.nodes))
    f = random_train(coarse, 2, rng)
    x = rng.uniform(coarse.lower, coarse.upper, size=(300, 2))
    # fine nodes include the coarse ones, so the fine hat space contains the coarse function
    np.testing.assert_allclose(f.prolong(fine).evaluate(x), f.evaluate(x), rtol=0, atol=EXACT)


def test_prolongation_refuses_a_larger_box_or_other_dimension(rng):
    g = Grid.uniform(lower=(0, 0), upper=(1, 1), shape=(3, 3))
    f = random_train(g, 1, rng)
    with pytest.raises(ValueError, match="extrapolation"):
        f.prolong(Grid.uniform(lower=(0, 0), upper=(1, 2), shape=(5, 5)))
    with pytest.raises(ValueError, match="3-D grid"):
        f.prolong(Grid.uniform(lower=(0, 0, 0), upper=(1, 1, 1), shape=(3, 3, 3)))


def test_prolongation_accepts_linspace_round_off():
    # a box rebuilt by linspace with another N can differ from the old one in the last bit
    g = Grid(nodes=(np.linspace(0.0, 0.7, 20),))
    fine = Grid(nodes=(np.linspace(0.0, 0.7, 40) * (1 + 2e-16),))
    f = FunctionTrain.from_function(g, lambda x: 2 * x[:, 0])
    np.testing.assert_allclose(f.prolong(fine).to_full(), 2 * fine.nodes[0], atol=EXACT)


def test_grid_product_iteration_matches_indices(grid3):
    # sanity of the test helper against itertools (C order)
    np.testing.assert_array_equal(all_indices(grid3), list(itertools.product(*map(range, grid3.shape))))
