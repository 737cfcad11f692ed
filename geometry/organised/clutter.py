"""The clutter pass on the image grid: per-component fits of the pixels no grid primitive took.

What the grid stages leave of an organised frame is clutter: mugs, bottles, balls, rails, the
small faces of objects. The residual pixels are an image too, so this pass finds its primitives
as CAPE [2]_ and PEAC [3]_ find planes, from the grid's neighbours, and fits each piece with
the paper's hypothesise-and-test loop (Algorithm 1 of [1]_) on that piece alone:

1. **components**: neighbouring residual pixels (4-connected in the image) are linked when
   their points lie within ``link_eps`` of their inlier threshold ε(z) of each other (a depth
   jump separates a mug from the shelf behind it); components of fewer than ``min_px`` pixels
   are left to the rims;
2. **normals**: each residual pixel's normal from the summed moments of the residual points in
   a block of grid cells round it (`residual.block_normals`), at the points path's normal
   radius (planes) and at the thin pass's (curved shapes, whose radius may be 1 cm);
3. **Algorithm 1 per component**: while at least ``min_px`` of its pixels remain, plane
   hypotheses from one oriented pixel, cylinder and sphere hypotheses from two (the partner
   drawn from the image neighbourhood, ``pair_px`` pixels away), scored by MSAC on at most
   ``sample_px`` of the remaining pixels with the points path's thresholds (`_thresholds`);
   the best of each shape refitted on its inliers (planes by total least squares, spheres
   algebraically, cylinders' axes from their normals then a circle); a curved fit seen over
   ``min_arc_deg`` round its axis (a sphere: across its cap both ways) that no plane
   explains nearly as well on its own inliers (`FLAT_SHARE` of its score), and a cylinder
   that two planes meeting along its axis do not explain as well either (`facets_rms`,
   `FACETS_MARGIN`: a box's rounded edge, a chair slat, a book's spine), goes first, a
   sphere before a cylinder unless the cylinder scores clearly more (``plane_preference``),
   else the plane (the points path's choice rule, `_choose`, checks likewise); the winner's
   inliers, split into image-connected pieces, each of at least ``min_px`` pixels, leave the
   remaining pixels; a component whose winner has no such piece is left;
4. pieces of one shape that touch in the image and that one refit explains are merged
   (`_merge_adjacent`, the points path's `decompose.merge`).

Departures from the paper and the points path: no voxel grid, no KD-tree, no Euclidean
clustering of the residual (the image components and links stand for the segments and the
clustering), hypotheses scored on at most `SAMPLE_PX` pixels, no Levenberg-Marquardt refit
(closed-form refits only), curved radii at most `MAX_RADIUS_M`, and a curved fit is tested
against planes on its own inliers (`FLAT_SHARE`, not the segment-wide ``plane_preference``)
and a cylinder against a pair of facets (not in the paper; session 9);
no separate thin pass: cylinders a few pixels across are components (or pieces) of their own.
Tuned on pcl_milk_cartoon_clorox, mosd_learn33 and the generated kitchen frame (session 8);
`FACETS_MARGIN` set on all 12 recorded frames against the lead's annotation
(`bench/curved_truth.py`, session 9: no frame held out).

References
----------
.. [1] P. Kaiser, T. Asfour et al., "Validation of Whole-Body Loco-Manipulation Affordances
       for Pushability and Liftability", IEEE-RAS Humanoids 2015 (Algorithm 1).
.. [2] P. F. Proença, Y. Gao, "Fast Cylinder and Plane Extraction from Depth Cameras for
       Visual Odometry", IROS 2018 (CAPE).
.. [3] C. Feng, Y. Taguchi, V. R. Kamat, "Fast Plane Extraction in Organized Point Clouds
       Using Agglomerative Hierarchical Clustering", ICRA 2014 (PEAC).
"""

from __future__ import annotations

from functools import partial

import numpy as np

from ..components import connected_components
from ..decompose._fits import _seed_for, _thresholds
from ..fit import cylinder as cylinder_fit
from ..fit import ransac
from ..fit import sphere as sphere_fit
from ..noise import NOISE_MODELS
from .residual import ResidualFit, block_moments, normals_at

