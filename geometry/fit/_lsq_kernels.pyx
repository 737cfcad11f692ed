# cython: language_level=3, boundscheck=False, wraparound=False, cdivision=True, initializedcheck=False
"""The element-wise chains of the small least-squares refits, one loop each (compiled; issue 14).

`afford.geometry.fit._lsq.solve` and the residuals and Jacobians of `cylinder.refine` and
`sphere.refine` run thousands of times a cloud over at most ~1500 residuals, where each numpy
call costs more in overhead than in arithmetic. Each function here is one such chain of numpy
element-wise operations written as one loop: the same IEEE operations (+, −, ×, ÷, √, the
maximum) on the same values in the same order, so the same bits (built with
``-ffp-contract=off``: no fused multiply-adds). What numpy computes with a platform-dependent
kernel stays in numpy and comes in as an argument: the matrix products (OpenBLAS), the row
dot products of ``np.einsum`` (its SIMD summation order) and ``t ** -1.5`` (SVML's ``pow`` on
AVX-512 builds). The numpy each replaces is quoted in its docstring; the tests compare the two
to the bit.
"""

from libc.math cimport sqrt


cdef inline double _maximum(double a, double b) noexcept nogil:
    """``np.maximum`` of a value and a constant that is not NaN: NaN stays NaN."""
    return a if (a >= b or a != a) else b


def soft_l1_rows(const double[::1] f, double scale, const double[::1] t, const double[::1] p,
                 double eps, double[::1] rho0, double[::1] f_row, double[::1] j_row):
    """The soft L1 loss of `_lsq._loss` from ``t = 1 + (f / scale) ** 2`` and
    ``p = t ** -1.5`` (numpy's): ``rho0`` = 2 (√t − 1), and the row factors ``f_row`` =
    rho1 / j and ``j_row`` = j with rho1 = 1 / √t, rho2 = −0.5 p, z = (f / scale)²,
    j = √max(rho1 + 2 rho2 z, eps)."""
    cdef Py_ssize_t i, n = f.shape[0]
    cdef double q, z, root, rho1, rho2, js
    with nogil:
        for i in range(n):
            q = f[i] / scale
            z = q * q
            root = sqrt(t[i])
            rho0[i] = 2.0 * (root - 1.0)
            rho1 = 1.0 / root
            rho2 = -0.5 * p[i]
            js = rho1 + 2.0 * rho2 * z
            js = sqrt(_maximum(js, eps))
            f_row[i] = rho1 / js
            j_row[i] = js


def cylinder_residuals(const double[::1] rowdot, const double[::1] along, double radius,
                       double[::1] out):
    """``np.sqrt(np.maximum(rowdot - along * along, 0.0)) - radius`` (`cylinder.refine`)."""
    cdef Py_ssize_t i, n = rowdot.shape[0]
    with nogil:
        for i in range(n):
            out[i] = sqrt(_maximum(rowdot[i] - along[i] * along[i], 0.0)) - radius


def cylinder_radial_units(const double[:, ::1] vec, const double[::1] along,
                          const double[::1] axis, double[:, ::1] e):
    """The unit radial directions of `cylinder.refine`'s Jacobian: ``radial = vec −
    np.outer(along, axis)``; ``e = radial / np.maximum(np.linalg.norm(radial, axis=1),
    1e-12)[:, None]`` (the norm: √((r0² + r1²) + r2²), numpy's order)."""
    cdef Py_ssize_t i, n = vec.shape[0]
    cdef double r0, r1, r2, length
    with nogil:
        for i in range(n):
            r0 = vec[i, 0] - along[i] * axis[0]
            r1 = vec[i, 1] - along[i] * axis[1]
            r2 = vec[i, 2] - along[i] * axis[2]
            length = _maximum(sqrt(r0 * r0 + r1 * r1 + r2 * r2), 1e-12)
            e[i, 0] = r0 / length
            e[i, 1] = r1 / length
            e[i, 2] = r2 / length


def cylinder_jacobian(const double[::1] along, const double[::1] eu, const double[::1] ev,
                      double norm, double[:, ::1] out):
    """`cylinder.refine`'s Jacobian (M, 5) from the radial units' components ``eu``, ``ev``:
    columns ``-along * eu / norm``, ``-along * ev / norm``, ``-eu``, ``-ev``, ``-1``."""
    cdef Py_ssize_t i, n = along.shape[0]
    with nogil:
        for i in range(n):
            out[i, 0] = -along[i] * eu[i] / norm
            out[i, 1] = -along[i] * ev[i] / norm
            out[i, 2] = -eu[i]
            out[i, 3] = -ev[i]
            out[i, 4] = -1.0


def row_lengths(const double[:, ::1] points, const double[::1] centre, double[:, ::1] vec,
                double[::1] length):
    """``vec = points - centre`` and ``np.linalg.norm(vec, axis=1)`` (√((v0² + v1²) + v2²),
    numpy's order) of (M, 3) ``points`` (`sphere.refine`)."""
    cdef Py_ssize_t i, n = points.shape[0]
    cdef double v0, v1, v2
    with nogil:
        for i in range(n):
            v0 = points[i, 0] - centre[0]
            v1 = points[i, 1] - centre[1]
            v2 = points[i, 2] - centre[2]
            vec[i, 0] = v0
            vec[i, 1] = v1
            vec[i, 2] = v2
            length[i] = sqrt(v0 * v0 + v1 * v1 + v2 * v2)


def sphere_jacobian(const double[:, ::1] vec, const double[::1] length, double[:, ::1] out):
    """`sphere.refine`'s Jacobian (M, 4): ``-vec / np.maximum(length, 1e-12)[:, None]``, then
    a column of −1."""
    cdef Py_ssize_t i, n = vec.shape[0]
    cdef double d
    with nogil:
        for i in range(n):
            d = _maximum(length[i], 1e-12)
            out[i, 0] = -vec[i, 0] / d
            out[i, 1] = -vec[i, 1] / d
            out[i, 2] = -vec[i, 2] / d
            out[i, 3] = -1.0
