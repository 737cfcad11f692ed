# cython: language_level=3, boundscheck=False, wraparound=False, cdivision=True, initializedcheck=False
"""The per-pixel loops of :mod:`.refine`, compiled (issue 14): the pixel normals of
`refine.pixel_normals`, the candidate pixels of a primitive and the test of
`refine.assign_pixels` for one plane.

After numpy's point-to-plane distances of a plane's candidate pixels, the same IEEE double
steps as the numpy code it replaces, in one pass and without its eight temporaries: the
distance as a fraction of the pixel's ``eps``, kept when within the best so far, dropped when
the pixel normal is beyond the pixel's tolerance (NaN normals pass, as in numpy), and the
label and best fraction written (CAPE [1]_ Sec. III-D's pixel-wise refinement).

References
----------
.. [1] P. F. Proença, Y. Gao, IROS 2018 (see :mod:`.cells`).
"""

from libc.math cimport fabs, sqrt

import numpy as np


def take_plane_pixels(const long long[::1] pix, const double[::1] dist, const double[::1] eps_m,
                      double[::1] best, long long[::1] label, long long k,
                      const double[:, ::1] normals, const double[::1] normal,
                      const double[::1] cos_min, bint with_normals):
    """In place on ``best`` and ``label`` (H·W,): pixel ``pix[i]`` at distance ``dist[i]`` from
    plane ``k`` (unit ``normal``) joins it when ``dist[i] / eps_m[pix[i]]`` is at most its
    ``best`` and, ``with_normals``, ``|normals[pix[i]] · normal|`` is not below its
    ``cos_min``."""
    cdef Py_ssize_t i, p
    cdef double d, c
    cdef double n0 = normal[0], n1 = normal[1], n2 = normal[2]
    with nogil:
        for i in range(pix.shape[0]):
            p = pix[i]
            d = dist[i] / eps_m[p]
            if not (d <= best[p]):
                continue
            if with_normals:
                c = fabs(normals[p, 0] * n0 + normals[p, 1] * n1 + normals[p, 2] * n2)
                if c < cos_min[p]:
                    continue
            best[p] = d
            label[p] = k


def normals_from_neighbours(const double[:, ::1] points, Py_ssize_t h, Py_ssize_t w,
                            const long long[::1] at, const long long[::1] pick,
                            const long long[::1] steps, double[:, ::1] out):
    """`refine.pixel_normals`' loop, in place on ``out`` (H·W, 3): at pixel ``at[i]`` the
    cross product of the central differences ``steps[pick[i]]`` pixels along the row and the
    column, over its norm (numpy's ``(x² + y²) + z²``); untouched where ``pick[i]`` is past the
    steps or the neighbours leave the image."""
    cdef Py_ssize_t q, r, s, i, j, n_steps = steps.shape[0]
    cdef double u0, u1, u2, v0, v1, v2, c0, c1, c2, norm
    with nogil:
        for q in range(at.shape[0]):
            if pick[q] >= n_steps:
                continue
            s = steps[pick[q]]
            r = at[q]
            i = r // w
            j = r - i * w
            if i < s or i >= h - s or j < s or j >= w - s:
                continue
            u0 = points[r + s, 0] - points[r - s, 0]
            u1 = points[r + s, 1] - points[r - s, 1]
            u2 = points[r + s, 2] - points[r - s, 2]
            v0 = points[r + s * w, 0] - points[r - s * w, 0]
            v1 = points[r + s * w, 1] - points[r - s * w, 1]
            v2 = points[r + s * w, 2] - points[r - s * w, 2]
            c0 = u1 * v2 - u2 * v1
            c1 = u2 * v0 - u0 * v2
            c2 = u0 * v1 - u1 * v0
            norm = sqrt((c0 * c0 + c1 * c1) + c2 * c2)
            out[r, 0] = c0 / norm
            out[r, 1] = c1 / norm
            out[r, 2] = c2 / norm


def candidate_pixels(const unsigned char[::1] cell_mask, Py_ssize_t hc, Py_ssize_t wc,
                     Py_ssize_t reach, const long long[:, ::1] cell_pixels,
                     const unsigned char[::1] valid):
    """The valid pixels (int64, cell by cell, each cell's in ``cell_pixels`` order) of the
    cells of the (hc, wc) grid within ``reach`` cells (a (2·reach+1)² square) of one in
    ``cell_mask``: numpy's ``cell_pixels[dilate_cells(cell_mask)].ravel()`` of the valid ones."""
    cdef Py_ssize_t n_cells = hc * wc, k = cell_pixels.shape[1]
    grown_arr = np.zeros(n_cells, dtype=np.uint8)
    cdef unsigned char[::1] grown = grown_arr
    cdef Py_ssize_t i, j, a, b, c, q, p, n = 0, n_grown = 0
    with nogil:
        for i in range(hc):
            for j in range(wc):
                if not cell_mask[i * wc + j]:
                    continue
                for a in range(max(i - reach, 0), min(i + reach + 1, hc)):
                    for b in range(max(j - reach, 0), min(j + reach + 1, wc)):
                        grown[a * wc + b] = 1
        for c in range(n_cells):
            n_grown += grown[c]
    out_arr = np.empty(n_grown * k, dtype=np.int64)
    cdef long long[::1] out = out_arr
    with nogil:
        for c in range(n_cells):
            if not grown[c]:
                continue
            for q in range(k):
                p = cell_pixels[c, q]
                if valid[p]:
                    out[n] = p
                    n += 1
    return out_arr[:n]


def members_order(const long long[::1] label, Py_ssize_t n, Py_ssize_t[::1] order,
                  Py_ssize_t[::1] bounds):
    """Counting sort of the entries of ``label`` equal to 0..n-1: ``order[bounds[k]:
    bounds[k + 1]]`` the increasing indices of the entries equal to k (``bounds`` (n + 1,),
    ``order`` at least as long as those entries); others (negative, n or more) are left out.
    The stable argsort of `refine.members_of` did the same in O(N log N) (a radix sort)."""
    cdef Py_ssize_t i, k, total = 0, m = label.shape[0]
    cdef long long v
    if bounds.shape[0] != n + 1:
        raise ValueError("bounds must hold n + 1 entries")
    with nogil:
        for k in range(n + 1):
            bounds[k] = 0
        for i in range(m):
            v = label[i]
            if 0 <= v < n:
                bounds[v + 1] += 1
        for k in range(n):
            bounds[k + 1] += bounds[k]
    if bounds[n] > order.shape[0]:
        raise ValueError("order is too short")
    cdef Py_ssize_t[::1] at = np.array(bounds[:n], dtype=np.intp) if n else np.zeros(1, np.intp)
    with nogil:
        for i in range(m):
            v = label[i]
            if 0 <= v < n:
                order[at[v]] = i
                at[v] += 1
