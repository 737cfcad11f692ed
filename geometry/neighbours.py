"""Fixed-radius, nearest and k-nearest neighbours by a hashed cubic grid, in numpy.

The points are sorted by the code of their grid cell (side ``r / 2``); every point within ``r``
of a query lies in the 5×5×5 cells round the query's, found by binary search on the sorted codes
(the cell lists of Bentley, Stanat & Williams, "The complexity of finding fixed-radius near
neighbors", Information Processing Letters 6(6), 1977). Exact: every candidate's distance is
computed. It serves the attachment step (contacts, parts of a primitive, local normals) on the
organised-frame path without importing scipy.spatial (cKDTree; ~0.4 s of a fresh process) for
a few thousand samples 2 cm apart. Departure: past `TREE_POINTS` points (or `TREE_PAIRS`
query-point pairs) a KD-tree answers, as before (the grid's candidate cube holds ~4× the
points of the ball, and numpy pays for each); below `BRUTE_PAIRS` pairs every distance is
computed. All three give the same neighbours (distances equal to rounding, ~1e-16 relative)."""

from __future__ import annotations

import sys

import numpy as np

from .voxel import voxel_keys

#: Cells per search radius: the candidates fill a cube 2.5 radii across (3 with one cell).
_SPLIT = 2

#: Query-point pairs up to which every distance is computed (one (Q, P) matrix, no grid).
BRUTE_PAIRS = 20_000

#: Points, or query-point pairs, from which a KD-tree answers instead (scipy.spatial imported
#: then: ~0.4 s once, but on 48 000 samples 2 cm apart, or two 4 000-sample halves of a tunnel,
#: its queries are 5-8 times faster than the hashed grid's).
TREE_POINTS = 20_000
TREE_PAIRS = 2_000_000


def tree_pays(n_points: int) -> bool:
    """Whether KD-trees should answer the queries of a problem of ``n_points`` points: past
    `TREE_POINTS`, or when scipy.spatial is imported already (the points path), its import
    cost sunk."""
    return n_points > TREE_POINTS or "scipy.spatial" in sys.modules


def _use_tree(n_queries: int, n_points: int, tree: bool | None) -> bool:
    if tree is not None:
        return tree
    return tree_pays(n_points) or n_queries * n_points > TREE_PAIRS


def _tree(points: np.ndarray):
    """KD-tree of ``points`` built for one use: a sliding-midpoint tree builds faster."""
    from scipy.spatial import cKDTree

    return cKDTree(points, balanced_tree=False, compact_nodes=False)


