"""A cylinder refitted on the full wall it belongs to, when its inliers hold only an arc.

The inlier thresholds of the extraction are the sensor's range noise (3.5 σ: about 3 mm at
0.25 m for a RealSense). A real pipe is not a perfect circle: the recorded 180 mm lab pipe
(`sewer_pipe_180mm`) is oval, semi-axes 89.9 and 83.4 mm, so its walls stray 3-5 mm either side
of the best circle, more than that threshold. RANSAC then keeps the densest arc (the far wall,
114° of the section, r = 0.0935 m), and the near walls, up to 17 mm inside that arc's circle,
are left unlabelled: a local optimum that regathering in bands of 3-8 mm does not leave
(0.0934-0.0922 m).

The pipe's section, not the sensor, sets the scale of that deviation, so the wall is
regathered in a band relative to the radius (`FULL_WALL_BAND`, or the arc's own residual
scale when that is larger: noise, not shape, then decides, and the fit is already the best
one; at most `FULL_WALL_MAX_BAND_M` unless the noise is larger): candidate points within
`FULL_WALL_WINDOW` radii of the surface and the arc's extent along the axis are projected on
the plane normal to the axis, circles through three of them are scored by the points in that
band (RANSAC in 2-D, the sanity check of the scenes' manifests), and the best circle is
refined by the geometric least-squares cylinder fit (`cylinder.refine`, soft L1) regathered
in the band. The refit stands for the wall when it holds `FULL_WALL_GAIN` times the points
the arc's circle holds in the same band and goes further round the axis
(`FULL_WALL_MORE_SECTORS`: clutter beside an arc shifts its circle without widening it; the
180 mm pipe's wall widens from about 20 to 24 of 36 sectors). Departure from Algorithm 1,
which reports the RANSAC model.
"""

from __future__ import annotations

import numpy as np

from . import cylinder as cylinder_fit

#: Band of the full-wall fit, as a fraction of the radius (an oval section of semi-axes
#: a > b strays about (a - b) / 2 from its best circle: 3.3 mm = 4 % of r for the 180 mm pipe).
FULL_WALL_BAND = 0.08
#: ... at most this wide, m: a tunnel (r = 1.8 m) is not searched 14 cm either side.
FULL_WALL_MAX_BAND_M = 0.02
#: Candidate points lie within this many radii of the arc's surface.
FULL_WALL_WINDOW = 0.35
#: The full-wall fit must hold this many times the points the arc's circle holds in its band.
FULL_WALL_GAIN = 1.05
#: ... and cover at least this many more of `SECTORS` sectors round the axis (10° each).
FULL_WALL_MORE_SECTORS, SECTORS = 2, 36
#: Circle hypotheses, points scored per hypothesis, and regathering rounds.
HYPOTHESES, SCORED, ROUNDS = 400, 4000, 4


