"""geometry._normal_kernels: open3d's hybrid-search normals to the bit, without open3d."""

import subprocess
import sys

import numpy as np
import pytest
from afford.geometry._open3d import import_open3d
from afford.geometry.normals import estimate_normals, hybrid_normals
from afford.geometry.voxel import voxel_downsample


def _same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    """Equal to the bit (np.array_equal would let -0.0 pass for 0.0)."""
    a, b = np.ascontiguousarray(a, np.float64), np.ascontiguousarray(b, np.float64)
    return a.shape == b.shape and bool(np.array_equal(a.view(np.uint64), b.view(np.uint64)))


def _open3d_normals(points: np.ndarray, radius: float, max_nn: int) -> np.ndarray:
    o3d = import_open3d()
    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
    pcd.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=radius, max_nn=max_nn))
    return np.asarray(pcd.normals)


def _noisy_room(rng: np.random.Generator, n: int) -> np.ndarray:
    """Floor, two walls and a pipe with 3 mm noise, voxelised at 1.5 cm as the points path
    does (voxel centroids)."""
    k = n // 4
    floor = np.c_[rng.uniform(0, 2, k), rng.uniform(0, 2, k), np.zeros(k)]
    wall = np.c_[np.zeros(k), rng.uniform(0, 2, k), rng.uniform(0, 1.5, k)]
    wall2 = np.c_[rng.uniform(0, 2, k), np.full(k, 2.0), rng.uniform(0, 1.5, k)]
    t = rng.uniform(0, 2 * np.pi, k)
    pipe = np.c_[1 + 0.05 * np.cos(t), rng.uniform(0, 2, k), 0.5 + 0.05 * np.sin(t)]
    pts = np.vstack([floor, wall, wall2, pipe]) + rng.normal(0, 0.003, (4 * k, 3))
    return voxel_downsample(pts, 0.015)[0]


def _lattice(step: float, n: int) -> np.ndarray:
    """A quantised plane and step: exact lattice coordinates, so many neighbours are
    equidistant (as on the voxel cloud of an organised frame) and nanoflann's order of ties
    decides which make the max_nn."""
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    x, y = i.ravel() * step, j.ravel() * step
    z = np.where(x > n * step / 2, 0.02, 0.0)
    return np.c_[x, y, z].astype(np.float64)


@pytest.mark.parametrize("radius,max_nn", [(0.035, 40), (0.06, 40), (0.1, 40), (0.1, 7)])
def test_noisy_cloud_bit_identical_to_open3d(radius, max_nn):
    pts = _noisy_room(np.random.default_rng(3), 60_000)
    assert _same_bits(hybrid_normals(pts, radius, max_nn), _open3d_normals(pts, radius, max_nn))


@pytest.mark.parametrize("radius,max_nn", [(0.05, 40), (0.1, 40), (0.031, 12)])
def test_lattice_ties_bit_identical_to_open3d(radius, max_nn):
    pts = _lattice(0.01, 80)
    got = hybrid_normals(pts, radius, max_nn)
    assert _same_bits(got, _open3d_normals(pts, radius, max_nn))
    # the step edge's neighbourhoods are where the choice among ties shows
    assert np.abs(got[:, 2]).min() < 0.999


def test_few_neighbours_and_duplicates():
    pts = np.array([[0, 0, 0], [1, 0, 0], [1, 0.01, 0], [5, 5, 5], [5, 5, 5], [5, 5, 5.0]])
    got = hybrid_normals(pts, 0.1, 40)
    assert _same_bits(got, _open3d_normals(pts, 0.1, 40))
    assert np.array_equal(got[0], [0, 0, 1])  # alone: open3d's (0, 0, 1)
    assert hybrid_normals(np.zeros((0, 3)), 0.1, 40).shape == (0, 3)


def test_estimate_normals_oriented_and_without_open3d():
    code = (
        "import sys, numpy as np\n"
        "from afford.geometry.normals import estimate_normals\n"
        "p = np.random.default_rng(0).random((2000, 3)) * [1, 1, 0.001]\n"
        "n = estimate_normals(p, radius_m=np.where(p[:, 0] > 0.5, 0.2, 0.1),"
        " camera_origins=np.array([[0.5, 0.5, 2.0]]))\n"
        "assert (n[:, 2] > 0.99).all(), n[:, 2].min()\n"
        "assert 'open3d' not in sys.modules\n"
        "print('ok')\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr[-2000:]
    # the same as open3d's normals oriented to the camera
    rng = np.random.default_rng(1)
    pts = _noisy_room(rng, 20_000)
    cam = np.array([1.0, 1.0, 1.2])
    ref = _open3d_normals(pts, 0.06, 40)
    ref[np.einsum("ij,ij->i", ref, cam - pts) < 0] *= -1
    got = estimate_normals(pts, radius_m=0.06, camera_origins=cam[None])
    assert _same_bits(got, ref)


def test_threads_do_not_change_the_normals():
    from afford.geometry._compiled import kernel

    pts = _noisy_room(np.random.default_rng(4), 30_000)
    runs = []
    for threads in (1, 2, 3):
        out = np.empty_like(pts)
        kernel("_normal_kernels").hybrid_normals(pts, 0.06, 40, out, threads)
        runs.append(out)
    assert _same_bits(runs[0], runs[1]) and _same_bits(runs[0], runs[2])


def test_afford_threads_must_be_a_positive_whole_number(monkeypatch):
    from afford.errors import AffordError
    from afford.geometry._compiled import kernel_threads

    monkeypatch.setenv("AFFORD_THREADS", "3")
    assert kernel_threads() == 3
    monkeypatch.delenv("AFFORD_THREADS")
    assert kernel_threads() >= 1
    for bad in ("two", "0", "-1", "1.5"):
        monkeypatch.setenv("AFFORD_THREADS", bad)
        with pytest.raises(AffordError, match="AFFORD_THREADS"):
            kernel_threads()


@pytest.mark.parametrize("scene_id", ["pcl_table_scene_mug", "cape_tunnel"])
def test_recorded_frame_bit_identical_to_open3d(scene_path, scene_id):
    # a recorded frame's voxel cloud (quantised depths: many equidistant neighbours), as the
    # points path hands it to the normals, at two of its radius levels
    from afford.geometry.io import load_scene

    scene = load_scene(scene_path(scene_id))
    pts = voxel_downsample(np.asarray(scene.points)[scene.valid], 0.01)[0]
    for radius, max_nn in ((0.035, 30), (0.07, 40)):
        got = hybrid_normals(pts, radius, max_nn)
        assert _same_bits(got, _open3d_normals(pts, radius, max_nn)), (scene_id, radius)
