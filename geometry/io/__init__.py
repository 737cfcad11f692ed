"""Scene input: cloud files (PCD, PLY, XYZ/TXT, NPY), manifest folders and RGB-D frames.

`load_scene` is the entry point; it returns an `afford.geometry.scene.Scene`. Bad input raises
`SceneReadError` (an `afford.errors.AffordError`) whose message is one line
``"<path>: line <line> (<field>): <message>"``; clouds in millimetres raise its subclass
`UnitsError`.
"""

from ._cloud import CloudData, unpack_rgb
from ._errors import SceneReadError, UnitsError
from ._load import MIN_VALID_POINTS, SUPPORTED_INPUTS, load_frames, load_scene, read_cloud
from .lzf import LZFError, lzf_decompress
from .pcd import read_pcd
from .ply import read_ply
from .rgbd import (
    DEFAULT_DEPTH_SCALE_M,
    Intrinsics,
    RGBDFrames,
    backproject,
    find_frames,
    fuse_frames,
    read_color,
    read_depth,
    read_intrinsics,
    read_pose,
    voxel_filter,
)
from .text import parse_columns, read_bin, read_npy, read_xyz

__all__ = [
    "DEFAULT_DEPTH_SCALE_M",
    "MIN_VALID_POINTS",
    "SUPPORTED_INPUTS",
    "CloudData",
    "Intrinsics",
    "LZFError",
    "RGBDFrames",
    "SceneReadError",
    "UnitsError",
    "backproject",
    "find_frames",
    "fuse_frames",
    "load_frames",
    "load_scene",
    "lzf_decompress",
    "parse_columns",
    "read_bin",
    "read_cloud",
    "read_color",
    "read_depth",
    "read_intrinsics",
    "read_npy",
    "read_pcd",
    "read_ply",
    "read_pose",
    "read_xyz",
    "unpack_rgb",
    "voxel_filter",
]
