"""A generated scene as a SLAM system would hand it over: one bare world-frame cloud.

Most users give afford the PLY a SLAM or fusion system wrote: x y z in the world frame, without
the sensor position of each point. `bare_cloud` turns the views of a generated scene into such
a cloud, the same surfaces with the same Kinect noise and quantisation terraces, so extraction
can be measured on it against the same ground truth as on the scene with its sensor rays.

Optionally the views are voxel-fused, as a SLAM map is (KinectFusion-style systems keep one
averaged point per voxel of the map): each occupied voxel of ``fuse_voxel_m`` keeps the mean
of the points that fell in it, labelled with the ground-truth part most of them came from.
"""

from __future__ import annotations

import numpy as np

from ..scene import Scene
from ..voxel import group_keys, voxel_keys


def bare_cloud(
    scene: Scene, labels: np.ndarray, *, fuse_voxel_m: float | None = None
) -> tuple[Scene, np.ndarray]:
    """The valid points of ``scene`` as a bare cloud, and their ground-truth labels.

    Parameters
    ----------
    scene : Scene
        A generated scene with its sensor rays (``fields["view"]``, camera origins).
    labels : (N,) int array
        Ground-truth part per point of ``scene`` (-1: none).
    fuse_voxel_m : float, optional
        Voxel-fuse the points (mean per voxel, majority label), m; None keeps every valid point.

    Returns
    -------
    (Scene, (M,) int32 array)
        A scene without the ``view`` field whose ``camera_origins`` are a placeholder
        (``source["camera_origins_known"]`` False, as `load_scene` gives for a world-frame
        PLY), and the label of each of its points.
    """
    pts = scene.points[scene.valid]
    lab = np.asarray(labels)[scene.valid].astype(np.int32)
    if fuse_voxel_m is not None:
        if not fuse_voxel_m > 0:
            raise ValueError(f"fuse_voxel_m must be > 0, got {fuse_voxel_m}")
        _, cell, count = group_keys(voxel_keys(pts, fuse_voxel_m)[0])
        mean = np.stack([np.bincount(cell, weights=pts[:, k]) for k in range(3)], axis=1)
        pts = mean / count[:, None]
        # majority label per voxel: count (voxel, label) pairs, keep the most frequent
        n_lab = int(lab.max(initial=-1)) + 2
        pair, pair_count = np.unique(cell * n_lab + (lab + 1), return_counts=True)
        order = np.lexsort((-pair_count, pair // n_lab))
        first = np.r_[True, np.diff(pair[order] // n_lab) > 0]
        winner = pair[order][first]
        fused = np.full(len(count), -1, dtype=np.int32)
        fused[winner // n_lab] = (winner % n_lab - 1).astype(np.int32)
        lab = fused
    source = {
        **scene.source,
        "camera_origins_known": False,
        "bare": True,
        "fuse_voxel_m": fuse_voxel_m,
        "n_points": len(pts),
    }
    bare = Scene(
        points=np.ascontiguousarray(pts, dtype=np.float64),
        valid=np.ones(len(pts), dtype=bool),
        up=scene.up,
        up_source=scene.up_source,
        source=source,
    )
    return bare, lab