#: Hypotheses per shape and iteration, the pixels they are scored on, the partner distance.
N_HYPOTHESES = 48
SAMPLE_PX = 1500
PAIR_PX = (3, 14)
#: Largest clutter cylinder or sphere, m: fatter ones span whole cells, which the grid's
#: cylinder stage fits (`cylinders`); here a larger radius is a curved fit of flat scraps.
MAX_RADIUS_M = 0.2


def residual_components(
    grid_index: np.ndarray, shape: tuple[int, int], pts: np.ndarray, link_m: np.ndarray
) -> np.ndarray:
    """(N,) component of each residual pixel (-1 none): ``grid_index`` (N,) their flat image
    indices (increasing), ``pts`` (N, 3) their points, ``link_m`` (N,) the largest distance at
    which a pixel links to its right or lower neighbour. Components numbered by size, largest
    first; with the links (two (E,) index arrays into ``pts``)."""
    h, w = shape
    at = np.full(h * w, -1, dtype=np.int64)
    at[grid_index] = np.arange(len(grid_index))
    rows, cols = [], []
    col = grid_index % w
    for step, edge in ((1, col < w - 1), (w, grid_index < (h - 1) * w)):
        a = np.flatnonzero(edge)
        b = at[grid_index[a] + step]
        a, b = a[b >= 0], b[b >= 0]
        d = np.linalg.norm(pts[a] - pts[b], axis=1)
        ok = d <= np.minimum(link_m[a], link_m[b])
        rows.append(a[ok])
        cols.append(b[ok])
    rows_a, cols_a = np.concatenate(rows), np.concatenate(cols)
    lab = connected_components(len(grid_index), rows_a, cols_a)
    sizes = np.bincount(lab)
    order = np.argsort(-sizes, kind="stable")
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    return rank[lab], rows_a, cols_a


#: A curved fit is flat when a plane scores this share of its MSAC score on its inliers
#: (the points path's ``plane_preference`` is 0.8: a 4 cm mug 1 m away, ε 6 mm, scores 0.84
#: as a plane; the flat scraps of the generated frames 0.95-0.97).
FLAT_SHARE = 0.9
#: A plane taking this share of a component's remaining pixels ends its search: no curved
#: model would be tested (the flat test rejects it on those inliers anyway).
FLAT_COVER = 0.97
#: Largest normal radius of curved shapes' hypotheses and tests, m.
CURVED_RADIUS_M = 0.035
#: Normal radii (m): each pixel takes the smallest that spans four depth steps at its range.
RADII_M = (0.012, 0.02, 0.035, 0.06, 0.1, 0.15)


def ranged_normals(pts, z, r_min, r_max, params, cams, moments=None) -> np.ndarray:
    """(N, 3) block normals (`residual.block_normals`), each at the smallest radius of `RADII_M`
    in [``r_min``, ``r_max``] that spans four depth-quantisation steps q(z) at the pixel's
    range (the points path's `_normal_radius`: fine normals at 3 m are quantisation noise;
    ``r_max`` keeps curved shapes' normals from blurring across a 4 cm mug). ``moments``: a
    dict {radius: `residual.block_moments` of ``pts``} filled and reused across calls on the
    same points (the flat and the curved normals share radii)."""
    q = NOISE_MODELS[params.sensor].quant_per_m * z**2
    levels = np.array([r for r in RADII_M if r_min <= r <= r_max] or [r_min])
    want = np.minimum(np.searchsorted(levels, np.clip(4.0 * q, r_min, levels[-1])), len(levels) - 1)
    out = np.full(pts.shape, np.nan)
    moments = {} if moments is None else moments
    for k in np.unique(want).tolist():
        r = float(levels[k])
        if r not in moments:
            moments[r] = block_moments(pts, r)
        sel = np.flatnonzero(want == k)
        out[sel] = normals_at(pts, moments[r], sel, cams)
    return out


