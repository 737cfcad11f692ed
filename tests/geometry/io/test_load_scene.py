"""load_scene dispatch and the bad-input contract: one-line SceneReadError for each case."""

from __future__ import annotations

import numpy as np
import pytest
from _io_writers import write_pcd, write_ply
from afford.geometry.io import SceneReadError, UnitsError, load_scene


def _room(n=3000, seed=0, offset=(0.0, 0.0, 0.0)):
    """A floor (z = 0) and a wall (x = 2), metres, z up."""
    rng = np.random.default_rng(seed)
    floor = np.column_stack([rng.uniform(-2, 2, n), rng.uniform(-2, 2, n), rng.normal(0, 0.003, n)])
    m = n // 3
    wall = np.column_stack(
        [2 + rng.normal(0, 0.003, m), rng.uniform(-2, 2, m), rng.uniform(0, 2, m)]
    )
    return np.vstack([floor, wall]) + np.asarray(offset)


def _one_line(err: pytest.ExceptionInfo, path) -> str:
    text = str(err.value)
    assert "\n" not in text
    assert text.startswith(str(path))
    return text


def test_npy_scene_with_given_and_auto_up(tmp_path):
    pts = _room()
    np.save(tmp_path / "room.npy", pts)
    s = load_scene(tmp_path / "room.npy", up=[0, 0, 2])
    assert s.up_source == "given" and np.allclose(s.up, [0, 0, 1])
    assert s.n_points == s.n_valid == len(pts)
    assert s.source["format"] == "npy" and s.source["n_points"] == len(pts)
    auto = load_scene(tmp_path / "room.npy", up="auto")
    assert auto.up_source == "estimated"
    assert np.degrees(np.arccos(auto.up @ [0, 0, 1])) < 1.0  # floor: most points above it


def test_pcd_nan_points_kept(tmp_path):
    pts = _room(300).astype(np.float32)
    pts[::3] = np.nan
    cols = {"x": pts[:, 0], "y": pts[:, 1], "z": pts[:, 2]}
    s = load_scene(write_pcd(tmp_path / "r.pcd", cols, encoding="binary_compressed"), up=[0, 0, 1])
    assert s.n_points == len(pts)
    assert s.n_valid == int(np.isfinite(pts).all(axis=1).sum())
    assert np.isnan(s.points[~s.valid]).all()


def test_empty_cloud(tmp_path):
    np.save(tmp_path / "e.npy", np.zeros((0, 3)))
    with pytest.raises(SceneReadError, match="empty cloud: 0 points") as err:
        load_scene(tmp_path / "e.npy")
    _one_line(err, tmp_path / "e.npy")
    p = write_pcd(tmp_path / "e.pcd", {k: np.zeros(0, np.float32) for k in "xyz"})
    with pytest.raises(SceneReadError, match="0 points"):
        load_scene(p)


def test_all_nan(tmp_path):
    p = write_ply(tmp_path / "n.ply", np.full((5, 3), np.nan))
    with pytest.raises(SceneReadError, match="all 5 points are NaN") as err:
        load_scene(p)
    _one_line(err, p)


def test_two_points(tmp_path):
    p = tmp_path / "two.xyz"
    p.write_text("0 0 1\n1 0 1\nnan nan nan\n")
    with pytest.raises(SceneReadError, match="2 valid points of 3, need at least 3") as err:
        load_scene(p)
    _one_line(err, p)


def test_corrupt_headers(tmp_path):
    cols = {k: np.ones(4, np.float32) for k in "xyz"}
    p1 = write_pcd(tmp_path / "f.pcd", cols, drop=("FIELDS",))
    with pytest.raises(SceneReadError, match="no FIELDS line"):
        load_scene(p1)
    p2 = write_pcd(tmp_path / "p.pcd", cols, header_override={"POINTS": "8", "WIDTH": "8"})
    with pytest.raises(SceneReadError, match="POINTS 8") as err:
        load_scene(p2)
    assert err.value.field == "POINTS"
    p3 = write_ply(tmp_path / "h.ply", np.ones((4, 3)), end_header=False)
    with pytest.raises(SceneReadError, match="end_header") as err:
        load_scene(p3)
    _one_line(err, p3)


def test_unknown_extension_missing_file_and_empty_folder(tmp_path):
    p = tmp_path / "mesh.obj"
    p.write_text("v 0 0 0\n")
    with pytest.raises(SceneReadError, match=r"unsupported input '\.obj'.*\.pcd") as err:
        load_scene(p)
    _one_line(err, p)
    with pytest.raises(SceneReadError, match="no such file"):
        load_scene(tmp_path / "nope.pcd")
    (tmp_path / "empty").mkdir()
    with pytest.raises(SceneReadError, match=r"folder holds no scene.*supported"):
        load_scene(tmp_path / "empty")


