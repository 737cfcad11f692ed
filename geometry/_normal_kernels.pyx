# cython: language_level=3, boundscheck=False, wraparound=False, cdivision=True, initializedcheck=False
"""Covariance normals of hybrid neighbourhoods, as open3d computes them (compiled; issue 14).

What ``open3d.geometry.PointCloud.estimate_normals(KDTreeSearchParamHybrid(radius, max_nn))``
computes (open3d 0.18-0.20), without importing open3d (~0.3 s of a fresh process):

- each point's neighbourhood is its ``max_nn`` nearest points (itself included) closer than
  ``radius``, found in a KD-tree built and searched as nanoflann's (the library open3d's
  ``KDTreeFlann`` wraps; Blanco & Rai, https://github.com/jlblancoc/nanoflann): leaves of at
  most 15 points, each node cut at the middle of its box along its widest spread (clamped to
  the points' range) by nanoflann's two-pass partition, the nearer child searched first.
  Equal distances are common on a voxel cloud of an organised frame, and which of them make
  the ``max_nn`` and in what order they are summed depends on that tree, so it is nanoflann's
  and not a cell grid;
- the covariance is open3d's ``ComputeCovariance`` (nine cumulants summed over the
  neighbours nearest first, divided by their number, products of the means subtracted);
- the normal is the eigenvector of its smallest eigenvalue by open3d's closed form
  (``FastEigen3x3``, after D. Eberly, "A Robust Eigensolver for 3 × 3 Symmetric Matrices",
  Geometric Tools, 2014) in the same order of operations. Fewer than 3 neighbours, or a zero
  covariance, give (0, 0, 1), as in open3d; signs are left as the solver returns them.

Notices of both libraries: THIRD_PARTY_NOTICES.md.

Built with ``-ffp-contract=off`` (no fused multiply-adds), the normals are open3d's to the bit
(tests/geometry/test_normal_kernels.py). The search runs on ``n_threads`` threads (OpenMP),
as open3d's does; each point's normal does not depend on the split.
"""

from cython.parallel cimport parallel, prange, threadid
from libc.math cimport INFINITY, acos, cos, fabs, sqrt
from libc.stdlib cimport free, malloc


cdef inline void _cross(double a0, double a1, double a2, double b0, double b1, double b2,
                        double *c) noexcept nogil:
    c[0] = a1 * b2 - a2 * b1
    c[1] = a2 * b0 - a0 * b2
    c[2] = a0 * b1 - a1 * b0


cdef void _eigenvector0(const double *A, double eval0, double *out) noexcept nogil:
    """open3d's ``ComputeEigenvector0``: the eigenvector of the simple eigenvalue ``eval0`` as
    the largest cross product of two rows of ``A - eval0 I``."""
    cdef double r0xr1[3]
    cdef double r0xr2[3]
    cdef double r1xr2[3]
    cdef double d0, d1, d2, dmax, s
    cdef int imax = 0
    _cross(A[0] - eval0, A[1], A[2], A[1], A[4] - eval0, A[5], r0xr1)
    _cross(A[0] - eval0, A[1], A[2], A[2], A[5], A[8] - eval0, r0xr2)
    _cross(A[1], A[4] - eval0, A[5], A[2], A[5], A[8] - eval0, r1xr2)
    d0 = r0xr1[0] * r0xr1[0] + r0xr1[1] * r0xr1[1] + r0xr1[2] * r0xr1[2]
    d1 = r0xr2[0] * r0xr2[0] + r0xr2[1] * r0xr2[1] + r0xr2[2] * r0xr2[2]
    d2 = r1xr2[0] * r1xr2[0] + r1xr2[1] * r1xr2[1] + r1xr2[2] * r1xr2[2]
    dmax = d0
    if d1 > dmax:
        dmax = d1
        imax = 1
    if d2 > dmax:
        imax = 2
    if imax == 0:
        s = sqrt(d0)
        out[0] = r0xr1[0] / s
        out[1] = r0xr1[1] / s
        out[2] = r0xr1[2] / s
    elif imax == 1:
        s = sqrt(d1)
        out[0] = r0xr2[0] / s
        out[1] = r0xr2[1] / s
        out[2] = r0xr2[2] / s
    else:
        s = sqrt(d2)
        out[0] = r1xr2[0] / s
        out[1] = r1xr2[1] / s
        out[2] = r1xr2[2] / s