def _plane_refit(p: np.ndarray) -> dict:
    mu = p.mean(axis=0)
    _, vec = np.linalg.eigh(np.cov((p - mu).T))
    n = vec[:, 0]
    return {"normal": n, "offset": float(-n @ mu)}


def _sphere_refit(p: np.ndarray) -> dict | None:
    a = np.c_[2.0 * p, np.ones(len(p))]
    sol, *_ = np.linalg.lstsq(a, (p * p).sum(axis=1), rcond=None)
    c = sol[:3]
    r2 = sol[3] + c @ c
    if not r2 > 0:
        return None
    return {"center": c, "radius": float(np.sqrt(r2))}


def _cylinder_refit(p: np.ndarray, n: np.ndarray, axis0: np.ndarray) -> dict | None:
    """Axis: the direction the normals are most nearly perpendicular to (CAPE's cylinder
    axis from cell normals), kept near the hypothesis; then a circle in the plane across it."""
    from .cylinders import fit_circle

    ok = np.isfinite(n).all(axis=1)
    if ok.sum() >= 10:
        _, vec = np.linalg.eigh(n[ok].T @ n[ok])
        axis = vec[:, 0]
        if abs(axis @ axis0) < np.cos(np.deg2rad(20.0)):
            axis = axis0
    else:
        axis = axis0
    e1, e2 = cylinder_fit.orthonormal(axis)
    mu = p.mean(axis=0)
    q = p - mu
    c2, r = fit_circle(q @ e1, q @ e2, iterations=3)
    return {"axis": axis, "axis_point": mu + c2[0] * e1 + c2[1] * e2, "radius": r}


def _refit(shape: str, params: dict, p: np.ndarray, n: np.ndarray) -> dict | None:
    if shape == "plane":
        return _plane_refit(p)
    if shape == "sphere":
        return _sphere_refit(p)
    return _cylinder_refit(p, n, np.asarray(params["axis"]))


def _surface_normals(shape: str, params: dict, p: np.ndarray) -> np.ndarray:
    if shape == "plane":
        return np.broadcast_to(np.asarray(params["normal"]), p.shape)
    if shape == "sphere":
        v = p - params["center"]
    else:
        axis = np.asarray(params["axis"])
        v = p - params["axis_point"]
        v = v - np.outer(v @ axis, axis)
    return v / np.maximum(np.linalg.norm(v, axis=1, keepdims=True), 1e-12)


def arc_deg(shape: str, params: dict, p: np.ndarray) -> float:
    """How far round a cylinder's axis (deg, 15° bins holding ≥ 1 % of the points) or across a
    sphere's cap (the 95 % range of angles along the narrower of its two principal directions)
    ``p`` reach."""
    u = _surface_normals(shape, params, p)
    if shape == "sphere":  # the narrower of the two spreads across the cap
        m = u.mean(axis=0)
        m /= max(np.linalg.norm(m), 1e-12)
        t = u - np.outer(u @ m, m)
        _, vec = np.linalg.eigh(t.T @ t)
        ang = np.degrees(np.arcsin(np.clip(t @ vec[:, 1:], -1.0, 1.0)))
        lo, hi = np.percentile(ang, [2.5, 97.5], axis=0)
        return float((hi - lo).min())
    e1, e2 = cylinder_fit.orthonormal(np.asarray(params["axis"]))
    phi = np.arctan2(u @ e2, u @ e1)
    bins = np.bincount(((phi + np.pi) / np.deg2rad(15.0)).astype(int).clip(0, 23), minlength=24)
    return 15.0 * int((bins >= max(2, 0.01 * len(p))).sum())


#: A clutter cylinder must fit its inliers better (RMS) than two planes meeting along its
#: axis do (`facets_rms`), by this factor: a box's rounded edge, a chair slat's face and its
#: rounded edge fit a circle within the noise, but two facets fit them as well (RMS ratio two
#: facets / cylinder 0.5-0.99 on the recorded frames' false fits), where a mug's or a tin's
#: side, seen over the same arc, needs the circle (1.02-8.3; a real bottle neck with a wider
#: cap, 0.87, is lost);
#: tested on a hypothesis's inliers and again on each piece the pass keeps (session 9,
#: `bench/curved_truth.py`; 1.05 lost a 7-Scenes mug piece at 1.02 on one seed).
FACETS_MARGIN = 1.0
#: Where the two facets may meet: these quantiles of the angle round the axis.
FACET_SPLITS = (0.2, 0.35, 0.5, 0.65, 0.8)


