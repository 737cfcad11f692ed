"""Connected components of an undirected graph given as edge lists, in numpy.

Labels as ``scipy.sparse.csgraph.connected_components(graph, directed=False)[1]`` numbers them
(components in the order of their smallest node), found by min-label propagation with pointer
jumping (Shiloach & Vishkin, J. Algorithms 3(1), 1982, the hook-and-compress scheme, here
synchronous in numpy): the organised-frame path's attachment step does not import
scipy.sparse (with scipy's array-API layer, ~0.2 s of a fresh process) for graphs of a few
hundred nodes.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt


def connected_components(n: int, rows: npt.ArrayLike, cols: npt.ArrayLike) -> np.ndarray:
    """(n,) int32 component label of each node of the graph with edges ``rows[k]``-``cols[k]``;
    labels 0.. increase with the smallest node of each component."""
    r = np.asarray(rows, dtype=np.intp).ravel()
    c = np.asarray(cols, dtype=np.intp).ravel()
    root = np.arange(n, dtype=np.intp)
    if n == 0:
        return root.astype(np.int32)
    while len(r):  # hook each edge's larger root under the smaller, then compress the paths
        a, b = root[r], root[c]
        lo, hi = np.minimum(a, b), np.maximum(a, b)
        np.minimum.at(root, hi, lo)
        while True:
            jumped = root[root]
            if np.array_equal(jumped, root):
                break
            root = jumped
        keep = root[r] != root[c]  # edges inside one tree are done
        r, c = r[keep], c[keep]
    return np.unique(root, return_inverse=True)[1].astype(np.int32).reshape(n)
