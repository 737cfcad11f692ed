"""`afford extract` on a folder of RGB-D frames without poses registers them first (issue 3)."""

from pathlib import Path

import numpy as np
from afford.extract import run_extract


def _unposed_kitchen(scene_path, tmp_path: Path, n: int = 8) -> Path:
    """Symlinks (no copies: the data is research-only) to depth frames and intrinsics only."""
    src = scene_path("sevenscenes_redkitchen")
    folder = tmp_path / "frames"
    folder.mkdir()
    (folder / "camera-intrinsics.txt").symlink_to(src / "camera-intrinsics.txt")
    for i in range(n):
        name = f"frame-{i:06d}.depth.png"
        (folder / name).symlink_to(src / name)
    return folder


def test_unposed_frames_are_registered_then_extracted(scene_path, tmp_path):
    folder = _unposed_kitchen(scene_path, tmp_path)
    result = run_extract(folder)
    doc = result.to_json()
    assert doc["up_source"] == "camera_poses"
    assert "afford register" in doc["input"]["frame"]
    assert len(doc["input"]["depth_files"]) == 8
    assert result.scene.camera_origins.shape == (8, 3)
    assert np.linalg.norm(result.scene.camera_origins[0]) < 1e-9
    planes = [p for p in result.primitives if p.type == "plane" and p.n_points > 5000]
    assert planes, "no large plane in the kitchen"
    # the floor or the table top: some large plane faces up (within 5 deg)
    assert max(float(np.dot(p.normal, result.scene.up)) for p in planes) > np.cos(np.radians(5))
