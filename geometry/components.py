"""Connected components of an undirected graph given as edge lists.

Labels as ``scipy.sparse.csgraph.connected_components(graph, directed=False)[1]`` numbers them
(components in the order of their smallest node), found by the compiled union-find of
`afford.geometry._cluster_kernels`: Euclidean clustering (`afford.geometry.cluster`) and the
attachment step use it without building a sparse matrix, and without importing scipy.sparse
(with scipy's array-API layer, ~0.2 s of a fresh process on the organised-frame path).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from ._compiled import kernel

_kernels = kernel("_cluster_kernels")


def connected_components(n: int, rows: npt.ArrayLike, cols: npt.ArrayLike) -> npt.NDArray[np.intp]:
    """(n,) component label of each node of the graph with edges ``rows[k]``-``cols[k]``;
    labels 0.. increase with the smallest node of each component."""
    labels = np.empty(n, dtype=np.intp)
    _kernels.edge_components(
        np.ascontiguousarray(rows, dtype=np.intp).ravel(),
        np.ascontiguousarray(cols, dtype=np.intp).ravel(),
        np.empty(n, dtype=np.intp),
        labels,
    )
    return labels
