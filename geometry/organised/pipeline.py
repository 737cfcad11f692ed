"""`extract_organised`: the organised-frame path from a depth image to typed primitives."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ..fit import plane as plane_fit
from ..noise import NOISE_MODELS
from ..primitives import Cylinder, Plane, Sphere
from ..properties import build_primitive, floor_height
from ..scene import Scene
from .cells import cell_planes
from .clutter import clutter_pass
from .cylinders import _surface_distance, cylinder_of_segment, fit_circle, grow_cylinder
from .grid import grid_shape
from .grow import grow_planes, grow_smooth, merge_regions
from .merge import merge_planes
from .params import GridParams
from .refine import assign_pixels, members_of, pixel_normals
from .residual import block_normals, residual_pass


@dataclass(eq=False)
class _Fit:
    """One primitive while the path runs: what `floor_height` reads (shape, params, raw)."""

    shape: str
    params: dict
    cells: np.ndarray  # (C,) bool
    segment: int
    raw: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))  # valid idx
    seed: int = 0  # the seed of the Algorithm 1 iteration that found it (residual, thin)


def _dominant_plane_cells(normal: np.ndarray, mask: np.ndarray, angle_deg: float) -> np.ndarray:
    """Cells of ``mask`` whose normal is within ``angle_deg`` of the most common normal of the
    segment (its largest flat part), (C,) bool; CAPE separates them by its cell RANSAC."""
    idx = np.flatnonzero(mask)
    probe = normal[idx[:: max(1, len(idx) // 200)]]
    near = np.abs(probe @ normal[idx].T) >= np.cos(np.deg2rad(angle_deg))
    best = probe[np.argmax(near.sum(axis=1))]
    out = np.zeros(len(mask), dtype=bool)
    out[idx] = np.abs(normal[idx] @ best) >= np.cos(np.deg2rad(angle_deg))
    return out


def _thin_cylinders(fits, raw, raw_label, origin, params, seed):
    """The points path's thin pass (:mod:`afford.geometry.decompose.thin`) on the pixels no
    grid primitive took: rails, legs and handles a few pixels across, which no cell resolves;
    its cylinders, and the grid's, refitted along the sensor rays as there
    (`refit._final_refit`). Its normals are the residual pass's moment normals
    (`residual.block_normals`), not open3d's."""
    from ..decompose.refit import _final_refit
    from ..decompose.thin import _thin_pass

    cams = origin.reshape(1, 3)
    z_raw = np.linalg.norm(raw - origin, axis=1)
    found: list = [None] * len(fits)  # the thin pass reads only the fits it adds
    raw_label = raw_label.copy()
    _thin_pass(raw, raw_label, z_raw, cams, cams, params, seed, found, normals_of=block_normals)
    origins = np.broadcast_to(origin, raw.shape)
    free = np.flatnonzero(raw_label < 0)
    out = list(fits)
    for f, idx in zip(fits, members_of(raw_label, len(fits)), strict=True):
        if f.shape == "cylinder":  # the grid's circle fit, refitted along the rays
            f.raw = idx
            _final_refit(f, raw, origins, params, free=free)
    for k in range(len(fits), len(found)):
        f = found[k]
        f.raw = np.flatnonzero(raw_label == k)
        if len(f.raw) < params.thin_tau_min:
            raw_label[f.raw] = -1
            continue
        _final_refit(f, raw, origins, params, free=free)
        raw_label[f.raw] = len(out)
        out.append(_Fit(f.shape, f.params, np.zeros(0, dtype=bool), f.segment, f.raw, f.seed))
    return out, raw_label


