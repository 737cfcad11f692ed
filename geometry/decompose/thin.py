"""The thin pass: a fine Algorithm 1 on the raw points left over, for thin cylinders.

Chair legs, handles and rails are a few voxels across at the coarse voxel size, too few for
the coarse pass to resolve; on the raw points that assignment left unlabelled, a fine voxel
grid resolves them. Departure from the paper, which has one pass.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..cluster import euclidean_clusters
from ..fit import ransac
from ..normals import estimate_normals
from ..voxel import voxel_downsample
from ._fits import _distance_to, _Found, _ranges, _thresholds
from .algorithm1 import SHAPES, _algorithm1
from .merge import _merge_similar
from .params import ExtractParams
from .stick import stick_cylinder


def _thin_pass(
    raw,
    raw_label,
    z_raw,
    cams,
    range_cams,
    params: ExtractParams,
    seed: int,
    found: list[_Found],
    normals_of=estimate_normals,
):
    """Fine pass for thin cylinders and small spheres on the raw points left unassigned.

    ``normals_of(points, radius_m=, camera_origins=)`` estimates the fine voxels' normals
    (`estimate_normals`; the grid path passes its moment normals, which import no open3d)."""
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
    nrm_fine = normals_of(pts, radius_m=max(3 * params.thin_voxel_m, 0.012), camera_origins=cams)
    nrm = dict.fromkeys(SHAPES, nrm_fine)
    thin_params = replace(params, eps_max_m=0.012, normal_tol_far_deg=params.normal_tol_deg)
    eps, cos_min = _thresholds(z[idx], thin_params, floor_m=0.003)
    start = len(found)
    bare = range_cams is None or callable(range_cams)  # no sensor positions: range estimated
    for gid in range(int(groups.max()) + 1):
        members = np.flatnonzero(groups == gid)
        before = len(found)
        _algorithm1(
            pts,
            nrm,
            eps,
            cos_min,
            members,
            params=thin_params,
            shapes=SHAPES,
            radius_range_m=(params.radius_range_m[0], params.thin_max_radius_m),
            tau_min=params.thin_tau_min,
            seed=seed,
            segment=-(gid + 2),
            found=found,
        )
        if bare and all(f.shape == "plane" for f in found[before:]):
            stick = _stick_of_cluster(pts, members, eps, params, seed=seed, segment=-(gid + 2))
            if stick is not None:
                found.append(stick)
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
            axis, point = f.params["axis"], f.params["axis_point"]
            along = (raw[left] - point) @ axis
            seen = (pts[f.voxels] - point) @ axis
            inside &= (along >= seen.min() - 0.02) & (along <= seen.max() + 0.02)
        better = inside & (d < best)
        best[better] = d[better]
        raw_label[left[better]] = i


def _stick_of_cluster(
    pts: np.ndarray,
    members: np.ndarray,
    eps: np.ndarray,
    params: ExtractParams,
    *,
    seed: int,
    segment: int,
) -> _Found | None:
    """The thin cylinder along a fine cluster's own long axis (`stick.stick_cylinder`), when
    random-sample consensus found no curved fit in it, or None.

    Without sensor positions the fine pass's threshold is at its cap (12 mm) on a 15 mm chair
    leg, a plane explains its near side as well as the cylinder does, and the strip is left
    (too narrow for a plane): the leg was found or lost with the draw (the generated obstacle
    scene, bare, seed 0: legs of 1165 and 623 fine voxels with no fit in float32, found in
    float64). The cluster's shape is no draw. Its inliers are the members within their
    threshold, at least half the cluster (a leg's cluster may hold a scrap of floor at its
    foot) and twice ``thin_tau_min`` (a hypothesis no sample proposed needs more support: a
    95-voxel blob of wall noise on the generated staircase, bare, seed 0, passed the shape
    tests); `_plausible_thin` then judges it like any thin fit.
    """
    fit = stick_cylinder(pts[members], (params.radius_range_m[0], params.thin_max_radius_m))
    if fit is None:
        return None
    near = members[ransac.distance("cylinder", fit, pts[members]) <= eps[members]]
    if len(near) < max(2 * params.thin_tau_min, 0.5 * len(members)):
        return None
    return _Found("cylinder", fit, np.zeros(0, np.intp), near, segment, seed)


def _plausible_thin(f: _Found, pts: np.ndarray) -> bool:
    """A thin cylinder must be elongated and seen around part of its circumference."""
    if f.shape == "sphere":
        return len(pts) >= 50
    axis, point, radius = f.params["axis"], f.params["axis_point"], f.params["radius"]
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
