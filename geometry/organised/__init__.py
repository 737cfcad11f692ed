"""The organised-frame path: primitives of one depth image found on its image grid.

A single organised frame (an organised PCD, one RGB-D frame) has its neighbours for free: the
pixels around a pixel. This package uses them as CAPE (Proença & Gao, IROS 2018) and PEAC
(Feng et al., ICRA 2014) do, instead of the voxel grid, KD-trees and RANSAC of the points path
(:mod:`afford.geometry.decompose`), and returns the same :class:`Extraction`:

- `grid`: whether a scene is one organised frame, and its (H, W);
- `cells`: moments and plane of every image cell, planar or not by the sensor noise;
- `grow`: plane regions grown on the cell graph and merged; smooth segments for cylinders;
- `cylinders`: the cylinder of a smooth segment;
- `refine`: pixel-level boundary refinement;
- `pipeline`: :func:`extract_organised`, which runs them and times each.

It imports neither open3d nor scipy.ndimage/optimize (most of a fresh process's start-up on
the points path).
"""

from .grid import chosen_path, grid_shape
from .params import GridParams
from .pipeline import extract_organised

__all__ = ["GridParams", "chosen_path", "extract_organised", "grid_shape"]
