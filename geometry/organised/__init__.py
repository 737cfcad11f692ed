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
- `residual`: the paper's Algorithm 1 (the points path's own loop) on the pixels the grid left,
  on normals from summed cell moments;
- `pipeline`: :func:`extract_organised`, which runs them and times each.

It never imports open3d (most of a fresh process's start-up on the points path); scipy's
KD-tree loads when the residual pass runs Algorithm 1 (the attachment step's neighbours come
from :mod:`afford.geometry.neighbours`, which calls on a KD-tree only for large sample sets).
Importing the package is light: `extract_organised` (the
pipeline and what it imports) loads on first use, so that the dispatch (`takes_grid`) costs
nothing on the points path.
"""

from typing import TYPE_CHECKING, Any

from .grid import chosen_path, grid_shape, takes_grid
from .params import GridParams

if TYPE_CHECKING:
    from .pipeline import extract_organised

__all__ = ["GridParams", "chosen_path", "extract_organised", "grid_shape", "takes_grid"]


def __getattr__(name: str) -> Any:
    if name == "extract_organised":
        from .pipeline import extract_organised

        return extract_organised
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
