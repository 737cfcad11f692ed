# cython: language_level=3, boundscheck=False, wraparound=False, cdivision=True, initializedcheck=False
"""Fixed-radius and nearest neighbours on a sorted cell grid (compiled; issue 14).

The loops of :mod:`afford.geometry.neighbours`' cell lists (Bentley, Stanat & Williams, "The
complexity of finding fixed-radius near neighbors", IPL 6(6), 1977) in C: the points' cell
codes sorted once (numpy), then for every query the 3×3×3 cells of side ``r`` round its own,
nine runs of codes (z varies fastest) found by binary search, every candidate's distance
computed. numpy had to materialise every candidate (a cube 2.5 radii across, ~4× the ball) and
lost to scipy's KD-tree past ~20 000 points; here no candidate is stored and scipy.spatial
(~0.4 s of a fresh process) stays unimported on the organised-frame path. Exact: the same
pairs and distances as the KD-tree (tests/geometry/test_numpy_neighbours.py).
"""

from libc.math cimport INFINITY, sqrt
from libc.stdlib cimport free, malloc, realloc

import numpy as np


cdef inline Py_ssize_t _first_at_least(const long long[::1] keys, long long v) noexcept nogil:
    return _first_at_least_in(keys, 0, keys.shape[0], v)


cdef inline Py_ssize_t _first_at_least_in(const long long[::1] keys, Py_ssize_t lo,
                                          Py_ssize_t hi, long long v) noexcept nogil:
    """The first index in lo..hi-1 of sorted ``keys`` holding at least ``v`` (hi if none)."""
    cdef Py_ssize_t mid
    while lo < hi:
        mid = (lo + hi) >> 1
        if keys[mid] < v:
            lo = mid + 1
        else:
            hi = mid
    return lo


cdef inline void _column(const long long[::1] keys, long long key, int ox, int oy,
                         long long step_x, long long step_y, Py_ssize_t *a,
                         Py_ssize_t *b) noexcept nogil:
    """The run ``a[0]..b[0]-1`` of sorted ``keys`` in the three cells along z at (x, y) offset
    (``ox``, ``oy``) from the cell coded ``key``."""
    cdef long long c = key + ox * step_x + oy * step_y
    a[0] = _first_at_least(keys, c - 1)
    b[0] = _first_at_least(keys, c + 2)


cdef inline double _dist2(const double[:, ::1] x, Py_ssize_t q, const double[:, ::1] y,
                          Py_ssize_t j) noexcept nogil:
    """Squared distance of ``x[q]`` and ``y[j]`` (coordinate differences, as numpy's)."""
    cdef double dx = x[q, 0] - y[j, 0], dy = x[q, 1] - y[j, 1], dz = x[q, 2] - y[j, 2]
    return dx * dx + dy * dy + dz * dz


cdef inline bint _grow(void **buf, Py_ssize_t size) noexcept nogil:
    """``realloc`` of ``*buf`` to ``size`` bytes, False (``*buf`` kept) if it fails."""
    cdef void *grown = realloc(buf[0], size)
    if grown == NULL:
        return False
    buf[0] = grown
    return True


def cell_pairs(const double[:, ::1] queries, const double[:, ::1] points, double r,
               const long long[::1] query_keys, const long long[::1] keys,
               const Py_ssize_t[::1] order, long long step_x, long long step_y):
    """All (i, j, d) with ``|queries[i] - points[j]| = d <= r``: three arrays (intp, intp,
    float64). ``keys`` are the points' cell codes (cells of side >= ``r``) sorted, ``order``
    the point of each, ``query_keys`` the queries' codes on the same grid (padded by one cell),
    ``step_x``/``step_y`` the code differences to the next cell along x and y (z: 1)."""
    cdef Py_ssize_t n_q = queries.shape[0], cap = 1024, n = 0, q, a, b, t, j
    cdef int ox, oy
    cdef double d
    cdef Py_ssize_t *out_i = <Py_ssize_t *> malloc(cap * sizeof(Py_ssize_t))
    cdef Py_ssize_t *out_j = <Py_ssize_t *> malloc(cap * sizeof(Py_ssize_t))
    cdef double *out_d = <double *> malloc(cap * sizeof(double))
    if out_i == NULL or out_j == NULL or out_d == NULL:
        free(out_i)
        free(out_j)
        free(out_d)
        raise MemoryError()
    try:
        with nogil:
            for q in range(n_q):
                for ox in range(-1, 2):
                    for oy in range(-1, 2):
                        _column(keys, query_keys[q], ox, oy, step_x, step_y, &a, &b)
                        for t in range(a, b):
                            j = order[t]
                            d = sqrt(_dist2(queries, q, points, j))
                            if d <= r:
                                if n == cap:
                                    cap *= 2
                                    if not (_grow(<void **> &out_i, cap * sizeof(Py_ssize_t))
                                            and _grow(<void **> &out_j, cap * sizeof(Py_ssize_t))
                                            and _grow(<void **> &out_d, cap * sizeof(double))):
                                        with gil:
                                            raise MemoryError()
                                out_i[n] = q
                                out_j[n] = j
                                out_d[n] = d
                                n += 1
        ii = np.empty(n, dtype=np.intp)
        jj = np.empty(n, dtype=np.intp)
        dd = np.empty(n, dtype=np.float64)
        _copy_out(ii, jj, dd, out_i, out_j, out_d, n)
        return ii, jj, dd
    finally:
        free(out_i)
        free(out_j)
        free(out_d)


