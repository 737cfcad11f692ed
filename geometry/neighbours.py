"""Fixed-radius, nearest and k-nearest neighbours by a sorted cubic cell grid (compiled).

The points are sorted by the code of their grid cell (side ``r``); every point within ``r``
of a query lies in the 3×3×3 cells round the query's, nine runs of codes found by binary search
(the cell lists of Bentley, Stanat & Williams, "The complexity of finding fixed-radius near
neighbors", Information Processing Letters 6(6), 1977). Exact: every candidate's distance is
computed, in the compiled loops of :mod:`afford.geometry._neighbour_kernels`, which store no
candidate. It serves the attachment step (contacts, parts of a primitive, local normals) on the
organised-frame path without importing scipy.spatial (cKDTree; ~0.4 s of a fresh process), at
any size: on pcl_office1's 48 000 samples 2 cm apart its queries are faster than the tree's
(session 7; the numpy grid before it lost 5-8× there and handed such sizes to the tree).
Departure: once scipy's KD-tree is loaded (the points path) a KD-tree answers, as it always did
there; below `BRUTE_PAIRS` pairs every distance is computed. All three give the same neighbours
(distances equal to rounding, ~1e-16 relative)."""

from __future__ import annotations

import sys

import numpy as np

from ._compiled import kernel
from .voxel import voxel_keys

#: Query-point pairs up to which every distance is computed (one (Q, P) matrix, no grid).
BRUTE_PAIRS = 20_000

#: Query-point pairs from which a KD-tree answers even with scipy.spatial not yet imported:
#: none (the compiled grid beats the tree and its import on every size the attachment step
#: meets; tests set it to 0 to check the tree's answers).
TREE_PAIRS = float("inf")


def tree_pays(n_points: int) -> bool:
    """Whether KD-trees should answer the queries of a problem of ``n_points`` points: when
    scipy's KD-tree is loaded already (the points path, through `afford.geometry._kdtree`,
    whose outputs stay those of the tree), its import cost sunk. ``n_points`` is kept for the
    callers (any size takes the grid)."""
    del n_points
    return "scipy.spatial._ckdtree" in sys.modules  # by scipy.spatial or `_kdtree`


def _use_tree(n_queries: int, n_points: int, tree: bool | None) -> bool:
    if tree is not None:
        return tree
    return tree_pays(n_points) or n_queries * n_points > TREE_PAIRS


def _tree(points: np.ndarray):
    """KD-tree of ``points`` built for one use: a sliding-midpoint tree builds faster."""
    from ._kdtree import cKDTree

    return cKDTree(points, balanced_tree=False, compact_nodes=False)