cdef void _eigenvector1(const double *A, const double *e0, double eval1,
                        double *out) noexcept nogil:
    """open3d's ``ComputeEigenvector1``: the eigenvector of ``eval1`` orthogonal to ``e0``,
    from the 2×2 problem in the plane orthogonal to ``e0``."""
    cdef double U[3]
    cdef double V[3]
    cdef double AU[3]
    cdef double AV[3]
    cdef double inv_length, m00, m01, m11, absM00, absM11
    cdef int i
    if fabs(e0[0]) > fabs(e0[1]):
        inv_length = 1 / sqrt(e0[0] * e0[0] + e0[2] * e0[2])
        U[0] = -e0[2] * inv_length
        U[1] = 0
        U[2] = e0[0] * inv_length
    else:
        inv_length = 1 / sqrt(e0[1] * e0[1] + e0[2] * e0[2])
        U[0] = 0
        U[1] = e0[2] * inv_length
        U[2] = -e0[1] * inv_length
    _cross(e0[0], e0[1], e0[2], U[0], U[1], U[2], V)
    AU[0] = A[0] * U[0] + A[1] * U[1] + A[2] * U[2]
    AU[1] = A[1] * U[0] + A[4] * U[1] + A[5] * U[2]
    AU[2] = A[2] * U[0] + A[5] * U[1] + A[8] * U[2]
    AV[0] = A[0] * V[0] + A[1] * V[1] + A[2] * V[2]
    AV[1] = A[1] * V[0] + A[4] * V[1] + A[5] * V[2]
    AV[2] = A[2] * V[0] + A[5] * V[1] + A[8] * V[2]
    m00 = U[0] * AU[0] + U[1] * AU[1] + U[2] * AU[2] - eval1
    m01 = U[0] * AV[0] + U[1] * AV[1] + U[2] * AV[2]
    m11 = V[0] * AV[0] + V[1] * AV[1] + V[2] * AV[2] - eval1
    absM00 = fabs(m00)
    absM11 = fabs(m11)
    if absM00 >= absM11:
        if _unit_pair(&m00, &m01):
            for i in range(3):
                out[i] = m01 * U[i] - m00 * V[i]
            return
    elif _unit_pair(&m11, &m01):
        for i in range(3):
            out[i] = m11 * U[i] - m01 * V[i]
        return
    for i in range(3):
        out[i] = U[i]


cdef inline bint _unit_pair(double *p, double *m01) noexcept nogil:
    """The 2×2 step of ``ComputeEigenvector1``: (``p``, ``m01``) scaled in place to a unit
    pair, dividing by the larger of the two as open3d does; False when both are 0."""
    cdef double ap = fabs(p[0]), am = fabs(m01[0])
    if (ap if ap >= am else am) <= 0:
        return False
    if ap >= am:
        m01[0] /= p[0]
        p[0] = 1 / sqrt(1 + m01[0] * m01[0])
        m01[0] *= p[0]
    else:
        p[0] /= m01[0]
        m01[0] = 1 / sqrt(1 + p[0] * p[0])
        p[0] *= m01[0]
    return True


