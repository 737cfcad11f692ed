# cython: language_level=3, boundscheck=False, wraparound=False, cdivision=True, initializedcheck=False
"""The per-pixel loops of :mod:`.refine`, compiled (issue 14): the pixel normals of
`refine.pixel_normals` and the test of `refine.assign_pixels` for one plane.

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
