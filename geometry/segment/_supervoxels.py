"""Supervoxel over-segmentation in the manner of VCCS (Papon et al. 2013), vectorised.

VCCS grows each supervoxel breadth-first from a seed through the voxel adjacency graph, assigning a
voxel to the seed nearest in a combined spatial / normal / colour distance. Here the growth is
replaced by SLIC-style local k-means (Achanta et al. 2012): every voxel is compared with the few
seeds within a seed spacing, the seeds are re-centred, and after a few rounds connectivity is
enforced on the voxel graph (a label split into disconnected pieces becomes several patches; tiny
pieces join a touching patch). All steps are array operations over voxels.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from .._types import Points
from ..voxel import group_keys
from ._voxels import (
    SegmentInputError,
    VoxelGrid,
    check_cloud,
    check_per_point,
    check_positive,
    in_row_chunks,
    orient_towards,
    smallest_eigenvectors_sym,
    unique_pairs,
    voxel_normals,
    voxelise,
)

__all__ = ["Patches", "supervoxel_patches", "supervoxels"]


@dataclass(frozen=True, eq=False)
class Patches:
    """Supervoxel patches of a cloud and their adjacency graph.

    Attributes
    ----------
    labels : (N,) int32
        Patch id of every input point; -1 for invalid (non-finite) input points.
    centroids : (M, 3) float64
        Patch centroids (mean of the patch's voxel centroids), metres.
    normals : (M, 3) float64
        Unit patch normals (see ``patch_normals`` of `supervoxels`), oriented towards the
        sensor (or like the caller's normals).
    n_points : (M,) int64
        Input points per patch.
    n_voxels : (M,) int64
        Voxels per patch.
    adjacency : (E, 2) intp
        Pairs ``(i, j)``, ``i < j``, of patches with adjacent voxels, each pair once.
    reliable : (M,) bool
        False for patches most of whose voxels had too few neighbours for a normal (sparse far
        surfaces, flying pixels); LCCP never joins them by convexity.
    voxel_patch : (V,) intp
        Patch of each voxel of ``grid``.
    grid : VoxelGrid
        The voxel grid of the valid points.
    valid : (N,) bool
        Which input points were finite.
    """

    labels: npt.NDArray[np.int32]
    centroids: Points
    normals: npt.NDArray[np.float64]
    n_points: npt.NDArray[np.int64]
    n_voxels: npt.NDArray[np.int64]
    adjacency: npt.NDArray[np.intp]
    reliable: npt.NDArray[np.bool_]
    voxel_patch: npt.NDArray[np.intp]
    grid: VoxelGrid
    valid: npt.NDArray[np.bool_]

    @property
    def n_patches(self) -> int:
        """Number of patches."""
        return int(self.centroids.shape[0])

    def point_labels(self, patch_values: npt.ArrayLike) -> npt.NDArray[np.int32]:
        """Map one integer per patch (M,) to the input points (N,), -1 on invalid points."""
        patch_values = np.asarray(patch_values)
        out = np.full(self.valid.shape[0], -1, dtype=np.int32)
        out[self.valid] = patch_values[self.voxel_patch[self.grid.voxel_of_point]]
        return out


def _group_sum(labels: npt.NDArray[np.intp], values: np.ndarray, n: int) -> np.ndarray:
    """Sum rows of (V, k) ``values`` per label in 0..n-1 -> (n, k)."""
    out = np.zeros((n, values.shape[1]))
    for d in range(values.shape[1]):
        out[:, d] = np.bincount(labels, weights=values[:, d], minlength=n)
    return out


def _unit_rows(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=1, keepdims=True)
    return v / np.maximum(n, 1e-12)


def _pca_normals(
    vpatch: npt.NDArray[np.intp],
    vcentroids: Points,
    centroids: Points,
    mean_normals: npt.NDArray[np.float64],
    n_vox: npt.NDArray[np.int64],
) -> npt.NDArray[np.float64]:
    """Patch normals as the least-variance direction of the patch's voxel centroids, signed
    like the mean voxel normal; patches of fewer than 5 voxels keep the mean normal."""
    m = len(centroids)
    rel = vcentroids - centroids[vpatch]
    pairs = ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))
    second = _group_sum(vpatch, np.stack([rel[:, a] * rel[:, b] for a, b in pairs], axis=1), m)
    nrm = smallest_eigenvectors_sym(*(second[:, k] / n_vox for k in range(6)))
    sign = np.sign(np.einsum("ij,ij->i", nrm, mean_normals))
    sign[sign == 0] = 1.0
    nrm = nrm * sign[:, None]
    ok = (n_vox >= 5) & (np.linalg.norm(nrm, axis=1) > 0.5)
    return np.where(ok[:, None], nrm, mean_normals)


def _seed_voxels(grid: VoxelGrid, seed_m: float, min_seed_voxels: float) -> npt.NDArray[np.intp]:
    """VCCS seeding: per occupied seed-grid cell, the voxel nearest the cell's voxel centroid
    (distinct voxels only).

    Seeds with fewer than ``min_seed_voxels`` voxels within ``seed_m / 2`` are dropped (VCCS's
    filter against seeds on isolated noise).
    """
    c = grid.centroids
    cell_ijk = np.floor((c - c.min(axis=0)) / seed_m).astype(np.int64)
    dims = cell_ijk.max(axis=0) + 1
    packed = (cell_ijk[:, 0] * dims[1] + cell_ijk[:, 1]) * dims[2] + cell_ijk[:, 2]
    _, cell, cell_count = group_keys(packed)
    n_cells = len(cell_count)
    cell_mean = _group_sum(cell, c, n_cells) / cell_count[:, None]
    _, nearest = grid.tree.query(cell_mean)
    seeds = np.unique(np.asarray(nearest, dtype=np.intp))  # few: one per seed cell
    if min_seed_voxels > 0 and len(seeds) > 0:
        n_near = grid.tree.query_ball_point(c[seeds], 0.5 * seed_m, return_length=True)
        keep = n_near >= min_seed_voxels
        if keep.any():
            seeds = seeds[keep]
    return seeds.astype(np.intp)


def _components_of_labels(
    labels: npt.NDArray[np.intp], edges: npt.NDArray[np.intp], n: int
) -> npt.NDArray[np.intp]:
    """Connected components of the voxel graph restricted to edges inside one label."""
    same = labels[edges[:, 0]] == labels[edges[:, 1]]
    e = edges[same]
    graph = coo_matrix((np.ones(len(e), dtype=np.int8), (e[:, 0], e[:, 1])), shape=(n, n))
    _, comp = connected_components(graph, directed=False)
    return comp.astype(np.intp)


def _absorb_small(
    comp: npt.NDArray[np.intp],
    edges: npt.NDArray[np.intp],
    min_voxels: int,
    n_rounds: int = 4,
) -> npt.NDArray[np.intp]:
    """Relabel voxel components smaller than ``min_voxels`` into the touching component sharing
    the most voxel edges with them; isolated small components are kept."""
    comp = comp.astype(np.intp)  # compact ids 0..C-1 (connected_components output)
    e = edges
    for _ in range(n_rounds):
        nc = int(comp.max()) + 1
        size = np.bincount(comp, minlength=nc)
        a, b = comp[e[:, 0]], comp[e[:, 1]]
        sa, sb = size[a] < min_voxels, size[b] < min_voxels
        # links inside a piece, or between two large pieces, never matter again (sizes grow)
        keep = (a != b) & (sa | sb)
        e, a, b, sa, sb = e[keep], a[keep], b[keep], sa[keep], sb[keep]
        src = np.concatenate([a[sa], b[sb]])
        dst = np.concatenate([b[sa], a[sb]])
        if len(src) == 0:
            break
        # count links per (src, dst) pair; each small piece picks the neighbour it shares most
        # links with (then the largest, then the lowest id)
        code, _, pc = group_keys(src.astype(np.int64) * nc + dst)
        ps, pd = code // nc, code % nc
        order = np.lexsort((pd, -size[pd], -pc, ps))
        ps, pd = ps[order], pd[order]
        first = np.r_[True, ps[1:] != ps[:-1]]
        # each small piece points at one neighbour: the weakly connected pieces of that
        # functional graph hold at most one large component, so merging them is safe
        src_m, dst_m = ps[first], pd[first]
        merge = coo_matrix((np.ones(len(src_m), dtype=np.int8), (src_m, dst_m)), shape=(nc, nc))
        _, target = connected_components(merge, directed=False)
        comp = target[comp].astype(np.intp)
    return comp


def _vccs_labels(
    grid: VoxelGrid,
    vnormals: npt.NDArray[np.float64],
    vcolors: npt.NDArray[np.float64] | None,
    *,
    seed_m: float,
    spatial_importance: float,
    normal_importance: float,
    color_importance: float,
    n_iterations: int,
    min_seed_voxels: float,
    min_patch_voxels: int,
    n_candidates: int = 8,
) -> npt.NDArray[np.intp]:
    """Patch id per voxel (0..M-1), every voxel assigned."""
    c = grid.centroids
    n_vox = grid.n_voxels
    seeds = _seed_voxels(grid, seed_m, min_seed_voxels)
    s_pos, s_nrm = c[seeds], vnormals[seeds]
    s_col = vcolors[seeds] if vcolors is not None else None
    m = len(seeds)
    # candidate seeds per voxel: the nearest few within one seed spacing of the initial seeds;
    # seeds move by less than half a spacing when re-centred, so the candidates are kept
    k = min(n_candidates, m)
    _, idx = cKDTree(s_pos).query(c, k=k, distance_upper_bound=seed_m, workers=-1)
    idx = idx.reshape(n_vox, k)
    ok = idx < m
    reached = ok.any(axis=1)
    idx = np.where(ok, idx, 0).astype(np.intp)
    c32, n32 = c.astype(np.float32), vnormals.astype(np.float32)
    col32 = vcolors.astype(np.float32) if vcolors is not None else None
    labels = np.full(n_vox, -1, dtype=np.intp)
    for _ in range(max(1, n_iterations)):
        sp, sn = s_pos.astype(np.float32), s_nrm.astype(np.float32)
        sc = s_col.astype(np.float32) if s_col is not None else None

        def assign(lo: int, hi: int, sp=sp, sn=sn, sc=sc) -> npt.NDArray[np.intp]:
            # VCCS distance (Papon et al. 2013, Eq. 1, as PCL implements it: a weighted sum)
            ix = idx[lo:hi]
            d = np.zeros(ix.shape, dtype=np.float32)
            dn = np.zeros(ix.shape, dtype=np.float32)
            for j in range(3):
                d += (sp[ix, j] - c32[lo:hi, j, None]) ** 2
                dn += sn[ix, j] * n32[lo:hi, j, None]
            d = np.sqrt(d) * np.float32(spatial_importance / seed_m)
            d += np.float32(normal_importance) * (1.0 - np.abs(dn))
            if col32 is not None and sc is not None and color_importance > 0:
                dc = np.zeros(ix.shape, dtype=np.float32)
                for j in range(3):
                    dc += (sc[ix, j] - col32[lo:hi, j, None]) ** 2
                d += np.float32(color_importance) * np.sqrt(dc)
            d[~ok[lo:hi]] = np.inf
            best = ix[np.arange(hi - lo), np.argmin(d, axis=1)]
            return np.where(reached[lo:hi], best, -1)

        labels = np.concatenate(in_row_chunks(assign, n_vox))
        # re-centre the seeds on their voxels (a seed that lost every voxel stays put)
        has = labels >= 0
        cnt = np.bincount(labels[has], minlength=m).astype(np.float64)
        live = cnt > 0
        sums = _group_sum(labels[has], c[has], m)
        s_pos = np.where(live[:, None], sums / np.maximum(cnt, 1.0)[:, None], s_pos)
        nsum = _group_sum(labels[has], vnormals[has], m)
        s_nrm = np.where(live[:, None], _unit_rows(nsum), s_nrm)
        if vcolors is not None and s_col is not None:
            csum = _group_sum(labels[has], vcolors[has], m)
            s_col = np.where(live[:, None], csum / np.maximum(cnt, 1.0)[:, None], s_col)
    # unreached voxels form their own patches; enforce connectivity, absorb crumbs
    comp = _components_of_labels(labels, grid.edges, n_vox)
    if min_patch_voxels > 1:
        comp = _absorb_small(comp, grid.edges, min_patch_voxels)
    return comp


def supervoxel_patches(
    points: npt.ArrayLike,
    normals: npt.ArrayLike | None = None,
    *,
    colors: npt.ArrayLike | None = None,
    camera_origins: npt.ArrayLike | None = None,
    voxel_m: float = 0.006,
    seed_m: float = 0.05,
    neighbour_radius_m: float | None = None,
    spatial_importance: float = 1.0,
    normal_importance: float = 4.0,
    color_importance: float = 0.0,
    n_iterations: int = 2,
    min_seed_voxels: float | None = None,
    min_patch_voxels: int = 4,
    patch_normals: str = "pca",
) -> Patches:
    """Over-segment a cloud into supervoxel patches and build their adjacency graph.

    Same parameters as `supervoxels`; returns the patch graph that `lccp` works on.
    """
    pts, valid = check_cloud(points)
    n = pts.shape[0]
    voxel_m = check_positive(voxel_m, name="voxel_m")
    seed_m = check_positive(seed_m, name="seed_m")
    if seed_m < voxel_m:
        raise SegmentInputError(f"seed_m: {seed_m} m is below voxel_m = {voxel_m} m")
    if neighbour_radius_m is None:
        neighbour_radius_m = 2.0 * voxel_m
    neighbour_radius_m = check_positive(neighbour_radius_m, name="neighbour_radius_m")
    if patch_normals not in ("mean", "pca"):
        raise SegmentInputError(f"patch_normals: expected 'mean' or 'pca', got {patch_normals!r}")
    if camera_origins is None:
        cams = np.zeros((1, 3))
    else:
        cams = np.asarray(camera_origins, dtype=np.float64).reshape(-1, 3)
        if len(cams) == 0 or not np.isfinite(cams).all():
            raise SegmentInputError("camera_origins: expected finite (F, 3) positions, F >= 1")
    given_normals = check_per_point(normals, n, name="normals")
    given_colors = check_per_point(colors, n, name="colors")

    vp = pts[valid]
    grid = voxelise(vp, voxel_m, radius_m=neighbour_radius_m)
    if given_normals is not None:
        gn = given_normals[valid]
        if not np.isfinite(gn).all():
            raise SegmentInputError("normals: non-finite normal at a finite point")
        vnormals = _unit_rows(grid.mean(gn))  # caller's orientation is kept
        vreliable = np.ones(grid.n_voxels, dtype=bool)
    else:
        vnormals, vreliable = voxel_normals(grid, camera_origins=cams)
    vcolors = grid.mean(given_colors[valid]) / 255.0 if given_colors is not None else None
    if min_seed_voxels is None:
        # VCCS: 5 % of the voxels that would fill the search sphere of radius seed_m / 2 on a
        # surface (PCL counts the sphere volume; a surface fills a disc).
        min_seed_voxels = 0.05 * np.pi * (0.5 * seed_m / voxel_m) ** 2
    vpatch = _vccs_labels(
        grid,
        vnormals,
        vcolors,
        seed_m=seed_m,
        spatial_importance=float(spatial_importance),
        normal_importance=float(normal_importance),
        color_importance=float(color_importance),
        n_iterations=int(n_iterations),
        min_seed_voxels=float(min_seed_voxels),
        min_patch_voxels=int(min_patch_voxels),
    )
    m = int(vpatch.max()) + 1
    n_vox = np.bincount(vpatch, minlength=m).astype(np.int64)
    n_pts = np.bincount(vpatch, weights=grid.counts, minlength=m).astype(np.int64)
    centroids = _group_sum(vpatch, grid.centroids, m) / n_vox[:, None]
    pnormals = _unit_rows(_group_sum(vpatch, vnormals, m))
    if patch_normals == "pca":
        pnormals = _pca_normals(vpatch, grid.centroids, centroids, pnormals, n_vox)
    if given_normals is None:
        pnormals = orient_towards(centroids, pnormals, cams)
    adjacency = unique_pairs(vpatch[grid.edges], m)
    reliable = np.bincount(vpatch, weights=vreliable, minlength=m) >= 0.5 * n_vox
    patches = Patches(
        labels=np.zeros(0, dtype=np.int32),
        centroids=centroids,
        normals=pnormals,
        n_points=n_pts,
        n_voxels=n_vox,
        adjacency=adjacency.astype(np.intp),
        reliable=reliable,
        voxel_patch=vpatch,
        grid=grid,
        valid=valid,
    )
    object.__setattr__(patches, "labels", patches.point_labels(np.arange(m)))
    return patches


def supervoxels(
    points: npt.ArrayLike,
    normals: npt.ArrayLike | None = None,
    *,
    colors: npt.ArrayLike | None = None,
    camera_origins: npt.ArrayLike | None = None,
    voxel_m: float = 0.006,
    seed_m: float = 0.05,
    neighbour_radius_m: float | None = None,
    spatial_importance: float = 1.0,
    normal_importance: float = 4.0,
    color_importance: float = 0.0,
    n_iterations: int = 2,
    min_seed_voxels: float | None = None,
    min_patch_voxels: int = 4,
    patch_normals: str = "pca",
) -> npt.NDArray[np.int32]:
    """Supervoxel over-segmentation in the manner of VCCS [1]_, vectorised as local k-means [2]_.

    The valid points are binned into voxels of edge ``voxel_m``; one seed is placed per occupied
    cell of a ``seed_m`` grid; each voxel joins the seed (among those within ``seed_m``) that
    minimises the VCCS distance ``D = w_s * d_s / R_seed + w_n * (1 - |n . n_seed|) + w_c * d_c``
    and the seeds are re-centred, ``n_iterations`` times; a label that falls apart into
    disconnected pieces on the voxel adjacency graph becomes several patches.

    Parameters
    ----------
    points : (N, 3) array_like
        Coordinates in metres; rows with a NaN or inf are allowed and get label -1.
    normals : (N, 3) array_like, optional
        Per-point unit normals, used as given (orientation included). By default they are
        estimated per voxel from the voxel centroids within ``neighbour_radius_m`` and
        oriented towards the nearest camera origin.
    colors : (N, 3) array_like, optional
        RGB in 0..255, used when ``color_importance > 0``.
    camera_origins : (F, 3) array_like, optional
        Sensor positions, metres (default: the origin, as for one cloud in a camera frame).
    voxel_m : float, > 0
        Voxel resolution ``R_voxel``, metres.
    seed_m : float, >= voxel_m
        Seed resolution ``R_seed``, metres: the spacing of supervoxels.
    neighbour_radius_m : float, optional
        Voxels whose centroids are closer than this are adjacent (region growth and patch
        adjacency follow these links), and each voxel's normal is fitted to its neighbours
        within it; metres, default ``2 * voxel_m``. Larger values bridge the gaps depth
        quantisation leaves on far oblique surfaces.
    spatial_importance, normal_importance, color_importance : float
        The VCCS weights ``w_s``, ``w_n``, ``w_c`` (PCL's LCCP example uses 1, 4, 0).
    n_iterations : int, >= 1
        Assignment / re-centring rounds.
    min_seed_voxels : float, optional
        Seeds with fewer voxels within ``seed_m / 2`` are dropped (default: 5 % of a full disc).
    min_patch_voxels : int
        Connected pieces with fewer voxels join the touching patch they share most links with.
    patch_normals : {"mean", "pca"}
        Patch normal as the normalised sum of its voxel normals (VCCS) or as the least-variance
        direction of its voxel centroids.

    Returns
    -------
    (N,) int32
        Patch id per input point, 0..M-1; -1 for invalid input points.

    References
    ----------
    .. [1] J. Papon, A. Abramov, M. Schoeler, F. Woergoetter, "Voxel Cloud Connectivity
           Segmentation - Supervoxels for Point Clouds", CVPR 2013.
    .. [2] R. Achanta, A. Shaji, K. Smith, A. Lucchi, P. Fua, S. Suesstrunk, "SLIC Superpixels
           Compared to State-of-the-Art Superpixel Methods", IEEE TPAMI 34(11), 2012.
    """
    return supervoxel_patches(
        points,
        normals,
        colors=colors,
        camera_origins=camera_origins,
        voxel_m=voxel_m,
        seed_m=seed_m,
        neighbour_radius_m=neighbour_radius_m,
        spatial_importance=spatial_importance,
        normal_importance=normal_importance,
        color_importance=color_importance,
        n_iterations=n_iterations,
        min_seed_voxels=min_seed_voxels,
        min_patch_voxels=min_patch_voxels,
        patch_normals=patch_normals,
    ).labels