def radial_offsets(params: dict, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distance (N,) of each of ``points`` from the axis of the cylinder ``params``, and its
    coordinate (N,) along the axis, m."""
    axis = np.asarray(params["axis"], dtype=np.float64)
    d = np.asarray(points, dtype=np.float64) - params["axis_point"]
    t = d @ axis
    return np.linalg.norm(d - np.outer(t, axis), axis=1), t


def circles_through(p1: np.ndarray, p2: np.ndarray, p3: np.ndarray):
    """Centres (K, 2) and radii (K,) of the circles through the (K, 2) point triples
    (inf or nan for collinear triples)."""
    ax, ay = p1.T
    bx, by = p2.T
    cx, cy = p3.T
    a2, b2, c2 = ax**2 + ay**2, bx**2 + by**2, cx**2 + cy**2
    with np.errstate(divide="ignore", invalid="ignore"):
        den = 2.0 * (ax * (by - cy) + bx * (cy - ay) + cx * (ay - by))
        ux = (a2 * (by - cy) + b2 * (cy - ay) + c2 * (ay - by)) / den
        uy = (a2 * (cx - bx) + b2 * (ax - cx) + c2 * (bx - ax)) / den
    return np.c_[ux, uy], np.hypot(ax - ux, ay - uy)


def refit_full_wall(
    own: np.ndarray, candidates: np.ndarray, params: dict, *, seed: int = 0
) -> dict | None:
    """The cylinder of the full wall that the arc ``params``, fitted to the (N, 3) points
    ``own``, belongs to, or None when no such fit holds `FULL_WALL_GAIN` times the arc's
    points (see the module).

    ``candidates`` (M, 3) are the other points that may be wall (the unlabelled ones); only
    those within `FULL_WALL_WINDOW` radii of the arc's surface and its extent along the axis
    are looked at. The axis direction is kept for the circle search and refined after.
    """
    r0 = float(params["radius"])
    rho_own, t_own = radial_offsets(params, own)
    rho_c, t_c = radial_offsets(params, candidates)
    near = (np.abs(rho_c - r0) <= FULL_WALL_WINDOW * r0) & (t_c >= t_own.min())
    near &= t_c <= t_own.max()
    pts = np.concatenate([own, candidates[near]])
    mad = float(np.median(np.abs(rho_own - r0)))
    band_rel = max(FULL_WALL_BAND, 3.0 * 1.4826 * mad / r0)

    band_m = min(band_rel * r0, max(FULL_WALL_MAX_BAND_M, 3.0 * 1.4826 * mad))

    def held(p: dict) -> np.ndarray:
        return np.abs(radial_offsets(p, pts)[0] - p["radius"]) <= band_m

    arc = held(params)  # the arc's circle's points in the band, kept for the final checks
    before = int(arc.sum())
    u, v = cylinder_fit.orthonormal(np.asarray(params["axis"], dtype=np.float64))
    d = pts - params["axis_point"]
    xy = np.c_[d @ u, d @ v]
    rng = np.random.default_rng(seed)
    sub = xy[rng.choice(len(xy), min(SCORED, len(xy)), replace=False)]
    triple = rng.integers(len(sub), size=(HYPOTHESES, 3))
    centre, radius = circles_through(sub[triple[:, 0]], sub[triple[:, 1]], sub[triple[:, 2]])
    ok = np.isfinite(radius) & (radius > 0.5 * r0) & (radius < 2.0 * r0)
    if not ok.any():
        return None
    centre, radius = centre[ok], radius[ok]
    score = np.zeros(len(radius), dtype=np.int64)
    for k in range(0, len(radius), 50):  # 50 circles at a time: (50, SCORED) distances
        dx = sub[None, :, 0] - centre[k : k + 50, 0:1]
        dy = sub[None, :, 1] - centre[k : k + 50, 1:2]
        score[k : k + 50] = _in_band(dx, dy, radius[k : k + 50, None], band_m).sum(axis=1)
    best = int(np.argmax(score))
    fit = {
        "axis": np.asarray(params["axis"], dtype=np.float64),
        "axis_point": params["axis_point"] + centre[best, 0] * u + centre[best, 1] * v,
        "radius": float(radius[best]),
    }
    for _ in range(ROUNDS):
        inl = held(fit)
        if inl.sum() < 50:
            return None
        fit = cylinder_fit.refine(pts[inl], np.zeros((int(inl.sum()), 3)), fit, max_points=20000)
    inl = held(fit)
    if inl.sum() < FULL_WALL_GAIN * before:
        return None
    # a fuller wall goes further round: clutter beside an arc only shifts its circle
    if _sectors(fit, pts[inl]) < _sectors(params, pts[arc]) + FULL_WALL_MORE_SECTORS:
        return None
    return fit


def _in_band(dx: np.ndarray, dy: np.ndarray, radius: np.ndarray, band_m: float) -> np.ndarray:
    """``|hypot(dx, dy) - radius| <= band_m``, with ``hypot`` (libm's, 8x slower than a square
    root here) evaluated only where ``sqrt(dx² + dy²)`` puts the point within 1e-12 of the
    band's edge relative to the radii: both are within a few ulp of the true distance, so
    elsewhere they decide alike and the test is the same, to the bit, as on ``hypot``
    everywhere."""
    off = dx * dx
    tmp = dy * dy
    off += tmp
    np.sqrt(off, out=off)
    off -= radius
    np.abs(off, out=off)
    np.subtract(off, band_m, out=tmp)
    np.abs(tmp, out=tmp)
    edge = tmp <= 2e-12 * (float(np.max(radius)) + band_m)  # near the edge, dist ~ r ± band
    if edge.any():
        exact = np.broadcast_to(radius, off.shape)[edge]
        off[edge] = np.abs(np.hypot(dx[edge], dy[edge]) - exact)
    return off <= band_m


def _sectors(params: dict, points: np.ndarray) -> int:
    """How many of `SECTORS` equal sectors round the axis of ``params`` hold a fair share of
    ``points`` (a fifth of an even spread, at least 3)."""
    u, v = cylinder_fit.orthonormal(np.asarray(params["axis"], dtype=np.float64))
    d = points - params["axis_point"]
    angle = np.arctan2(d @ v, d @ u)
    count = np.histogram(angle, bins=SECTORS, range=(-np.pi, np.pi))[0]
    return int((count >= max(3.0, 0.2 * len(points) / SECTORS)).sum())