cdef void _smallest_eigenvector(double *A, double *out) noexcept nogil:
    """open3d's ``FastEigen3x3`` of the symmetric 3×3 ``A`` (row-major, scaled in place by its
    largest entry): the unit eigenvector of the smallest eigenvalue, (0, 0, 0) for A = 0."""
    cdef double max_coeff = A[0], norm, q, b00, b11, b22, p, c00, c01, c02, det, half_det
    cdef double angle, beta0, beta1, beta2, ev0, ev1, ev2, first, other
    cdef double two_thirds_pi = 2.09439510239319549
    cdef double e_a[3]
    cdef double e_b[3]
    cdef int i
    for i in range(1, 9):
        if A[i] > max_coeff:
            max_coeff = A[i]
    if max_coeff == 0:
        out[0] = 0
        out[1] = 0
        out[2] = 0
        return
    for i in range(9):
        A[i] = A[i] / max_coeff
    norm = A[1] * A[1] + A[2] * A[2] + A[5] * A[5]
    if norm > 0:
        q = (A[0] + A[4] + A[8]) / 3
        b00 = A[0] - q
        b11 = A[4] - q
        b22 = A[8] - q
        p = sqrt((b00 * b00 + b11 * b11 + b22 * b22 + norm * 2) / 6)
        c00 = b11 * b22 - A[5] * A[5]
        c01 = A[1] * b22 - A[5] * A[2]
        c02 = A[1] * A[5] - b11 * A[2]
        det = (b00 * c00 - A[1] * c01 + A[2] * c02) / (p * p * p)
        half_det = det * 0.5
        if half_det < -1.0:
            half_det = -1.0
        if half_det > 1.0:
            half_det = 1.0
        angle = acos(half_det) / <double> 3
        beta2 = cos(angle) * 2
        beta0 = cos(angle + two_thirds_pi) * 2
        beta1 = -(beta0 + beta2)
        ev0 = q + p * beta0
        ev1 = q + p * beta1
        ev2 = q + p * beta2
        # half_det >= 0: the largest eigenvalue ev2 is the best separated, its vector first;
        # else the smallest, ev0
        first, other = (ev2, ev0) if half_det >= 0 else (ev0, ev2)
        _eigenvector0(A, first, e_a)
        if first < other and first < ev1:
            out[0] = e_a[0]
            out[1] = e_a[1]
            out[2] = e_a[2]
            return
        _eigenvector1(A, e_a, ev1, e_b)  # evec1
        if ev1 < ev0 and ev1 < ev2:
            out[0] = e_b[0]
            out[1] = e_b[1]
            out[2] = e_b[2]
            return
        if half_det >= 0:
            _cross(e_b[0], e_b[1], e_b[2], e_a[0], e_a[1], e_a[2], out)  # evec1 × evec2
        else:
            _cross(e_a[0], e_a[1], e_a[2], e_b[0], e_b[1], e_b[2], out)  # evec0 × evec1
    else:
        out[0] = 0
        out[1] = 0
        out[2] = 0
        if A[0] < A[4] and A[0] < A[8]:
            out[0] = 1
        elif A[4] < A[0] and A[4] < A[8]:
            out[1] = 1
        else:
            out[2] = 1



cdef struct Tree:
    const double *pts      # (N, 3) row-major
    Py_ssize_t *vacc       # nanoflann's vAcc_: the point of each slot, leaves contiguous
    Py_ssize_t *child1     # per node; -1 for a leaf
    Py_ssize_t *child2
    Py_ssize_t *left       # a leaf's slots left..right-1
    Py_ssize_t *right
    int *divfeat
    double *divlow
    double *divhigh
    Py_ssize_t n_nodes
    Py_ssize_t leaf_max


cdef inline bint _before(double x, double cutval, bint strict) noexcept nogil:
    """Whether a coordinate ``x`` belongs before the cut: below it (``strict``) or not above."""
    return x < cutval if strict else x <= cutval


cdef inline bint _after(double x, double cutval, bint strict) noexcept nogil:
    """Whether ``x`` belongs after the cut: not below it (``strict``) or above."""
    return x >= cutval if strict else x > cutval


cdef Py_ssize_t _partition(Tree *t, Py_ssize_t *v, Py_ssize_t left, Py_ssize_t count,
                           int cutfeat, double cutval, bint strict) noexcept nogil:
    """One pass of nanoflann's ``planeSplit`` over slots ``v[left..count-1]``: the points
    before the cut swapped to the front, as its loop swaps them; returns the first slot after."""
    cdef Py_ssize_t right = count - 1, tmp
    while True:
        while left <= right and _before(t.pts[3 * v[left] + cutfeat], cutval, strict):
            left += 1
        while right and left <= right and _after(t.pts[3 * v[right] + cutfeat], cutval, strict):
            right -= 1
        if left > right or not right:
            break
        tmp = v[left]
        v[left] = v[right]
        v[right] = tmp
        left += 1
        right -= 1
    return left