def test_millimetres_rejected_then_scaled(tmp_path):
    mm = _room(seed=2) * 1000.0 + [0, 0, 1500]
    np.save(tmp_path / "mm.npy", mm)
    with pytest.raises(UnitsError, match=r"millimetres.*--scale 0\.001") as err:
        load_scene(tmp_path / "mm.npy")
    assert isinstance(err.value, SceneReadError) and isinstance(err.value, ValueError)
    _one_line(err, tmp_path / "mm.npy")
    s = load_scene(tmp_path / "mm.npy", scale=0.001, up=[0, 0, 1])
    np.testing.assert_allclose(s.points, mm * 0.001)
    assert any("scale" in n for n in s.source["notes"])


def test_small_object_in_mm_far_from_origin(tmp_path):
    # spread small (a 40 mm object) but coordinates ~ 1000: median distance from the origin rule
    rng = np.random.default_rng(4)
    np.save(tmp_path / "o.npy", rng.uniform(-20, 20, (500, 3)) + np.array([0, 0, 1000]))
    with pytest.raises(UnitsError, match="median distance from the origin"):
        load_scene(tmp_path / "o.npy")
    # metres far from the origin load once the user states the scale
    s = load_scene(tmp_path / "o.npy", scale=1.0, up=[0, 0, 1])
    assert s.n_valid == 500


def test_metres_with_far_outliers_load(tmp_path):
    # like the sewer-pipe PLYs: a small metric cloud plus points at z = -65.535 m (max range)
    rng = np.random.default_rng(5)
    theta = rng.uniform(0, 2 * np.pi, 5000)
    pipe = np.column_stack(
        [0.09 * np.cos(theta), 0.09 * np.sin(theta), -rng.uniform(0.1, 1.5, 5000)]
    )
    far = np.column_stack([rng.uniform(-36, 25, 60), rng.uniform(-22, 1, 60), np.full(60, -65.535)])
    p = write_ply(tmp_path / "pipe.ply", np.vstack([pipe, far]))
    s = load_scene(p, up=[0, 1, 0])
    assert s.n_points == 5060


def test_bad_arguments(tmp_path):
    np.save(tmp_path / "a.npy", _room(100))
    with pytest.raises(SceneReadError, match="scale must be a positive"):
        load_scene(tmp_path / "a.npy", scale=-1)
    with pytest.raises(ValueError, match="'auto' or None"):
        load_scene(tmp_path / "a.npy", up="sideways")


def test_error_pickles_with_fields():
    import pickle

    err = SceneReadError("a.pcd", "bad\nthing", line=3, field="POINTS")
    assert str(err) == "a.pcd: line 3 (POINTS): bad thing"
    back = pickle.loads(pickle.dumps(err))
    assert (back.path, back.line, back.field, str(back)) == ("a.pcd", 3, "POINTS", str(err))
    assert str(SceneReadError("a.pcd", "x")) == "a.pcd: x"


def test_units_check_median_is_numpy_median():
    # the units check's median (np.partition, no numpy.ma) gives np.median's value: odd and
    # even counts, ties, one value, a NaN
    from afford.geometry.io._load import _median, _row_norms

    rng = np.random.default_rng(3)
    cases = [rng.normal(size=n) * 50 for n in (1, 2, 3, 4, 7, 10, 1001, 20_000)]
    cases += [np.array([2.0, 2.0, 1.0, 2.0]), np.array([1.0, np.nan, 3.0])]
    for values in cases:
        expected = np.median(values)
        assert _median(values.copy()) == expected or (
            np.isnan(expected) and np.isnan(_median(values))
        )
    p = rng.normal(size=(5000, 3)) * 1e3
    assert np.array_equal(_row_norms(p), np.linalg.norm(p, axis=1))


def test_loading_a_pcd_cloud_imports_neither_yaml_nor_numpy_ma(tmp_path):
    # a fresh `afford extract FRAME.pcd` pays for what reading the frame needs, no more
    import subprocess
    import sys

    pts = _room()
    cols = {k: pts[:, i].astype(np.float32) for i, k in enumerate("xyz")}
    path = write_pcd(tmp_path / "room.pcd", cols, encoding="binary_compressed")
    code = (
        "import sys; from afford.geometry.io import load_scene;"
        f"s = load_scene({str(path)!r}, up=[0, 0, 1]);"
        "print(s.n_valid, sorted(m for m in ('numpy.ma', 'yaml', 'logging', 'pydantic', 'scipy')"
        " if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == [str(len(pts)), "[]"]
