"""Primitive extraction: Algorithm 1 (primitiveExtraction) of Kaiser et al., Humanoids 2015.

For each segment ``s`` of the segmentation S, with ``O = s``: while τmin < |O|, fit a plane, a
cylinder and a sphere by RANSAC, keep the model with the best score, split its inliers by
Euclidean clustering, add each cluster of at least τmin points as a primitive, remove the
inliers from O, repeat. τmax bounds the points one RANSAC iteration scores (larger O are scored
on a random τmax-point subset and the winners re-scored on all of O), so every RANSAC call runs
on τmin < |O| ≤ τmax points, as in the paper's loop condition.

Robustness measures, each from a measured failure (``../shared/notes/perception-lessons.md``):

- normals by radius, scaled with depth, used in hypothesis generation and in the inlier test;
- distance and angle thresholds that grow with the sensor noise at each point's range;
- localised sampling with adaptive stopping, and a least-squares refit on the final inliers;
- a cylinder or sphere only wins over a plane when the plane cannot explain its inliers, and
  radii are bounded;
- the extraction runs on a voxel-downsampled cloud; afterwards *every* input point is assigned
  to the primitive it lies on (within its threshold), so labels refer to the input file;
- a second, fine pass on the raw points left over looks for thin cylinders (chair legs,
  handles, rails) that the voxel cloud cannot resolve.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.spatial import cKDTree

from .attachment import attachment
from .cluster import euclidean_clusters, grid_components
from .fit import cylinder as cylinder_fit
from .fit import plane as plane_fit
from .fit import ransac
from .noise import NOISE_MODELS, nearest_sensor_distance
from .normals import estimate_normals
from .primitives import Cylinder, Plane, Sphere
from .properties import build_primitive, floor_height
from .scene import Scene
from .steps import split_steps
from .voxel import voxel_downsample

Progress = Callable[[str, float], None]


@dataclass(frozen=True)
class ExtractParams:
    """Tuning parameters of :func:`extract_primitives` (SI units; counts in voxel points).

    Attributes
    ----------
    voxel_m : voxel size of the working cloud, m.
    tau_min : τmin, smallest primitive (and remaining point set) worth fitting, voxel points.
    tau_max : τmax, most points one RANSAC iteration scores; larger sets are subsampled.
    sensor : noise model name in :data:`afford.geometry.noise.NOISE_MODELS`.
    eps_sigmas : inlier distance threshold in noise standard deviations at the point's range.
    eps_min_m, eps_max_m : bounds of that threshold, m.
    normal_tol_deg, normal_tol_far_deg : normal tolerance near (≤ 1.5 m) and from 3.5 m range, deg.
    normal_radius_m : smallest normal-estimation radius, m (grows with range).
    cluster_tolerance_m : Euclidean clustering link length, m.
    radius_range_m : accepted cylinder radii, m (a tunnel is a cylinder too).
    sphere_radius_range_m : accepted sphere radii, m.
    plane_preference : a curved model loses to the plane when the plane explains this fraction
        of its score.
    flat_fraction : a curved model also loses when one plane found among its own inliers
        scores this fraction of it.
    min_plane_width_m : planar clusters narrower than this (m) are left to the thin pass.
    strip_width_m : planar clusters narrower than this (m) are re-tested as cylinders.
    merge_gap_m : pieces of one curved surface (same model) closer than this (m) are merged,
        bridging the occlusion shadows of thin objects in front of them.
    min_arc_deg : a curved model must be seen over at least this arc round its axis (cylinder)
        or centre (sphere), deg, or it is a plane within the noise.
    knn : neighbourhood size of localised sampling.
    max_primitives : hard cap on primitives per scene.
    thin_pass : run the fine pass for thin cylinders on left-over raw points.
    thin_voxel_m, thin_max_radius_m, thin_tau_min : the fine pass's voxel, largest radius and
        smallest primitive (fine voxel points).
    step_m : smallest step edge (m) that splits one plane fit into layers (a door proud of its
        carcass), see :func:`afford.geometry.steps.split_steps`.
    attachment : decide each primitive's ``free_standing`` from its contacts
        (:mod:`afford.geometry.attachment`); off, every primitive is free-standing.
    max_incidence_deg : plane fits seen at a median incidence beyond this (deg) are veils of
        flying pixels, not surfaces, and are dropped (only when the sensor positions are known).
    """

    voxel_m: float = 0.015
    tau_min: int = 150
    tau_max: int = 12000
    sensor: str = "kinect"
    eps_sigmas: float = 3.5
    eps_min_m: float = 0.006
    eps_max_m: float = 0.08
    normal_tol_deg: float = 25.0
    normal_tol_far_deg: float = 50.0
    normal_radius_m: float = 0.035
    cluster_tolerance_m: float = 0.05
    radius_range_m: tuple[float, float] = (0.01, 3.0)
    sphere_radius_range_m: tuple[float, float] = (0.01, 1.0)
    plane_preference: float = 0.8
    min_arc_deg: float = 75.0
    min_plane_width_m: float = 0.08
    strip_width_m: float = 0.3
    merge_gap_m: float = 0.25
    flat_fraction: float = 0.65
    knn: int = 24
    max_primitives: int = 300
    thin_pass: bool = True
    thin_voxel_m: float = 0.005
    thin_max_radius_m: float = 0.06
    thin_tau_min: int = 80
    step_m: float = 0.01
    max_incidence_deg: float = 85.0
    attachment: bool = True

    def __post_init__(self) -> None:
        if self.sensor not in NOISE_MODELS:
            raise ValueError(f"sensor: unknown {self.sensor!r}; choose from {sorted(NOISE_MODELS)}")
        for name in (
            "voxel_m",
            "eps_min_m",
            "eps_max_m",
            "normal_radius_m",
            "cluster_tolerance_m",
            "thin_voxel_m",
            "thin_max_radius_m",
        ):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")
        if not 3 <= self.tau_min < self.tau_max:
            raise ValueError(f"need 3 <= tau_min < tau_max, got {self.tau_min}, {self.tau_max}")
        lo, hi = self.radius_range_m
        if not 0 < lo < hi:
            raise ValueError(
                f"radius_range_m must satisfy 0 < min < max, got {self.radius_range_m}"
            )


@dataclass(frozen=True)
class Extraction:
    """Result of :func:`extract_primitives`.

    ``labels`` has one entry per input point (``scene.points``), the primitive id or -1;
    ``segments`` likewise the segment id (or None when no segmentation was given or computed).
    """

    primitives: tuple[Plane | Cylinder | Sphere, ...]
    labels: np.ndarray
    segments: np.ndarray | None
    timings_s: dict[str, float]
    params: ExtractParams
    stats: dict[str, object] = field(default_factory=dict)


@dataclass(eq=False)
class _Found:
    shape: str
    params: dict
    raw: np.ndarray  # indices into the valid raw points
    voxels: np.ndarray | None  # indices into the voxel cloud (coarse pass)
    segment: int
    seed: int
    step: int = -1  # layers split off one plane at a step edge share this id and stay apart


def _thresholds(z, params: ExtractParams, *, floor_m: float = 0.0):
    sigma = NOISE_MODELS[params.sensor].sigma(z)
    eps = np.clip(params.eps_sigmas * sigma, max(params.eps_min_m, floor_m), params.eps_max_m)
    t = np.clip((z - 1.5) / 2.0, 0.0, 1.0)
    tol = np.deg2rad(
        params.normal_tol_deg + t * (params.normal_tol_far_deg - params.normal_tol_deg)
    )
    return eps, np.cos(tol)


def _normal_radius(z, params: ExtractParams):
    """Normal-estimation radius per point: wide enough to span several quantisation steps."""
    q = NOISE_MODELS[params.sensor].quant_per_m * z**2
    r = np.clip(4.0 * q, max(params.normal_radius_m, 2.5 * params.voxel_m), 0.15)
    levels = np.array([0.035, 0.06, 0.1, 0.15])  # few levels: one normal pass each
    return levels[np.minimum(np.searchsorted(levels, r), len(levels) - 1)].clip(min=r.min())


#: Range (m) assumed for every point when the sensor positions are unknown.
UNKNOWN_RANGE_M = 1.5


def _ranges(points, cams):
    """Distance of each point to the nearest sensor, m; ``cams=None`` (unknown) gives
    UNKNOWN_RANGE_M everywhere, so thresholds stay at a mid-range noise level."""
    if cams is None:
        return np.full(len(points), UNKNOWN_RANGE_M)
    return nearest_sensor_distance(points, cams)


def _at_most(idx: np.ndarray, k: int, rng: np.random.Generator) -> np.ndarray:
    """``idx`` itself when it has at most ``k`` entries, else ``k`` of them drawn at random."""
    return idx if len(idx) <= k else rng.choice(idx, k, replace=False)


def _seed_for(seed: int, *keys: int) -> int:
    return int(np.random.SeedSequence([seed, *(k % 2**32 for k in keys)]).generate_state(1)[0])


def _split(points: np.ndarray, tolerance_m: float, min_points: int) -> np.ndarray:
    """Algorithm 1's Euclidean split of a model's inliers: exact below 20 000 points, on a grid
    of half the tolerance above (joins points up to 0.87 tolerance further; 5x faster)."""
    if len(points) <= 20000:
        return euclidean_clusters(points, tolerance_m=tolerance_m, min_points=min_points)
    return grid_components(points, cell_m=0.5 * tolerance_m, min_points=min_points)


def _plane_width(points: np.ndarray, normal: np.ndarray) -> float:
    """Width of a planar cluster across its minor in-plane axis (±2σ), m."""
    q = points[:: max(1, len(points) // 5000)]
    q = q - q.mean(axis=0)
    q -= np.outer(q @ normal, normal)
    sv = np.linalg.svd(q, compute_uv=False)
    return float(4.0 * sv[1] / np.sqrt(max(len(q), 1)))


def _curved_strip(sel, p, n_of, e, c, *, params: ExtractParams, radius_range, rng):
    """A cylinder that explains a narrow planar cluster ``sel`` and the surface around it.

    Returns ``(params, inliers)`` with inliers indexing ``p`` (the strip's connected piece of
    the cylinder's inliers), or None. The strip alone looks flat by construction, so the
    cylinder is judged on all its inliers: it must reach round the axis (arc test), hold more
    points than the strip, and not be explained by one plane at a third of the threshold.
    """
    sub = _at_most(sel, 4000, rng)
    nrm = n_of["cylinder"]
    fit = ransac.best_fit(
        "cylinder",
        p[sub],
        nrm[sub],
        e[sub],
        c[sub],
        sub=np.arange(len(sub)),
        tree=cKDTree(p[sub]),
        knn=_knn("cylinder", params),
        rng=rng,
        radius_range=radius_range,
        max_batches=10,
    )
    if fit is None or fit.params["radius"] > 0.5 * params.strip_width_m:
        return None
    mask, _ = ransac.score_single("cylinder", fit.params, p, nrm, e, c)
    mask[sel] = True
    idx = np.flatnonzero(mask)
    pieces = euclidean_clusters(p[idx], tolerance_m=params.cluster_tolerance_m)
    in_strip = np.isin(idx, sel)
    piece = np.bincount(pieces[in_strip & (pieces >= 0)]).argmax()
    idx = idx[pieces == piece]
    if len(idx) < 1.05 * len(sel):
        return None
    full = np.zeros(len(p), dtype=bool)
    full[idx] = True
    _, score = ransac.score_single("cylinder", fit.params, p[idx], nrm[idx], e[idx], c[idx])
    whole = ransac.ShapeFit("cylinder", fit.params, full, score, len(idx))
    if _arc_deg(whole, p, params.cluster_tolerance_m) < params.min_arc_deg:
        return None
    if (
        _flat_explains(whole, p, n_of, e, c, params.flat_fraction, params=params, rng=rng)
        is not None
    ):
        return None
    return fit.params, idx


def _radii(shape: str, radius_range, params: ExtractParams) -> tuple[float, float]:
    """Accepted radii of ``shape``: the pass's cylinder range, narrowed for spheres."""
    if shape != "sphere":
        return radius_range
    lo, hi = params.sphere_radius_range_m
    return (max(lo, radius_range[0]), min(hi, radius_range[1]))


def _knn(shape: str, params: ExtractParams) -> int:
    """Sampling neighbourhood: curved shapes need their two samples further apart, or the
    axis (the cross product of two noisy, nearly parallel normals) is noise."""
    return params.knn if shape == "plane" else 3 * params.knn


def _flat_explains(fit, p, n_of, e, c, fraction: float, *, params, rng) -> ransac.ShapeFit | None:
    """A plane that explains ``fraction`` of a curved fit's own MSAC score, if there is one.

    The plane is searched by RANSAC among the curved fit's inliers (so a cylinder wrapped round a
    box edge is caught by the box's top face alone) with the curved model's own normals (like
    with like), then re-scored on all points with the plane normals.
    """
    sel = _at_most(np.flatnonzero(fit.inliers), 4000, rng)
    n = n_of[fit.shape][sel]
    flat = ransac.best_fit(
        "plane",
        p[sel],
        n,
        e[sel],
        c[sel],
        sub=np.arange(len(sel)),
        tree=cKDTree(p[sel]),
        knn=params.knn,
        rng=rng,
        radius_range=params.radius_range_m,
    )
    if flat is None:
        return None
    # Compare both models on the curved fit's inliers at a third of the threshold (about one
    # noise σ), where a plane through a pipe loses the points its curvature takes away and a
    # plane on a box face loses no more than the cylinder does (at full far-range thresholds
    # both explain almost everything).
    half = 0.35 * e[sel]
    _, flat_tight = ransac.score_single("plane", flat.params, p[sel], n, half, c[sel])
    _, curved_tight = ransac.score_single(fit.shape, fit.params, p[sel], n, half, c[sel])
    if flat_tight < fraction * curved_tight:
        return None
    mask, score = ransac.score_single("plane", flat.params, p, n_of["plane"], e, c)
    return ransac.ShapeFit("plane", flat.params, mask, score, int(mask.sum()))


def _arc_deg(fit: ransac.ShapeFit, p: np.ndarray, tolerance_m: float) -> float:
    """How far round its axis (cylinder) or centre (sphere) a curved fit's largest connected
    piece of inliers reaches, deg.

    Curvature is only evidence when the surface turns visibly: a cylinder whose inliers span a
    few degrees of arc is a plane within the noise, whatever its score. The largest piece is
    measured because a 1 m cylinder can pass through a box top and a patch of wall, whose
    union spans a wide arc that no single surface does.
    """
    pts = p[fit.inliers]
    if len(pts) < 10:
        return 0.0
    pts = pts[:: max(1, len(pts) // 20000)]
    pieces = euclidean_clusters(pts, tolerance_m=tolerance_m)
    pts = pts[pieces == 0]
    if fit.shape == "sphere":
        d = pts - fit.params["center"]
        d /= np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-12)
        mean = d.mean(axis=0)
        mean /= max(np.linalg.norm(mean), 1e-12)
        return float(2 * np.degrees(np.arccos(np.clip(np.percentile(d @ mean, 5), -1, 1))))
    axis = fit.params["axis"]
    radial = pts - fit.params["point"]
    radial -= np.outer(radial @ axis, axis)
    u = radial.mean(axis=0)
    if np.linalg.norm(u) < 1e-3 * fit.params["radius"]:  # seen all round: mean cancels out
        return 360.0
    u /= np.linalg.norm(u)
    w = np.cross(axis, u)
    ang = np.degrees(np.arctan2(radial @ w, radial @ u))  # 0 = the mean direction
    lo, hi = np.percentile(ang, [5.0, 95.0])
    return float((hi - lo) / 0.9)  # the 5-95 % spread, scaled to the whole arc


def _choose(fits, p, n_of, e, c, *, params: ExtractParams, radius_range, rng):
    """The winning model of one Algorithm 1 iteration.

    The best MSAC score wins, with two checks between planes and curved shapes, because loose
    far-range thresholds let either imitate the other: a curved winner is replaced by a plane
    that explains its inliers nearly as well (a large-radius cylinder on a box face), and a
    plane winner is replaced by a curved model that explains the plane's inliers clearly
    better (a plane through the top of a pipe), found by RANSAC on those inliers alone.
    """
    fits = {
        k: f
        for k, f in fits.items()
        if k == "plane"
        or "plane" not in fits
        or _arc_deg(f, p, params.cluster_tolerance_m) >= params.min_arc_deg
    }
    best = max(fits.values(), key=lambda f: f.score)
    if best.shape != "plane" and "plane" in fits:
        flat = fits["plane"]
        if flat.score >= params.plane_preference * best.score:
            best = flat
        else:
            best = (
                _flat_explains(best, p, n_of, e, c, params.flat_fraction, params=params, rng=rng)
                or best
            )
    if best.shape != "plane":
        return best
    sel = _at_most(np.flatnonzero(best.inliers), 4000, rng)
    _, plane_here = ransac.score_single(
        "plane", best.params, p[sel], n_of["plane"][sel], e[sel], c[sel]
    )
    local_tree = cKDTree(p[sel])
    for shape in (s for s in fits if s != "plane"):
        local = ransac.best_fit(
            shape,
            p[sel],
            n_of[shape][sel],
            e[sel],
            c[sel],
            sub=np.arange(len(sel)),
            tree=local_tree,
            knn=_knn(shape, params),
            rng=rng,
            radius_range=_radii(shape, radius_range, params),
            max_batches=10,
        )
        if local is None or local.score < plane_here / params.plane_preference:
            continue
        mask, score = ransac.score_single(shape, local.params, p, n_of[shape], e, c)
        curved = ransac.ShapeFit(shape, local.params, mask, score, int(mask.sum()))
        if (
            score > best.score
            and _arc_deg(curved, p, params.cluster_tolerance_m) >= params.min_arc_deg
            and _flat_explains(curved, p, n_of, e, c, params.flat_fraction, params=params, rng=rng)
            is None
        ):
            best = curved
    return best


def _algorithm1(
    pts,
    nrm,
    eps,
    cos_min,
    members,
    *,
    params: ExtractParams,
    shapes,
    radius_range,
    tau_min,
    seed: int,
    segment: int,
    found: list[_Found],
    on_step=None,
):
    """Run Algorithm 1 on the points ``members`` (indices into pts) of one segment.

    ``nrm`` maps each shape to the normals its inlier test uses: planes take normals from a
    neighbourhood wide enough to average depth quantisation away, curved shapes take normals
    from a small one, which keeps a pipe's curvature that a wide one would flatten.
    """
    remaining = np.asarray(members)
    failures = 0
    iteration = 0
    while len(remaining) > tau_min and failures < 3 and len(found) < params.max_primitives:
        iteration += 1
        it_seed = _seed_for(seed, segment, iteration)
        rng = np.random.default_rng(it_seed)
        p, e, c = pts[remaining], eps[remaining], cos_min[remaining]
        # one gather per distinct normals array (curved shapes share theirs; the fine pass
        # has one for all): read-only below, so sharing the copy is safe
        gathered = {id(nrm[shape]): nrm[shape] for shape in shapes}
        gathered = {key: arr[remaining] for key, arr in gathered.items()}
        n_of = {shape: gathered[id(nrm[shape])] for shape in shapes}
        m = len(remaining)
        sub = rng.choice(m, params.tau_max, replace=False) if m > params.tau_max else np.arange(m)
        # sliding-midpoint splits (no median balancing, no node shrinking) build 2x faster on
        # 250 k points and query as fast; the k nearest of a seed are the same points (only
        # exact distance ties could order differently, and noisy centroids have none)
        tree = cKDTree(p, balanced_tree=False, compact_nodes=False)
        fits = {}
        for shape in shapes:
            fit = ransac.best_fit(
                shape,
                p,
                n_of[shape],
                e,
                c,
                sub=sub,
                tree=tree,
                knn=_knn(shape, params),
                rng=rng,
                radius_range=_radii(shape, radius_range, params),
            )
            if fit is not None:
                fits[shape] = fit
        if not fits:
            break
        best = _choose(fits, p, n_of, e, c, params=params, radius_range=radius_range, rng=rng)
        if best.count <= tau_min:
            break
        inliers = np.flatnonzero(best.inliers)
        clusters = _split(p[inliers], params.cluster_tolerance_m, tau_min)
        mod = ransac.SHAPES[best.shape]
        n = n_of[best.shape]
        extra: list[np.ndarray] = []
        for cid in range(int(clusters.max(initial=-1)) + 1):
            sel = inliers[clusters == cid]
            shape, fit_params, sel_mod = best.shape, best.params, mod
            if shape == "plane":
                width = _plane_width(p[sel], best.params["normal"])
                if width < params.min_plane_width_m:
                    clusters[clusters == cid] = -1  # a strip: a thin cylinder's job (fine pass)
                    continue
                if width < params.strip_width_m and "cylinder" in shapes:
                    # a long narrow "plane" is often a pipe or rail seen through loose
                    # far-range thresholds: a cylinder that explains the strip better wins
                    curved = _curved_strip(
                        sel, p, n_of, e, c, params=params, radius_range=radius_range, rng=rng
                    )
                    if curved is not None:
                        shape, sel_mod = "cylinder", ransac.SHAPES["cylinder"]
                        fit_params, sel = curved
                        extra.append(sel)
            n = n_of[shape]
            if len(sel) > 10:
                fit_params = sel_mod.refine(p[sel], n[sel], fit_params)
            lo, hi = _radii(shape, radius_range, params)
            if shape != "plane" and not lo <= fit_params["radius"] <= hi:
                fit_params = best.params if shape == best.shape else curved[0]
            found.append(
                _Found(shape, fit_params, np.zeros(0, np.intp), remaining[sel], segment, it_seed)
            )
        taken = clusters >= 0
        if taken.any():
            failures = 0
            drop = np.unique(np.concatenate([inliers[taken], *extra]))
        else:
            failures += 1
            drop = inliers
        keep = np.ones(m, dtype=bool)
        keep[drop] = False
        remaining = remaining[keep]
        if on_step is not None:
            on_step(len(drop))


def extract_primitives(
    scene: Scene,
    *,
    params: ExtractParams | None = None,
    seed: int = 0,
    segments: np.ndarray | None = None,
    progress: Progress | None = None,
) -> Extraction:
    """Find planes, cylinders and spheres in ``scene`` and label every input point.

    Parameters
    ----------
    scene : Scene
        World-frame cloud with its up direction and sensor positions.
    params : ExtractParams, optional
        Tuning parameters; defaults suit depth cameras at 0.4-4 m.
    seed : int
        Seeds every RANSAC iteration (each primitive records the seed of its iteration); the same
        seed and input give the same output.
    segments : (N,) int array, optional
        A segmentation of the input points (-1 = none), e.g. from LCCP. Without one, the
        Euclidean connected components of the voxel cloud are the segments.
    progress : callable(stage, fraction), optional
        Called as the work advances.

    Returns
    -------
    Extraction
    """
    params = params or ExtractParams()
    timings: dict[str, float] = {}
    notify = progress or (lambda stage, frac: None)
    t0 = time.perf_counter()
    valid_idx = np.flatnonzero(scene.valid)
    raw = scene.points[valid_idx]
    origins = scene.point_origins()  # each point's sensor, when the scene records it
    origins = None if origins is None else origins[valid_idx]
    cams = scene.viewpoints()  # where normals point; the sensors, or a virtual observer
    range_cams = cams if scene.camera_origins_known else None
    up = np.asarray(scene.up, dtype=np.float64)
    labels = np.full(scene.n_points, -1, dtype=np.int32)
    if len(raw) < params.tau_min:
        raise ValueError(f"{len(raw)} valid points, fewer than tau_min = {params.tau_min}")

    notify("voxel", 0.0)
    vox, inverse, _ = voxel_downsample(raw, params.voxel_m)
    z_vox = _ranges(vox, range_cams)
    timings["voxel"] = time.perf_counter() - t0

    t = time.perf_counter()
    notify("normals", 0.0)
    radius = _normal_radius(z_vox, params)
    nrm_small = estimate_normals(vox, radius_m=radius.min(), camera_origins=cams)
    nrm_wide = estimate_normals(vox, radius_m=radius, camera_origins=cams, finest=nrm_small)
    nrm = {"plane": nrm_wide, "cylinder": nrm_small, "sphere": nrm_small}
    eps, cos_min = _thresholds(z_vox, params, floor_m=0.4 * params.voxel_m)
    timings["normals"] = time.perf_counter() - t

    t = time.perf_counter()
    notify("segments", 0.0)
    if segments is not None:
        segments = np.asarray(segments)
        if segments.shape != (scene.n_points,):
            raise ValueError(f"segments: expected {scene.n_points} entries, got {segments.shape}")
        seg_vox = np.full(len(vox), -1, dtype=np.int64)
        seg_vox[inverse[::-1]] = segments[valid_idx][::-1]  # first point of each voxel decides
        seg_of_points = segments
    else:
        seg_vox = grid_components(
            vox, cell_m=params.cluster_tolerance_m, min_points=params.tau_min
        ).astype(np.int64)
        seg_of_points = None
    seg_ids, seg_sizes = np.unique(seg_vox[seg_vox >= 0], return_counts=True)
    order = np.argsort(-seg_sizes, kind="stable")
    timings["segments"] = time.perf_counter() - t

    t = time.perf_counter()
    found: list[_Found] = []
    total = max(int((seg_vox >= 0).sum()), 1)
    done = [0]

    def on_step(n_removed: int) -> None:
        done[0] += n_removed
        notify("ransac", min(done[0] / total, 1.0))

    radius_range = params.radius_range_m
    by_segment = np.argsort(seg_vox, kind="stable")
    starts = np.searchsorted(seg_vox[by_segment], seg_ids)
    ends = np.searchsorted(seg_vox[by_segment], seg_ids, side="right")
    # Segments too small for a primitive are pooled and run last as one more "segment":
    # over-segmentation (flying pixels, quantisation strips) must not make surfaces vanish.
    small = [by_segment[starts[k] : ends[k]] for k in order if seg_sizes[k] <= params.tau_min]
    runs = [
        (int(seg_ids[k]), by_segment[starts[k] : ends[k]])
        for k in order
        if seg_sizes[k] > params.tau_min
    ]
    if small:
        runs.append((-1, np.concatenate(small)))
    for sid, members in runs:
        if len(members) <= params.tau_min:
            continue
        _algorithm1(
            vox,
            nrm,
            eps,
            cos_min,
            members,
            params=params,
            shapes=("plane", "cylinder", "sphere"),
            radius_range=radius_range,
            tau_min=params.tau_min,
            seed=seed,
            segment=sid,
            found=found,
            on_step=on_step,
        )
    found = _merge_similar(found, vox, eps, params)
    timings["ransac"] = time.perf_counter() - t

    t = time.perf_counter()
    notify("assign", 0.0)
    z_raw = _ranges(raw, range_cams)
    eps_raw, _ = _thresholds(z_raw, params, floor_m=0.5 * params.voxel_m)
    raw_label = _assign_raw(raw, eps_raw, vox, inverse, found, params.voxel_m)
    timings["assign"] = time.perf_counter() - t

    if params.thin_pass:
        t = time.perf_counter()
        notify("thin", 0.0)
        _thin_pass(raw, raw_label, z_raw, cams, range_cams, params, seed, found)
        timings["thin"] = time.perf_counter() - t

    t = time.perf_counter()
    notify("consolidate", 0.0)
    found, raw_label = _consolidate(found, raw, raw_label, eps_raw, range_cams, params)
    timings["consolidate"] = time.perf_counter() - t

    t = time.perf_counter()
    notify("properties", 0.0)
    primitives = []
    _set_raw(found, raw_label)
    keep = [i for i, f in enumerate(found) if len(f.raw) >= 3]
    kept = [found[i] for i in keep]
    remap = np.full(len(found) + 1, -1, dtype=np.int32)  # the last entry maps label -1
    remap[keep] = np.arange(len(keep), dtype=np.int32)
    raw_label = remap[raw_label]
    h0 = floor_height(kept, raw, up)
    free = np.flatnonzero(raw_label < 0)  # raw points no fit labels
    for f in kept:  # final geometric refit on the raw points each fit labels
        _final_refit(f, raw, origins, params, free=free, eps_raw=eps_raw)
    for new_id, f in enumerate(kept):
        primitives.append(
            build_primitive(
                new_id,
                f.shape,
                f.params,
                raw[f.raw],
                up=up,
                cams=cams,
                floor=h0,
                seed=f.seed,
                segment=f.segment,
                eps=eps_raw[f.raw],
                cams_known=scene.camera_origins_known,
            )
        )
    labels[valid_idx] = raw_label
    timings["properties"] = time.perf_counter() - t
    if params.attachment and primitives:
        t = time.perf_counter()
        notify("attachment", 0.0)
        att = attachment(
            primitives, raw, raw_label, up, floor_height_m=h0, camera_origins=range_cams
        )
        primitives = [
            p.model_copy(update={"free_standing": bool(free), "attachment": why})
            for p, free, why in zip(primitives, att.free, att.reason, strict=True)
        ]
        timings["attachment"] = time.perf_counter() - t
    timings["extract_total"] = time.perf_counter() - t0
    if seg_of_points is None:
        seg_out = np.full(scene.n_points, -1, dtype=np.int32)
        seg_out[valid_idx] = seg_vox[inverse]
    else:
        seg_out = np.asarray(seg_of_points, dtype=np.int32)
    notify("done", 1.0)
    stats = {"n_voxels": len(vox), "n_segments": len(seg_ids), "floor_height": h0}
    return Extraction(tuple(primitives), labels, seg_out, timings, params, stats)


#: Cylinders whose geometric refit is at most this thick get the thin-cylinder ray refit
#: (`_thin_refit`): up to here the radius is within a few σ of the range noise at 1-3 m.
THIN_REFIT_RADIUS_M = 0.03


def _final_refit(
    f: _Found,
    raw: np.ndarray,
    origins: np.ndarray | None,
    params: ExtractParams,
    *,
    free: np.ndarray | None = None,
    eps_raw: np.ndarray | None = None,
) -> None:
    """Refit ``f.params`` on the raw points ``f.raw`` (in place).

    Planes: robust TLS on ``f.raw`` and the unlabelled raw points ``free`` within the plane's
    inlier threshold ``eps_raw`` and its extent (`_plane_support`). Cylinders and spheres: a
    geometric refit; then, for cylinders whose
    points record their sensor (``origins``), the maximum-likelihood refit along the sensor
    rays, on a support gathered by ray geometry from ``f.raw`` and the unlabelled raw points
    ``free`` when the cylinder is thin (`_thin_refit`).
    """
    if len(f.raw) < 50:
        return
    if f.shape == "plane":
        f.params = plane_fit.refine_robust(raw[f.raw], f.params)
        idx = _plane_support(f, raw, free, eps_raw)  # about the refitted plane
        if len(idx) - len(f.raw) >= max(20, 0.02 * len(f.raw)):  # else the same plane
            f.params = plane_fit.refine_robust(raw[idx], f.params)
        return
    mod = ransac.SHAPES[f.shape]
    refit = mod.refine(raw[f.raw], np.zeros((len(f.raw), 3)), f.params)
    if f.shape == "cylinder" and origins is not None and np.isfinite(origins[f.raw]).all():
        # the thinner of the RANSAC and the geometric fit starts it: clutter inflates a
        # geometric refit (a 2 cm rail read as 4.4 cm), noise only shrinks it
        start = refit if refit["radius"] <= f.params["radius"] else f.params
        thin = _thin_refit(f, raw, origins, free, start, params)
        if thin is not None:
            refit = thin
        else:
            o = origins[f.raw]
            sigma = NOISE_MODELS[params.sensor].sigma(np.linalg.norm(raw[f.raw] - o, axis=1))
            along = cylinder_fit.refine_along_rays(raw[f.raw], o, sigma, refit)
            # the geometric fit reads thin radii up to ~30 % small; a ray fit far
            # from it is the noise speaking (a 2 cm post at 3 m), not a correction
            if abs(along["radius"] - refit["radius"]) <= 0.5 * refit["radius"]:
                refit = along
    lo, hi = _radii(f.shape, params.radius_range_m, params)
    # The range bounds hypotheses; a refit may measure a hypothesis at the bound a little
    # beyond it (a 1 cm handle at 0.98 cm, where RANSAC could only return >= 1 cm): only a
    # refit far outside, a collapse or a runaway, keeps the hypothesis.
    if 0.8 * lo <= refit["radius"] <= 1.25 * hi:
        f.params = refit


def _plane_support(f: _Found, raw, free, eps_raw) -> np.ndarray:
    """``f.raw`` and the unlabelled raw points within the plane's threshold and in the
    rectangle its own points span (in a basis of the plane).

    The points a plane loses are not a random sample: at 3 m (σ ≈ 1.7 cm, depth steps of
    2.9 cm) those that noise put beyond the threshold of the fit as it stood during
    assignment stay unlabelled, and a refit without them tilts (a 0.55 m box side seen at
    3 m: 2.1° off on its own points, 0.7° with them).
    """
    if free is None or eps_raw is None or not len(free):
        return f.raw
    normal = np.asarray(f.params["normal"], dtype=np.float64)
    dist = raw[free] @ normal + f.params["offset"]
    near = free[np.abs(dist) <= eps_raw[free]]
    if not len(near):
        return f.raw
    u, v = cylinder_fit.orthonormal(normal)
    basis = np.stack([u, v], axis=1)
    own = raw[f.raw[:: max(1, len(f.raw) // 20000)]] @ basis
    lo, hi = own.min(axis=0), own.max(axis=0)
    q = raw[near] @ basis
    near = near[np.all((q >= lo) & (q <= hi), axis=1)]
    return np.concatenate([f.raw, near])


#: A thin refit may turn the axis this far from the starting fit (`_thin_refit`) ...
THIN_REFIT_MAX_TURN_DEG = 10.0
#: ... or further, onto the fit's points' principal direction: to within this angle, when
#: the points are at least THIN_REFIT_MIN_ELONGATION times longer than wide (RMS spread).
THIN_REFIT_PRINCIPAL_TOL_DEG = 5.0
THIN_REFIT_MIN_ELONGATION = 3.0


def _principal_direction(points: np.ndarray) -> tuple[np.ndarray, float]:
    """Unit direction of largest spread of (N, 3) ``points`` and the ratio of the RMS
    spreads along it and along the next direction (the elongation, >= 1)."""
    centred = points - points.mean(axis=0)
    w, v = np.linalg.eigh(centred.T @ centred)
    return v[:, -1], float(np.sqrt(w[-1] / max(w[-2], 1e-18)))


def _axis_plausible(own: np.ndarray, start_axis, new_axis) -> bool:
    """Is a thin refit's axis a correction of ``start_axis``, not a runaway?

    Within `THIN_REFIT_MAX_TURN_DEG` of the start; or, for an elongated fit, within
    `THIN_REFIT_PRINCIPAL_TOL_DEG` of its points' principal direction and nearer to it than
    the start: the extent of the points is evidence of the axis independent of both fits. A
    chair leg whose RANSAC axis came out 13° off (radius 2.5 cm for 1.5 cm) is refitted to
    2.4° from the truth, 2° from its points' direction: an 11° turn the bare angle rejected.
    """
    turn = abs(float(np.dot(new_axis, start_axis)))
    if turn >= np.cos(np.deg2rad(THIN_REFIT_MAX_TURN_DEG)):
        return True
    direction, elongation = _principal_direction(own[:: max(1, len(own) // 5000)])
    to_new = abs(float(np.dot(direction, new_axis)))
    return (
        elongation >= THIN_REFIT_MIN_ELONGATION
        and to_new >= np.cos(np.deg2rad(THIN_REFIT_PRINCIPAL_TOL_DEG))
        and to_new > abs(float(np.dot(direction, start_axis)))
    )


def _thin_refit(f: _Found, raw, origins, free, start: dict, params: ExtractParams) -> dict | None:
    """`cylinder.refine_thin_along_rays` of a thin cylinder, or None (not thin, or the result
    is implausible: radius beyond half or twice the starting one, or an axis turn that
    `_axis_plausible` rejects).

    Candidates are the fit's raw points and the unlabelled ones (``free``) in its bounding box
    grown by 5 cm: the silhouette points an inlier test against a too-thin fit dropped are
    unlabelled, not lost to another fit.
    """
    radius = float(start["radius"])
    if radius > THIN_REFIT_RADIUS_M:
        return None
    own = raw[f.raw]
    cand = np.zeros(0, dtype=np.intp)
    if free is not None and len(free):
        lo, hi = own.min(axis=0) - 0.05, own.max(axis=0) + 0.05
        q = raw[free, 0]  # x first: most free points are far off, and one column is cheap
        near = free[(q >= lo[0]) & (q <= hi[0])]
        q = raw[near]
        cand = near[np.all((q >= lo) & (q <= hi), axis=1)]
        cand = cand[np.isfinite(origins[cand]).all(axis=1)]
    idx = np.concatenate([f.raw, cand])
    pts, org = raw[idx], origins[idx]
    sigma = NOISE_MODELS[params.sensor].sigma(np.linalg.norm(pts - org, axis=1))
    members = np.zeros(len(idx), dtype=bool)
    members[: len(f.raw)] = True
    fit, _ = cylinder_fit.refine_thin_along_rays(pts, org, sigma, start, members=members)
    if not 0.5 * radius <= fit["radius"] <= 2.0 * radius:
        return None
    if not _axis_plausible(own, np.asarray(start["axis"]), np.asarray(fit["axis"])):
        return None
    return fit


def _similar(a: _Found, b: _Found, tol_m: float, max_angle_deg: float = 10.0) -> bool:
    """Do two fits of one shape describe the same surface (parameters only)?

    ``tol_m`` is the distance threshold at their range: radii and axes may differ by that much
    (thin cylinders' radii are no better known than the noise).
    """
    if a.shape != b.shape:
        return False
    cos10 = np.cos(np.deg2rad(max_angle_deg))
    if a.shape == "plane":
        return abs(float(a.params["normal"] @ b.params["normal"])) >= cos10
    ra, rb = a.params["radius"], b.params["radius"]
    if abs(ra - rb) > max(0.2 * max(ra, rb), tol_m):
        return False
    if a.shape == "sphere":
        gap = float(np.linalg.norm(a.params["center"] - b.params["center"]))
        return gap < max(0.3 * max(ra, rb), tol_m)
    if abs(float(a.params["axis"] @ b.params["axis"])) < cos10:
        return False
    d = b.params["point"] - a.params["point"]
    d = d - (d @ a.params["axis"]) * a.params["axis"]
    return float(np.linalg.norm(d)) < max(0.5 * max(ra, rb), tol_m)


def _merge_similar(
    found: list[_Found],
    pts,
    eps,
    params: ExtractParams,
    *,
    max_angle_deg: float = 10.0,
    on: str = "voxels",
) -> list[_Found]:
    """Merge fits of one surface that RANSAC returned in pieces (far walls in slabs, a pipe or
    a tunnel in arcs, a leg in stubs).

    Two fits merge when they have one shape and similar parameters, touch (planes: closer than
    the clustering tolerance; cylinders and spheres: closer than ``merge_gap_m``, since a
    tunnel wall split by the shadow of a pipe in front of it is one surface, while stair treads
    17 cm apart are not one plane), and one refitted model explains their union about as well
    as each explains its own points (inlier fraction within the distance thresholds, at least
    90 % of theirs). Merging repeats until no pair qualifies. ``on`` names the point sets
    compared, ``"voxels"`` (indices into the coarse voxel cloud) or ``"raw"``.
    """
    groups = list(found)
    rng = np.random.default_rng(0)

    def sample(idx: np.ndarray) -> np.ndarray:
        return _at_most(idx, 3000, rng)

    def inlier_fraction(f: _Found, idx: np.ndarray) -> float:
        return float(np.mean(_distance_to(f, pts[idx]) <= eps[idx]))

    own = [inlier_fraction(f, sample(getattr(f, on))) for f in groups]
    changed = True
    while changed:
        changed = False
        for i in range(len(groups)):
            for j in range(i + 1, len(groups)):
                a, b = groups[i], groups[j]
                if a.shape != b.shape or (a.step >= 0 and a.step == b.step):
                    continue
                ia, ib = getattr(a, on), getattr(b, on)
                tol = float(np.median(eps[np.r_[ia[:200], ib[:200]]]))
                if not _similar(a, b, 2.0 * tol, max_angle_deg):
                    continue
                sa, sb = sample(ia), sample(ib)
                gap = cKDTree(pts[sa]).query(pts[sb[:: max(1, len(sb) // 1000)]], k=1)[0].min()
                reach = params.merge_gap_m if a.shape != "plane" else params.cluster_tolerance_m
                if gap > max(reach, params.cluster_tolerance_m):
                    continue
                union = np.concatenate([ia, ib])
                mod = ransac.SHAPES[a.shape]
                big = a if len(ia) >= len(ib) else b
                su = sample(union)
                refit = mod.refine(pts[su], np.zeros((len(su), 3)), big.params)
                lo, hi = _radii(a.shape, params.radius_range_m, params)
                if a.shape != "plane" and not lo <= refit["radius"] <= hi:
                    refit = big.params  # a thin refit can leave the range: keep the model
                merged = replace(big, params=refit, **{on: union})
                frac = inlier_fraction(merged, su)
                expect = (own[i] * len(ia) + own[j] * len(ib)) / len(union)
                if frac < 0.9 * expect:
                    continue
                groups[i], own[i] = merged, frac
                del groups[j], own[j]
                changed = True
                break
            if changed:
                break
    return groups


def _set_raw(found: list[_Found], raw_label: np.ndarray) -> None:
    """Give each fit the raw points ``raw_label`` assigns to it."""
    for f in found:
        f.raw = np.zeros(0, dtype=np.intp)
    for i, members in _members(raw_label, len(found)):
        found[i].raw = members


def _consolidate(found: list[_Found], raw, raw_label, eps_raw, cams, params: ExtractParams):
    """Join the pieces of one surface that the coarse and the fine pass returned apart.

    Fits of one shape with similar parameters merge (`_merge_similar` on the raw points: a rail
    or a leg found in two stubs, one by each pass), then small fits are absorbed by bigger ones
    that explain them (`_absorb`). Returns the fits and the raw labels.
    """
    _set_raw(found, raw_label)
    if cams is not None:
        found = [f for f in found if not _veil(f, raw, cams, params.max_incidence_deg)]
    found = [layer for f in found for layer in _layers(f, raw, params)]
    raw_label = _absorb(found, raw, _labels_of(found, len(raw)), eps_raw, params)
    _set_raw(found, raw_label)
    for f in found:
        if f.shape == "plane":
            _stick_not_strip(f, raw, eps_raw, params)
    found = _merge_similar([f for f in found if len(f.raw)], raw, eps_raw, params, on="raw")
    raw_label = _labels_of(found, len(raw))
    _grow_along_axis(found, raw, raw_label, eps_raw, params.cluster_tolerance_m)
    found = _merge_similar(found, raw, eps_raw, params, on="raw")
    raw_label = _labels_of(found, len(raw))
    return found, _absorb(found, raw, raw_label, eps_raw, params)


def _veil(f: _Found, raw, cams, max_incidence_deg: float) -> bool:
    """Is a plane fit a veil of flying pixels rather than a surface?

    Pixels on a depth edge that mix the two sides lie along the camera rays between them, so
    a plane through them contains those rays: its median incidence (ray vs normal) is near
    90°. No depth camera returns a real surface beyond about 85°; ``cams`` are the sensor
    positions (each point is taken as seen from the nearest).
    """
    if f.shape != "plane" or len(f.raw) == 0:
        return False
    q = raw[f.raw[:: max(1, len(f.raw) // 5000)]]
    ray = q - cams[cKDTree(cams).query(q)[1]]
    ray /= np.maximum(np.linalg.norm(ray, axis=1, keepdims=True), 1e-12)
    cos = np.abs(ray @ f.params["normal"])
    return bool(np.median(cos) < np.cos(np.deg2rad(max_incidence_deg)))


def _layers(f: _Found, raw, params: ExtractParams) -> list[_Found]:
    """A plane fit split at its step edges (`split_steps`: a door proud of its carcass), each
    layer refitted; any other fit as it is."""
    if f.shape != "plane" or len(f.raw) < 4 * params.tau_min:
        return [f]
    layer = split_steps(
        raw[f.raw], f.params["normal"], f.params["offset"], step_m=params.step_m,
        min_points=params.tau_min,
    )  # fmt: skip
    if layer.max() == 0:
        return [f]
    out = []
    for k in range(int(layer.max()) + 1):
        idx = f.raw[layer == k]
        fit = plane_fit.refine(raw[idx], np.zeros((len(idx), 3)), f.params)
        out.append(replace(f, params=fit, raw=idx, step=id(f)))
    return out


def _labels_of(found: list[_Found], n: int) -> np.ndarray:
    labels = np.full(n, -1, dtype=np.int32)
    for i, f in enumerate(found):
        labels[f.raw] = i
    return labels


def _stick_not_strip(f: _Found, raw, eps_raw, params: ExtractParams) -> None:
    """Turn a long, narrow, thick plane fit into the thin cylinder it is.

    Beyond about 2 m a post or rail of 2 cm radius is a band of points whose depth noise
    (1-2 cm) is as large as the radius: the coarse pass takes it for a plane strip and the thin
    pass never sees it (the points are taken). Its cross-section, seen along the band's long
    axis, is a compact blob: at most ``2 * thin_max_radius_m`` across (5-95 % spread) and at
    least a third as thick as it is wide (a strip of a real plane is thin across). Such a fit
    becomes a cylinder along the long axis, its radius started at half the mean spread and
    refitted by geometric least squares on the points (kept only when it stays in the thin
    range); its points are those the cylinder explains. Run after `_absorb`, so strips of a
    bigger surface (the rim of a wall) are already part of it.
    """
    q = raw[f.raw]
    if len(q) < 50:
        return
    centre = q.mean(axis=0)
    _, sv, vt = np.linalg.svd(q[:: max(1, len(q) // 5000)] - centre, full_matrices=False)
    if sv[0] < 4.0 * sv[1]:  # not elongated
        return
    along = (q - centre) @ vt[0]
    lo_t, hi_t = np.percentile(along, [10.0, 90.0])
    body = (along > lo_t) & (along < hi_t)  # the ends meet floors and rails: leave them out
    uv = (q[body] - centre) @ vt[1:].T
    lo_w, hi_w = np.percentile(uv, [5.0, 95.0], axis=0)
    width = hi_w - lo_w  # across the band, then through it (sv order: width[0] >= width[1])
    lo, hi = params.radius_range_m[0], params.thin_max_radius_m
    if width.max() > 2.0 * hi or width.min() < width.max() / 3.0:
        return
    mid = np.median(uv, axis=0)
    start = {
        "axis": vt[0],
        "point": centre + mid[0] * vt[1] + mid[1] * vt[2],
        "radius": float(np.clip(width.mean() / 4.0, lo, hi)),
    }
    fit = cylinder_fit.refine(q, np.zeros_like(q), start)
    if not lo <= fit["radius"] <= hi:
        fit = start
    f.shape, f.params = "cylinder", fit
    f.raw = f.raw[_distance_to(f, q) <= eps_raw[f.raw]]


def _grow_along_axis(
    found: list[_Found], raw, raw_label, eps_raw, gap_m: float, *, min_density: float = 0.2
) -> None:
    """Extend each cylinder along its axis over unassigned points on its surface.

    A rail seen at a growing range thins out into clusters too small for either pass, so it
    comes back as stubs with unassigned stretches between them. Points within the distance
    threshold of a cylinder's surface join it when a chain of such points, no two further apart
    along the axis than ``gap_m`` (and than three radii, at least 2 cm: flying pixels at a
    door edge line up with a handle), links them to the part already found, and the chain has
    at least ``min_density`` times the points per metre of the part (``raw_label`` is updated
    in place).
    """
    for i, f in enumerate(found):
        if f.shape != "cylinder" or len(f.raw) == 0:
            continue
        free = np.flatnonzero(raw_label < 0)
        if len(free) == 0:
            return
        near = free[_distance_to(f, raw[free]) <= eps_raw[free]]
        if len(near) == 0:
            continue
        axis, point = f.params["axis"], f.params["point"]
        gap = min(gap_m, max(3.0 * f.params["radius"], 0.02))  # a 1 cm handle: 3 cm
        t_own = (raw[f.raw] - point) @ axis
        t = (raw[near] - point) @ axis
        order = np.argsort(t)
        t, near = t[order], near[order]
        run = np.r_[0, np.cumsum(np.diff(t) > gap)]
        runs = np.arange(run[-1] + 1)
        first = np.searchsorted(run, runs)
        last = np.searchsorted(run, runs, side="right") - 1
        touches = (t[first] <= t_own.max() + gap) & (t[last] >= t_own.min() - gap)
        # a run must be about as dense as the cylinder: a few strays on the surface behind a
        # chair leg line up with it too
        per_m = (last - first + 1) / np.maximum(t[last] - t[first], gap)
        touches &= per_m >= min_density * len(t_own) / max(float(np.ptp(t_own)), gap)
        take = near[touches[run]]
        raw_label[take] = i
        f.raw = np.concatenate([f.raw, take])


def _absorb(
    found: list[_Found], raw, raw_label, eps_raw, params: ExtractParams, *, explained: float = 0.8
) -> np.ndarray:
    """Give the points of a small fit to a bigger neighbouring one that explains them.

    A surface cut by an occlusion shadow, or whose rim points had normals bent by the edge of
    their neighbourhood, comes back as a second, small fit whose own parameters are poorly
    determined (a 7 cm strip along the top of a wall is fitted with a horizontal normal), so
    comparing parameters cannot join it; the bigger fit's model can. A fit is absorbed when a
    fit with at least twice its points, of any shape, has ``explained`` of its points within the
    distance threshold and touches it (closer than the clustering tolerance). Its points that
    the bigger model explains join it; the rest become unassigned. Returns the new labels.
    """
    _set_raw(found, raw_label)
    rng = np.random.default_rng(0)
    sizes = np.array([len(f.raw) for f in found])
    trees: dict[int, cKDTree] = {}
    out = raw_label.copy()
    for i in np.argsort(sizes, kind="stable"):
        own = found[i].raw
        if len(own) == 0:
            continue
        probe = _at_most(own, 2000, rng)
        for j in np.argsort(-sizes, kind="stable"):
            if (
                sizes[j] < len(own)
                or j == i
                or (found[i].step >= 0 and found[i].step == found[j].step)
            ):
                continue
            near = _distance_to(found[j], raw[probe]) <= eps_raw[probe]
            if near.mean() < explained:
                continue
            if sizes[j] < 2 * len(own):  # about as big: absorb only what explains less
                back = _at_most(found[j].raw, 2000, rng)
                if np.mean(_distance_to(found[i], raw[back]) <= eps_raw[back]) >= 0.5:
                    continue
            if j not in trees:
                theirs = found[j].raw
                step = max(1, len(theirs) // 50000)
                trees[j] = cKDTree(raw[theirs[::step]])
            gap = trees[j].query(raw[probe[near]], k=1, distance_upper_bound=1.0)[0].min()
            if gap > params.cluster_tolerance_m:
                continue
            ok = _distance_to(found[j], raw[own]) <= eps_raw[own]
            out[own[ok]] = j
            out[own[~ok]] = -1
            found[j].raw = np.concatenate([found[j].raw, own[ok]])
            found[i].raw = np.zeros(0, dtype=np.intp)
            sizes[j] += int(ok.sum())
            sizes[i] = 0
            trees.pop(j, None)
            break
    return out


def _distance_to(found: _Found, points: np.ndarray) -> np.ndarray:
    return ransac.distance(found.shape, found.params, points)


def _members(labels: np.ndarray, n: int):
    """``(label, indices)`` for each label 0..n-1 that occurs: one sort, not n scans."""
    # a stable sort of 16-bit keys is a radix sort: 12 ms instead of 16 on the bench scene's
    # 1.5 M labels (19 instead of 70 shuffled); a stable order is unique, the indices the same
    keys = labels.astype(np.int16) if n < np.iinfo(np.int16).max else labels
    order = np.argsort(keys, kind="stable")
    sorted_labels = labels[order]
    starts = np.searchsorted(sorted_labels, np.arange(n))
    ends = np.searchsorted(sorted_labels, np.arange(n), side="right")
    for i in np.flatnonzero(ends > starts):
        yield int(i), order[starts[i] : ends[i]]


def _assign_raw(raw, eps_raw, vox, inverse, found: list[_Found], voxel_m: float) -> np.ndarray:
    """Label every raw point with the primitive its voxel (or a neighbouring voxel) belongs to."""
    vox_label = np.full(len(vox), -1, dtype=np.int32)
    for i, f in enumerate(found):
        vox_label[f.voxels] = i
    cand = vox_label[inverse]
    out = np.full(len(raw), -1, dtype=np.int32)
    for i, sel in _members(cand, len(found)):
        ok = _distance_to(found[i], raw[sel]) <= eps_raw[sel]
        out[sel[ok]] = i
    # points whose own voxel is unlabelled or rejected: try the nearest labelled voxels
    rest = np.flatnonzero(out < 0)
    labelled = np.flatnonzero(vox_label >= 0)
    if len(rest) and len(labelled):
        k = 4
        dist, nb = cKDTree(vox[labelled]).query(
            raw[rest], k=k, distance_upper_bound=2 * voxel_m, workers=-1
        )
        best = np.full(len(rest), np.inf)
        best_label = np.full(len(rest), -1, dtype=np.int32)
        hit = np.isfinite(dist)
        nb_label = np.full(nb.shape, -1, dtype=np.int32)
        nb_label[hit] = vox_label[labelled[nb[hit]]]
        for i in np.unique(nb_label[nb_label >= 0]):
            rows = np.flatnonzero((nb_label == i).any(axis=1))
            d = _distance_to(found[i], raw[rest[rows]])
            better = (d <= eps_raw[rest[rows]]) & (d < best[rows])
            best[rows[better]] = d[better]
            best_label[rows[better]] = i
        out[rest] = best_label
    return out


def _thin_pass(
    raw, raw_label, z_raw, cams, range_cams, params: ExtractParams, seed: int, found: list[_Found]
):
    """Fine pass for thin cylinders and small spheres on the raw points left unassigned."""
    left = np.flatnonzero(raw_label < 0)
    if len(left) < params.thin_tau_min:
        return
    fine, _, _ = voxel_downsample(raw[left], params.thin_voxel_m)
    z = _ranges(fine, range_cams)
    keep = z < 3.0  # beyond, depth steps (2.9 cm) exceed a thin cylinder's diameter
    groups = euclidean_clusters(fine[keep], tolerance_m=0.02, min_points=params.thin_tau_min)
    if groups.max(initial=-1) < 0:
        return
    idx = np.flatnonzero(keep)
    pts = fine[idx]
    nrm_fine = estimate_normals(
        pts, radius_m=max(3 * params.thin_voxel_m, 0.012), camera_origins=cams
    )
    nrm = dict.fromkeys(("plane", "cylinder", "sphere"), nrm_fine)
    thin_params = replace(params, eps_max_m=0.012, normal_tol_far_deg=params.normal_tol_deg)
    eps, cos_min = _thresholds(z[idx], thin_params, floor_m=0.003)
    start = len(found)
    for gid in range(int(groups.max()) + 1):
        members = np.flatnonzero(groups == gid)
        _algorithm1(
            pts,
            nrm,
            eps,
            cos_min,
            members,
            params=thin_params,
            shapes=("plane", "cylinder", "sphere"),
            radius_range=(params.radius_range_m[0], params.thin_max_radius_m),
            tau_min=params.thin_tau_min,
            seed=seed,
            segment=-(gid + 2),
            found=found,
        )
    # keep only plausible thin curved primitives; planes here are scraps of bigger surfaces
    new = _merge_similar(found[start:], pts, eps, thin_params, max_angle_deg=20.0)
    del found[start:]
    found.extend(f for f in new if f.shape != "plane" and _plausible_thin(f, pts[f.voxels]))
    # Raw points left over join the nearest thin primitive whose surface they lie on, within
    # its extent: its fine-voxel inliers alone miss the raw noise around a 3 cm leg.
    eps_raw, _ = _thresholds(z_raw[left], params, floor_m=0.004)
    eps_raw = np.minimum(eps_raw, 0.02)
    best = np.full(len(left), np.inf)
    for i in range(start, len(found)):
        f = found[i]
        d = _distance_to(f, raw[left])
        inside = d <= eps_raw
        if f.shape == "cylinder":
            axis, point = f.params["axis"], f.params["point"]
            along = (raw[left] - point) @ axis
            seen = (pts[f.voxels] - point) @ axis
            inside &= (along >= seen.min() - 0.02) & (along <= seen.max() + 0.02)
        better = inside & (d < best)
        best[better] = d[better]
        raw_label[left[better]] = i


def _plausible_thin(f: _Found, pts: np.ndarray) -> bool:
    """A thin cylinder must be elongated and seen around part of its circumference."""
    if f.shape == "sphere":
        return len(pts) >= 50
    axis, point, radius = f.params["axis"], f.params["point"], f.params["radius"]
    vec = pts - point
    along = vec @ axis
    if np.ptp(along) < 2 * radius:  # a mug is 2.5 radii tall
        return False
    radial = vec - np.outer(along, axis)
    u = radial[0] / max(np.linalg.norm(radial[0]), 1e-12)
    w = np.cross(axis, u)
    ang = np.arctan2(radial @ w, radial @ u)
    bins = np.bincount(((ang + np.pi) / (np.pi / 6)).astype(int).clip(0, 11), minlength=12)
    return int((bins >= max(3, 0.02 * len(pts))).sum()) >= 3