def _join_rims(fits, label, points, valid, eps_px, cells, reach_cells, loose=(), min_px=0):
    """The valid pixels no primitive took join the surface nearest them within their distance
    threshold, ``reach_cells`` cells round its own, by distance alone (in place on ``label``):
    the normal test of the refinement leaves the rims of planes and objects whose pixel
    normals straddle an edge, which the points path's assignment (`decompose.assign`), by
    distance too, labels. Only fits with cells take part (the residual and thin fits have
    none; their pixels were all taken by distance already). The fits of ``loose`` (fit
    indices: the clutter pass's) yield too: one with at least half of its pixels on a grid
    surface is a scrap of it, those pixels join it and the rest stay only if ``min_px``.
    Curved ones as well as planes (session 9): a clutter cylinder half on a grid cylinder is
    a rim or a foot of it (the clorox bottle's), one half on a grid plane a curved fit of
    the plane's rounded edge (chair slats, a cabinet's top edge, a box's corner)."""
    ids = [k for k, f in enumerate(fits) if len(f.cells) and f.cells.any()]
    if not ids:
        return
    surfaces = [(fits[k].shape, fits[k].params, fits[k].cells) for k in ids]
    free = valid & ((label < 0) | np.isin(label, loose))
    got = assign_pixels(points, free, eps_px, cells.pixels, cells.shape, surfaces,
                        reach_cells=reach_cells)  # fmt: skip
    hit = got >= 0
    for k in loose:  # a clutter fit keeps its pixels unless it is a scrap of a grid surface
        mine = label == k
        moved = mine & hit
        if moved.sum() < 0.5 * mine.sum():
            hit &= ~mine
        elif (mine & ~hit).sum() < min_px:
            label[mine & ~hit] = -1
    label[hit] = np.asarray(ids)[got[hit]]


def _drop_empty(fits, label):
    """The fits that still label a pixel (the rims may take a clutter plane's), ``label``
    renumbered to them."""
    n = np.bincount(label[label >= 0], minlength=len(fits))
    keep = np.flatnonzero(n > 0)
    if len(keep) == len(fits):
        return fits, label
    remap = np.full(len(fits) + 1, -1, dtype=np.int64)
    remap[keep] = np.arange(len(keep))
    return [fits[k] for k in keep.tolist()], remap[label]