cdef void _copy_out(Py_ssize_t[::1] ii, Py_ssize_t[::1] jj, double[::1] dd, Py_ssize_t *out_i,
                    Py_ssize_t *out_j, double *out_d, Py_ssize_t n) noexcept:
    cdef Py_ssize_t t
    for t in range(n):
        ii[t] = out_i[t]
        jj[t] = out_j[t]
        dd[t] = out_d[t]


def cell_nearest(const double[:, ::1] queries, const double[:, ::1] points, double upper,
                 const long long[::1] query_keys, const long long[::1] keys,
                 const Py_ssize_t[::1] order, long long step_x, long long step_y,
                 double[::1] out):
    """Distance from each query to its nearest point into ``out`` (Q,), ``inf`` at or beyond
    ``upper``; the grid as for `cell_pairs`, its cells of side >= ``upper``."""
    cdef Py_ssize_t n_q = queries.shape[0], q, a, b, t, j
    cdef int ox, oy
    cdef double d2, best
    with nogil:
        for q in range(n_q):
            best = INFINITY
            for ox in range(-1, 2):
                for oy in range(-1, 2):
                    _column(keys, query_keys[q], ox, oy, step_x, step_y, &a, &b)
                    for t in range(a, b):
                        j = order[t]
                        d2 = _dist2(queries, q, points, j)
                        if d2 < best:
                            best = d2
            best = sqrt(best)
            out[q] = best if best < upper else INFINITY


def cell_knn(const double[:, ::1] queries, const double[:, ::1] points, double r, Py_ssize_t k,
             const long long[::1] query_keys, const long long[::1] keys,
             const Py_ssize_t[::1] order, long long step_x, long long step_y,
             Py_ssize_t[:, ::1] out, unsigned char[::1] done):
    """The ``k`` nearest points of each query within ``r`` into ``out`` (Q, k), nearest first
    (equal distances by index), and ``done[q] = 1`` where at least ``k`` lie within ``r`` (the
    others' rows are to be searched again, farther); the grid as for `cell_pairs`."""
    cdef Py_ssize_t n_q = queries.shape[0], q, a, b, t, j, m, n_in, s
    cdef int ox, oy
    cdef double d
    cdef double *best_d = <double *> malloc(k * sizeof(double))
    cdef Py_ssize_t *best_j = <Py_ssize_t *> malloc(k * sizeof(Py_ssize_t))
    if best_d == NULL or best_j == NULL:
        free(best_d)
        free(best_j)
        raise MemoryError()
    with nogil:
        for q in range(n_q):
            m = 0  # entries held in best_*, sorted by (distance, index)
            n_in = 0
            for ox in range(-1, 2):
                for oy in range(-1, 2):
                    _column(keys, query_keys[q], ox, oy, step_x, step_y, &a, &b)
                    for t in range(a, b):
                        j = order[t]
                        d = sqrt(_dist2(queries, q, points, j))
                        if d > r:
                            continue
                        n_in += 1
                        if m == k and (d > best_d[k - 1] or (d == best_d[k - 1] and j > best_j[k - 1])):
                            continue
                        s = m if m < k else k - 1  # insertion from the end
                        while s > 0 and (best_d[s - 1] > d or (best_d[s - 1] == d and best_j[s - 1] > j)):
                            best_d[s] = best_d[s - 1]
                            best_j[s] = best_j[s - 1]
                            s -= 1
                        best_d[s] = d
                        best_j[s] = j
                        if m < k:
                            m += 1
            done[q] = n_in >= k
            for s in range(m):
                out[q, s] = best_j[s]
    free(best_d)
    free(best_j)


