# cython: language_level=3, boundscheck=False, wraparound=False, cdivision=True, initializedcheck=False
"""Percentile spreads of projected points (compiled; issue 14).

The two order statistics either side of a low and a high percentile of a row, found with a
bounded heap (Floyd's heap selection; Knuth, TAOCP vol. 3, 5.2.3) in one pass instead of a
partition of the row, and interpolated as numpy's linear method does: the same values, to the
last bit, as ``np.percentile(x, percent)`` (`afford.geometry.properties._percentiles`).
`rectangle_best` runs the tightest-rectangle search of `afford.geometry.properties.
_rectangle_axis` over its candidate angles without materialising the (angles, points)
projections. Built with ``-ffp-contract=off`` (pyproject) so that ``c*u + s*v`` rounds as
numpy's two products and one sum.
"""

from libc.stdlib cimport free, malloc

import numpy as np


cdef inline void _sift_max(double *h, Py_ssize_t k, Py_ssize_t i) noexcept nogil:
    """Restore the max-heap ``h[0..k-1]`` below ``i``."""
    cdef Py_ssize_t c
    cdef double x = h[i]
    while True:
        c = 2 * i + 1
        if c >= k:
            break
        if c + 1 < k and h[c + 1] > h[c]:
            c += 1
        if h[c] <= x:
            break
        h[i] = h[c]
        i = c
    h[i] = x


cdef inline void _sift_min(double *h, Py_ssize_t k, Py_ssize_t i) noexcept nogil:
    """Restore the min-heap ``h[0..k-1]`` below ``i``."""
    cdef Py_ssize_t c
    cdef double x = h[i]
    while True:
        c = 2 * i + 1
        if c >= k:
            break
        if c + 1 < k and h[c + 1] < h[c]:
            c += 1
        if h[c] >= x:
            break
        h[i] = h[c]
        i = c
    h[i] = x


cdef void _low_pair(const double *x, Py_ssize_t n, Py_ssize_t k, double *h,
                    double *r0, double *r1) noexcept nogil:
    """The values of rank k-2 and k-1 (ascending, 0-based) of ``x[0..n-1]``; k >= 2, n >= k.

    The heap is first run over every 8th value (when those hold k): its top is then a bound
    at or above the k-th smallest of all, and the pass over all values, from a heap of k
    copies of it, rarely inserts (the values found are the same: at least k values are at or
    below the bound)."""
    cdef Py_ssize_t i, step = 8 if n >= 8 * k else 1
    cdef double bound
    for i in range(k):
        h[i] = x[i * step]
    i = k // 2 - 1
    while i >= 0:
        _sift_max(h, k, i)
        i -= 1
    i = k * step
    while i < n:
        if x[i] < h[0]:
            h[0] = x[i]
            _sift_max(h, k, 0)
        i += step
    if step > 1:  # k copies of the bound found, then every value
        bound = h[0]
        for i in range(k):
            h[i] = bound
        for i in range(n):
            if x[i] < h[0]:
                h[0] = x[i]
                _sift_max(h, k, 0)
    r1[0] = h[0]
    if k == 2:
        r0[0] = h[1]
    else:
        r0[0] = h[1] if h[1] > h[2] else h[2]


cdef void _high_pair(const double *x, Py_ssize_t n, Py_ssize_t k, double *h,
                    double *r0, double *r1) noexcept nogil:
    """The values of rank n-k and n-k+1 (ascending, 0-based) of ``x[0..n-1]``; k >= 2, n >= k:
    `_low_pair` mirrored."""
    cdef Py_ssize_t i, step = 8 if n >= 8 * k else 1
    cdef double bound
    for i in range(k):
        h[i] = x[i * step]
    i = k // 2 - 1
    while i >= 0:
        _sift_min(h, k, i)
        i -= 1
    i = k * step
    while i < n:
        if x[i] > h[0]:
            h[0] = x[i]
            _sift_min(h, k, 0)
        i += step
    if step > 1:  # k copies of the bound found, then every value
        bound = h[0]
        for i in range(k):
            h[i] = bound
        for i in range(n):
            if x[i] > h[0]:
                h[0] = x[i]
                _sift_min(h, k, 0)
    r0[0] = h[0]
    if k == 2:
        r1[0] = h[1]
    else:
        r1[0] = h[1] if h[1] < h[2] else h[2]


cdef inline double _lerp(double a, double b, double t) noexcept nogil:
    """numpy's ``_lerp``: ``a + (b - a) t``, from ``b`` for ``t >= 0.5``."""
    cdef double diff = b - a
    if t >= 0.5:
        return b - diff * (1 - t)
    return a + diff * t


cdef inline void _pair(const double *x, Py_ssize_t n, Py_ssize_t lo, Py_ssize_t hi,
                       double g0, double g1, double *h, double *low,
                       double *high) noexcept nogil:
    cdef double a, b
    _low_pair(x, n, lo + 2, h, &a, &b)
    low[0] = _lerp(a, b, g0)
    _high_pair(x, n, n - hi, h, &a, &b)
    high[0] = _lerp(a, b, g1)


def percentile_pair(const double[::1] x, Py_ssize_t lo, Py_ssize_t hi, double g0, double g1):
    """(low, high): the linear-method percentiles of ``x`` whose virtual indices are
    ``lo + g0`` and ``hi + g1`` (0 <= lo, hi <= n - 2)."""
    cdef Py_ssize_t n = x.shape[0]
    cdef double low, high
    if lo < 0 or hi < lo or hi > n - 2:
        raise ValueError("ranks out of range")
    cdef double *h = <double *> malloc(n * sizeof(double))
    if h == NULL:
        raise MemoryError()
    with nogil:
        _pair(&x[0], n, lo, hi, g0, g1, h, &low, &high)
    free(h)
    return low, high


def rectangle_best(const double[::1] u, const double[::1] v, const double[::1] c,
                   const double[::1] s, Py_ssize_t lo, Py_ssize_t hi, double g0, double g1):
    """The first index ``j`` minimising the product of the spreads (high - low percentile)
    of ``c[j] u + s[j] v`` and ``-s[j] u + c[j] v``."""
    cdef Py_ssize_t n = u.shape[0], m = c.shape[0], i, j, best = 0
    cdef double cj, sj, la, ha, lb, hb, area, best_area = 0
    if v.shape[0] != n or s.shape[0] != m or m < 1:
        raise ValueError("shapes differ")
    if lo < 0 or hi < lo or hi > n - 2:
        raise ValueError("ranks out of range")
    cdef double *buf = <double *> malloc(3 * n * sizeof(double))
    if buf == NULL:
        raise MemoryError()
    cdef double *a = buf
    cdef double *b = buf + n
    cdef double *h = buf + 2 * n
    with nogil:
        for j in range(m):
            cj = c[j]
            sj = s[j]
            for i in range(n):
                a[i] = cj * u[i] + sj * v[i]
                b[i] = (-sj) * u[i] + cj * v[i]
            _pair(a, n, lo, hi, g0, g1, h, &la, &ha)
            _pair(b, n, lo, hi, g0, g1, h, &lb, &hb)
            area = (ha - la) * (hb - lb)
            if j == 0 or area < best_area:
                best_area = area
                best = j
    free(buf)
    return best