def _rms_plane(p: np.ndarray) -> float:
    """RMS distance of ``p`` from its total-least-squares plane."""
    q = p - p.mean(axis=0)
    return float(np.sqrt(max(np.linalg.eigvalsh(q.T @ q)[0], 0.0) / len(p)))


def facets_rms(params: dict, p: np.ndarray) -> float:
    """RMS distance of ``p`` from the best pair of planes that splits them along the angle
    round the cylinder's axis (``params``), at one of `FACET_SPLITS`: the piecewise-flat
    model a cylinder must beat (an edge between two faces, a face with a rounded rim)."""
    axis = np.asarray(params["axis"])
    e1, e2 = cylinder_fit.orthonormal(axis)
    v = p - params["axis_point"]
    phi = np.arctan2(v @ e2, v @ e1)
    phi = np.mod(phi - np.median(phi) + np.pi, 2 * np.pi)  # no wrap inside the visible arc
    order = np.argsort(phi, kind="stable")
    best = np.inf
    for q in FACET_SPLITS:
        k = int(q * len(p))
        if k < 10 or len(p) - k < 10:
            continue
        a, b = p[order[:k]], p[order[k:]]
        best = min(best, (_rms_plane(a) ** 2 * len(a) + _rms_plane(b) ** 2 * len(b)) / len(p))
    return float(np.sqrt(best))


def _faceted(params: dict, p: np.ndarray) -> bool:
    """Do two planes (`facets_rms`) explain a cylinder's inliers ``p`` about as well as it?"""
    d = ransac.distance("cylinder", params, p)
    return FACETS_MARGIN * float(np.sqrt(np.mean(d * d))) >= facets_rms(params, p)


def _hypotheses(shape, p, n, sub, partner_of, rng, radius_range):
    """A batch of ``shape`` hypotheses from pixels of ``sub`` (and their image partners)."""
    k = N_HYPOTHESES
    seeds = sub[rng.integers(len(sub), size=k)]
    if shape == "plane":
        nn = n[seeds]
        ok = np.isfinite(nn).all(axis=1)
        nn, pp = nn[ok], p[seeds[ok]]
        return {"normal": nn, "offset": -np.einsum("kj,kj->k", nn, pp)}
    mate = partner_of(seeds, rng)
    ok = (mate >= 0) & np.isfinite(n[seeds]).all(axis=1)
    ok &= np.isfinite(n[np.maximum(mate, 0)]).all(axis=1)
    seeds, mate = seeds[ok], mate[ok]
    if not len(seeds):
        return None
    idx = np.stack([seeds, mate], axis=1)
    mod = cylinder_fit if shape == "cylinder" else sphere_fit
    batch, good = mod.from_samples(p[idx], n[idx], 0.0, radius_range)
    if not good.any():
        return None
    return {key: value[good] for key, value in batch.items()}


def _score(shape, hyp, p, n, eps, cos_min):
    return ransac.score_single(shape, hyp, p, n, eps, cos_min)


def _best_of_shape(shape, p, nrm, eps, cos_min, remaining, sub, partner_of, rng, radii, params):
    """The best ``shape`` hypothesis on ``sub``, refitted on its inliers among ``remaining``:
    (score, params, inlier mask over ``remaining``) or None."""
    batch = _hypotheses(shape, p, nrm, sub, partner_of, rng, radii.get(shape))
    if batch is None or not len(batch[next(iter(batch))]):
        return None
    _, scores = ransac.scores_by_block(ransac.SHAPES[shape], batch, p[sub], nrm[sub], eps[sub],
                                       cos_min[sub])  # fmt: skip
    hyp = ransac.one(batch, int(np.argmax(scores)))
    pr, nr, er, cr = p[remaining], nrm[remaining], eps[remaining], cos_min[remaining]
    for _ in range(2):  # refit on the inliers among all remaining pixels, twice
        inl, _s = _score(shape, hyp, pr, nr, er, cr)
        if inl.sum() < 20:
            return None
        hyp = _refit(shape, hyp, pr[inl], nr[inl])
        if hyp is None:
            return None
    if shape != "plane":
        lo, hi = radii[shape]
        if not lo <= hyp["radius"] <= hi:
            return None
    inl, score = _score(shape, hyp, pr, nr, er, cr)
    if inl.sum() < 20:
        return None
    if shape != "plane" and arc_deg(shape, hyp, pr[inl]) < params.min_arc_deg:
        return None
    if shape == "cylinder" and _faceted(hyp, pr[inl]):
        return None
    return score, hyp, inl


