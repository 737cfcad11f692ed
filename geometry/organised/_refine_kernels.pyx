# cython: language_level=3, boundscheck=False, wraparound=False, cdivision=True, initializedcheck=False
"""The per-pixel test of `refine.assign_pixels` for one plane, compiled (issue 14).

After numpy's point-to-plane distances of a plane's candidate pixels, the same IEEE double
steps as the numpy code it replaces, in one pass and without its eight temporaries: the
distance as a fraction of the pixel's ``eps``, kept when within the best so far, dropped when
the pixel normal is beyond the pixel's tolerance (NaN normals pass, as in numpy), and the
label and best fraction written (CAPE [1]_ Sec. III-D's pixel-wise refinement).

References
----------
.. [1] P. F. Proença, Y. Gao, IROS 2018 (see :mod:`.cells`).
"""

from libc.math cimport fabs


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
