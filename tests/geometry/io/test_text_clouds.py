from __future__ import annotations

import numpy as np
import pytest
from afford.geometry.io import SceneReadError, read_npy, read_xyz


def test_xyz_whitespace_and_comment(tmp_path):
    p = tmp_path / "c.xyz"
    p.write_text("# x y z\n0 0 1\n1.5 2 3\n  4 5 6  \n")
    c = read_xyz(p)
    np.testing.assert_array_equal(c.points, [[0, 0, 1], [1.5, 2, 3], [4, 5, 6]])
    assert c.colors is None


def test_txt_comma_with_colour_255(tmp_path):
    p = tmp_path / "c.txt"
    p.write_text("0,0,1,255,0,10\n1,2,3,0,128,255\n")
    c = read_xyz(p)
    np.testing.assert_array_equal(c.colors, [[255, 0, 10], [0, 128, 255]])


def test_colour_unit_range(tmp_path):
    p = tmp_path / "c.txt"
    p.write_text("0 0 1 1.0 0.5 0\n1 2 3 0 0 0.25\n")
    np.testing.assert_array_equal(read_xyz(p).colors, [[255, 128, 0], [0, 0, 64]])


def test_bad_columns_and_values(tmp_path):
    p = tmp_path / "bad.xyz"
    p.write_text("0 0 1\n1 2 3 4\n")
    with pytest.raises(SceneReadError) as err:
        read_xyz(p)
    assert "\n" not in str(err.value)
    p.write_text("0 0 1\n1 2 3\n1 x 3\n")
    with pytest.raises(SceneReadError, match="not a numeric table") as err:
        read_xyz(p)
    assert err.value.line == 3
    p.write_text("0 0 1 1\n1 2 3 1\n")  # N x 4
    with pytest.raises(SceneReadError, match=r"N x 3 \(xyz\) or N x 6"):
        read_xyz(p)


def test_npy_shapes(tmp_path):
    xyz = np.random.default_rng(0).normal(size=(20, 3))
    np.save(tmp_path / "a.npy", xyz)
    np.testing.assert_array_equal(read_npy(tmp_path / "a.npy").points, xyz)
    six = np.hstack([xyz, np.full((20, 3), 0.5)])
    np.save(tmp_path / "b.npy", six)
    assert (read_npy(tmp_path / "b.npy").colors == 128).all()
    six_int = np.hstack([xyz, np.full((20, 3), 200.0)])
    np.save(tmp_path / "c.npy", six_int)
    assert (read_npy(tmp_path / "c.npy").colors == 200).all()
    np.save(tmp_path / "d.npy", np.zeros((4, 4, 3)))
    with pytest.raises(SceneReadError, match="shape"):
        read_npy(tmp_path / "d.npy")
    np.save(tmp_path / "e.npy", np.array([{"a": 1}], dtype=object), allow_pickle=True)
    with pytest.raises(SceneReadError, match=r"not a readable \.npy"):
        read_npy(tmp_path / "e.npy")


def test_npy_structured(tmp_path):
    rec = np.zeros(5, dtype=[("x", "f4"), ("y", "f4"), ("z", "f4"), ("intensity", "f4")])
    rec["z"] = 1.0
    rec["intensity"] = np.arange(5)
    np.save(tmp_path / "s.npy", rec)
    c = read_npy(tmp_path / "s.npy")
    assert c.points.shape == (5, 3)
    np.testing.assert_array_equal(c.fields["intensity"], np.arange(5))