cdef void _plane_split(Tree *t, Py_ssize_t ind, Py_ssize_t count, int cutfeat, double cutval,
                       Py_ssize_t *lim1, Py_ssize_t *lim2) noexcept nogil:
    """nanoflann's ``planeSplit``: slots ``ind..ind+count-1`` reordered into the points below
    ``cutval`` along ``cutfeat`` (``lim1`` of them), those equal, and those above (from
    ``lim2``), by the same swaps (its second pass starts where the first stopped)."""
    cdef Py_ssize_t *v = t.vacc + ind
    lim1[0] = _partition(t, v, 0, count, cutfeat, cutval, True)
    lim2[0] = _partition(t, v, lim1[0], count, cutfeat, cutval, False)


cdef Py_ssize_t _divide(Tree *t, Py_ssize_t left, Py_ssize_t right, double *bbox) noexcept nogil:
    """nanoflann's ``divideTree`` of slots ``left..right-1`` whose box is ``bbox`` (low, high
    per axis; set to the box of the points below on return): the new node's index."""
    cdef Py_ssize_t node = t.n_nodes, k, count, lim1, lim2, idx
    cdef int i, cutfeat
    cdef double max_span, span, max_spread, spread, lo, hi, v, min_elem, max_elem
    cdef double split_val, cutval
    cdef double lbox[6]
    cdef double rbox[6]
    cdef double EPS = 0.00001
    t.n_nodes += 1
    if right - left <= t.leaf_max:
        t.child1[node] = -1
        t.child2[node] = -1
        t.left[node] = left
        t.right[node] = right
        for i in range(3):
            bbox[2 * i] = t.pts[3 * t.vacc[left] + i]
            bbox[2 * i + 1] = t.pts[3 * t.vacc[left] + i]
        for k in range(left + 1, right):
            for i in range(3):
                v = t.pts[3 * t.vacc[k] + i]
                if bbox[2 * i] > v:
                    bbox[2 * i] = v
                if bbox[2 * i + 1] < v:
                    bbox[2 * i + 1] = v
        return node
    count = right - left
    # middleSplit_
    max_span = bbox[1] - bbox[0]
    for i in range(1, 3):
        span = bbox[2 * i + 1] - bbox[2 * i]
        if span > max_span:
            max_span = span
    max_spread = -1
    cutfeat = 0
    min_elem = 0
    max_elem = 0
    for i in range(3):
        span = bbox[2 * i + 1] - bbox[2 * i]
        if span > (1 - EPS) * max_span:
            lo = t.pts[3 * t.vacc[left] + i]
            hi = lo
            for k in range(left + 1, right):
                v = t.pts[3 * t.vacc[k] + i]
                if v < lo:
                    lo = v
                if v > hi:
                    hi = v
            spread = hi - lo
            if spread > max_spread:
                cutfeat = i
                max_spread = spread
                min_elem = lo
                max_elem = hi
    split_val = (bbox[2 * cutfeat] + bbox[2 * cutfeat + 1]) / 2
    if split_val < min_elem:
        cutval = min_elem
    elif split_val > max_elem:
        cutval = max_elem
    else:
        cutval = split_val
    _plane_split(t, left, count, cutfeat, cutval, &lim1, &lim2)
    if lim1 > count / 2:
        idx = lim1
    elif lim2 < count / 2:
        idx = lim2
    else:
        idx = count / 2
    t.divfeat[node] = cutfeat
    for i in range(6):
        lbox[i] = bbox[i]
        rbox[i] = bbox[i]
    lbox[2 * cutfeat + 1] = cutval
    t.child1[node] = _divide(t, left, left + idx, lbox)
    rbox[2 * cutfeat] = cutval
    t.child2[node] = _divide(t, left + idx, right, rbox)
    t.divlow[node] = lbox[2 * cutfeat + 1]
    t.divhigh[node] = rbox[2 * cutfeat]
    for i in range(3):
        bbox[2 * i] = lbox[2 * i] if lbox[2 * i] < rbox[2 * i] else rbox[2 * i]
        bbox[2 * i + 1] = lbox[2 * i + 1] if lbox[2 * i + 1] > rbox[2 * i + 1] else rbox[2 * i + 1]
    return node


