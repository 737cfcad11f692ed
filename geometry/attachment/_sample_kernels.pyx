# cython: language_level=3, boundscheck=False, wraparound=False, cdivision=True, initializedcheck=False
"""The plane pass of :func:`afford.geometry.attachment.samples._on_own_surface`, compiled
(issue 14).

After numpy's sample-to-plane products ``q @ normals.T`` (BLAS, kept: a C dot product is not
guaranteed the same bits), the same IEEE double steps as the numpy code it replaces, in one
pass over the (samples, planes) matrix without its temporaries: a sample lies on another
plane when ``|product + offset| <= near``, the plane is not its own and the sample lies in
that plane's (padded) box of samples; such samples are marked. The numpy code walked the
planes one column at a time over the whole matrix; a mark does not depend on the order.
"""


def mark_on_other_plane(const double[:, ::1] dot, const double[::1] offset, double near,
                        const long long[::1] own, const long long[::1] plane,
                        const double[:, ::1] lo, const double[:, ::1] hi,
                        const double[:, ::1] q, unsigned char[::1] onto):
    """Set ``onto[s] = 1`` for each sample ``s`` (row of ``dot``, (S, P)) and some plane
    ``j`` (column) with ``|dot[s, j] + offset[j]| <= near``, ``own[s] != plane[j]`` and
    ``lo[j] <= q[s] <= hi[j]`` on all three axes; ``onto`` is left as it is elsewhere."""
    cdef Py_ssize_t n = dot.shape[0], m = dot.shape[1], s, j
    cdef double d
    if (offset.shape[0] != m or plane.shape[0] != m or lo.shape[0] != m or hi.shape[0] != m
            or own.shape[0] != n or q.shape[0] != n or onto.shape[0] != n):
        raise ValueError("shapes differ")
    with nogil:
        for s in range(n):
            if onto[s]:
                continue
            for j in range(m):
                d = dot[s, j] + offset[j]
                if d < 0:
                    d = -d
                if not d <= near or own[s] == plane[j]:
                    continue
                if (lo[j, 0] <= q[s, 0] <= hi[j, 0] and lo[j, 1] <= q[s, 1] <= hi[j, 1]
                        and lo[j, 2] <= q[s, 2] <= hi[j, 2]):
                    onto[s] = 1
                    break