def _distances(queries: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(Q, P) distances, computed as the grid's and the tree's are (coordinate differences)."""
    diff = queries[:, None, :] - points[None, :, :]
    return np.sqrt(np.einsum("qpi,qpi->qp", diff, diff))


def pairs_within(queries: np.ndarray, points: np.ndarray, r: float, *, tree: bool | None = None):
    """All pairs closer than or at ``r``: (i, j, d), ``|queries[i] - points[j]| = d <= r``,
    in no particular order (``cKDTree.sparse_distance_matrix`` lists the same pairs).

    Cells of side ``r``; the cells round a query's that share its x and y offsets are one run
    of codes (z varies fastest), so 9 binary searches a query find its candidates (compiled).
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
    grid = None if _use_tree(len(queries), len(points), tree) else _cell_grid(queries, points, r)
    if grid is None:
        hits = _tree(queries).sparse_distance_matrix(_tree(points), r, output_type="ndarray")
        return hits["i"].astype(np.intp), hits["j"].astype(np.intp), hits["v"]
    return kernel("_neighbour_kernels").cell_pairs(queries, points, r, *grid)


def _cell_grid(queries: np.ndarray, points: np.ndarray, side: float):
    """The compiled kernels' grid of cells of ``side`` over both sets (one padding cell): the
    queries' codes, the points' codes sorted, the point of each, and the code steps along x
    and y; None for a grid too fine to number in 63 bits even with its empty gaps closed (the
    tree has no such limit)."""
    both = np.vstack([points, queries])
    try:
        codes, dims = voxel_keys(both, side, pad=1)
    except ValueError:
        found = _gapless_keys(both, side)
        if found is None:
            return None
        codes, dims = found
    kp = codes[: len(points)]
    order = np.argsort(kp, kind="stable").astype(np.intp)
    step_y = int(dims[2])
    return codes[len(points) :], kp[order], order, int(dims[1]) * step_y, step_y


def squeeze_empty_cells(ijk: np.ndarray, pad: int, gap: int) -> list[int]:
    """Renumber the integer cells ``ijk`` (N, 3) in place, axis by axis, so that each run of
    more than ``gap`` empty cells between occupied ones shrinks to ``gap`` (the order of cells,
    and which are neighbours up to ``gap`` cells apart, kept), with ``pad`` empty cells below the
    first occupied and ``gap`` above the last; the dimensions of the squeezed grid."""
    dims = []
    for axis in range(3):
        occupied, inverse = np.unique(ijk[:, axis], return_inverse=True)
        step = np.minimum(np.diff(occupied, prepend=occupied[0]), gap + 1)
        ijk[:, axis] = pad + np.cumsum(step)[inverse]
        dims.append(int(ijk[:, axis].max()) + 1 + gap)
    return dims


def _gapless_keys(points: np.ndarray, side: float, pad: int = 1):
    """Cell codes of ``points`` on a grid of ``side`` whose runs of more than ``pad`` empty
    cells along each axis shrink to ``pad`` (the cells up to ``pad`` away and their order
    kept), ``pad`` padding cells, and the grid dimensions; None when even that grid is too
    large to number in 63 bits."""
    ijk = np.floor((points - points.min(axis=0)) / side).astype(np.int64)
    dims = squeeze_empty_cells(ijk, pad, pad)
    if float(dims[0]) * dims[1] * dims[2] > 2.0**62:
        return None
    return (ijk[:, 0] * dims[1] + ijk[:, 1]) * dims[2] + ijk[:, 2], np.array(dims)


def nearest_distance(
    queries: np.ndarray, points: np.ndarray, upper: float, *, tree: bool | None = None
) -> np.ndarray:
    """(Q,) distance from each query to its nearest point, ``inf`` at or beyond ``upper``
    (``cKDTree(points).query(queries, distance_upper_bound=upper)[0]``).

    One pass over the cells of side ``upper`` round each query (compiled), no candidate
    stored."""
    queries = np.asarray(queries, dtype=np.float64).reshape(-1, 3)
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if len(points) == 0:
        return np.full(len(queries), np.inf)
    if len(queries) * len(points) <= BRUTE_PAIRS:
        out = _distances(queries, points).min(axis=1)
        out[out >= upper] = np.inf
        return out
    grid = (
        None if _use_tree(len(queries), len(points), tree) else _cell_grid(queries, points, upper)
    )
    if grid is None:
        return _tree(points).query(queries, distance_upper_bound=upper)[0]
    out = np.empty(len(queries))
    kernel("_neighbour_kernels").cell_nearest(queries, points, upper, *grid, out)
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
        grid = _cell_grid(queries[todo], points, r)
        if grid is None:
            out[todo] = _tree(points).query(queries[todo], k=k)[1].reshape(len(todo), k)
            break
        got = np.zeros((len(todo), k), dtype=np.intp)
        done = np.zeros(len(todo), dtype=np.uint8)
        kernel("_neighbour_kernels").cell_knn(queries[todo], points, r, k, *grid, got, done)
        ok = done.view(bool)
        out[todo[ok]] = got[ok]
        todo = todo[~ok]
        r *= 2.0
    return out


#: Cells per search radius of `touching_others` (the cells searched round a point's span at
#: most 2 + 1 / span radii, those beyond the point's own tolerance skipped): on pcl_office1's
#: 48 000 samples 1 takes 0.04 s CPU, 2 0.10 s and 3 0.22 s (more binary searches).
_TOUCH_SPAN = 1


def touching_others(points: np.ndarray, owner: np.ndarray, tol: np.ndarray, upper: float):
    """(i, o): every point ``i`` and other owner ``o`` with a point of ``o`` at a distance
    ``d <= tol[i]`` and ``d < upper`` (``owner`` (N,) labels 0..; ``tol`` (N,) at most
    ``upper``): what the nearest distance from each owner's points to each other owner's
    (a KD-tree query per pair, bounded by ``upper``) decides, in one pass over the compiled
    grid (cells of side ``upper / _TOUCH_SPAN``; a point's search stops per owner at its first
    point close enough). Raises ValueError for a grid too fine to number in 63 bits."""
    points = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3)
    owner = np.ascontiguousarray(owner, dtype=np.intp)
    tol = np.ascontiguousarray(tol, dtype=np.float64)
    empty = np.zeros(0, np.intp)
    if len(points) == 0 or not upper > 0:
        return empty, empty
    n_owner = int(owner.max()) + 1
    side = upper / _TOUCH_SPAN
    scaled = (points - points.min(axis=0)) / side
    frac = scaled - np.floor(scaled)  # where in its cell each point lies
    try:
        codes, dims = voxel_keys(points, side, pad=_TOUCH_SPAN)
    except ValueError:
        codes, dims = None, None
    if codes is None or float(np.prod(dims.astype(float))) * n_owner > 2.0**62:
        found = _gapless_keys(points, side, pad=_TOUCH_SPAN)
        if found is None or float(np.prod(found[1].astype(float))) * n_owner > 2.0**62:
            raise ValueError(f"touching_others: cells of {upper} m too small to number")
        codes, dims = found
    keyed = codes * n_owner + owner
    order = np.argsort(keyed, kind="stable").astype(np.intp)
    step_y = int(dims[2])
    return kernel("_neighbour_kernels").cell_touching(
        points, owner, n_owner, tol, float(upper), codes, keyed[order], order,
        int(dims[1]) * step_y, step_y, np.ascontiguousarray(frac), side, _TOUCH_SPAN,
    )  # fmt: skip
