from __future__ import annotations

import numpy as np
import pytest
from _io_writers import pack_rgb_float, pack_rgba, write_pcd
from afford.geometry.io import SceneReadError, read_pcd


def _cloud(n=60, seed=0):
    rng = np.random.default_rng(seed)
    xyz = rng.uniform(-1, 1, size=(n, 3)).astype(np.float32) + np.float32([0, 0, 2])
    xyz[::7] = np.nan  # organized-cloud holes
    rgb = rng.integers(0, 256, size=(n, 3)).astype(np.uint8)
    label = rng.integers(0, 40, size=n).astype(np.uint32)
    return xyz, rgb, label


@pytest.mark.parametrize("encoding", ["ascii", "binary", "binary_compressed"])
def test_encodings_agree(tmp_path, encoding):
    xyz, rgb, label = _cloud()
    cols = {"x": xyz[:, 0], "y": xyz[:, 1], "z": xyz[:, 2], "rgb": pack_rgb_float(rgb),
            "label": label}  # fmt: skip
    path = write_pcd(tmp_path / "c.pcd", cols, encoding=encoding, width=12, height=5)
    c = read_pcd(path)
    assert c.n_points == 60
    bad = np.isnan(xyz).any(axis=1)
    assert np.isnan(c.points[bad]).all()
    np.testing.assert_array_equal(c.points[~bad], xyz[~bad].astype(np.float64))
    np.testing.assert_array_equal(c.colors, rgb)  # colour kept at NaN points too
    np.testing.assert_array_equal(c.fields["label"], label)
    assert c.meta["encoding"] == encoding
    assert c.meta["organized"] and (c.meta["width"], c.meta["height"]) == (12, 5)


@pytest.mark.parametrize("encoding", ["ascii", "binary", "binary_compressed"])
def test_rgba_uint_and_double_coordinates(tmp_path, encoding):
    xyz, rgb, _ = _cloud(seed=3)
    x64 = xyz.astype(np.float64) * 1.000001
    cols = {"x": x64[:, 0], "y": x64[:, 1], "z": x64[:, 2], "rgba": pack_rgba(rgb, 255)}
    c = read_pcd(write_pcd(tmp_path / "d.pcd", cols, encoding=encoding))
    np.testing.assert_array_equal(c.colors, rgb)
    ok = ~np.isnan(x64).any(axis=1)
    np.testing.assert_array_equal(c.points[ok], x64[ok])
    assert not c.meta["organized"]
    assert c.fields == {}


def _xyz_cols(n=10):
    xyz, _, _ = _cloud(n)
    return {"x": xyz[:, 0], "y": xyz[:, 1], "z": xyz[:, 2]}


def test_missing_fields_line(tmp_path):
    path = write_pcd(tmp_path / "m.pcd", _xyz_cols(), drop=("FIELDS",))
    with pytest.raises(SceneReadError, match="no FIELDS line") as err:
        read_pcd(path)
    assert err.value.field == "FIELDS"
    assert "\n" not in str(err.value) and str(err.value).startswith(str(path))


def test_fields_without_z(tmp_path):
    cols = _xyz_cols()
    cols["w"] = cols.pop("z")
    with pytest.raises(SceneReadError, match="no 'z'") as err:
        read_pcd(write_pcd(tmp_path / "noz.pcd", cols))
    assert err.value.line == 3  # comment, VERSION, FIELDS


def test_points_differ_from_width_height(tmp_path):
    path = write_pcd(tmp_path / "p.pcd", _xyz_cols(), header_override={"POINTS": "11"})
    with pytest.raises(SceneReadError, match="POINTS 11 differs") as err:
        read_pcd(path)
    assert err.value.line == 10 and f"{path}: line 10:" in str(err.value)


@pytest.mark.parametrize("encoding", ["ascii", "binary"])
def test_points_more_than_data(tmp_path, encoding):
    # header says 20 points, data holds 10
    path = write_pcd(tmp_path / "t.pcd", _xyz_cols(10), encoding=encoding,
                     header_override={"POINTS": "20", "WIDTH": "20"})  # fmt: skip
    with pytest.raises(SceneReadError, match="POINTS"):
        read_pcd(path)


def test_truncated_compressed(tmp_path):
    path = write_pcd(tmp_path / "tc.pcd", _xyz_cols(200), encoding="binary_compressed", truncate=9)
    with pytest.raises(SceneReadError, match="truncated"):
        read_pcd(path)


def test_compressed_size_mismatch(tmp_path):
    path = write_pcd(tmp_path / "sz.pcd", _xyz_cols(10), encoding="binary_compressed",
                     header_override={"POINTS": "9", "WIDTH": "9"})  # fmt: skip
    with pytest.raises(SceneReadError, match="uncompressed bytes"):
        read_pcd(path)


def test_no_data_line(tmp_path):
    path = tmp_path / "h.pcd"
    path.write_bytes(b"VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\n")
    with pytest.raises(SceneReadError, match="no DATA line"):
        read_pcd(path)


def test_unknown_type_and_encoding(tmp_path):
    p1 = write_pcd(tmp_path / "ty.pcd", _xyz_cols(), header_override={"TYPE": "F F Q"})
    with pytest.raises(SceneReadError, match="unsupported TYPE") as err:
        read_pcd(p1)
    assert err.value.field == "z"
    p2 = write_pcd(tmp_path / "enc.pcd", _xyz_cols(), header_override={"DATA": "binary_lz4"})
    with pytest.raises(SceneReadError, match="DATA 'binary_lz4'"):
        read_pcd(p2)


def test_ascii_non_number_names_line(tmp_path):
    path = write_pcd(tmp_path / "a.pcd", _xyz_cols(4), encoding="ascii")
    text = path.read_text().splitlines()
    text[-2] = "1 2 oops"
    path.write_text("\n".join(text) + "\n")
    with pytest.raises(SceneReadError, match="non-number 'oops'") as err:
        read_pcd(path)
    assert err.value.line == len(text) - 1
