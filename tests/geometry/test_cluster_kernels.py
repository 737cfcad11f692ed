"""The compiled union-find (`afford.geometry._cluster_kernels`, behind
`components.connected_components`) gives exactly scipy's connected_components labels, and
`euclidean_clusters` is unchanged by it (the reference is the session 5 code, kept here)."""

import numpy as np
import pytest
from afford.geometry import _compiled
from afford.geometry.cluster import euclidean_clusters, radius_components, relabel_by_size
from afford.geometry.components import connected_components as edge_components
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree


def _scipy_components(n, rows, cols):
    graph = coo_matrix((np.ones(len(rows), dtype=np.int8), (rows, cols)), shape=(n, n))
    return connected_components(graph, directed=False)[1]


@pytest.mark.parametrize("seed", range(30))
def test_edge_components_equal_scipy(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 3000))
    e = int(rng.integers(0, 2 * n))
    rows, cols = rng.integers(0, n, e), rng.integers(0, n, e)  # loops and repeats included
    got = edge_components(n, rows, cols)
    assert np.array_equal(got, _scipy_components(n, rows, cols))


def test_no_edges_is_one_component_per_node():
    assert edge_components(4, [], []).tolist() == [0, 1, 2, 3]
    assert edge_components(0, [], []).tolist() == []


def test_edge_outside_the_nodes_is_an_error():
    with pytest.raises(IndexError, match="outside"):
        edge_components(3, [0, 1], [1, 3])


@pytest.mark.parametrize("seed", range(5))
def test_euclidean_clusters_equal_the_sparse_graph_version(seed):
    rng = np.random.default_rng(seed)
    pts = np.concatenate([rng.normal(c, 0.05, (400, 3)) for c in rng.uniform(-1, 1, (6, 3))])
    pairs = cKDTree(pts).query_pairs(0.03, output_type="ndarray")
    want = relabel_by_size(_scipy_components(len(pts), pairs[:, 0], pairs[:, 1]), min_points=5)
    assert np.array_equal(euclidean_clusters(pts, tolerance_m=0.03, min_points=5), want)


def test_a_missing_kernel_says_to_run_setup():
    with pytest.raises(ImportError, match=r"scripts/setup\.sh"):
        _compiled.kernel("_no_such_kernels")


@pytest.mark.parametrize(
    ("seed", "n", "r", "flat"),
    [(0, 3000, 0.01, False), (1, 20000, 0.03, False), (2, 20000, 0.02, True), (3, 500, 0.3, False)],
)
def test_radius_components_equal_the_pairs_of_a_kd_tree(seed, n, r, flat):
    # sparse (thousands of components), dense and surface-like clouds; the grid kernel
    # never lists pairs, yet must give the components of the pairs within r
    rng = np.random.default_rng(seed)
    pts = rng.uniform(0, 1, (n, 3))
    if flat:
        pts[:, 2] *= 0.01
    pairs = cKDTree(pts).query_pairs(r, output_type="ndarray")
    want = _scipy_components(n, pairs[:, 0], pairs[:, 1])
    assert len(np.unique(want)) > (100 if seed < 2 else 0)
    assert np.array_equal(radius_components(pts, r), want)


def test_radius_components_on_a_lattice_at_the_tolerance():
    # points exactly r apart along x on lines 1.5 r apart: each line one component
    x, y = np.meshgrid(np.arange(40) * 0.01, np.arange(5) * 0.015)
    pts = np.column_stack([x.ravel(), y.ravel(), np.zeros(x.size)])
    pairs = cKDTree(pts).query_pairs(0.01, output_type="ndarray")
    want = _scipy_components(len(pts), pairs[:, 0], pairs[:, 1])
    assert np.array_equal(radius_components(pts, 0.01), want)