cdef inline void _add(double d, Py_ssize_t j, double *dists, Py_ssize_t *idx, Py_ssize_t *count,
                      Py_ssize_t cap) noexcept nogil:
    """nanoflann's ``KNNResultSet::addPoint``: sorted by distance, a tie after the ones held."""
    cdef Py_ssize_t i = count[0]
    while i > 0:
        if dists[i - 1] > d:
            if i < cap:
                dists[i] = dists[i - 1]
                idx[i] = idx[i - 1]
        else:
            break
        i -= 1
    if i < cap:
        dists[i] = d
        idx[i] = j
    if count[0] < cap:
        count[0] += 1


cdef void _search(const Tree *t, Py_ssize_t node, const double *q, double mindist,
                  double *box_d, double *dists, Py_ssize_t *idx, Py_ssize_t *count,
                  Py_ssize_t cap) noexcept nogil:
    """nanoflann's ``searchLevel`` for a KNN result set (exact: eps 0)."""
    cdef Py_ssize_t i, j
    cdef double worst, d, diff, diff1, diff2, cut_dist, dst
    cdef Py_ssize_t best, other
    cdef int f
    if t.child1[node] < 0:
        worst = dists[cap - 1]
        for i in range(t.left[node], t.right[node]):
            j = t.vacc[i]
            diff = q[0] - t.pts[3 * j]
            d = 0.0
            d = d + diff * diff
            diff = q[1] - t.pts[3 * j + 1]
            d = d + diff * diff
            diff = q[2] - t.pts[3 * j + 2]
            d = d + diff * diff
            if d < worst:
                _add(d, j, dists, idx, count, cap)
        return
    f = t.divfeat[node]
    diff1 = q[f] - t.divlow[node]
    diff2 = q[f] - t.divhigh[node]
    if diff1 + diff2 < 0:
        best = t.child1[node]
        other = t.child2[node]
        cut_dist = (q[f] - t.divhigh[node]) * (q[f] - t.divhigh[node])
    else:
        best = t.child2[node]
        other = t.child1[node]
        cut_dist = (q[f] - t.divlow[node]) * (q[f] - t.divlow[node])
    _search(t, best, q, mindist, box_d, dists, idx, count, cap)
    dst = box_d[f]
    mindist = mindist + cut_dist - dst
    box_d[f] = cut_dist
    if mindist * <float> 1.0 <= dists[cap - 1]:
        _search(t, other, q, mindist, box_d, dists, idx, count, cap)
    box_d[f] = dst



cdef void _normal_of(const Tree *t, Py_ssize_t q, double r2, Py_ssize_t max_nn,
                     double *dists, Py_ssize_t *idx, double[:, ::1] out) noexcept nogil:
    """The normal of point ``q`` into ``out[q]``: open3d's ``SearchHybrid`` (the ``max_nn``
    nearest, then those closer than the radius), ``ComputeCovariance`` and ``FastEigen3x3``."""
    cdef Py_ssize_t m = 0, s, j, k
    cdef double n
    cdef double cum[9]
    cdef double A[9]
    cdef double v[3]
    cdef double box_d[3]
    cdef const double *p = t.pts + 3 * q
    cdef const double *pj
    for s in range(max_nn):
        dists[s] = INFINITY
    box_d[0] = 0
    box_d[1] = 0
    box_d[2] = 0
    _search(t, 0, p, 0.0, box_d, dists, idx, &m, max_nn)
    k = 0
    while k < m and dists[k] < r2:
        k += 1
    if k < 3:
        out[q, 0] = 0
        out[q, 1] = 0
        out[q, 2] = 1
        return
    for s in range(9):
        cum[s] = 0
    for s in range(k):
        pj = t.pts + 3 * idx[s]
        cum[0] += pj[0]
        cum[1] += pj[1]
        cum[2] += pj[2]
        cum[3] += pj[0] * pj[0]
        cum[4] += pj[0] * pj[1]
        cum[5] += pj[0] * pj[2]
        cum[6] += pj[1] * pj[1]
        cum[7] += pj[1] * pj[2]
        cum[8] += pj[2] * pj[2]
    n = <double> k
    for s in range(9):
        cum[s] = cum[s] / n
    A[0] = cum[3] - cum[0] * cum[0]
    A[4] = cum[6] - cum[1] * cum[1]
    A[8] = cum[8] - cum[2] * cum[2]
    A[1] = cum[4] - cum[0] * cum[1]
    A[3] = A[1]
    A[2] = cum[5] - cum[0] * cum[2]
    A[6] = A[2]
    A[5] = cum[7] - cum[1] * cum[2]
    A[7] = A[5]
    _smallest_eigenvector(A, v)
    if sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) == 0.0:
        v[0] = 0
        v[1] = 0
        v[2] = 1
    out[q, 0] = v[0]
    out[q, 1] = v[1]
    out[q, 2] = v[2]


