# cython: language_level=3, boundscheck=False, wraparound=False, cdivision=True, initializedcheck=False
"""The flood fills of :mod:`.grow` on the 4-connected cell grid, compiled (issue 14).

The same depth-first fills, in the same order, with the same double arithmetic as the Python
loops they replace (CAPE [1]_ Sec. III-B's region growing; PEAC [2]_'s refit on the summed
moments, which stays in numpy and is called back each time a region doubles), so the labels
are identical; the Python loops cost ~0.15 s of a 640×480 frame.

References
----------
.. [1] P. F. Proença, Y. Gao, IROS 2018 (see :mod:`.cells`).
.. [2] C. Feng, Y. Taguchi, V. R. Kamat, ICRA 2014 (see :mod:`.cells`).
"""

from libc.math cimport fabs

import numpy as np


cdef inline int _neighbours(Py_ssize_t c, Py_ssize_t hc, Py_ssize_t wc,
                            Py_ssize_t *nb) noexcept nogil:
    """The 4-neighbours of cell ``c`` in ``nb``, in `grow._neighbours`' order (up, down, left,
    right); their number."""
    cdef Py_ssize_t i = c // wc, j = c - (c // wc) * wc
    cdef int k = 0
    if i > 0:
        nb[k] = c - wc
        k += 1
    if i < hc - 1:
        nb[k] = c + wc
        k += 1
    if j > 0:
        nb[k] = c - 1
        k += 1
    if j < wc - 1:
        nb[k] = c + 1
        k += 1
    return k


def grow_planes_fill(Py_ssize_t hc, Py_ssize_t wc, const long long[::1] order,
                     const unsigned char[::1] free, const double[:, ::1] normal,
                     const double[:, ::1] mean, const double[::1] eps, double cos_t, refit):
    """Region id per cell (int64, -1 for none) of `grow.grow_planes`' fill: seeds in ``order``,
    ``refit(members)`` -> (mean (3,), normal (3,)) each time a region's size reaches the next
    power of two."""
    cdef Py_ssize_t n = hc * wc
    label_arr = np.full(n, -1, dtype=np.int64)
    members_arr = np.empty(n, dtype=np.int64)
    stack_arr = np.empty(n, dtype=np.int64)
    cdef long long[::1] label = label_arr
    cdef long long[::1] members = members_arr
    cdef long long[::1] stack = stack_arr
    cdef Py_ssize_t nb[4]
    cdef Py_ssize_t s, seed, c, m, top, n_members, refit_at
    cdef int k, n_nb
    cdef long long region = 0
    cdef double nx, ny, nz, mx, my, mz
    for s in range(order.shape[0]):
        seed = order[s]
        if label[seed] >= 0:
            continue
        label[seed] = region
        members[0] = seed
        n_members = 1
        nx, ny, nz = normal[seed, 0], normal[seed, 1], normal[seed, 2]
        mx, my, mz = mean[seed, 0], mean[seed, 1], mean[seed, 2]
        refit_at = 2
        stack[0] = seed
        top = 1
        while top:
            top -= 1
            c = stack[top]
            n_nb = _neighbours(c, hc, wc, nb)
            for k in range(n_nb):
                m = nb[k]
                if not free[m] or label[m] >= 0:
                    continue
                if fabs(normal[m, 0] * nx + normal[m, 1] * ny + normal[m, 2] * nz) < cos_t:
                    continue
                if fabs((mean[m, 0] - mx) * nx + (mean[m, 1] - my) * ny
                        + (mean[m, 2] - mz) * nz) > eps[m]:
                    continue
                label[m] = region
                members[n_members] = m
                n_members += 1
                stack[top] = m
                top += 1
                if n_members >= refit_at:
                    refit_at *= 2
                    mu, nn = refit(members_arr[:n_members])
                    mx, my, mz = mu
                    nx, ny, nz = nn
        region += 1
    return label_arr


def grow_smooth_fill(Py_ssize_t hc, Py_ssize_t wc, const unsigned char[::1] free,
                     const double[:, ::1] normal, const double[:, ::1] mean,
                     const double[::1] eps, double cos_t):
    """Segment id per cell (int64, -1 for none) of `grow.grow_smooth`' fill: seeds in cell
    order, each neighbour tested against the cell it is reached from."""
    cdef Py_ssize_t n = hc * wc
    label_arr = np.full(n, -1, dtype=np.int64)
    stack_arr = np.empty(n, dtype=np.int64)
    cdef long long[::1] label = label_arr
    cdef long long[::1] stack = stack_arr
    cdef Py_ssize_t nb[4]
    cdef Py_ssize_t seed, c, m, top
    cdef int k, n_nb
    cdef long long region = 0
    cdef double gap
    for seed in range(n):
        if not free[seed] or label[seed] >= 0:
            continue
        label[seed] = region
        stack[0] = seed
        top = 1
        while top:
            top -= 1
            c = stack[top]
            n_nb = _neighbours(c, hc, wc, nb)
            for k in range(n_nb):
                m = nb[k]
                if not free[m] or label[m] >= 0:
                    continue
                if fabs(normal[m, 0] * normal[c, 0] + normal[m, 1] * normal[c, 1]
                        + normal[m, 2] * normal[c, 2]) < cos_t:
                    continue
                gap = ((mean[m, 0] - mean[c, 0]) * normal[c, 0]
                       + (mean[m, 1] - mean[c, 1]) * normal[c, 1]
                       + (mean[m, 2] - mean[c, 2]) * normal[c, 2])
                if fabs(gap) > eps[m] + eps[c]:
                    continue
                label[m] = region
                stack[top] = m
                top += 1
        region += 1
    return label_arr
