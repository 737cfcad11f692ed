"""Locally Convex Connected Patches (Stein, Schoeler, Papon, Woergoetter, CVPR 2014).

The supervoxel adjacency graph's edges are classified convex or concave from the patch centroids
and normals; segments are the connected components of the convex edges; segments below a minimum
size are merged into their largest neighbour. Everything is vectorised over patches/edges.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace
from typing import Any

import numpy as np
import numpy.typing as npt
from scipy.sparse import coo_matrix, csr_matrix
from scipy.sparse.csgraph import connected_components

from ._supervoxels import Patches, supervoxel_patches
from ._voxels import SegmentInputError

__all__ = ["LccpParams", "convex_edges", "lccp", "lccp_patches"]

# Sanity criterion threshold theta_thresh(beta) = theta_max / (1 + exp(-a (beta - beta_off))),
# Stein et al. 2014, Sec. 3.2, with the paper's values.
_THETA_MAX_DEG = 60.0
_SANITY_A = 0.25
_SANITY_BETA_OFF_DEG = 25.0


def _angle_deg(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise angle between vectors, degrees (NaN where one is zero)."""
    na = np.linalg.norm(a, axis=1)
    nb = np.linalg.norm(b, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        cos = np.einsum("ij,ij->i", a, b) / (na * nb)
    return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))


def convex_edges(
    centroids: npt.ArrayLike,
    normals: npt.ArrayLike,
    edges: npt.ArrayLike,
    *,
    concavity_tolerance_deg: float = 10.0,
    use_sanity: bool = True,
    k_convexity: int = 0,
    smoothness_threshold: float | None = None,
    voxel_m: float = 0.006,
    seed_m: float = 0.05,
) -> npt.NDArray[np.bool_]:
    """Classify the edges of a patch adjacency graph as convex (True) or concave (False).

    Parameters
    ----------
    centroids, normals : (M, 3) array_like
        Patch centroids ``x_i`` (metres) and unit normals ``n_i`` oriented towards the sensor.
    edges : (E, 2) array_like of int
        Adjacent patch pairs.
    concavity_tolerance_deg : float
        ``beta_thresh``: a concave edge whose normals differ by less is still taken as convex
        (noise on flat surfaces). Negative: no edge is convex.
    use_sanity : bool
        Apply the sanity criterion ``SC``: an edge is not convex when the connection vector is
        nearly parallel to the intersection line of the two patch planes (singular
        configuration), with the paper's sigmoid threshold ``theta_thresh(beta)``.
    k_convexity : int, >= 0
        Extended convexity: a convex edge stays convex only when at least ``k`` common
        neighbours are convexly connected to both of its patches (0: off).
    smoothness_threshold : float, optional
        PCL's step check (not in the paper): an edge is cut when the patch centroids are offset
        along the normals by more than ``|n_i x n_j| * seed_m + smoothness_threshold * voxel_m``.
        None (default) switches it off.
    voxel_m, seed_m : float
        Voxel and seed resolutions, metres (only the smoothness check uses them).

    Returns
    -------
    (E,) bool
        True for convex (mergeable) edges.

    Notes
    -----
    With ``d = (x_i - x_j) / |x_i - x_j|`` and ``beta`` the angle between the normals, the basic
    convexity criterion of Stein et al. [1]_ (Eq. 3-4) is
    ``CC_b = (n_i - n_j) . d > 0  or  beta < beta_thresh``; the edge is convex when
    ``CC_b`` (and ``SC``, Eq. 6, if used) hold.

    References
    ----------
    .. [1] S. C. Stein, M. Schoeler, J. Papon, F. Woergoetter, "Object Partitioning using Local
           Convexity", CVPR 2014.
    """
    c = np.asarray(centroids, dtype=np.float64)
    nrm = np.asarray(normals, dtype=np.float64)
    e = np.asarray(edges, dtype=np.intp).reshape(-1, 2)
    if len(e) == 0:
        return np.zeros(0, dtype=bool)
    if concavity_tolerance_deg < 0:
        return np.zeros(len(e), dtype=bool)
    ni, nj = nrm[e[:, 0]], nrm[e[:, 1]]
    d = c[e[:, 0]] - c[e[:, 1]]
    dist = np.linalg.norm(d, axis=1)
    dn = d / np.maximum(dist, 1e-12)[:, None]
    beta = _angle_deg(ni, nj)
    basic_convex = np.einsum("ij,ij->i", ni - nj, dn) >= 0.0
    convex = basic_convex | (beta < concavity_tolerance_deg)
    if use_sanity:
        s = np.cross(ni, nj)
        theta = _angle_deg(s, dn)
        theta = np.minimum(theta, 180.0 - theta)
        thresh = _THETA_MAX_DEG / (1.0 + np.exp(-_SANITY_A * (beta - _SANITY_BETA_OFF_DEG)))
        singular = theta < thresh  # NaN (parallel normals) compares False: not singular
        convex &= ~singular
    if smoothness_threshold is not None:
        expected = np.linalg.norm(np.cross(ni, nj), axis=1) * seed_m
        step = np.minimum(
            np.abs(np.einsum("ij,ij->i", d, ni)), np.abs(np.einsum("ij,ij->i", d, nj))
        )
        convex &= step <= expected + smoothness_threshold * voxel_m
    if k_convexity > 0 and convex.any():
        m = len(c)
        ce = e[convex]
        a = csr_matrix(
            (np.ones(2 * len(ce)), (np.r_[ce[:, 0], ce[:, 1]], np.r_[ce[:, 1], ce[:, 0]])),
            shape=(m, m),
        )
        common = (a @ a).multiply(a).tocsr()  # common convex neighbours per convex edge
        n_common = np.asarray(common[ce[:, 0], ce[:, 1]]).ravel()
        keep = n_common >= k_convexity
        idx = np.flatnonzero(convex)
        convex[idx[~keep]] = False
    return convex


