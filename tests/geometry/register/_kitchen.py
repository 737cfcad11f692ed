"""The recorded 7-Scenes kitchen for registration tests, read in place (never copied)."""

from __future__ import annotations

from collections.abc import Callable


def kitchen(scene_path, keep: Callable[[int], bool]):
    """(depths, ground-truth poses, intrinsics) of the kitchen frames whose frame number (the
    NNNNNN of ``frame-NNNNNN``) passes ``keep``; skips the test without the scenes."""
    from afford.geometry.io.rgbd import find_frames, read_depth

    frames = find_frames(scene_path("sevenscenes_redkitchen"))
    numbers = [int(p.name.split("-")[1].split(".")[0]) for p in frames.depth_paths]
    sel = [k for k, i in enumerate(numbers) if keep(i)]
    depths = [
        read_depth(frames.depth_paths[k], depth_scale_m=frames.depth_scale_m,
                   invalid_values=frames.invalid_values)
        for k in sel
    ]  # fmt: skip
    return depths, frames.poses[sel], frames.intrinsics
