# cython: language_level=3, boundscheck=False, wraparound=False, cdivision=True, initializedcheck=False
"""Percentile spreads of projected points (compiled; issue 14).

The two order statistics either side of a low and a high percentile of a row, found by heap
selection (a max-heap of the k smallest, a min-heap of the k largest; Knuth, TAOCP vol. 3,
5.2.3) over every 8th value and then the whole row, instead of a partition of the row, and
interpolated as numpy's linear method does: the same values, to the last bit, as
``np.percentile(x, percent)`` (`afford.geometry.properties._percentiles`).
`rectangle_best` runs the tightest-rectangle search of `afford.geometry.properties.
_rectangle_axis` over its candidate angles without materialising the (angles, points)
projections, each angle's heaps started from where the points they held at the angle before
now project (few values then enter them). Built with ``-ffp-contract=off`` (pyproject) so that ``c*u + s*v`` rounds as
numpy's two products and one sum.
"""

from libc.math cimport INFINITY
from libc.stdlib cimport free, malloc


cdef inline void _sift_max(double *h, Py_ssize_t *ix, Py_ssize_t k,
                           Py_ssize_t i) noexcept nogil:
    """Restore the max-heap ``h[0..k-1]`` below ``i``, moving each value's point index
    ``ix`` along (NULL: no indices)."""
    cdef Py_ssize_t c, xi = ix[i] if ix != NULL else 0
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
        if ix != NULL:
            ix[i] = ix[c]
        i = c
    h[i] = x
    if ix != NULL:
        ix[i] = xi


cdef inline void _sift_min(double *h, Py_ssize_t *ix, Py_ssize_t k,
                           Py_ssize_t i) noexcept nogil:
    """Restore the min-heap ``h[0..k-1]`` below ``i``, moving each value's point index
    ``ix`` along (NULL: no indices)."""
    cdef Py_ssize_t c, xi = ix[i] if ix != NULL else 0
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
        if ix != NULL:
            ix[i] = ix[c]
        i = c
    h[i] = x
    if ix != NULL:
        ix[i] = xi


cdef inline void _scan(const double *x, Py_ssize_t n, Py_ssize_t step, double *hl,
                       Py_ssize_t kl, double *hh, Py_ssize_t kh) noexcept nogil:
    """Keep in the max-heap ``hl`` the kl smallest, in the min-heap ``hh`` the kh largest of
    its own values and every ``step``-th of ``x``."""
    cdef Py_ssize_t i = 0
    cdef double xi
    while i < n:
        xi = x[i]
        if xi < hl[0]:
            hl[0] = xi
            _sift_max(hl, NULL, kl, 0)
        if xi > hh[0]:
            hh[0] = xi
            _sift_min(hh, NULL, kh, 0)
        i += step


cdef inline void _fill(double *h, Py_ssize_t k, double value) noexcept nogil:
    cdef Py_ssize_t i
    for i in range(k):
        h[i] = value


cdef void _order_pairs(const double *x, Py_ssize_t n, Py_ssize_t lo, Py_ssize_t hi,
                       double *hl, double *hh, double *r) noexcept nogil:
    """``r[0..3]``: the values of rank lo, lo+1, hi, hi+1 (ascending, 0-based) of
    ``x[0..n-1]``; 0 <= lo <= hi <= n-2.

    Heap selection of the lo+2 smallest and n-hi largest. The heaps are first run over every
    8th value (when those hold enough): their tops are then bounds at or beyond the ranks
    sought, and the pass over all values, from heaps holding only copies of the bounds,
    rarely inserts (the values found are the same: enough values lie at or beyond a bound)."""
    cdef Py_ssize_t kl = lo + 2, kh = n - hi
    cdef Py_ssize_t step = 8 if n >= 8 * (kl if kl > kh else kh) else 1
    _fill(hl, kl, INFINITY)
    _fill(hh, kh, -INFINITY)
    if step > 1:
        _scan(x, n, step, hl, kl, hh, kh)
        _fill(hl, kl, hl[0])
        _fill(hh, kh, hh[0])
    _scan(x, n, 1, hl, kl, hh, kh)
    r[1] = hl[0]
    r[0] = hl[1] if kl == 2 or hl[1] > hl[2] else hl[2]
    r[2] = hh[0]
    r[3] = hh[1] if kh == 2 or hh[1] < hh[2] else hh[2]