def _distances(queries: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(Q, P) distances, computed as the grid's and the tree's are (coordinate differences)."""
    diff = queries[:, None, :] - points[None, :, :]
    return np.sqrt(np.einsum("qpi,qpi->qp", diff, diff))


def pairs_within(queries: np.ndarray, points: np.ndarray, r: float, *, tree: bool | None = None):
    """All pairs closer than or at ``r``: (i, j, d), ``|queries[i] - points[j]| = d <= r``,
    in no particular order (``cKDTree.sparse_distance_matrix`` lists the same pairs).

    Cells of side ``r / 2``; the cells round a query's that share its x and y offsets are one
    run of codes (z varies fastest), so 25 binary searches a query find its candidates.
    ``tree``: answer by KD-trees (True), by the grid (False) or as the sizes say (None, as in
    every function here); few pairs are always computed outright."""
    queries = np.asarray(queries, dtype=np.float64).reshape(-1, 3)
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    empty = np.zeros(0, np.intp)
    if len(queries) == 0 or len(points) == 0 or not r > 0:
        return empty, empty, np.zeros(0)
    if len(queries) * len(points) <= BRUTE_PAIRS:
        dist = _distances(queries, points)
        qi, pj = np.nonzero(dist <= r)
        return qi, pj, dist[qi, pj]
    m = _SPLIT
    codes = None
    if not _use_tree(len(queries), len(points), tree):
        try:  # one grid over both sets, m padding cells each side
            codes, dims = voxel_keys(np.vstack([points, queries]), r / m, pad=m)
        except ValueError:  # a grid too fine to number in 63 bits: the tree has no such limit
            pass
    if codes is None:
        hits = _tree(queries).sparse_distance_matrix(_tree(points), r, output_type="ndarray")
        return hits["i"].astype(np.intp), hits["j"].astype(np.intp), hits["v"]
    kp, kq = codes[: len(points)], codes[len(points) :]
    order = np.argsort(kp, kind="stable")
    keys = kp[order]
    d = np.arange(-m, m + 1)
    shift = ((d[:, None] * dims[1] + d[None, :]) * dims[2]).ravel()  # (x, y) offsets
    centre = kq[:, None] + shift[None]  # (Q, (2m+1)^2)
    start = np.searchsorted(keys, centre - m, side="left").ravel()
    count = np.searchsorted(keys, centre + m, side="right").ravel() - start
    qi = np.repeat(np.repeat(np.arange(len(queries)), len(shift)), count)
    first = np.repeat(start - np.cumsum(count) + count, count)  # start of each run
    pj = order[first + np.arange(len(qi))]
    diff = queries[qi] - points[pj]
    dist = np.sqrt(np.einsum("ij,ij->i", diff, diff))
    close = dist <= r
    return qi[close], pj[close], dist[close]


def nearest_distance(
    queries: np.ndarray, points: np.ndarray, upper: float, *, tree: bool | None = None
) -> np.ndarray:
    """(Q,) distance from each query to its nearest point, ``inf`` at or beyond ``upper``
    (``cKDTree(points).query(queries, distance_upper_bound=upper)[0]``).

    Searched within ``upper / 8``, then doubling for the queries with nothing so close: a
    query by a surface finds its nearest point among few candidates."""
    queries = np.asarray(queries, dtype=np.float64).reshape(-1, 3)
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if len(points) == 0:
        return np.full(len(queries), np.inf)
    if len(queries) * len(points) <= BRUTE_PAIRS:
        out = _distances(queries, points).min(axis=1)
        out[out >= upper] = np.inf
        return out
    if _use_tree(len(queries), len(points), tree):
        return _tree(points).query(queries, distance_upper_bound=upper)[0]
    out = np.full(len(queries), np.inf)
    todo = np.arange(len(queries))
    for r in (upper / 8, upper / 4, upper / 2, upper):
        if len(todo) == 0:
            break
        i, _, d = pairs_within(queries[todo], points, r, tree=False)
        best = np.full(len(todo), np.inf)
        np.minimum.at(best, i, d)
        out[todo] = best
        todo = todo[~np.isfinite(best)]
    out[out >= upper] = np.inf  # the tree's bound is strict
    return out


def k_nearest(
    queries: np.ndarray, points: np.ndarray, k: int, r0: float, *, tree: bool | None = None
) -> np.ndarray:
    """(Q, k) indices into ``points`` of each query's ``k`` nearest, nearest first (equal
    distances by index); searched within ``r0``, doubled for the queries with fewer than
    ``k`` points so close. ``points`` must hold at least ``k`` points."""
    queries = np.asarray(queries, dtype=np.float64).reshape(-1, 3)
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if len(points) < k:
        raise ValueError(f"k_nearest: {k} neighbours asked of {len(points)} points")
    if _use_tree(len(queries), len(points), tree):
        return _tree(points).query(queries, k=k)[1].reshape(len(queries), k)
    out = np.zeros((len(queries), k), dtype=np.intp)
    todo = np.arange(len(queries))
    r = float(r0)
    while len(todo):
        i, j, d = pairs_within(queries[todo], points, r, tree=False)
        by = np.lexsort((j, d, i))  # per query, nearest first
        i, j = i[by], j[by]
        n = np.bincount(i, minlength=len(todo))
        done = np.flatnonzero(n >= k)
        first = np.cumsum(n) - n
        rows = first[done][:, None] + np.arange(k)[None]
        out[todo[done]] = j[rows]
        todo = todo[n < k]
        r *= 2.0
    return out
