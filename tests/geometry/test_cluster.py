"""Euclidean clustering and its grid stand-in."""

import numpy as np
import pytest
from afford.geometry.cluster import euclidean_clusters, grid_components, relabel_by_size


def _blobs(rng):
    a = rng.uniform(0, 0.5, (500, 3))
    b = rng.uniform(0, 0.5, (300, 3)) + np.array([2.0, 0, 0])
    lone = np.array([[10.0, 10, 10]])
    return np.r_[a, b, lone]


def test_euclidean_clusters_split_by_distance_and_size():
    pts = _blobs(np.random.default_rng(0))
    labels = euclidean_clusters(pts, tolerance_m=0.2, min_points=2)
    assert (labels[:500] == 0).all() and (labels[500:800] == 1).all() and labels[800] == -1


def test_grid_components_never_split_points_closer_than_the_cell():
    rng = np.random.default_rng(1)
    pts = rng.uniform(0, 3, (4000, 3))
    exact = euclidean_clusters(pts, tolerance_m=0.1)
    grid = grid_components(pts, cell_m=0.1)
    # every exact cluster lies inside one grid component (grid may join more)
    for c in np.unique(exact):
        assert len(np.unique(grid[exact == c])) == 1
    assert grid_components(_blobs(rng), cell_m=0.2, min_points=2)[-1] == -1


def test_relabel_orders_by_size():
    out = relabel_by_size([5, 5, 7, 7, 7, -1, 9], min_points=2)
    assert out.tolist() == [1, 1, 0, 0, 0, -1, -1]


def test_bad_tolerance():
    with pytest.raises(ValueError, match="tolerance_m"):
        euclidean_clusters(np.zeros((3, 3)), tolerance_m=0)