cdef inline double _lerp(double a, double b, double t) noexcept nogil:
    """numpy's ``_lerp``: ``a + (b - a) t``, from ``b`` for ``t >= 0.5``."""
    cdef double diff = b - a
    if t >= 0.5:
        return b - diff * (1 - t)
    return a + diff * t


cdef inline void _pair(const double *x, Py_ssize_t n, Py_ssize_t lo, Py_ssize_t hi,
                       double g0, double g1, double *h, double *low,
                       double *high) noexcept nogil:
    """The linear-method percentiles at virtual indices lo + g0, hi + g1; ``h`` holds 2n."""
    cdef double r[4]
    _order_pairs(x, n, lo, hi, h, h + n, r)
    low[0] = _lerp(r[0], r[1], g0)
    high[0] = _lerp(r[2], r[3], g1)


def percentile_pair(const double[::1] x, Py_ssize_t lo, Py_ssize_t hi, double g0, double g1):
    """(low, high): the linear-method percentiles of ``x`` whose virtual indices are
    ``lo + g0`` and ``hi + g1`` (0 <= lo, hi <= n - 2)."""
    cdef Py_ssize_t n = x.shape[0]
    cdef double low, high
    if lo < 0 or hi < lo or hi > n - 2:
        raise ValueError("ranks out of range")
    cdef double *h = <double *> malloc(2 * n * sizeof(double))
    if h == NULL:
        raise MemoryError()
    with nogil:
        _pair(&x[0], n, lo, hi, g0, g1, h, &low, &high)
    free(h)
    return low, high


cdef struct _Tails:
    # the max-heap of the kl smallest and the min-heap of the kh largest values of one
    # projection, each value with its point (-1 for a copy of a bound)
    double *lo
    Py_ssize_t *lo_ix
    double *hi
    Py_ssize_t *hi_ix


cdef inline void _take(_Tails *t, Py_ssize_t kl, Py_ssize_t kh, double x,
                       Py_ssize_t i) noexcept nogil:
    if x < t.lo[0]:
        t.lo[0] = x
        t.lo_ix[0] = i
        _sift_max(t.lo, t.lo_ix, kl, 0)
    if x > t.hi[0]:
        t.hi[0] = x
        t.hi_ix[0] = i
        _sift_min(t.hi, t.hi_ix, kh, 0)


cdef inline void _fill_i(double *h, Py_ssize_t *ix, Py_ssize_t k, double value) noexcept nogil:
    cdef Py_ssize_t i
    for i in range(k):
        h[i] = value
        ix[i] = -1


cdef inline bint _known(const Py_ssize_t *ix, Py_ssize_t k) noexcept nogil:
    cdef Py_ssize_t i
    for i in range(k):
        if ix[i] < 0:
            return False
    return True


