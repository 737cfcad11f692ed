# cython: language_level=3, boundscheck=False, wraparound=False, cdivision=True, initializedcheck=False
"""Connected components of an undirected graph given as an edge list (compiled; issue 14).

Union-find (path halving, the smaller index always the root) over the edges, then each node
numbered by its component in order of the component's smallest node: the labels
`scipy.sparse.csgraph.connected_components(coo_matrix(edges), directed=False)` gives, exactly.

It replaces that call in `afford.geometry.cluster` (Euclidean clustering of
`cKDTree.query_pairs`' pairs, and `grid_components`' cell adjacency), where building the
sparse matrix, sorting its indices and the traversal cost 2-3× the pair query itself
(0.42 s of 0.68 s on `cape_tunnel`'s 69 clusterings). Tested against scipy on random graphs
(tests/geometry/test_cluster_kernels.py).
"""


cdef inline Py_ssize_t _root(Py_ssize_t[::1] parent, Py_ssize_t v) noexcept nogil:
    while parent[v] != v:
        parent[v] = parent[parent[v]]
        v = parent[v]
    return v


def edge_components(const Py_ssize_t[::1] rows, const Py_ssize_t[::1] cols,
                    Py_ssize_t[::1] parent, Py_ssize_t[::1] labels):
    """Component of every node (0..n-1 with n = len(labels)) of the graph with edges
    rows[e]–cols[e], written to ``labels``; ``parent`` (n,) is scratch. Returns the number of
    components. Raises IndexError for an edge outside 0..n-1."""
    cdef Py_ssize_t e, a, b, v, n = labels.shape[0], count = 0
    if rows.shape[0] != cols.shape[0] or parent.shape[0] != n:
        raise ValueError("rows and cols must have one length, parent that of labels")
    with nogil:
        for v in range(n):
            parent[v] = v
        for e in range(rows.shape[0]):
            a = rows[e]
            b = cols[e]
            if a < 0 or a >= n or b < 0 or b >= n:
                with gil:
                    raise IndexError(f"edge {e} ({a}, {b}) outside 0..{n - 1}")
            a = _root(parent, a)
            b = _root(parent, b)
            if a < b:
                parent[b] = a
            elif b < a:
                parent[a] = b
        for v in range(n):
            a = _root(parent, v)
            if a == v:
                labels[v] = count
                count += 1
            else:
                labels[v] = labels[a]
    return count