def _flat_explains(curved, p, n_flat, eps, cos_min, idx, rng, plane, params) -> bool:
    """Does a plane explain the curved fit's inliers ``idx`` nearly as well (at least
    `FLAT_SHARE` of its score)? The best plane of the component and the best of
    plane hypotheses drawn on those inliers are tried (the points path's `_flat_explains`)."""
    want = FLAT_SHARE * curved
    sel = idx if len(idx) <= SAMPLE_PX else rng.choice(idx, SAMPLE_PX, replace=False)
    scale = len(idx) / len(sel)
    tries = [] if plane is None else [ransac.batch_of(plane)]
    seeds = sel[rng.integers(len(sel), size=N_HYPOTHESES // 2)]
    nn = n_flat[seeds]
    ok = np.isfinite(nn).all(axis=1)
    if ok.any():
        nn = nn[ok]
        tries.append({"normal": nn, "offset": -np.einsum("kj,kj->k", nn, p[seeds[ok]])})
    for batch in tries:
        _, sc = ransac.scores_by_block(ransac.SHAPES["plane"], batch, p[sel], n_flat[sel],
                                       eps[sel], cos_min[sel])  # fmt: skip
        if scale * sc.max() >= want:
            return True
    return False


def _fit_component(p, n_flat, n_curved, eps, cos_min, partner_of, split, params, min_px, seed,
                   comp):  # fmt: skip
    """Algorithm 1 on one component: [(shape, params, member indices into p, iteration)]."""
    remaining = np.arange(len(p))
    out = []
    radii = {
        "cylinder": (params.radius_range_m[0], min(params.radius_range_m[1], MAX_RADIUS_M)),
        "sphere": (
            params.sphere_radius_range_m[0],
            min(params.sphere_radius_range_m[1], MAX_RADIUS_M),
        ),
    }
    for it in range(32):
        if len(remaining) < min_px:
            break
        rng = np.random.default_rng(_seed_for(seed, comp, it))
        sub = (
            remaining
            if len(remaining) <= SAMPLE_PX
            else rng.choice(remaining, SAMPLE_PX, replace=False)
        )
        alive = np.zeros(len(p), dtype=bool)
        alive[remaining] = True

        mates = partial(partner_of, alive=alive)
        best = {}
        for shape, nrm in (("plane", n_flat), ("cylinder", n_curved), ("sphere", n_curved)):
            got = _best_of_shape(shape, p, nrm, eps, cos_min, remaining, sub, mates, rng, radii,
                                 params)  # fmt: skip
            if got is not None:
                best[shape] = got
            if shape == "plane" and got is not None and got[2].mean() >= FLAT_COVER:
                break  # one plane takes (nearly) every remaining pixel: no curved model to try
        if not best:
            break
        plane = best["plane"][1] if "plane" in best else None
        curved = [
            s for s in ("cylinder", "sphere") if s in best and best[s][2].sum() >= min_px
            and not _flat_explains(best[s][0], p, n_flat, eps, cos_min, remaining[best[s][2]],
                                   rng, plane, params)
        ]  # fmt: skip
        if curved:  # not flat: it goes first, the plane is drawn again on what it leaves
            win = max(curved, key=lambda s: best[s][0])
            # a sphere seen across its cap in both directions (`arc_deg`) is the narrower
            # model: it wins unless the cylinder explains clearly more
            if "sphere" in curved and best["sphere"][0] >= params.plane_preference * best[win][0]:
                win = "sphere"
        elif "plane" in best:
            win = "plane"
        else:
            break
        _, hyp, inl = best[win]
        taken = remaining[inl]
        pieces = [q for q in split(taken) if len(q) >= min_px]
        if not pieces:
            break
        for q in pieces:
            out.append((win, hyp, q, it))
        used = np.zeros(len(p), dtype=bool)
        used[np.concatenate(pieces)] = True
        remaining = remaining[~used[remaining]]
    return out


def _image_partners(seeds, rng, alive, *, px, at, shape):
    """For each local pixel of ``seeds``, a partner of the same component (``at``: flat image
    index → local index, -1 elsewhere) `PAIR_PX` pixels away in a random direction, or -1
    where that pixel is not one of the component's ``alive`` pixels; ``px`` the local pixels'
    flat image indices."""
    h, w = shape
    r = rng.integers(PAIR_PX[0], PAIR_PX[1] + 1, size=len(seeds))
    ang = rng.random(len(seeds)) * 2 * np.pi
    u = px[seeds] % w + np.rint(r * np.cos(ang)).astype(np.int64)
    v = px[seeds] // w + np.rint(r * np.sin(ang)).astype(np.int64)
    inside = (u >= 0) & (u < w) & (v >= 0) & (v < h)
    mate = np.full(len(seeds), -1, dtype=np.int64)
    mate[inside] = at[v[inside] * w + u[inside]]
    hit = mate >= 0
    mate[hit] = np.where(alive[mate[hit]], mate[hit], -1)
    return mate


def _pieces(idx, *, la, lb, n):
    """The image-connected pieces of the local pixels ``idx`` of a component of ``n`` pixels
    whose links are ``la``-``lb``."""
    mine = np.zeros(n, dtype=bool)
    mine[idx] = True
    sel = mine[la] & mine[lb]
    pos = np.full(n, -1, dtype=np.int64)
    pos[idx] = np.arange(len(idx))
    lab = connected_components(len(idx), pos[la[sel]], pos[lb[sel]])
    o = np.argsort(lab, kind="stable")
    cuts = np.flatnonzero(np.diff(lab[o])) + 1
    return [idx[g] for g in np.split(o, cuts)]


def _merge_adjacent(fits, p, n_flat, n_curved, eps, la, lb):
    """Join fits of one shape that touch in the image (a link between their pixels) where one
    refit explains their union about as well as each its own pixels (inlier fraction within ε
    at least 90 % of the lower of theirs): one surface that the sequential loop took in two
    pieces (the points path's `decompose.merge`, with image links for its distance test)."""
    fits = list(fits)
    while len(fits) > 1:
        owner = np.full(len(p), -1, dtype=np.int64)
        for k, f in enumerate(fits):
            owner[f[2]] = k
        a, b = owner[la], owner[lb]
        pair = (a >= 0) & (b >= 0) & (a != b)
        if not pair.any():
            break
        keys = np.unique(np.minimum(a[pair], b[pair]) * len(fits) + np.maximum(a[pair], b[pair]))
        done = False
        for key in keys.tolist():
            i, j = divmod(key, len(fits))
            (si, pi, ii, ti), (sj, pj, ij, _) = fits[i], fits[j]
            if si != sj:
                continue
            nrm = n_flat if si == "plane" else n_curved
            union = np.concatenate([ii, ij])
            new = _refit(si, pi if len(ii) >= len(ij) else pj, p[union], nrm[union])
            if new is None:
                continue

            def frac(prm, idx, shape=si):
                return float(np.mean(ransac.distance(shape, prm, p[idx]) <= eps[idx]))

            if frac(new, union) >= 0.9 * min(frac(pi, ii), frac(pj, ij)):
                fits[i] = (si, new, union, ti)
                del fits[j]
                done = True
                break
        if not done:
            break
    return fits


def clutter_pass(
    raw: np.ndarray,
    raw_label: np.ndarray,
    valid_idx: np.ndarray,
    shape: tuple[int, int],
    origin: np.ndarray,
    params,
    *,
    seed: int,
    min_px: int,
    link_eps: float = 2.0,
) -> list[ResidualFit]:
    """Primitives of the raw points ``raw`` (N, 3) whose ``raw_label`` is -1, found per image
    component; ``valid_idx`` (N,) their flat pixel indices in the ``shape`` (H, W) image,
    ``origin`` the sensor (3,), ``params`` the points path's `ExtractParams` (thresholds, radii,
    ``min_arc_deg``, ``plane_preference``). Returns the fits of at least ``min_px`` pixels,
    largest first; their ``raw`` sets (indices into ``raw``) are disjoint."""
    left = np.flatnonzero(raw_label < 0)
    if len(left) < min_px:
        return []
    pts = np.take(raw, left, axis=0)
    cams = np.asarray(origin, dtype=np.float64).reshape(1, 3)
    z = np.linalg.norm(pts - cams[0], axis=1)
    eps, cos_min = _thresholds(z, params, floor_m=0.4 * params.voxel_m)
    pix = valid_idx[left]
    comp, e_a, e_b = residual_components(pix, shape, pts, link_eps * eps)
    sizes = np.bincount(comp)
    big = np.flatnonzero(sizes >= min_px)
    if not len(big):
        return []
    in_big = sizes[comp] >= min_px
    keep = np.flatnonzero(in_big)
    pts_k = pts[keep]
    moments: dict = {}
    n_flat = ranged_normals(pts_k, z[keep], params.normal_radius_m, 0.15, params, cams, moments)
    r_fine = max(3 * params.thin_voxel_m, 0.012)  # the thin pass's normal radius
    n_curved = ranged_normals(pts_k, z[keep], r_fine, CURVED_RADIUS_M, params, cams, moments)
    h, w = shape
    at = np.full(h * w, -1, dtype=np.int64)
    comp_k = comp[keep]
    order = np.argsort(comp_k, kind="stable")
    starts = np.searchsorted(comp_k[order], big)
    ends = np.searchsorted(comp_k[order], big, side="right")
    # the links of each component, as indices into ``keep``
    k_of = np.full(len(pts), -1, dtype=np.int64)
    k_of[keep] = np.arange(len(keep))
    on = in_big[e_a]
    e_a, e_b = k_of[e_a[on]], k_of[e_b[on]]
    e_comp = comp_k[e_a]
    e_order = np.argsort(e_comp, kind="stable")
    e_starts = np.searchsorted(e_comp[e_order], big)
    e_ends = np.searchsorted(e_comp[e_order], big, side="right")
    local_of = np.full(len(keep), -1, dtype=np.int64)
    found = []
    for j, c in enumerate(big.tolist()):
        members = order[starts[j] : ends[j]]  # indices into keep
        local_of[members] = np.arange(len(members))
        px = pix[keep[members]]
        at[px] = np.arange(len(members))
        ee = e_order[e_starts[j] : e_ends[j]]
        la, lb = local_of[e_a[ee]], local_of[e_b[ee]]

        partner_of = partial(_image_partners, px=px, at=at, shape=shape)
        split = partial(_pieces, la=la, lb=lb, n=len(members))
        fits = _fit_component(
            pts_k[members], n_flat[members], n_curved[members], eps[keep[members]],
            cos_min[keep[members]], partner_of, split, params, min_px, seed, c,
        )  # fmt: skip
        at[px] = -1
        fits = _merge_adjacent(fits, pts_k[members], n_flat[members], n_curved[members],
                               eps[keep[members]], la, lb)  # fmt: skip
        # each cylinder piece once more on its own pixels: a piece of a winner's inliers, or a
        # merged refit, may be the flat part that two facets explain
        fits = [f for f in fits if f[0] != "cylinder" or not _faceted(f[1], pts_k[members[f[2]]])]
        for shp, prm, idx, it in fits:
            found.append(ResidualFit(shp, prm, left[keep[members[idx]]], c, it))
    found.sort(key=lambda f: -len(f.raw))
    return found