def _merge_small_segments(
    seg: npt.NDArray[np.intp],
    adjacency: npt.NDArray[np.intp],
    n_patches: npt.NDArray[np.int64],
    n_points: npt.NDArray[np.int64],
    *,
    min_segment_size: int,
    min_segment_points: int,
    n_rounds: int = 10,
) -> npt.NDArray[np.intp]:
    """Merge segments with fewer than ``min_segment_size`` patches or ``min_segment_points``
    points into their largest adjacent segment (Stein et al. 2014, Sec. 3.3), until stable."""
    for _ in range(n_rounds):
        _, seg = np.unique(seg, return_inverse=True)
        seg = seg.reshape(-1)
        k = int(seg.max()) + 1
        s_patches = np.bincount(seg, weights=n_patches, minlength=k)
        s_points = np.bincount(seg, weights=n_points, minlength=k)
        small = (s_patches < min_segment_size) | (s_points < min_segment_points)
        if not small.any():
            break
        a, b = seg[adjacency[:, 0]], seg[adjacency[:, 1]]
        cross = a != b
        src = np.r_[a[cross], b[cross]]
        dst = np.r_[b[cross], a[cross]]
        keep = small[src]
        src, dst = src[keep], dst[keep]
        if len(src) == 0:
            break
        # for each small segment its largest neighbour (by points, then id for determinism)
        order = np.lexsort((dst, -s_points[dst], src))
        src, dst = src[order], dst[order]
        first = np.r_[True, src[1:] != src[:-1]]
        src, dst = src[first], dst[first]
        merge = coo_matrix((np.ones(len(src), dtype=np.int8), (src, dst)), shape=(k, k))
        _, seg_of_seg = connected_components(merge, directed=False)
        seg = seg_of_seg[seg]
    return seg.astype(np.intp)


