from __future__ import annotations

import numpy as np
import pytest
from _io_writers import write_ply
from afford.geometry.io import SceneReadError, read_ply


@pytest.mark.parametrize("encoding", ["ascii", "binary_little_endian", "binary_big_endian"])
@pytest.mark.parametrize("float_type", ["float", "double"])
def test_encodings_and_types(tmp_path, encoding, float_type):
    rng = np.random.default_rng(0)
    xyz = rng.normal(size=(50, 3))
    if float_type == "float":
        xyz = xyz.astype(np.float32).astype(np.float64)
    rgb = rng.integers(0, 256, size=(50, 3)).astype(np.uint8)
    path = write_ply(tmp_path / "c.ply", xyz, encoding=encoding, float_type=float_type,
                     colors=rgb, with_faces=True)  # fmt: skip
    c = read_ply(path)
    np.testing.assert_array_equal(c.points, xyz)
    np.testing.assert_array_equal(c.colors, rgb)
    assert c.meta["encoding"] == encoding


def test_without_colour(tmp_path):
    xyz = np.arange(30, dtype=float).reshape(10, 3)
    c = read_ply(write_ply(tmp_path / "n.ply", xyz))
    assert c.colors is None and c.fields == {}
    np.testing.assert_array_equal(c.points, xyz)


def test_no_end_header(tmp_path):
    path = write_ply(tmp_path / "h.ply", np.zeros((3, 3)), end_header=False)
    with pytest.raises(SceneReadError, match="no end_header") as err:
        read_ply(path)
    assert err.value.field == "end_header" and "\n" not in str(err.value)


def test_truncated_binary(tmp_path):
    path = write_ply(tmp_path / "t.ply", np.ones((10, 3)))
    path.write_bytes(path.read_bytes()[:-5])
    with pytest.raises(SceneReadError, match="truncated: 10 vertices"):
        read_ply(path)


def test_not_ply_and_bad_format(tmp_path):
    p = tmp_path / "x.ply"
    p.write_bytes(b"solid cube\n")
    with pytest.raises(SceneReadError, match="not a PLY file"):
        read_ply(p)
    p.write_bytes(b"ply\nformat binary_middle_endian 1.0\nelement vertex 1\n"
                  b"property float x\nend_header\n")  # fmt: skip
    with pytest.raises(SceneReadError, match="format 'binary_middle_endian") as err:
        read_ply(p)
    assert err.value.line == 2


def test_no_xyz(tmp_path):
    p = tmp_path / "nz.ply"
    p.write_bytes(b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n"
                  b"property float y\nend_header\n1 2\n")  # fmt: skip
    with pytest.raises(SceneReadError, match="no 'z' property"):
        read_ply(p)


def test_ascii_row_width(tmp_path):
    p = write_ply(tmp_path / "a.ply", np.ones((4, 3)), encoding="ascii")
    lines = p.read_text().splitlines()
    lines[-2] = "1 2"
    p.write_text("\n".join(lines) + "\n")
    with pytest.raises(SceneReadError, match="vertex 2 has 2 values, expected 3"):
        read_ply(p)
