"""``afford register``: folders of synthetic depth PNGs, cloud pairs, and bad input."""

from __future__ import annotations

import numpy as np
import pytest
from _register_synth import CAMERA, render, trajectory
from afford.cli import main
from afford.geometry.register import read_tum
from PIL import Image

N = 6


def _write_frames(folder, depths, *, intrinsics=True):
    folder.mkdir()
    for i, d in enumerate(depths):
        mm = np.nan_to_num(d * 1000.0, nan=0.0).astype(np.uint16)
        Image.fromarray(mm).save(folder / f"frame-{i:06d}.depth.png")
    if intrinsics:
        np.savetxt(folder / "camera-intrinsics.txt", CAMERA.matrix)
    return folder


@pytest.fixture(scope="module")
def depths():
    return [render(p, rng=i) for i, p in enumerate(trajectory(N, step_m=0.015, step_deg=0.8))]


def _one_error_line(err: str) -> str:
    lines = [ln for ln in err.splitlines() if ln.strip() and not ln.startswith("register:")]
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


def test_frames_to_cloud_and_trajectory(tmp_path, depths, capsys):
    from afford.geometry.io.ply import read_ply

    folder = _write_frames(tmp_path / "seq", depths)
    out, traj = tmp_path / "cloud.ply", tmp_path / "traj.txt"
    rc = main(
        ["register", str(folder), "-o", str(out), "--trajectory", str(traj), "--voxel", "0.02"]
    )
    assert rc == 0
    cloud = read_ply(out)
    assert cloud.points.shape[0] > 10_000
    assert np.isfinite(cloud.points).all()
    ts, poses = read_tum(traj)
    np.testing.assert_array_equal(ts, np.arange(N))
    np.testing.assert_allclose(poses[0], np.eye(4), atol=1e-12)
    assert "registered 6/6 frames" in capsys.readouterr().out


def test_untracked_frame_is_a_warning_and_left_out(tmp_path, depths, capsys):
    rng = np.random.default_rng(0)
    bad = rng.uniform(0.5, 4.0, depths[0].shape).astype(np.float32)
    folder = _write_frames(tmp_path / "seq", [*depths[:3], bad, *depths[3:]])
    traj = tmp_path / "traj.txt"
    rc = main(
        ["register", str(folder), "-o", str(tmp_path / "c.ply"), "--trajectory", str(traj), "-q"]
    )
    assert rc == 0
    err = capsys.readouterr().err
    warn = [ln for ln in err.splitlines() if "warning" in ln]
    assert len(warn) == 1
    assert "frame-000003.depth.png" in warn[0]
    assert "skipped" in warn[0]
    ts, _ = read_tum(traj)
    np.testing.assert_array_equal(ts, [0, 1, 2, 4, 5, 6])


def test_missing_intrinsics_is_one_line_exit_2(tmp_path, depths, capsys):
    folder = _write_frames(tmp_path / "seq", depths[:2], intrinsics=False)
    rc = main(["register", str(folder), "-o", str(tmp_path / "c.ply")])
    assert rc == 2
    assert "intrinsics" in _one_error_line(capsys.readouterr().err)


def test_frames_of_different_sizes_exit_2(tmp_path, depths, capsys):
    folder = _write_frames(tmp_path / "seq", depths[:3])
    small = (np.nan_to_num(depths[1][::2, ::2]) * 1000).astype(np.uint16)
    Image.fromarray(small).save(folder / "frame-000001.depth.png")
    rc = main(["register", str(folder), "-o", str(tmp_path / "c.ply"), "-q"])
    assert rc == 2
    line = _one_error_line(capsys.readouterr().err)
    assert "frame-000001.depth.png" in line
    assert "160x120" in line


def test_output_must_be_ply_and_folder_must_exist(tmp_path, depths, capsys):
    folder = _write_frames(tmp_path / "seq", depths[:2])
    assert main(["register", str(folder), "-o", str(tmp_path / "c.xyz")]) == 2
    assert main(["register", str(folder), "-o", str(tmp_path / "no" / "c.ply")]) == 2
    assert main(["register", str(folder)]) == 2


def test_pair_of_npy_clouds(tmp_path, capsys):
    from scipy.spatial.transform import Rotation
    from test_global import _room_cloud

    rng = np.random.default_rng(1)
    ref = _room_cloud(rng)
    gt = np.eye(4)
    gt[:3, :3] = Rotation.from_euler("z", 40, degrees=True).as_matrix()
    gt[:3, 3] = [0.5, 0.2, -0.1]
    src = (_room_cloud(rng) - gt[:3, 3]) @ gt[:3, :3]
    np.save(tmp_path / "a.npy", src)
    np.save(tmp_path / "b.npy", ref)
    out = tmp_path / "T.txt"
    assert main(["register", str(tmp_path / "a.npy"), str(tmp_path / "b.npy"), "-o", str(out)]) == 0
    T = np.loadtxt(out)
    assert np.linalg.norm(T[:3, 3] - gt[:3, 3]) < 0.03
    # the same pair as PLY files (read through afford.geometry.io.load_scene)
    from afford.geometry.register import write_ply

    write_ply(tmp_path / "a.ply", src)
    write_ply(tmp_path / "b.ply", ref)
    out2 = tmp_path / "T2.txt"
    assert (
        main(["register", str(tmp_path / "a.ply"), str(tmp_path / "b.ply"), "-o", str(out2)]) == 0
    )
    assert np.linalg.norm(np.loadtxt(out2)[:3, 3] - gt[:3, 3]) < 0.03
    np.save(tmp_path / "bad.npy", np.zeros((20, 2)))
    assert main(["register", str(tmp_path / "bad.npy"), str(tmp_path / "b.npy")]) == 2
    assert "bad.npy" in _one_error_line(capsys.readouterr().err)