def lccp_patches(
    patches: Patches,
    *,
    concavity_tolerance_deg: float = 10.0,
    use_sanity: bool = True,
    k_convexity: int = 0,
    smoothness_threshold: float | None = 0.5,
    min_segment_size: int = 3,
    min_segment_points: int = 0,
    seed_m: float = 0.05,
) -> npt.NDArray[np.intp]:
    """LCCP on a ready patch graph: segment id (0..K-1, by decreasing size) per patch."""
    m = patches.n_patches
    convex = convex_edges(
        patches.centroids,
        patches.normals,
        patches.adjacency,
        concavity_tolerance_deg=concavity_tolerance_deg,
        use_sanity=use_sanity,
        k_convexity=k_convexity,
        smoothness_threshold=smoothness_threshold,
        voxel_m=patches.grid.voxel_m,
        seed_m=seed_m,
    )
    e = patches.adjacency
    convex &= patches.reliable[e[:, 0]] & patches.reliable[e[:, 1]]
    ce = e[convex]
    graph = coo_matrix((np.ones(len(ce), dtype=np.int8), (ce[:, 0], ce[:, 1])), shape=(m, m))
    _, seg = connected_components(graph, directed=False)
    if min_segment_size > 1 or min_segment_points > 1:
        seg = _merge_small_segments(
            seg.astype(np.intp),
            patches.adjacency,
            np.ones(m, dtype=np.int64),
            patches.n_points,
            min_segment_size=min_segment_size,
            min_segment_points=min_segment_points,
        )
    # order segments by decreasing point count (ties: first patch) so ids do not depend on
    # component numbering details
    counts = np.bincount(seg, weights=patches.n_points)
    order = np.lexsort((np.arange(len(counts)), -counts))
    rank = np.zeros_like(order)
    rank[order] = np.arange(len(order))
    return rank[seg].astype(np.intp)


@dataclass(frozen=True)
class LccpParams:
    """Tuning parameters of :func:`lccp` (metres; degrees where named ``_deg``).

    Attributes
    ----------
    voxel_m : float
        Voxel resolution ``R_voxel``, metres.
    seed_m : float
        Seed resolution ``R_seed`` (supervoxel spacing), metres.
    neighbour_radius_m : float, optional
        Voxel neighbourhood radius for adjacency and normals, metres (default
        ``2 * voxel_m``; see `supervoxels`).
    spatial_importance, normal_importance, color_importance : float
        VCCS distance weights.
    concavity_tolerance_deg : float
        ``beta_thresh`` of the convexity criterion, degrees.
    use_sanity : bool
        Use the sanity criterion against singular configurations.
    k_convexity : int, >= 0
        Extended (k-)convexity, 0 = off.
    smoothness_threshold : float, optional
        PCL's step check (see `convex_edges`), slack in units of ``voxel_m``; None = off.
        It cuts the link between a patch on a box top and one on the table behind it that
        touch only through a few side-face voxels.
    min_segment_size : int
        Segments with fewer supervoxels are merged into their largest neighbour (``n_filter``).
    min_segment_points : int
        Likewise for segments with fewer input points.
    n_iterations, min_seed_voxels, min_patch_voxels, patch_normals
        Supervoxel settings, see `supervoxels`.
    """

    voxel_m: float = 0.006
    seed_m: float = 0.05
    neighbour_radius_m: float | None = None
    spatial_importance: float = 1.0
    normal_importance: float = 4.0
    color_importance: float = 0.0
    concavity_tolerance_deg: float = 10.0
    use_sanity: bool = True
    k_convexity: int = 0
    smoothness_threshold: float | None = 0.5
    min_segment_size: int = 3
    min_segment_points: int = 0
    n_iterations: int = 2
    min_seed_voxels: float | None = None
    min_patch_voxels: int = 4
    patch_normals: str = "pca"

    def __post_init__(self) -> None:
        if int(self.k_convexity) < 0:
            raise SegmentInputError(f"k_convexity: must be >= 0, got {self.k_convexity}")
        if not np.isfinite(self.concavity_tolerance_deg):
            raise SegmentInputError(
                f"concavity_tolerance_deg: not finite ({self.concavity_tolerance_deg})"
            )


_LCCP_FIELDS = frozenset(f.name for f in fields(LccpParams))


