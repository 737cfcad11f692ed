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


cdef inline Py_ssize_t _number_roots(Py_ssize_t[::1] parent,
                                     Py_ssize_t[::1] labels) noexcept nogil:
    """Number the components of the union-find forest ``parent`` 0, 1, ... in the order of
    their smallest node (roots are the smallest nodes: unions hook the larger root under the
    smaller), writing each node's component to ``labels``; returns their number."""
    cdef Py_ssize_t v, a, count = 0
    for v in range(labels.shape[0]):
        a = _root(parent, v)
        if a == v:
            labels[v] = count
            count += 1
        else:
            labels[v] = labels[a]
    return count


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
        count = _number_roots(parent, labels)
    return count


cdef inline void _join_first(const double[:, ::1] points, const Py_ssize_t[::1] order,
                             Py_ssize_t[::1] parent, Py_ssize_t a0, Py_ssize_t a1,
                             Py_ssize_t b0, Py_ssize_t b1, double r2) noexcept nogil:
    """Join the components of the points order[a0:a1] and order[b0:b1] (two cells, each one
    component) at the first pair of them at most √r2 apart."""
    cdef Py_ssize_t ia, ib, a, b
    cdef double ex, ey, ez
    for ia in range(a0, a1):
        a = order[ia]
        for ib in range(b0, b1):
            b = order[ib]
            ex = points[a, 0] - points[b, 0]
            ey = points[a, 1] - points[b, 1]
            ez = points[a, 2] - points[b, 2]
            if ex * ex + ey * ey + ez * ez <= r2:
                a = _root(parent, a)
                b = _root(parent, b)
                if a < b:
                    parent[b] = a
                elif b < a:
                    parent[a] = b
                return


def radius_components(const double[:, ::1] points, const Py_ssize_t[::1] order,
                      const long long[::1] cell_key, const Py_ssize_t[::1] cell_start,
                      const long long[::1] dims, double side, double r, Py_ssize_t[::1] parent,
                      Py_ssize_t[::1] labels):
    """Components of the graph joining every two of the (N, 3) ``points`` at most ``r`` apart
    (Euclidean clustering), numbered as `edge_components` numbers them; returns their number.

    The points are bucketed in cells of ``side`` < r/√3 (``cell_key``: the sorted keys
    of the occupied cells of a grid of ``dims`` padded by 2 cells, ``order[cell_start[c]:
    cell_start[c + 1]]`` the points of cell c), so the points of one cell are all closer than
    r and join outright. Cells up to 2 apart are compared (one forward pass over the sorted
    keys, a pointer per row of neighbour cells): a pair of cells already in one component is
    skipped, else its points are compared until one pair is at most r apart (squared
    distances against r², as `scipy.spatial.cKDTree.query_pairs` compares them).
    No pair list is built.
    """
    cdef Py_ssize_t n = labels.shape[0], n_cells = cell_key.shape[0]
    cdef Py_ssize_t c, o, q, a, b, v, count = 0
    cdef long long key, want, base, d1 = dims[1], d2 = dims[2]
    cdef int dx, dy, dz, gx, gy, gz, row
    cdef double r2 = r * r, gap2
    cdef Py_ssize_t ptr[13]
    if not side * side * 3.0 < r2:
        raise ValueError("side must be below r / sqrt(3)")
    if points.shape[0] != n or order.shape[0] != n or parent.shape[0] != n:
        raise ValueError("points, order and parent must have one length per label")
    if cell_start.shape[0] != n_cells + 1:
        raise ValueError("cell_start must have one entry more than cell_key")
    for row in range(13):
        ptr[row] = 0
    with nogil:
        for v in range(n):
            parent[v] = v
        for c in range(n_cells):  # a cell is one component
            a = _root(parent, order[cell_start[c]])
            for o in range(cell_start[c] + 1, cell_start[c + 1]):
                b = _root(parent, order[o])
                if a < b:
                    parent[b] = a
                elif b < a:
                    parent[a] = b
                    a = b
        for c in range(n_cells):
            key = cell_key[c]
            for row in range(13):  # rows (dx, dy) of the forward half of the 5×5×5 block
                if row < 3:
                    dx, dy = 0, row
                else:
                    dx, dy = 1 + (row - 3) // 5, (row - 3) % 5 - 2
                base = key + (dx * d1 + dy) * d2
                want = base + 1 if row == 0 else base - 2
                while ptr[row] < n_cells and cell_key[ptr[row]] < want:
                    ptr[row] += 1  # the keys wanted grow with c: a merge, no search
                q = ptr[row]
                while q < n_cells and cell_key[q] <= base + 2:
                    dz = <int>(cell_key[q] - base)
                    # the nearest two points of the two cells can be: skip cells beyond r
                    gx = dx - 1 if dx > 1 else 0
                    gy = (dy - 1 if dy > 1 else (-dy - 1 if dy < -1 else 0))
                    gz = (dz - 1 if dz > 1 else (-dz - 1 if dz < -1 else 0))
                    gap2 = side * side * (gx * gx + gy * gy + gz * gz)
                    if gap2 <= r2 and _root(parent, order[cell_start[c]]) != _root(
                            parent, order[cell_start[q]]):
                        _join_first(points, order, parent, cell_start[c], cell_start[c + 1],
                                    cell_start[q], cell_start[q + 1], r2)
                    q += 1
        count = _number_roots(parent, labels)
    return count
