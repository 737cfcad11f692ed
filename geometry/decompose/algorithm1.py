"""Algorithm 1 (primitiveExtraction) of Kaiser et al., Humanoids 2015, on one segment.

For each segment ``s`` with ``O = s``: while τmin < |O|, fit a plane, a cylinder and a sphere by
RANSAC, keep the model with the best score, split its inliers by Euclidean clustering, add each
cluster of at least τmin points as a primitive, remove the inliers from O, repeat. τmax bounds
the points one RANSAC iteration scores (larger O are scored on a random τmax-point subset and
the winners re-scored on all of O), so every RANSAC call runs on τmin < |O| ≤ τmax points, as
in the paper's loop condition.

Where the loop departs from the paper, each from a measured failure: the winner is not simply
the best score (`_choose`: loose far-range thresholds let a plane and a curved model imitate
each other); a curved model must be seen over `ExtractParams.min_arc_deg` round its axis
(`_arc_deg`); narrow planar clusters are left to the thin pass or re-tested as the cylinder they
often are (`_curved_strip`); the loop stops after three iterations that add nothing.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np

from .._kdtree import cKDTree
from ..cluster import euclidean_clusters, grid_components
from ..fit import ransac
from ._fits import _at_most, _Found, _knn, _radii, _seed_for
from .params import ExtractParams
from .prepare import VoxelSegments

#: The shapes Algorithm 1 fits, in the order it tries them.
SHAPES = ("plane", "cylinder", "sphere")


@dataclass(frozen=True)
class _WorkingSet:
    """The points one Algorithm 1 iteration works on: the segment's remaining set O.

    ``normals`` maps each shape to the (M, 3) unit normals its inlier test uses (planes take
    them from a wide neighbourhood that averages depth quantisation away, curved shapes from a
    small one that keeps a pipe's curvature); ``eps_m`` and ``cos_min`` are each point's inlier
    distance threshold (m) and the cosine of its normal tolerance.
    """

    points: np.ndarray
    normals: Mapping[str, np.ndarray]
    eps_m: np.ndarray
    cos_min: np.ndarray

    def score(self, shape: str, params: dict) -> ransac.ShapeFit:
        """``shape`` with ``params`` scored on all of O, with that shape's normals."""
        mask, score = ransac.score_single(
            shape, params, self.points, self.normals[shape], self.eps_m, self.cos_min
        )
        return ransac.ShapeFit(shape, params, mask, score, int(mask.sum()))

    def fit_on(
        self,
        shape: str,
        sel: np.ndarray,
        *,
        params: ExtractParams,
        rng: np.random.Generator,
        radius_range_m: tuple[float, float],
        normals_of: str | None = None,
        tree: cKDTree | None = None,
        max_batches: int | None = None,
    ) -> ransac.ShapeFit | None:
        """RANSAC for ``shape`` on the points ``sel`` of O alone (all of them scored).

        ``normals_of`` picks another shape's normals (default: ``shape``'s own); ``tree`` is a
        KD-tree over ``points[sel]`` when the caller has one.
        """
        p = self.points[sel]
        options = {} if max_batches is None else {"max_batches": max_batches}
        return ransac.best_fit(
            shape,
            p,
            self.normals[normals_of or shape][sel],
            self.eps_m[sel],
            self.cos_min[sel],
            sub=None,  # all of them
            tree=cKDTree(p) if tree is None else tree,
            knn=_knn(shape, params),
            rng=rng,
            radius_range=radius_range_m,
            **options,
        )


def _split(points: np.ndarray, tolerance_m: float, min_points: int) -> np.ndarray:
    """Algorithm 1's Euclidean split of a model's inliers: exact below 20 000 points, on a grid
    of half the tolerance above (joins points up to 0.87 tolerance further, and is much faster
    on large inlier sets)."""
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


def _curved_strip(
    sel: np.ndarray,
    ws: _WorkingSet,
    *,
    params: ExtractParams,
    radius_range_m: tuple[float, float],
    rng: np.random.Generator,
) -> tuple[dict, np.ndarray] | None:
    """A cylinder that explains a narrow planar cluster ``sel`` and the surface around it.

    Returns ``(params, inliers)`` with inliers indexing ``ws.points`` (the strip's connected
    piece of the cylinder's inliers), or None. The strip alone looks flat by construction, so
    the cylinder is judged on all its inliers: it must reach round the axis (arc test), hold
    more points than the strip, and not be explained by one plane at a third of the threshold.
    """
    sub = _at_most(sel, 4000, rng)
    fit = ws.fit_on("cylinder", sub, params=params, rng=rng, radius_range_m=radius_range_m,
                    max_batches=10)  # fmt: skip
    if fit is None or fit.params["radius"] > 0.5 * params.strip_width_m:
        return None
    p, nrm, e, c = ws.points, ws.normals["cylinder"], ws.eps_m, ws.cos_min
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
    if _flat_explains(whole, ws, params=params, rng=rng) is not None:
        return None
    return fit.params, idx


def _flat_explains(
    fit: ransac.ShapeFit, ws: _WorkingSet, *, params: ExtractParams, rng: np.random.Generator
) -> ransac.ShapeFit | None:
    """A plane that explains `ExtractParams.flat_fraction` of a curved fit's own MSAC score,
    if there is one.

    The plane is searched by RANSAC among the curved fit's inliers (so a cylinder wrapped round a
    box edge is caught by the box's top face alone) with the curved model's own normals (like
    with like), then re-scored on all points with the plane normals.
    """
    sel = _at_most(np.flatnonzero(fit.inliers), 4000, rng)
    flat = ws.fit_on("plane", sel, params=params, rng=rng, radius_range_m=params.radius_range_m,
                     normals_of=fit.shape)  # fmt: skip
    if flat is None:
        return None
    # Compare both models on the curved fit's inliers at a third of the threshold (about one
    # noise σ), where a plane through a pipe loses the points its curvature takes away and a
    # plane on a box face loses no more than the cylinder does (at full far-range thresholds
    # both explain almost everything).
    p, n, c = ws.points[sel], ws.normals[fit.shape][sel], ws.cos_min[sel]
    half = 0.35 * ws.eps_m[sel]
    _, flat_tight = ransac.score_single("plane", flat.params, p, n, half, c)
    _, curved_tight = ransac.score_single(fit.shape, fit.params, p, n, half, c)
    if flat_tight < params.flat_fraction * curved_tight:
        return None
    return ws.score("plane", flat.params)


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
    radial = pts - fit.params["axis_point"]
    radial -= np.outer(radial @ axis, axis)
    u = radial.mean(axis=0)
    if np.linalg.norm(u) < 1e-3 * fit.params["radius"]:  # seen all round: mean cancels out
        return 360.0
    u /= np.linalg.norm(u)
    w = np.cross(axis, u)
    ang = np.degrees(np.arctan2(radial @ w, radial @ u))  # 0 = the mean direction
    lo, hi = np.percentile(ang, [5.0, 95.0])
    return float((hi - lo) / 0.9)  # the 5-95 % spread, scaled to the whole arc


def _choose(
    fits: dict[str, ransac.ShapeFit],
    ws: _WorkingSet,
    *,
    params: ExtractParams,
    radius_range_m: tuple[float, float],
    rng: np.random.Generator,
) -> ransac.ShapeFit:
    """The winning model of one Algorithm 1 iteration.

    The best MSAC score wins, with two checks between planes and curved shapes, because loose
    far-range thresholds let either imitate the other: a curved winner is replaced by a plane
    that explains its inliers nearly as well (a large-radius cylinder on a box face), and a
    plane winner is replaced by a curved model that explains the plane's inliers clearly
    better (a plane through the top of a pipe), found by RANSAC on those inliers alone.
    """
    tol_m = params.cluster_tolerance_m
    fits = {
        k: f
        for k, f in fits.items()
        if k == "plane"
        or "plane" not in fits
        or _arc_deg(f, ws.points, tol_m) >= params.min_arc_deg
    }
    best = max(fits.values(), key=lambda f: f.score)
    if best.shape != "plane" and "plane" in fits:
        flat = fits["plane"]
        if flat.score >= params.plane_preference * best.score:
            best = flat
        else:
            best = _flat_explains(best, ws, params=params, rng=rng) or best
    if best.shape != "plane":
        return best
    sel = _at_most(np.flatnonzero(best.inliers), 4000, rng)
    _, plane_here = ransac.score_single(
        "plane", best.params, ws.points[sel], ws.normals["plane"][sel], ws.eps_m[sel],
        ws.cos_min[sel],
    )  # fmt: skip
    local_tree = cKDTree(ws.points[sel])
    for shape in (s for s in fits if s != "plane"):
        local = ws.fit_on(shape, sel, params=params, rng=rng, tree=local_tree, max_batches=10,
                          radius_range_m=_radii(shape, radius_range_m, params))  # fmt: skip
        if local is None or local.score < plane_here / params.plane_preference:
            continue
        curved = ws.score(shape, local.params)
        if (
            curved.score > best.score
            and _arc_deg(curved, ws.points, tol_m) >= params.min_arc_deg
            and _flat_explains(curved, ws, params=params, rng=rng) is None
        ):
            best = curved
    return best


def _gather(
    points: np.ndarray,
    normals: Mapping[str, np.ndarray],
    eps_m: np.ndarray,
    cos_min: np.ndarray,
    remaining: np.ndarray,
    shapes: tuple[str, ...],
) -> _WorkingSet:
    """The working set O of the points ``remaining``."""
    # one gather per distinct normals array (curved shapes share theirs; the fine pass
    # has one for all): read-only below, so sharing the copy is safe
    gathered = {id(normals[shape]): normals[shape] for shape in shapes}
    gathered = {key: arr[remaining] for key, arr in gathered.items()}
    by_shape = {shape: gathered[id(normals[shape])] for shape in shapes}
    return _WorkingSet(points[remaining], by_shape, eps_m[remaining], cos_min[remaining])


def _algorithm1(
    points: np.ndarray,
    normals: Mapping[str, np.ndarray],
    eps_m: np.ndarray,
    cos_min: np.ndarray,
    members: np.ndarray,
    *,
    params: ExtractParams,
    shapes: tuple[str, ...],
    radius_range_m: tuple[float, float],
    tau_min: int,
    seed: int,
    segment: int,
    found: list[_Found],
    on_step: Callable[[int], None] | None = None,
) -> None:
    """Run Algorithm 1 on the points ``members`` (indices into ``points``) of one segment.

    ``normals``, ``eps_m`` and ``cos_min`` are per point of ``points`` (see `_WorkingSet`).
    Each primitive found is appended to ``found`` (its ``voxels`` index ``points``);
    ``on_step`` is told how many points each iteration removed from O.
    """
    remaining = np.asarray(members)
    failures = 0
    iteration = 0
    while len(remaining) > tau_min and failures < 3 and len(found) < params.max_primitives:
        iteration += 1
        it_seed = _seed_for(seed, segment, iteration)
        rng = np.random.default_rng(it_seed)
        ws = _gather(points, normals, eps_m, cos_min, remaining, shapes)
        p = ws.points
        m = len(remaining)
        sub = rng.choice(m, params.tau_max, replace=False) if m > params.tau_max else None
        # sliding-midpoint splits (no median balancing, no node shrinking) build faster and
        # query as fast; the k nearest of a seed are the same points (only exact distance
        # ties could order differently, and noisy centroids have none)
        tree = cKDTree(p, balanced_tree=False, compact_nodes=False)
        fits = {}
        for shape in shapes:
            fit = ransac.best_fit(
                shape,
                p,
                ws.normals[shape],
                ws.eps_m,
                ws.cos_min,
                sub=sub,
                tree=tree,
                knn=_knn(shape, params),
                rng=rng,
                radius_range=_radii(shape, radius_range_m, params),
            )
            if fit is not None:
                fits[shape] = fit
        if not fits:
            break
        best = _choose(fits, ws, params=params, radius_range_m=radius_range_m, rng=rng)
        if best.count <= tau_min:
            break
        inliers = np.flatnonzero(best.inliers)
        clusters = _split(p[inliers], params.cluster_tolerance_m, tau_min)
        mod = ransac.SHAPES[best.shape]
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
                        sel, ws, params=params, radius_range_m=radius_range_m, rng=rng
                    )
                    if curved is not None:
                        shape, sel_mod = "cylinder", ransac.SHAPES["cylinder"]
                        fit_params, sel = curved
                        extra.append(sel)
            n = ws.normals[shape]
            if len(sel) > 10:
                fit_params = sel_mod.refine(p[sel], n[sel], fit_params)
            lo, hi = _radii(shape, radius_range_m, params)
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