def lccp(
    points: npt.ArrayLike,
    *,
    normals: npt.ArrayLike | None = None,
    colors: npt.ArrayLike | None = None,
    camera_origins: npt.ArrayLike | None = None,
    params: LccpParams | None = None,
    **overrides: Any,
) -> npt.NDArray[np.int32]:
    """Segment a cloud into locally convex connected patches (LCCP) [1]_.

    Supervoxel patches (`supervoxel_patches`, after VCCS [2]_) are built on a voxel grid;
    each edge of the patch adjacency graph is classified convex or concave (`convex_edges`);
    segments are the connected components of the convex edges; segments below the minimum size
    are merged into their largest neighbour.

    Parameters
    ----------
    points : (N, 3) array_like
        Coordinates in metres (any frame). Rows with NaN/inf are allowed: they keep their place
        and get segment -1.
    normals : (N, 3) array_like, optional
        Per-point unit normals pointing out of the surfaces (towards the sensor); estimated when
        omitted.
    colors : (N, 3) array_like, optional
        RGB 0..255, used by the supervoxels when ``color_importance > 0``.
    camera_origins : (F, 3) array_like, optional
        Sensor positions the estimated normals are oriented towards (default: the origin).
    params : LccpParams, optional
        Tuning parameters (defaults: ``LccpParams()``).
    **overrides
        Fields of :class:`LccpParams` given as keywords (``voxel_m=0.01``) replace those of
        ``params``.

    Returns
    -------
    (N,) int32
        Segment id per input point, 0..K-1 in order of decreasing size; -1 for invalid points.

    Raises
    ------
    SegmentInputError
        Malformed points / normals / colours / camera origins or non-positive resolutions.
    TypeError
        A keyword that is no field of :class:`LccpParams`.

    Notes
    -----
    Paper symbols: ``R_voxel`` = ``voxel_m``, ``R_seed`` = ``seed_m``, ``beta_thresh`` =
    ``concavity_tolerance_deg``, ``SC`` = ``use_sanity``, ``k`` = ``k_convexity``, ``n_filter``
    = ``min_segment_size``; VCCS weights ``w_s, w_n, w_c`` = ``spatial_importance``,
    ``normal_importance``, ``color_importance``.

    Differences from PCL's implementation: voxels are linked within ``neighbour_radius_m``
    rather than by touching octree leaves (bridges the gaps depth quantisation leaves on far
    oblique surfaces); supervoxels come from local k-means plus enforced connectivity rather
    than breadth-first flow; patch normals are least-variance directions by default; patches
    whose voxels mostly lacked neighbours for a normal never join by convexity.

    The defaults were chosen on the mOSD scenes learn0 and learn33 only (weighted overlap 0.984,
    objects-only 0.948 there); on the held-out test24 and test55 they give 0.886 / 0.897, over
    all four 0.935 / 0.922 (PCL's example defaults: 0.753), see ``bench/segment_mosd.py``.

    References
    ----------
    .. [1] S. C. Stein, M. Schoeler, J. Papon, F. Woergoetter, "Object Partitioning using Local
           Convexity", CVPR 2014.
    .. [2] J. Papon, A. Abramov, M. Schoeler, F. Woergoetter, "Voxel Cloud Connectivity
           Segmentation - Supervoxels for Point Clouds", CVPR 2013.

    Examples
    --------
    A noisy 40 cm square seen from 1 m above is one segment:

    >>> import numpy as np
    >>> xy = np.mgrid[-0.2:0.2:0.002, -0.2:0.2:0.002].reshape(2, -1).T
    >>> z = 0.0005 * np.random.default_rng(0).standard_normal(len(xy))
    >>> labels = lccp(np.c_[xy, z], camera_origins=[[0.0, 0.0, 1.0]])
    >>> labels.shape, int(labels.max())
    ((40000,), 0)
    """
    unknown = sorted(set(overrides) - _LCCP_FIELDS)
    if unknown:  # as Python reports an unknown keyword
        raise TypeError(f"lccp() got an unexpected keyword argument {unknown[0]!r}")
    cfg = replace(params or LccpParams(), **overrides)
    patches = supervoxel_patches(
        points,
        normals,
        colors=colors,
        camera_origins=camera_origins,
        voxel_m=cfg.voxel_m,
        seed_m=cfg.seed_m,
        neighbour_radius_m=cfg.neighbour_radius_m,
        spatial_importance=cfg.spatial_importance,
        normal_importance=cfg.normal_importance,
        color_importance=cfg.color_importance,
        n_iterations=cfg.n_iterations,
        min_seed_voxels=cfg.min_seed_voxels,
        min_patch_voxels=cfg.min_patch_voxels,
        patch_normals=cfg.patch_normals,
    )
    seg = lccp_patches(
        patches,
        concavity_tolerance_deg=cfg.concavity_tolerance_deg,
        use_sanity=cfg.use_sanity,
        k_convexity=int(cfg.k_convexity),
        smoothness_threshold=cfg.smoothness_threshold,
        min_segment_size=int(cfg.min_segment_size),
        min_segment_points=int(cfg.min_segment_points),
        seed_m=cfg.seed_m,
    )
    return patches.point_labels(seg)  # segment ids already ordered by decreasing size
