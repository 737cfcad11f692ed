"""The image grid of an organised scene: points as an (H, W, 3) image, and their ranges."""

from __future__ import annotations

import numpy as np

from ..scene import Scene


def grid_shape(scene: Scene) -> tuple[int, int] | None:
    """(height, width) of ``scene``'s image grid, or None when the scene is not one organised frame.

    Organised: an organised PCD (``source`` width/height with more than one row) or a single
    RGB-D frame (``intrinsics`` width/height), whose points are in row-major image order, one
    sensor position known.
    """
    src = scene.source or {}
    w, h = src.get("width"), src.get("height")
    if w is None and src.get("format") == "rgbd" and src.get("frames") == 1:
        intr = src.get("intrinsics")
        if isinstance(intr, dict):
            w, h = intr.get("width"), intr.get("height")
    if not isinstance(w, int) or not isinstance(h, int) or h < 2 or w < 2:
        return None
    if w * h != scene.n_points or not scene.camera_origins_known:
        return None
    if np.asarray(scene.camera_origins).reshape(-1, 3).shape[0] != 1:
        return None
    return h, w


def chosen_path(scene: Scene, path: str) -> str:
    """``"grid"`` or ``"points"``: the decomposition ``path`` (``ExtractParams.path``) picks for
    ``scene``; ``"auto"`` is the grid for one organised frame.

    Raises
    ------
    ValueError
        ``path="grid"`` for a scene that is not one organised frame.
    """
    if path == "points":
        return "points"
    organised = grid_shape(scene) is not None
    if path == "grid" and not organised:
        raise ValueError(
            "path grid: the grid path needs one organised frame (an organised PCD or one RGB-D "
            "frame, width × height points, one sensor); use path points or auto"
        )
    return "grid" if organised else "points"


def takes_grid(scene: Scene, path: str, segments=None) -> bool:
    """Whether extraction with ``ExtractParams.path = path`` runs the organised-frame path on
    ``scene``: the one predicate `afford.extract` (to import only that path) and
    `extract_primitives` decide by. A given segmentation (``segments``) takes the points path.

    Raises
    ------
    ValueError
        As `chosen_path`: ``path="grid"`` for a scene that is not one organised frame.
    """
    if segments is not None or path == "points":
        return False
    return chosen_path(scene, path) == "grid"