cdef inline double _gap(double f, int o) noexcept nogil:
    """Distance, in cells, from a point at ``f`` (0..1) inside its cell to the cell ``o`` away."""
    if o == 0:
        return 0.0
    if o < 0:
        return f + (-o - 1)
    return (1.0 - f) + (o - 1)


def cell_touching(const double[:, ::1] points, const Py_ssize_t[::1] owner,
                  Py_ssize_t n_owner, const double[::1] tol, double upper,
                  const long long[::1] point_keys, const long long[::1] keys,
                  const Py_ssize_t[::1] order, long long step_x, long long step_y,
                  const double[:, ::1] frac, double side, int span):
    """For every point and every other owner with a point at a distance ``d <= tol[point]``
    and ``d < upper``: (point, other owner), two arrays. ``keys`` are the points' sorted codes
    ``cell * n_owner + owner`` (cells of side ``side >= upper / span``, padded by ``span``),
    ``order`` the point of each, ``point_keys`` every point's cell code, ``frac`` (N, 3) its
    position inside its cell in units of ``side``: the cells up to ``span`` away are searched,
    those farther than ``tol`` skipped. A run
    of one owner's points in a cell is skipped whole where that owner is the point's own or is
    found already."""
    cdef Py_ssize_t n_p = points.shape[0], cap = 1024, n = 0, q, a, b, t, j, o, m, u, mine
    cdef long long c, cell
    cdef int ox, oy, oz
    cdef double d2, d, lim, lim2, gx, gy, gz
    cdef unsigned char *found = <unsigned char *> malloc(n_owner)
    cdef Py_ssize_t *touched = <Py_ssize_t *> malloc(n_owner * sizeof(Py_ssize_t))
    cdef Py_ssize_t *out_i = <Py_ssize_t *> malloc(cap * sizeof(Py_ssize_t))
    cdef Py_ssize_t *out_o = <Py_ssize_t *> malloc(cap * sizeof(Py_ssize_t))
    cdef bint failed = False
    try:
        if found == NULL or touched == NULL or out_i == NULL or out_o == NULL:
            raise MemoryError()
        with nogil:
            for o in range(n_owner):
                found[o] = 0
            for q in range(n_p):
                m = 0
                mine = owner[q]
                lim = tol[q] if tol[q] < upper else upper
                lim2 = (lim * (1.0 + 1e-9) + 1e-12 * side) ** 2  # box test: conservative
                for ox in range(-span, span + 1):
                    gx = _gap(frac[q, 0], ox) * side
                    for oy in range(-span, span + 1):
                        gy = _gap(frac[q, 1], oy) * side
                        for oz in range(-span, span + 1):
                            gz = _gap(frac[q, 2], oz) * side
                            if gx * gx + gy * gy + gz * gz > lim2:
                                continue
                            cell = point_keys[q] + ox * step_x + oy * step_y + oz
                            a = _first_at_least(keys, cell * n_owner)
                            b = _first_at_least(keys, (cell + 1) * n_owner)
                            t = a
                            while t < b:
                                j = order[t]
                                o = owner[j]
                                if o == mine or found[o]:  # skip this owner's run
                                    c = keys[t] + 1
                                    t = _first_at_least_in(keys, t + 1, b, c)
                                    continue
                                d2 = _dist2(points, q, points, j)
                                t += 1
                                if d2 > lim2:
                                    continue
                                d = sqrt(d2)
                                if d <= tol[q] and d < upper:
                                    found[o] = 1
                                    touched[m] = o
                                    m += 1
                for u in range(m):
                    o = touched[u]
                    found[o] = 0
                    if n == cap:
                        cap *= 2
                        if not (_grow(<void **> &out_i, cap * sizeof(Py_ssize_t))
                                and _grow(<void **> &out_o, cap * sizeof(Py_ssize_t))):
                            failed = True
                            break
                    out_i[n] = q
                    out_o[n] = o
                    n += 1
                if failed:
                    break
        if failed:
            raise MemoryError()
        ii = np.empty(n, dtype=np.intp)
        oo = np.empty(n, dtype=np.intp)
        _copy_pairs(ii, oo, out_i, out_o, n)
        return ii, oo
    finally:
        free(found)
        free(touched)
        free(out_i)
        free(out_o)


cdef void _copy_pairs(Py_ssize_t[::1] ii, Py_ssize_t[::1] oo, Py_ssize_t *out_i,
                      Py_ssize_t *out_o, Py_ssize_t n) noexcept:
    cdef Py_ssize_t t
    for t in range(n):
        ii[t] = out_i[t]
        oo[t] = out_o[t]