def coarse_pass(
    vox: np.ndarray,
    normals: Mapping[str, np.ndarray],
    eps_m: np.ndarray,
    cos_min: np.ndarray,
    segments: VoxelSegments,
    *,
    params: ExtractParams,
    seed: int,
    report: Callable[[float], None],
) -> list[_Found]:
    """Algorithm 1 on every segment of the voxel cloud ``vox``, largest first.

    Segments too small for a primitive are pooled and run last as one more "segment" (id -1):
    over-segmentation (flying pixels, quantisation strips) must not make surfaces vanish.
    ``report`` is told the fraction of the segmented voxels done.
    """
    found: list[_Found] = []
    seg_vox, seg_ids, seg_sizes = segments.of_voxel, segments.ids, segments.sizes
    total = max(int((seg_vox >= 0).sum()), 1)
    done = [0]

    def on_step(n_removed: int) -> None:
        done[0] += n_removed
        report(min(done[0] / total, 1.0))

    order = np.argsort(-seg_sizes, kind="stable")
    by_segment = np.argsort(seg_vox, kind="stable")
    starts = np.searchsorted(seg_vox[by_segment], seg_ids)
    ends = np.searchsorted(seg_vox[by_segment], seg_ids, side="right")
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
            normals,
            eps_m,
            cos_min,
            members,
            params=params,
            shapes=SHAPES,
            radius_range_m=params.radius_range_m,
            tau_min=params.tau_min,
            seed=seed,
            segment=sid,
            found=found,
            on_step=on_step,
        )
    return found