def hybrid_normals(const double[:, ::1] points, double radius, Py_ssize_t max_nn,
                   double[:, ::1] out, int n_threads=1):
    """The unoriented normal of every point of ``points`` (N, 3) into ``out`` (N, 3), from its
    ``max_nn`` nearest points closer than ``radius`` (m), on ``n_threads`` threads."""
    cdef Py_ssize_t n = points.shape[0], q, i, tid
    cdef double r2 = radius * radius
    cdef double bbox[6]
    cdef Tree t
    if max_nn < 1 or n_threads < 1:
        raise ValueError(f"max_nn and n_threads must be >= 1, got {max_nn}, {n_threads}")
    if out.shape[0] != n or out.shape[1] != 3 or points.shape[1] != 3:
        raise ValueError("hybrid_normals: points and out must both be (N, 3)")
    if n == 0:
        return
    t.pts = &points[0, 0]
    t.leaf_max = 15
    t.n_nodes = 0
    t.vacc = <Py_ssize_t *> malloc(n * sizeof(Py_ssize_t))
    t.child1 = <Py_ssize_t *> malloc(2 * n * sizeof(Py_ssize_t))
    t.child2 = <Py_ssize_t *> malloc(2 * n * sizeof(Py_ssize_t))
    t.left = <Py_ssize_t *> malloc(2 * n * sizeof(Py_ssize_t))
    t.right = <Py_ssize_t *> malloc(2 * n * sizeof(Py_ssize_t))
    t.divfeat = <int *> malloc(2 * n * sizeof(int))
    t.divlow = <double *> malloc(2 * n * sizeof(double))
    t.divhigh = <double *> malloc(2 * n * sizeof(double))
    cdef double *dists = <double *> malloc(n_threads * max_nn * sizeof(double))
    cdef Py_ssize_t *idx = <Py_ssize_t *> malloc(n_threads * max_nn * sizeof(Py_ssize_t))
    try:
        if (t.vacc == NULL or t.child1 == NULL or t.child2 == NULL or t.left == NULL
                or t.right == NULL or t.divfeat == NULL or t.divlow == NULL
                or t.divhigh == NULL or dists == NULL or idx == NULL):
            raise MemoryError()
        with nogil:
            for i in range(n):
                t.vacc[i] = i
            for i in range(3):  # computeBoundingBox
                bbox[2 * i] = points[0, i]
                bbox[2 * i + 1] = points[0, i]
            for q in range(1, n):
                for i in range(3):
                    if points[q, i] < bbox[2 * i]:
                        bbox[2 * i] = points[q, i]
                    if points[q, i] > bbox[2 * i + 1]:
                        bbox[2 * i + 1] = points[q, i]
            _divide(&t, 0, n, bbox)
            with parallel(num_threads=n_threads):
                tid = threadid()
                for q in prange(n, schedule="static"):
                    _normal_of(&t, q, r2, max_nn, dists + tid * max_nn, idx + tid * max_nn, out)
    finally:
        free(t.vacc)
        free(t.child1)
        free(t.child2)
        free(t.left)
        free(t.right)
        free(t.divfeat)
        free(t.divlow)
        free(t.divhigh)
        free(dists)
        free(idx)
