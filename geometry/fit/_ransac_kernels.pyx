# cython: language_level=3, boundscheck=False, wraparound=False, cdivision=True, initializedcheck=False
"""MSAC scoring of a batch of shape hypotheses in one fused loop (compiled; issue 14).

For each hypothesis k and point m: the point-to-surface distance d and the |cos| between the
point's normal and the surface normal there, the inlier test d ≤ ε_m and |cos| ≥ cos_min_m,
and the MSAC gain 1 − (d/ε_m)² of an inlier (Torr & Zisserman 2000), summed per hypothesis.

It replaces, in `afford.geometry.fit.ransac.scores_by_block`, the numpy path that formed
(K, block) arrays of distances and cosines with the shapes' `residuals` (matrix products of
expanded terms such as |p − c|² = |p|² − 2 p·c + |c|²) and then `ransac.msac` on them: about ten
passes over K × M temporaries. Here every (k, m) pair is computed once, in registers, from the
direct formulas (v = p − c, its component along the axis removed for a cylinder), which are
at least as accurate. Distances and cosines agree with the numpy ones to rounding (≤ 1e-12 m
on clouds within 10 m); scores differ only in the order of the summation (sequential here,
pairwise in numpy): relative differences of ~1e-15 (tests/geometry/fit/test_ransac_kernels.py).
"""

from libc.math cimport fabs, sqrt


cdef inline bint _gain(double d, double c, double e, double cmin, double *g) noexcept nogil:
    """Inlier test and MSAC gain, the arithmetic of ransac.msac: (d/ε)², then 1 − it."""
    cdef double r
    if d <= e and c >= cmin:
        r = d / e
        r = r * r
        g[0] = 1.0 - r
        return 1
    g[0] = 0.0
    return 0


def plane_scores(const double[:, ::1] normal, const double[::1] offset,
                 const double[:, ::1] points, const double[:, ::1] normals,
                 const double[::1] eps, const double[::1] cos_min,
                 double[::1] scores, unsigned char[:, ::1] inliers=None):
    """Planes n·x + offset = 0: d = |n·p + offset|, |cos| = |n·n_m|. Writes ``scores`` (K,)
    and, if given, ``inliers`` (K, M) as 0/1."""
    cdef Py_ssize_t k, m, K = normal.shape[0], M = points.shape[0]
    cdef double nx, ny, nz, off, d, c, g, total
    cdef bint keep = inliers is not None, inl
    with nogil:
        for k in range(K):
            nx = normal[k, 0]; ny = normal[k, 1]; nz = normal[k, 2]; off = offset[k]
            total = 0.0
            for m in range(M):
                d = fabs(points[m, 0] * nx + points[m, 1] * ny + points[m, 2] * nz + off)
                c = fabs(normals[m, 0] * nx + normals[m, 1] * ny + normals[m, 2] * nz)
                inl = _gain(d, c, eps[m], cos_min[m], &g)
                total = total + g
                if keep:
                    inliers[k, m] = inl
            scores[k] = total


def cylinder_scores(const double[:, ::1] axis, const double[:, ::1] axis_point,
                    const double[::1] radius,
                    const double[:, ::1] points, const double[:, ::1] normals,
                    const double[::1] eps, const double[::1] cos_min,
                    double[::1] scores, unsigned char[:, ::1] inliers=None):
    """Cylinders (unit axis a through c, radius r): with v = p − c and the radial part
    u = v − (v·a) a, d = ||u| − r| and |cos| = |u·n_m| / max(|u|, 1e-12)."""
    cdef Py_ssize_t k, m, K = axis.shape[0], M = points.shape[0]
    cdef double ax, ay, az, cx, cy, cz, r, vx, vy, vz, t, ux, uy, uz, rho, d, c, g, total
    cdef bint keep = inliers is not None, inl
    with nogil:
        for k in range(K):
            ax = axis[k, 0]; ay = axis[k, 1]; az = axis[k, 2]
            cx = axis_point[k, 0]; cy = axis_point[k, 1]; cz = axis_point[k, 2]
            r = radius[k]
            total = 0.0
            for m in range(M):
                vx = points[m, 0] - cx; vy = points[m, 1] - cy; vz = points[m, 2] - cz
                t = vx * ax + vy * ay + vz * az
                ux = vx - t * ax; uy = vy - t * ay; uz = vz - t * az
                rho = sqrt(ux * ux + uy * uy + uz * uz)
                d = fabs(rho - r)
                c = fabs(ux * normals[m, 0] + uy * normals[m, 1] + uz * normals[m, 2])
                c = c / (rho if rho > 1e-12 else 1e-12)
                inl = _gain(d, c, eps[m], cos_min[m], &g)
                total = total + g
                if keep:
                    inliers[k, m] = inl
            scores[k] = total


def sphere_scores(const double[:, ::1] center, const double[::1] radius,
                  const double[:, ::1] points, const double[:, ::1] normals,
                  const double[::1] eps, const double[::1] cos_min,
                  double[::1] scores, unsigned char[:, ::1] inliers=None):
    """Spheres (centre c, radius r): with v = p − c, d = ||v| − r| and
    |cos| = |v·n_m| / max(|v|, 1e-12)."""
    cdef Py_ssize_t k, m, K = center.shape[0], M = points.shape[0]
    cdef double cx, cy, cz, r, vx, vy, vz, rho, d, c, g, total
    cdef bint keep = inliers is not None, inl
    with nogil:
        for k in range(K):
            cx = center[k, 0]; cy = center[k, 1]; cz = center[k, 2]
            r = radius[k]
            total = 0.0
            for m in range(M):
                vx = points[m, 0] - cx; vy = points[m, 1] - cy; vz = points[m, 2] - cz
                rho = sqrt(vx * vx + vy * vy + vz * vz)
                d = fabs(rho - r)
                c = fabs(vx * normals[m, 0] + vy * normals[m, 1] + vz * normals[m, 2])
                c = c / (rho if rho > 1e-12 else 1e-12)
                inl = _gain(d, c, eps[m], cos_min[m], &g)
                total = total + g
                if keep:
                    inliers[k, m] = inl
            scores[k] = total