def _refit(fit: _Fit, points: np.ndarray, idx: np.ndarray) -> None:
    """Refit ``fit.params`` on its labelled points ``points[idx]`` (in place); a plane
    gathers only the every k-th it fits to."""
    if len(idx) < 50:
        return
    if fit.shape == "plane":
        # plain TLS on the inliers: a robust refit's scale (MAD) is 0 on a far wall whose
        # depths sit mostly on one quantisation step, and it returns that step's plane
        q = np.take(points, idx[:: max(1, len(idx) // 20000)], axis=0)
        fit.params = plane_fit.refine(q, q, fit.params)
        return
    from ..fit.cylinder import orthonormal

    pts = np.take(points, idx, axis=0)
    axis = np.asarray(fit.params["axis"])
    e1, e2 = orthonormal(axis)
    centre = pts.mean(axis=0)
    q = pts - centre
    c2, r = fit_circle(q @ e1, q @ e2)
    lo, hi = 0.8 * fit.params["radius"], 1.25 * fit.params["radius"]
    if lo <= r <= hi:
        fit.params = {"axis": axis, "axis_point": centre + c2[0] * e1 + c2[1] * e2, "radius": r}


def extract_organised(
    scene: Scene,
    *,
    params=None,
    grid: GridParams | None = None,
    seed: int = 0,
    progress=None,
):
    """Planes, cylinders and spheres of one organised frame, found on its image grid first.

    Parameters
    ----------
    scene : Scene
        One organised frame (:func:`~afford.geometry.organised.grid_shape` is not None).
    params : ExtractParams, optional
        The points path's parameters (its defaults when omitted, as in `extract_primitives`);
        ``sensor``, ``eps_min_m``/``eps_max_m``, ``radius_range_m``, ``min_arc_deg`` and
        ``attachment`` apply here too.
    grid : GridParams, optional
        The image-grid tuning; defaults tuned on mosd_learn0/learn33 and pcl_office1.
    seed : int
        Seeds the residual and thin passes' RANSAC (the grid stages draw no random numbers).
    progress : callable(stage, fraction), optional

    Returns
    -------
    Extraction
        As :func:`afford.geometry.decompose.extract_primitives` returns it: primitives,
        labels per input point, segments (the cell region of each pixel), ``timings_s`` per
        stage (``cells``, ``grow``, ``cylinders``, ``pixels``, ``residual``, ``thin``, ``rims``,
        ``properties``, ``attachment``, ``extract_total``) and stats.

    Notes
    -----
    1. ``cells`` (`cells`): moments and plane of every ``cell_px`` cell, planarity by the noise.
    2. ``grow`` (`grow`): plane regions grown over planar cells, then merged (CAPE, PEAC).
    3. ``cylinders`` (`cylinders`): smooth segments of the cells left, tested as cylinders.
    4. ``pixels`` (`refine`): every valid pixel near a primitive's cells joins the nearest
       surface within its threshold; primitives refitted on their pixels, assigned once more.
    5. ``residual``: the paper's Algorithm 1 on the valid pixels no grid primitive took
       (clutter: small planes, cylinders, spheres), per connected component of them on the
       image grid (`clutter`, ``GridParams.residual_fits="components"``, the default), or as
       the points path runs it on their voxels (`residual`, ``"algorithm1"``).
    6. ``thin`` (with ``"algorithm1"`` and ``GridParams.thin_pass``): the points path's thin
       pass on the pixels still left, on moment normals; cylinders refitted along the rays.
    7. ``rims``: the pixels still free join the nearest grid surface by distance alone, and
       so do the clutter planes that are scraps of one (half their pixels on it).
    8. ``properties``, ``attachment``: as on the points path (`afford.geometry.properties`,
       `afford.geometry.attachment`).

    Departures from the points path: the large surfaces come from the image grid (no voxel
    grid, no KD-tree neighbourhoods, no RANSAC: the grid gives neighbours and the cells'
    moments the fits); RANSAC runs only on what they leave (steps 5-6), which the comparison
    bench (``bench/organised.py``) measures against the points path.
    """
    from ..decompose.params import Extraction, ExtractParams

    params = params or ExtractParams()
    if grid is None:  # the clutter stage (5) only when asked for; the thin pass (6) belongs
        grid = GridParams(residual_pass=params.grid_clutter)  # to residual_fits="algorithm1"
    notify = progress or (lambda stage, frac: None)
    timings: dict[str, float] = {}
    started = time.perf_counter()
    tick = [started]

    def stage(name: str) -> None:
        now = time.perf_counter()
        timings[name] = now - tick[0]
        tick[0] = now
        notify(name, 1.0)

    shape = grid_shape(scene)
    if shape is None:
        raise ValueError("the grid path needs one organised frame (width × height points)")
    if scene.n_valid < params.tau_min:
        raise ValueError(f"{scene.n_valid} valid points, fewer than tau_min = {params.tau_min}")
    points, valid = scene.points, scene.valid
    origin = np.asarray(scene.camera_origins, dtype=np.float64).reshape(3)
    noise = NOISE_MODELS[params.sensor]
    cells = cell_planes(
        points, valid, shape, origin, noise, cell_px=grid.cell_px,
        min_valid_fraction=grid.min_valid_fraction, planar_sigmas=grid.planar_sigmas,
    )  # fmt: skip
    stage("cells")

    sigma_cell = noise.sigma(cells.range_m)
    enough = cells.count >= grid.min_valid_fraction * grid.cell_px**2
    with np.errstate(invalid="ignore"):
        smooth_ok = enough & (cells.rms <= 2.0 * grid.planar_sigmas * sigma_cell)
    smooth = grow_smooth(
        cells, smooth_ok, noise, smooth_angle_deg=grid.smooth_angle_deg,
        eps_sigmas=grid.plane_eps_sigmas,
    )  # fmt: skip
    eps_px = np.full(len(valid), np.inf)
    rng = np.linalg.norm(points[valid] - origin, axis=1)
    eps_px[valid] = np.clip(
        grid.pixel_eps_sigmas * noise.sigma(rng), params.eps_min_m, params.eps_max_m
    )
    fits: list[_Fit] = []
    seg = smooth >= 0  # pixels per segment (exact sums: integer counts)
    seg_px = np.bincount(smooth[seg], weights=cells.count[seg]) if seg.any() else np.zeros(0)
    for s in np.flatnonzero(seg_px >= grid.min_cylinder_px).tolist():
        m = smooth == s  # CAPE: a smooth segment is a cylinder or left to the planes
        pix = cells.pixels[m].ravel()
        pix = pix[valid[pix]]
        cyl = cylinder_of_segment(
            points, cells.normal[m], radius_range_m=params.radius_range_m,
            min_arc_deg=grid.min_arc_deg, eps_m=eps_px, pix=pix,
        )  # fmt: skip
        if cyl is None:  # a floor that runs smoothly into a curved wall: try without it
            m = m & ~_dominant_plane_cells(cells.normal, m, grid.plane_angle_deg)
            pix = cells.pixels[m].ravel()
            pix = pix[valid[pix]]
            if len(pix) >= grid.min_cylinder_px:
                cyl = cylinder_of_segment(
                    points, cells.normal[m], radius_range_m=params.radius_range_m,
                    min_arc_deg=grid.min_arc_deg, eps_m=eps_px, pix=pix,
                )  # fmt: skip
        if cyl is not None:
            f = _Fit("cylinder", cyl, m, len(fits))
            for _ in range(2):  # grow over the cells on it, refit on their pixels
                f.cells = grow_cylinder(f.params, f.cells, points, valid, eps_px, cells.pixels,
                                        cells.shape)  # fmt: skip
                pix = cells.pixels[f.cells].ravel()
                pix = pix[valid[pix]]
                on = _surface_distance(f.params, np.take(points, pix, axis=0)) <= eps_px[pix]
                _refit(f, points, pix[on])
            fits.append(f)
    in_cylinder = np.zeros(len(cells.count), dtype=bool)
    for f in fits:
        in_cylinder |= f.cells
    stage("cylinders")

    region = grow_planes(
        cells, noise, origin, plane_angle_deg=grid.plane_angle_deg,
        plane_eps_sigmas=grid.plane_eps_sigmas, candidates=cells.planar & ~in_cylinder,
    )  # fmt: skip
    region = merge_regions(
        cells, region, noise, plane_angle_deg=grid.plane_angle_deg,
        planar_sigmas=grid.planar_sigmas, gap_cells=grid.merge_gap_cells,
    )  # fmt: skip
    if (region >= 0).any():
        px = np.bincount(region[region >= 0], weights=cells.count[region >= 0])
        for r in np.flatnonzero(px >= grid.min_plane_px).tolist():
            m = region == r
            cnt = cells.count[m].sum(keepdims=True)
            tot = cells.sum[m].sum(axis=0)[None]
            from .cells import plane_of_moments

            mu, nn, _ = plane_of_moments(cnt, tot, cells.outer[m].sum(axis=0)[None])
            n = nn[0]
            fits.append(
                _Fit("plane", {"normal": n, "offset": float(-n @ (mu[0] + origin))}, m, len(fits))
            )
    stage("grow")

    cos_px = np.full(len(valid), -1.0)  # Algorithm 1's normal tolerance, wider with range
    t = np.clip((rng - 1.5) / 2.0, 0.0, 1.0)
    cos_px[valid] = np.cos(
        np.deg2rad(params.normal_tol_deg + t * (params.normal_tol_far_deg - params.normal_tol_deg))
    )
    step_px = np.full(len(valid), 2.0)  # span 4 depth steps: q(z) = quant · z², as the cells
    step_px[valid] = 2.0 * noise.quant_per_m * rng**2 / (cells.pixel_rad * rng)
    tol = {"normals": pixel_normals(points, shape, step_px, valid=valid), "cos_min": cos_px,
           "reach_cells": grid.refine_cells}  # fmt: skip
    label = np.full(len(valid), -1, dtype=np.int64)
    for _ in range(2):  # assign, refit on the pixels, assign again
        surfaces = [(f.shape, f.params, f.cells) for f in fits]
        label = assign_pixels(points, valid, eps_px, cells.pixels, cells.shape, surfaces, **tol)
        for f, idx in zip(fits, members_of(label, len(fits)), strict=True):
            _refit(f, points, idx)
    fits, label = merge_planes(
        fits, label, points, eps_px, cells.shape, gap_cells=grid.merge_gap_cells,
        angle_deg=grid.plane_angle_deg,
    )  # fmt: skip
    surfaces = [(f.shape, f.params, f.cells) for f in fits]  # the merged planes take their rims
    label = assign_pixels(points, valid, eps_px, cells.pixels, cells.shape, surfaces, **tol)
    for f, idx in zip(fits, members_of(label, len(fits)), strict=True):
        if f.shape == "plane":
            _refit(f, points, idx)
    counts = np.bincount(label[label >= 0], minlength=len(fits))
    min_px = [grid.min_plane_px if f.shape == "plane" else grid.min_cylinder_px for f in fits]
    keep = [k for k in np.argsort(-counts, kind="stable").tolist() if counts[k] >= min_px[k]]
    remap = np.full(len(fits) + 1, -1, dtype=np.int64)
    remap[keep] = np.arange(len(keep))
    label = remap[label]
    fits = [fits[k] for k in keep]
    stage("pixels")

    valid_idx = np.flatnonzero(valid)
    raw = np.take(points, valid_idx, axis=0)
    raw_label = label[valid_idx].astype(np.int32)
    n_grid = len(fits)
    if grid.residual_pass and grid.residual_fits == "components":  # per image component
        left = clutter_pass(raw, raw_label, valid_idx, shape, origin, params, seed=seed,
                            min_px=grid.residual_min_px)  # fmt: skip
    elif grid.residual_pass:  # Algorithm 1 on the voxels of the clutter
        left = residual_pass(
            raw, raw_label, origin, params, seed=seed, min_px=grid.residual_min_px,
        )  # fmt: skip
    if grid.residual_pass:
        for r in left:
            raw_label[r.raw] = len(fits)
            no_cells = np.zeros(len(cells.count), dtype=bool)
            fits.append(_Fit(r.shape, r.params, no_cells, len(fits), r.raw, r.seed))
        label[valid_idx] = raw_label
        stage("residual")
    if grid.thin_pass and params.thin_pass:
        fits, raw_label = _thin_cylinders(fits, raw, raw_label, origin, params, seed)
        label[valid_idx] = raw_label
        stage("thin")
    if grid.join_rims:
        _join_rims(fits, label, points, valid, eps_px, cells, grid.refine_cells,
                   loose=range(n_grid, len(fits)) if grid.residual_fits == "components" else (),
                   min_px=grid.residual_min_px)  # fmt: skip
        fits, label = _drop_empty(fits, label)
        raw_label = label[valid_idx].astype(np.int32)
        stage("rims")
    for f, idx in zip(fits, members_of(raw_label, len(fits)), strict=True):
        f.raw = idx
    up = np.asarray(scene.up, dtype=np.float64)
    h0 = floor_height(fits, raw, up)
    cams = scene.viewpoints()
    primitives: list[Plane | Cylinder | Sphere] = [
        build_primitive(
            k,
            f.shape,
            f.params,
            np.take(raw, f.raw, axis=0),
            up=up,
            cams=cams,
            floor=h0,
            seed=seed,
            segment=f.segment,
            eps=eps_px[valid_idx[f.raw]],
            cams_known=True,
        )
        for k, f in enumerate(fits)
    ]
    stage("properties")
    if params.attachment and primitives:
        from ..attachment import attachment

        att = attachment(primitives, raw, raw_label, up, floor_height_m=h0, camera_origins=cams)
        primitives = [
            p.model_copy(update={"free_standing": bool(free), "attachment": why})
            for p, free, why in zip(primitives, att.free, att.reason, strict=True)
        ]
        stage("attachment")
    timings["extract_total"] = time.perf_counter() - started
    segments = np.full(len(valid), -1, dtype=np.int32)
    for f in fits:
        if not len(f.cells):  # found on the pixels (thin pass): no cells
            continue
        pix = cells.pixels[f.cells].ravel()
        segments[pix] = f.segment
    notify("done", 1.0)
    stats = {
        "path": "grid",
        "n_cells": len(cells.count),
        "n_planar_cells": int(cells.planar.sum()),
        "n_segments": len(fits),
        "clutter": grid.residual_fits if grid.residual_pass else None,
        "floor_height": h0,
    }
    return Extraction(tuple(primitives), label.astype(np.int32), segments, timings, params, stats)