def rectangle_best(const double[::1] u, const double[::1] v, const double[::1] c,
                   const double[::1] s, Py_ssize_t lo, Py_ssize_t hi, double g0, double g1):
    """The first index ``j`` minimising the product of the spreads (high - low percentile)
    of ``c[j] u + s[j] v`` and ``-s[j] u + c[j] v``.

    For each angle the four heaps of `_order_pairs` (the kl smallest, the kh largest of each
    projection) start full of a bound and take, in one pass over the points, each value beyond
    it. The bound is where the points the heap held at the angle before now project (their
    extreme: as many points lie at or within it as the heap holds), a bound that the next
    angle's order statistic is close to, so that few values enter the heap; at the first angle,
    or when a heap ended with a bound's copy in it, the heap's top over every 8th point, as
    `_order_pairs` takes it. A heap's values do not depend on the bound it starts from nor on
    the order the values come in (the kl smallest of all): the same spreads to the last bit."""
    cdef Py_ssize_t n = u.shape[0], m = c.shape[0], i, j, t, best = 0
    cdef Py_ssize_t kl, kh
    cdef double cj, sj, la, ha, lb, hb, area, best_area = 0, x, y, bla, bha, blb, bhb
    if v.shape[0] != n or s.shape[0] != m or m < 1:
        raise ValueError("shapes differ")
    if lo < 0 or hi < lo or hi > n - 2:
        raise ValueError("ranks out of range")
    kl = lo + 2
    kh = n - hi
    cdef Py_ssize_t k = kl if kl > kh else kh
    cdef double *vals = <double *> malloc(4 * k * sizeof(double))
    cdef Py_ssize_t *idx = <Py_ssize_t *> malloc(4 * k * sizeof(Py_ssize_t))
    if vals == NULL or idx == NULL:
        free(vals)
        free(idx)
        raise MemoryError()
    cdef _Tails ta, tb
    ta.lo, ta.hi, tb.lo, tb.hi = vals, vals + k, vals + 2 * k, vals + 3 * k
    ta.lo_ix, ta.hi_ix, tb.lo_ix, tb.hi_ix = idx, idx + k, idx + 2 * k, idx + 3 * k
    cdef bint strided = n >= 8 * k
    with nogil:
        _fill_i(ta.lo, ta.lo_ix, kl, INFINITY)  # no points held yet: strided bounds
        _fill_i(ta.hi, ta.hi_ix, kh, -INFINITY)
        _fill_i(tb.lo, tb.lo_ix, kl, INFINITY)
        _fill_i(tb.hi, tb.hi_ix, kh, -INFINITY)
        for j in range(m):
            cj = c[j]
            sj = s[j]
            if strided and not (_known(ta.lo_ix, kl) and _known(ta.hi_ix, kh)
                                and _known(tb.lo_ix, kl) and _known(tb.hi_ix, kh)):
                _fill_i(ta.lo, ta.lo_ix, kl, INFINITY)
                _fill_i(ta.hi, ta.hi_ix, kh, -INFINITY)
                _fill_i(tb.lo, tb.lo_ix, kl, INFINITY)
                _fill_i(tb.hi, tb.hi_ix, kh, -INFINITY)
                i = 0
                while i < n:
                    _take(&ta, kl, kh, cj * u[i] + sj * v[i], i)
                    _take(&tb, kl, kh, (-sj) * u[i] + cj * v[i], i)
                    i += 8
                bla, bha, blb, bhb = ta.lo[0], ta.hi[0], tb.lo[0], tb.hi[0]
            elif strided:  # where the points held at the angle before project now
                bla, bha, blb, bhb = -INFINITY, INFINITY, -INFINITY, INFINITY
                for t in range(kl):
                    i = ta.lo_ix[t]
                    x = cj * u[i] + sj * v[i]
                    bla = x if x > bla else bla
                    i = tb.lo_ix[t]
                    y = (-sj) * u[i] + cj * v[i]
                    blb = y if y > blb else blb
                for t in range(kh):
                    i = ta.hi_ix[t]
                    x = cj * u[i] + sj * v[i]
                    bha = x if x < bha else bha
                    i = tb.hi_ix[t]
                    y = (-sj) * u[i] + cj * v[i]
                    bhb = y if y < bhb else bhb
            else:  # short rows: from nothing, as `_order_pairs` without its strided pass
                bla, bha, blb, bhb = INFINITY, -INFINITY, INFINITY, -INFINITY
            _fill_i(ta.lo, ta.lo_ix, kl, bla)
            _fill_i(ta.hi, ta.hi_ix, kh, bha)
            _fill_i(tb.lo, tb.lo_ix, kl, blb)
            _fill_i(tb.hi, tb.hi_ix, kh, bhb)
            for i in range(n):
                _take(&ta, kl, kh, cj * u[i] + sj * v[i], i)
                _take(&tb, kl, kh, (-sj) * u[i] + cj * v[i], i)
            _extract(ta.lo, kl, ta.hi, kh, g0, g1, &la, &ha)
            _extract(tb.lo, kl, tb.hi, kh, g0, g1, &lb, &hb)
            area = (ha - la) * (hb - lb)
            if j == 0 or area < best_area:
                best_area = area
                best = j
    free(vals)
    free(idx)
    return best


cdef inline void _extract(const double *hl, Py_ssize_t kl, const double *hh, Py_ssize_t kh,
                          double g0, double g1, double *low, double *high) noexcept nogil:
    """The two percentiles from heaps filled as `_order_pairs` fills them."""
    cdef double r0, r1, r2, r3
    r1 = hl[0]
    r0 = hl[1] if kl == 2 or hl[1] > hl[2] else hl[2]
    r2 = hh[0]
    r3 = hh[1] if kh == 2 or hh[1] < hh[2] else hh[2]
    low[0] = _lerp(r0, r1, g0)
    high[0] = _lerp(r2, r3, g1)
