"""Grid: validation, identity (hash/equality), location, stencils and 1-D operators."""

import dataclasses

import numpy as np
import pytest

from autorot.ft import Grid

NONUNIFORM = ([0.0, 0.5, 2.0], [1.0, 2.0])


def test_rejects_bad_nodes():
    with pytest.raises(ValueError, match="strictly increasing"):
        Grid(nodes=([0.0, 1.0, 1.0],))
    with pytest.raises(ValueError, match="at least 2"):
        Grid(nodes=([0.0],))
    with pytest.raises(ValueError, match="finite"):
        Grid(nodes=([0.0, np.nan],))
    with pytest.raises(ValueError, match="1-D"):
        Grid(nodes=(np.zeros((2, 2)),))
    with pytest.raises(ValueError, match="at least one dimension"):
        Grid(nodes=())
    with pytest.raises(TypeError, match="sequence of 1-D arrays"):
        Grid(nodes=np.array([0.0, 1.0]))


def test_frozen_and_read_only():
    g = Grid(nodes=NONUNIFORM)
    with pytest.raises(dataclasses.FrozenInstanceError):
        g.nodes = ()  # type: ignore[misc]
    with pytest.raises(ValueError, match="read-only"):
        g.nodes[0][0] = 3.0


def test_nodes_are_copied():
    a = np.array([0.0, 1.0, 2.0])
    g = Grid(nodes=(a,))
    a[0] = -5.0
    assert g.nodes[0][0] == 0.0


def test_equality_and_stable_hash():
    g1 = Grid(nodes=NONUNIFORM)
    g2 = Grid(nodes=tuple(np.array(a) for a in NONUNIFORM))
    g3 = Grid(nodes=([0.0, 0.5, 2.0], [1.0, 2.5]))
    assert g1 == g2 and hash(g1) == hash(g2) and len({g1, g2, g3}) == 2
    assert g1 != g3
    # pinned: the digest is SHA-256 of the node bytes, identical in every process and on every machine
    assert g1.digest == "564f27243b4f42331c13629b268665d0ac36fa4bb534795cf37f699fc353ac70"


def test_uniform_and_description():
    g = Grid.uniform(lower=(0.0, -1.0), upper=(1.0, 1.0), shape=(3, 5))
    assert g.shape == (3, 5) and g.ndim == 2 and g.size == 15
    np.testing.assert_array_equal(g.lower, [0.0, -1.0])
    np.testing.assert_array_equal(g.upper, [1.0, 1.0])
    assert "x3" in repr(g)


def test_points_and_index_checks():
    g = Grid(nodes=NONUNIFORM)
    np.testing.assert_array_equal(g.points(np.array([[2, 1], [1, 0]])), [[2.0, 2.0], [0.5, 1.0]])
    with pytest.raises(IndexError, match="dimension 1"):
        g.points(np.array([[0, 2]]))
    with pytest.raises(TypeError, match="integers"):
        g.points(np.array([[0.0, 1.0]]))
    with pytest.raises(ValueError, match="shape"):
        g.points(np.array([0, 1]))
    assert g.points(np.zeros((0, 2), dtype=int)).shape == (0, 2)


def test_locate_clamps_and_handles_nodes_and_faces():
    g = Grid(nodes=NONUNIFORM)
    cell, t = g.locate(np.array([[0.5, 1.5], [2.0, 2.0], [-3.0, 9.0], [1.25, 1.0]]))
    np.testing.assert_array_equal(cell, [[1, 0], [1, 0], [0, 0], [1, 0]])
    # 0.5 is an interior node: it starts cell 1 (t = 0); upper faces end the last cell (t = 1)
    np.testing.assert_allclose(t, [[0.0, 0.5], [1.0, 1.0], [0.0, 1.0], [0.5, 0.0]], rtol=0, atol=1e-15)
    np.testing.assert_array_equal(g.contains(np.array([[0.1, 1.1], [-0.1, 1.1]])), [True, False])
    with pytest.raises(ValueError, match="finite"):
        g.locate(np.array([[np.nan, 1.0]]))


def test_stencil_weights_are_a_partition_of_unity(rng):
    g = Grid(nodes=([0.0, 0.3, 1.0, 1.1], [-1.0, 0.0, 4.0], [0.0, 1.0]))
    x = rng.uniform(-1.0, 5.0, size=(50, 3))
    st = g.stencil(x)
    assert st.indices.shape == (50, 8, 3) and st.weights.shape == (50, 8)
    assert np.all(st.weights >= 0.0)
    # round-off of a product of 3 numbers in [0, 1] summed over 8 corners: a few eps
    np.testing.assert_allclose(st.weights.sum(axis=1), 1.0, rtol=0, atol=1e-14)
    # the stencil reproduces the (clamped) coordinates themselves: hats are exact on linear functions
    # (coordinates up to 5 in size: 1e-13 is a few hundred ulps of their weighted sums)
    coords = np.stack([g.nodes[k][st.indices[..., k]] for k in range(3)], axis=-1)
    np.testing.assert_allclose(np.einsum("bk,bkd->bd", st.weights, coords), g.clamp(x), rtol=0, atol=1e-13)


def test_trapezoid_weights_and_mass_matrices_integrate_exactly():
    g = Grid(nodes=([0.0, 0.2, 1.0, 3.0],))
    (w,) = g.trapezoid_weights()
    (m,) = g.mass_matrices()
    x = g.nodes[0]
    # integral of 1 and of x over [0, 3] (exact for linear functions), and of x^2 with the consistent mass
    assert w.sum() == pytest.approx(3.0, rel=1e-15)
    assert w @ x == pytest.approx(4.5, rel=1e-15)
    assert x @ m @ x == pytest.approx(9.0, rel=1e-14)
    np.testing.assert_allclose(m.sum(axis=1), w, rtol=1e-15)


def test_interpolation_matrix_is_linear_interpolation_and_refuses_extrapolation():
    g = Grid(nodes=([0.0, 1.0, 3.0],))
    p = g.interpolation_matrix(0, [0.0, 0.5, 2.0, 3.0])
    np.testing.assert_allclose(p @ np.array([1.0, 3.0, 7.0]), [1.0, 2.0, 5.0, 7.0], rtol=1e-15)
    with pytest.raises(ValueError, match="extrapolation"):
        g.interpolation_matrix(0, [0.0, 3.5])
