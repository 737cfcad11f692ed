"""Parameters of the organised-frame path (:func:`afford.geometry.organised.extract_organised`)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class GridParams:
    """Tuning of the image-grid decomposition (SI units; cells and pixels of the depth image).

    Attributes
    ----------
    cell_px : side of a square image cell, pixels (CAPE's patch size; 20 there at 640×480,
        smaller here so that tabletop objects span several cells).
    min_valid_fraction : a cell with fewer valid pixels than this fraction is not fitted.
    planar_sigmas : a cell is planar when the RMS residual of its plane is at most this many
        sensor noise σ at its range (CAPE's depth-dependent MSE test).
    plane_angle_deg : largest angle between a cell's normal and the normal of the plane region
        it joins, deg (CAPE's θ).
    plane_eps_sigmas : a joining cell's centroid lies within this many σ of the region plane.
    smooth_angle_deg : largest angle between neighbouring cells of one curved segment, deg.
    min_plane_px, min_cylinder_px : smallest plane / cylinder kept, labelled pixels.
    pixel_eps_sigmas : pixel-level boundary refinement: a pixel joins a primitive within this
        many σ of its surface.
    thin_pass : run the points path's thin pass (``ExtractParams.thin_pass`` too) on the pixels
        left over, for cylinders a few pixels across, and refit cylinders along the rays; its
        normals are the residual pass's moment normals (`residual.block_normals`), so it
        imports no open3d. Off by default: with ``residual_fits="algorithm1"`` it and the
        residual pass were the clutter stages of session 7 (0.1-2.7 s a recorded frame,
        docs/performance.md); the ``"components"`` fits need no thin pass.
    refine_cells : a primitive's candidate pixels in the refinement are those of its cells and
        of the cells up to this many steps round them (clutter between planes: pixels of no
        planar cell that lie on a plane nonetheless). 4, tuned on the three tuning frames
        (pcl_office1 83.9 → 92.8 % of the valid points labelled, mOSD overlaps unchanged or
        up; 1 until session 6).
    merge_gap_cells : plane regions separated by at most this many cells that no region took
        (an occlusion shadow) are merged when one plane fits both.
    residual_pass : fit the valid pixels no grid primitive took: the clutter's small planes,
        cylinders and spheres (``ExtractParams.grid_clutter``, ``afford extract --clutter``);
        off by default.
    residual_min_px : smallest primitive the residual pass keeps, labelled pixels.
    residual_fits : how the residual pass fits: ``"components"`` (`clutter`: Algorithm 1 per
        connected component of the residual pixels on the image grid, closed-form refits) or
        ``"algorithm1"`` (`residual`: the points path's coarse pass on their voxels).
    join_rims : last, the valid pixels still free join the nearest grid surface within their
        distance threshold by distance alone (the points path's assignment has no normal
        test): rims whose pixel normals straddle an edge (mOSD learn33 GT objects overlap
        0.567 with it before the residual stages, 0.507 without).
    min_arc_deg : a cylinder must be seen over at least this arc round its axis, deg.
    """

    cell_px: int = 8
    min_valid_fraction: float = 0.6
    planar_sigmas: float = 2.5
    plane_angle_deg: float = 12.0
    plane_eps_sigmas: float = 3.0
    smooth_angle_deg: float = 20.0
    min_plane_px: int = 300
    min_cylinder_px: int = 300
    pixel_eps_sigmas: float = 3.5
    min_arc_deg: float = 75.0
    merge_gap_cells: int = 4
    refine_cells: int = 4
    thin_pass: bool = False
    residual_pass: bool = False
    residual_min_px: int = 300
    residual_fits: str = "components"
    join_rims: bool = True

    def __post_init__(self) -> None:
        if not (isinstance(self.refine_cells, int) and 0 <= self.refine_cells <= 16):
            raise ValueError(f"refine_cells must be an integer in [0, 16], got {self.refine_cells}")
        if self.residual_fits not in ("components", "algorithm1"):
            raise ValueError(
                f"residual_fits must be 'components' or 'algorithm1', got {self.residual_fits!r}"
            )
        if not (isinstance(self.cell_px, int) and 3 <= self.cell_px <= 64):
            raise ValueError(f"cell_px must be an integer in [3, 64], got {self.cell_px!r}")
        for name in ("planar_sigmas", "plane_angle_deg", "plane_eps_sigmas", "smooth_angle_deg",
                     "pixel_eps_sigmas", "min_valid_fraction"):  # fmt: skip
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")
