"""The numpy neighbour search, the (compiled) connected components and the numpy planar hull
against scipy's (which the organised-frame path no longer imports): the same pairs, distances,
labels and half-planes."""

from __future__ import annotations

import numpy as np
import pytest
from afford.geometry import neighbours
from afford.geometry.components import connected_components
from afford.geometry.hull2d import hull_equations
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components as scipy_components
from scipy.spatial import ConvexHull, cKDTree


@pytest.mark.parametrize("mode", ["grid", "brute", "tree"])
def test_neighbours_match_the_kd_tree(mode, monkeypatch):
    # scipy.spatial is imported here, so `tree_pays` would always choose the tree
    monkeypatch.setattr(neighbours, "tree_pays", lambda n_points: mode == "tree")
    monkeypatch.setattr(neighbours, "TREE_PAIRS", 0 if mode == "tree" else 10**18)
    monkeypatch.setattr(neighbours, "BRUTE_PAIRS", 10**12 if mode == "brute" else 0)
    rng = np.random.default_rng(3)
    for _ in range(25):
        p = rng.uniform(0, 1, (int(rng.integers(12, 2500)), 3))
        q = rng.uniform(-0.1, 1.1, (int(rng.integers(1, 400)), 3))
        r = float(rng.uniform(0.01, 0.2))
        tp = cKDTree(p)
        want = cKDTree(q).sparse_distance_matrix(tp, r, output_type="ndarray")
        i, j, d = neighbours.pairs_within(q, p, r)
        assert set(zip(want["i"].tolist(), want["j"].tolist(), strict=True)) == set(
            zip(i.tolist(), j.tolist(), strict=True)
        )
        assert np.allclose(d, np.linalg.norm(q[i] - p[j], axis=1), rtol=1e-12, atol=0)
        near = tp.query(q, distance_upper_bound=r)[0]
        got = neighbours.nearest_distance(q, p, r)
        assert np.array_equal(np.isinf(near), np.isinf(got))
        assert np.allclose(near[np.isfinite(near)], got[np.isfinite(got)], rtol=1e-12, atol=0)
        assert np.array_equal(tp.query(q, k=12)[1], neighbours.k_nearest(q, p, 12, 0.02))


def test_components_are_labelled_as_scipy_labels_them():
    rng = np.random.default_rng(0)
    for _ in range(200):
        n, m = int(rng.integers(1, 300)), int(rng.integers(0, 400))
        r, c = rng.integers(0, n, m), rng.integers(0, n, m)
        graph = coo_matrix((np.ones(m), (r, c)), shape=(n, n))
        want = scipy_components(graph, directed=False)[1]
        assert np.array_equal(connected_components(n, r, c), want)
    assert len(connected_components(0, [], [])) == 0


def test_hull_equations_are_qhulls():
    rng = np.random.default_rng(1)
    for _ in range(100):
        xy = rng.normal(size=(int(rng.integers(3, 3000)), 2))
        want, got = ConvexHull(xy).equations, hull_equations(xy)
        assert got is not None and len(got) == len(want)
        probe = rng.normal(size=(500, 2)) * 1.5
        dist_want = (probe @ want[:, :2].T + want[:, 2]).max(axis=1)
        dist_got = (probe @ got[:, :2].T + got[:, 2]).max(axis=1)
        assert np.allclose(dist_got, dist_want, atol=1e-12)
    seg = hull_equations(np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]]))  # collinear: a segment
    inside = (np.array([[1.0, 1.0], [1.0, 1.1], [2.5, 2.5]]) @ seg[:, :2].T + seg[:, 2]).max(1)
    assert inside[0] <= 1e-12 and inside[1] > 0 and inside[2] > 0
    assert hull_equations(np.zeros((4, 2))) is None
