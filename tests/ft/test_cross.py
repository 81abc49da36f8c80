"""TT-cross: exactness on low-rank functions, the hard rank cap, warm starts, the cache, determinism."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from autorot.ft import CrossPivots, CrossResult, CrossStatus, FunctionTrain, Grid, cross

# An exactly low-rank tensor is reproduced by the cross up to the conditioning of the maxvol
# interpolation (entries of B bounded by 1.05) times float64 round-off: ~1e-14 in practice.
# The brief's acceptance bound 1e-10 leaves a wide margin.
EXACT = 1e-10


def all_indices(grid: Grid) -> np.ndarray:
    return np.indices(grid.shape).reshape(grid.ndim, -1).T


def rel_error_on_grid(res: CrossResult, fn) -> float:
    idx = all_indices(res.train.grid)
    y = fn(idx)
    return float(np.linalg.norm(res.train.evaluate_indices(idx) - y) / np.linalg.norm(y))


def random_train(grid: Grid, rank: int, rng: np.random.Generator) -> FunctionTrain:
    ranks = [1] + [rank] * (grid.ndim - 1) + [1]
    return FunctionTrain(
        grid=grid,
        cores=tuple(rng.standard_normal((ranks[k], n, ranks[k + 1])) for k, n in enumerate(grid.shape)),
    )


class Recorder:
    """Black box wrapper that keeps every batch it was asked for."""

    def __init__(self, fn):
        self.fn = fn
        self.batches: list[np.ndarray] = []

    def __call__(self, idx: np.ndarray) -> np.ndarray:
        assert idx.dtype == np.int64 and not idx.flags.writeable
        self.batches.append(idx.copy())
        return self.fn(idx)

    @property
    def asked(self) -> np.ndarray:
        return np.concatenate(self.batches)


@pytest.fixture
def grid5() -> Grid:
    rng = np.random.default_rng(5)
    # non-uniform nodes: the cross only sees indices, but the black box below uses coordinates
    return Grid(nodes=tuple(np.sort(rng.uniform(-1.0, 1.0, 7)) for _ in range(5)))


@pytest.fixture
def separable(grid5):
    a = np.array([0.3, -0.2, 0.5, 0.1, -0.4])

    def fn(idx):  # exp(a . x) + prod cos(x_i): TT rank exactly 2
        x = grid5.points(idx)
        return np.exp(x @ a) + np.prod(np.cos(x), axis=1)

    return fn


@pytest.fixture
def tt5() -> FunctionTrain:
    g = Grid.uniform(lower=(0,) * 5, upper=(1,) * 5, shape=(6, 5, 7, 6, 5))
    return random_train(g, 3, np.random.default_rng(11))


# --- exactness ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("kick", ["maxvol", "random"])
def test_reproduces_a_separable_rank_2_function(grid5, separable, kick):
    res = cross(separable, grid5, r_max=6, tol=1e-12, kick=kick)
    assert res.converged, res.message
    assert res.ranks == (2, 2, 2, 2)
    assert rel_error_on_grid(res, separable) <= EXACT
    assert res.n_evaluations < grid5.size / 4


@pytest.mark.parametrize(("backend", "kick"), [("own", "maxvol"), ("own", "random"), ("teneva", "maxvol")])
def test_reproduces_a_random_tensor_train(tt5, backend, kick):
    res = cross(tt5.evaluate_indices, tt5.grid, r_max=6, tol=1e-12, backend=backend, kick=kick)
    assert res.converged, res.message
    assert res.ranks == (3, 3, 3, 3) and res.backend == backend
    assert rel_error_on_grid(res, tt5.evaluate_indices) <= EXACT


@settings(max_examples=25)
@given(st.data())
def test_property_low_rank_trains_are_reproduced(data):
    shape = tuple(data.draw(st.lists(st.integers(2, 6), min_size=2, max_size=4), label="shape"))
    rank = data.draw(st.integers(1, 3), label="rank")
    seed = data.draw(st.integers(0, 2**32 - 1), label="seed")
    g = Grid.uniform(lower=(0,) * len(shape), upper=(1,) * len(shape), shape=shape)
    a = random_train(g, rank, np.random.default_rng(seed))
    res = cross(a.evaluate_indices, g, r_max=4, tol=1e-12, rng=seed)
    assert res.converged and rel_error_on_grid(res, a.evaluate_indices) <= EXACT
    assert max(res.ranks) <= rank  # rounding removes the kicked directions


def test_one_dimensional_grid_is_sampled_once():
    g = Grid(nodes=([0.0, 0.5, 2.0, 3.0],))
    res = cross(lambda idx: g.points(idx)[:, 0] ** 2, g)
    assert res.converged and res.half_sweeps == 1 and res.n_evaluations == 4
    np.testing.assert_allclose(res.train.to_full(), g.nodes[0] ** 2, rtol=1e-15)


# --- the rank cap ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("backend", ["own", "teneva"])
def test_rank_cap_is_hard_for_a_full_rank_tensor(backend):
    g = Grid.uniform(lower=(0,) * 4, upper=(1,) * 4, shape=(6, 6, 6, 6))
    full = np.random.default_rng(3).standard_normal(g.shape)  # generic: TT ranks 6, 36, 6

    box = Recorder(lambda idx: full[tuple(idx.T)])
    r_max = 4
    res = cross(box, g, r_max=r_max, tol=1e-12, max_sweeps=4, backend=backend)
    assert max(res.cross_ranks) == r_max and max(res.ranks) <= r_max and res.rank_capped
    # intermediate ranks too: no fibre (left pivots x N x right pivots) may exceed r_max * N * r_max; the only
    # other batches are the random accuracy checks of at most check_samples (200) nodes
    if backend == "own":
        assert all(b.shape[0] <= max(r_max * 6 * r_max, 200) for b in box.batches)
        res0 = cross(Recorder(lambda idx: full[tuple(idx.T)]), g, r_max=r_max, tol=1e-12, max_sweeps=4, check_samples=0)
        assert max(res0.cross_ranks) == r_max
    assert all(a.shape[0] <= r_max for a in res.pivots.left + res.pivots.right)
    # the pivots may settle (small rel_change) but the out-of-sample error shows the rank is too small:
    # a rank-4 train captures a small fraction of a Gaussian random tensor's energy
    assert res.error_estimate > 0.5 and not res.converged


def test_settled_pivots_at_the_cap_are_reported_rank_limited():
    g = Grid.uniform(lower=(0,) * 4, upper=(1,) * 4, shape=(8,) * 4)

    def fn(idx):  # 1 / (1 + sum x): smooth, numerical TT rank ~5 at 1e-6
        return 1.0 / (1.0 + g.points(idx).sum(axis=1))

    res = cross(fn, g, r_max=2, tol=1e-12, max_sweeps=10)
    assert res.status is CrossStatus.RANK_LIMITED and "increase r_max" in res.message
    # the estimate is of the right size: within a factor 10 of the true error on all nodes
    true = rel_error_on_grid(res, fn)
    assert true / 10 < res.error_estimate < 10 * true
    assert cross(fn, g, r_max=8, tol=1e-6).converged


def test_not_converging_reports_max_sweeps():
    g = Grid.uniform(lower=(0,) * 3, upper=(1,) * 3, shape=(8, 8, 8))
    full = np.random.default_rng(4).standard_normal(g.shape)
    res = cross(lambda idx: full[tuple(idx.T)], g, r_max=2, tol=1e-12, max_sweeps=2)
    assert res.status is CrossStatus.MAX_SWEEPS and res.half_sweeps == 4 and res.sweeps == 2.0
    assert "increase max_sweeps" in res.message and len(res.rel_changes) == len(res.sample_errors) == 3


# --- warm start -----------------------------------------------------------------------------------------
def test_warm_start_reduces_evaluations(tt5, rng):
    fn = tt5.evaluate_indices
    cold = cross(fn, tt5.grid, r_max=6, tol=1e-12)
    # the next "DP iteration": a nearby function of the same structure
    nxt = (tt5 + 0.01 * random_train(tt5.grid, 1, rng)).round(1e-14)
    cold2 = cross(nxt.evaluate_indices, tt5.grid, r_max=6, tol=1e-12)
    warm = cross(nxt.evaluate_indices, tt5.grid, r_max=6, tol=1e-12, start=cold)
    from_train = cross(nxt.evaluate_indices, tt5.grid, r_max=6, tol=1e-12, start=cold.train)
    for res in (cold2, warm, from_train):
        assert res.converged and rel_error_on_grid(res, nxt.evaluate_indices) <= EXACT
    assert warm.n_evaluations < cold2.n_evaluations
    assert from_train.n_evaluations < cold2.n_evaluations
    # a warm start needs one full sweep: the first half-sweep samples, the second confirms
    assert warm.half_sweeps == 2 < cold2.half_sweeps


def test_warm_start_from_pivots_of_either_direction(tt5):
    fn = tt5.evaluate_indices
    first = cross(fn, tt5.grid, r_max=6, tol=1e-12)
    for direction in ("ltr", "rtl"):
        p = CrossPivots(
            grid_shape=first.pivots.grid_shape,
            left=first.pivots.left,
            right=first.pivots.right,
            next_direction=direction,
        )
        res = cross(fn, tt5.grid, r_max=6, tol=1e-12, start=p)
        assert res.converged and rel_error_on_grid(res, fn) <= EXACT


def test_warm_start_with_a_lower_cap_truncates_the_pivots(tt5):
    first = cross(tt5.evaluate_indices, tt5.grid, r_max=6, tol=1e-12)
    res = cross(tt5.evaluate_indices, tt5.grid, r_max=2, tol=1e-12, start=first, max_sweeps=2)
    assert max(res.cross_ranks) <= 2


def test_warm_start_from_another_grid_is_refused(tt5, grid5, separable):
    other = cross(separable, grid5, r_max=3, tol=1e-10)
    with pytest.raises(ValueError, match="prolonged"):
        cross(tt5.evaluate_indices, tt5.grid, start=other)
    with pytest.raises(ValueError, match="prolong it first"):
        cross(tt5.evaluate_indices, tt5.grid, start=other.train)
    with pytest.raises(TypeError, match="start"):
        cross(tt5.evaluate_indices, tt5.grid, start="previous")  # type: ignore[arg-type]


# --- cache, determinism, errors -------------------------------------------------------------------------
def test_black_box_is_never_asked_twice_for_a_node(tt5):
    g = tt5.grid
    box = Recorder(tt5.evaluate_indices)
    res = cross(box, g, r_max=6, tol=1e-12)
    flat = np.ravel_multi_index(tuple(box.asked.T), g.shape)
    assert flat.size == np.unique(flat).size == res.n_evaluations
    assert res.cache_hits > 0  # consecutive half-sweeps share the end fibres
    assert res.black_box_time_s <= res.wall_time_s


def test_hit_count_accounts_for_every_requested_node():
    g = Grid.uniform(lower=(0, 0), upper=(1, 1), shape=(4, 5))

    def fn(idx):  # rank 1
        x = g.points(idx)
        return (1.0 + x[:, 0]) * (2.0 + x[:, 1])

    # fixed rank 1: each half-sweep asks for fibres of 4 and 5 nodes, 18 requests in one sweep
    res = cross(fn, g, r_max=1, r_start=1, dr_min=0, dr_max=0, max_sweeps=1, check_samples=0)
    assert res.half_sweeps == 2 and res.n_evaluations + res.cache_hits == 18
    # the random accuracy check (on by default) asks for its distinct random nodes on top, through the cache
    res = cross(fn, g, r_max=1, r_start=1, dr_min=0, dr_max=0, max_sweeps=1, check_samples=15)
    assert 18 < res.n_evaluations + res.cache_hits <= 18 + 15 and res.n_evaluations <= g.size


@pytest.mark.parametrize("kick", ["maxvol", "random"])
def test_same_seed_gives_bit_identical_results(grid5, separable, kick):
    a = cross(separable, grid5, r_max=5, tol=1e-12, kick=kick, rng=np.random.default_rng(42))
    b = cross(separable, grid5, r_max=5, tol=1e-12, kick=kick, rng=42)
    for ca, cb in zip(a.train.cores, b.train.cores, strict=True):
        np.testing.assert_array_equal(ca, cb)
    for pa, pb in zip(a.pivots.right + a.pivots.left, b.pivots.right + b.pivots.left, strict=True):
        np.testing.assert_array_equal(pa, pb)
    assert a.n_evaluations == b.n_evaluations and a.rel_changes == b.rel_changes


def test_black_box_errors_are_reported(grid5):
    def nan_box(idx):
        out = np.ones(idx.shape[0])
        out[-1] = np.nan
        return out

    with pytest.raises(ValueError, match="grid index"):
        cross(nan_box, grid5)
    with pytest.raises(ValueError, match="shape"):
        cross(lambda idx: np.ones((idx.shape[0], 2)), grid5)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"r_max": 0}, "r_max"),
        ({"tol": 0.0}, "tol"),
        ({"max_sweeps": 0}, "max_sweeps"),
        ({"patience": 0}, "patience"),
        ({"r_start": 0}, "r_start"),
        ({"dr_min": 2, "dr_max": 1}, "dr_min"),
        ({"kick": "svd"}, "kick"),
        ({"backend": "ttpy"}, "backend"),
        ({"round_tol": -1.0}, "round_tol"),
    ],
)
def test_parameter_validation(grid5, separable, kwargs, match):
    with pytest.raises(ValueError, match=match):
        cross(separable, grid5, **kwargs)


def test_pivot_validation():
    ok = np.zeros((1, 1), dtype=np.int64)
    with pytest.raises(ValueError, match="repeated"):
        CrossPivots(grid_shape=(3, 3), left=(np.array([[1], [1]]),), right=(ok,), next_direction="ltr")
    with pytest.raises(ValueError, match="outside"):
        CrossPivots(grid_shape=(3, 3), left=(np.array([[3]]),), right=(ok,), next_direction="ltr")
    with pytest.raises(ValueError, match="2 left and right"):
        CrossPivots(grid_shape=(3, 3, 3), left=(ok,), right=(ok,), next_direction="ltr")
    with pytest.raises(ValueError, match="next_direction"):
        CrossPivots(grid_shape=(3, 3), left=(ok,), right=(ok,), next_direction="up")  # type: ignore[arg-type]
    p = CrossPivots(grid_shape=(3, 3), left=(np.array([[0], [2]]),), right=(ok,), next_direction="rtl")
    assert p.ranks == (2,)


def test_zero_function_is_handled(grid5):
    res = cross(lambda idx: np.zeros(idx.shape[0]), grid5, r_max=4)
    assert res.converged and res.train.norm() == 0.0 and res.ranks == (1, 1, 1, 1)


def test_function_vanishing_on_most_nodes(grid5):
    # a value function may be exactly zero on a region (e.g. safe landings): zero rows must not break maxvol
    def fn(idx):
        x = grid5.points(idx)
        return np.where(x[:, 0] > 0.3, x[:, 0] - 0.3, 0.0) * np.exp(x[:, 1:].sum(axis=1))

    res = cross(fn, grid5, r_max=5, tol=1e-12)
    assert res.converged and rel_error_on_grid(res, fn) <= EXACT
