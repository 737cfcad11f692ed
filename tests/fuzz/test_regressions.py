"""Every crash site the fuzzers found, as the minimal file that showed it (issue 16).

Each of these once raised something other than afford's error (IndexError, numpy's ValueError,
yaml's ScannerError, a TokenError...), printed a numpy RuntimeWarning / UserWarning, or
allocated what a header claimed before checking the file could hold it. Each must now raise
`AffordError` naming the file and the line or field, with no warning; the command line prints it
as one line and exits 2.
"""

from __future__ import annotations

import io
import struct
import warnings

import numpy as np
import pytest
from afford.cli import main
from afford.errors import AffordError
from afford.geometry.io import load_scene, lzf_decompress, read_bin, read_intrinsics
from afford.geometry.register import read_tum

PCD_HEAD = (
    "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH {n}\nHEIGHT 1\n"
    "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS {n}\nDATA {enc}\n"
)
ROWS = "0 0 0\n1 0 0\n0 1 0\n1 1 0.01\n"


def _pcd(tmp_path, head: str, body: bytes = ROWS.encode(), name="scan.pcd"):
    path = tmp_path / name
    path.write_bytes(head.encode() + body)
    return path


def _raises(path, match: str, **kw) -> AffordError:
    """load_scene(path) raises AffordError matching ``match``, naming the file, no warning."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(AffordError, match=match) as err:
            load_scene(path, up=(0, 0, 1), **kw)
    assert str(path) in str(err.value) and "\n" not in str(err.value)
    return err.value


# -- PCD header values ------------------------------------------------------------------------
def test_points_line_without_value(tmp_path):  # was IndexError from `afford extract` (exit 1)
    head = PCD_HEAD.format(n=4, enc="ascii").replace("POINTS 4", "POINTS")
    err = _raises(_pcd(tmp_path, head), "POINTS has 0 entries, expected 1")
    assert (err.line, err.field) == (9, "POINTS")
    assert "scan.pcd: line 9" in str(err)


def test_viewpoint_glued_to_the_next_token(tmp_path):  # was "could not convert ... '0ascii'"
    head = PCD_HEAD.format(n=4, enc="ascii").replace("0 0 0\nPOINTS 4", "0 0 0ascii\nPOINTS 4")
    err = _raises(_pcd(tmp_path, head), r"VIEWPOINT must be 7 finite numbers.*0ascii'")
    assert (err.line, err.field) == (8, "VIEWPOINT")


@pytest.mark.parametrize("value", ["nan", "inf", "0 0 0 1 0 0", "0 0 0 1 0 0 0 0"])
def test_viewpoint_not_finite_or_wrong_length(tmp_path, value):
    head = PCD_HEAD.format(n=4, enc="ascii").replace(
        "VIEWPOINT 0 0 0 1 0 0 0", f"VIEWPOINT {value}"
    )
    _raises(_pcd(tmp_path, head), "VIEWPOINT")


def test_count_beyond_the_file(tmp_path):  # was "dimension does not fit into a C int"
    head = PCD_HEAD.format(n=4, enc="binary").replace("COUNT 1 1 1", "COUNT 1 1 99999999999")
    err = _raises(_pcd(tmp_path, head, b"\0" * 48), r"COUNT 99999999999, expected 1 to \d+")
    assert err.line == 5 and "line 5 (COUNT)" not in str(err)  # the message names COUNT


@pytest.mark.parametrize("enc", ["ascii", "binary", "binary_compressed"])
def test_a_billion_points_in_a_small_file_refused_before_allocating(tmp_path, enc):
    n = 10**8 if enc == "binary_compressed" else 10**9  # its header's sizes are uint32
    head = PCD_HEAD.format(n=n, enc=enc)
    body = struct.pack("<II", 64, 12 * n) + b"\0" * 64 if enc == "binary_compressed" else b""
    _raises(_pcd(tmp_path, head, body or b"\0" * 1000), f"POINTS {n}")


def test_lzf_refuses_an_impossible_size_before_allocating():
    with pytest.raises(AffordError, match="cannot expand"):
        lzf_decompress(b"\x00a", 10**12)


def test_negative_and_garbage_counts(tmp_path):
    for line, value in (
        ("WIDTH 4", "WIDTH -4"),
        ("HEIGHT 1", "HEIGHT x"),
        ("POINTS 4", "POINTS 1e3"),
    ):
        head = PCD_HEAD.format(n=4, enc="ascii").replace(line, value)
        _raises(_pcd(tmp_path, head), line.split()[0])


def test_signalling_nan_in_binary_data_is_an_invalid_point(tmp_path):  # was a RuntimeWarning
    rows = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0.01], [2, 2, 0]], "<f4")
    raw = bytearray(rows.tobytes())
    raw[4 * 12 : 4 * 12 + 4] = struct.pack("<I", 0x7F800001)  # x of the last point: an sNaN
    path = _pcd(tmp_path, PCD_HEAD.format(n=5, enc="binary"), bytes(raw))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        scene = load_scene(path, up=(0, 0, 1))
    assert scene.valid.tolist() == [True, True, True, True, False]


@pytest.mark.parametrize("value", ["nan", "300", "-1", "1.5"])
def test_ascii_integer_field_that_does_not_fit(tmp_path, value):  # nan was a RuntimeWarning
    head = PCD_HEAD.format(n=4, enc="ascii").replace("FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\n"
        "COUNT 1 1 1", "FIELDS x y z label\nSIZE 4 4 4 1\nTYPE F F F U\nCOUNT 1 1 1 1")  # fmt: skip
    body = "".join(f"{r} {value if i == 2 else 1}\n" for i, r in enumerate(ROWS.splitlines()))
    _raises(_pcd(tmp_path, head, body.encode()), r"point 2: field 'label' holds")


# -- coordinates out of range -----------------------------------------------------------------
def test_coordinates_of_1e11_m(tmp_path):  # was a bare ValueError from the voxel grid + warnings
    path = tmp_path / "far.xyz"
    path.write_text(ROWS + "1e11 0 0\n")
    err = _raises(path, r"point 4: x = 1e\+11 m is beyond \+-10000 m")
    assert err.field == "x"


def test_huge_coordinates_do_not_overflow_the_units_check(tmp_path):  # was an overflow warning
    np.save(tmp_path / "huge.npy", np.full((5, 3), 1e200))
    _raises(tmp_path / "huge.npy", "beyond")


def test_millimetres_still_get_the_units_message(tmp_path):
    np.save(tmp_path / "mm.npy", np.random.default_rng(0).uniform(0, 3000, (50, 3)))
    _raises(tmp_path / "mm.npy", "look like millimetres")
    load_scene(tmp_path / "mm.npy", scale=0.001, up=(0, 0, 1))
    np.save(tmp_path / "mm_far.npy", np.vstack([np.zeros((4, 3)), [[2e7, 0, 0]]]) * 0.001)
    _raises(tmp_path / "mm_far.npy", "beyond", scale=1000.0)


# -- PLY ---------------------------------------------------------------------------------------
def test_ply_repeated_property_before_the_vertices(tmp_path):  # was numpy's "occurs more than once"
    head = ("ply\nformat binary_little_endian 1.0\nelement camera 1\nproperty float a\n"
            "property float a\nelement vertex 3\nproperty float x\nproperty float y\n"
            "property float z\nend_header\n")  # fmt: skip
    path = tmp_path / "scan.ply"
    path.write_bytes(head.encode() + np.arange(11, dtype="<f4").tobytes())
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert load_scene(path, up=(0, 0, 1)).points.shape == (3, 3)


def test_ply_negative_vertex_count(tmp_path):  # frombuffer(count=-1) would read everything
    path = tmp_path / "scan.ply"
    path.write_bytes(b"ply\nformat binary_little_endian 1.0\nelement vertex -1\nproperty float x\n"
                     b"property float y\nproperty float z\nend_header\n" + b"\0" * 48)  # fmt: skip
    err = _raises(path, "count >= 0")
    assert err.line == 3


@pytest.mark.parametrize("row", ["1e300 0 0 1 2 3", "0 0 0 1 2 300"])
def test_ply_ascii_value_that_does_not_fit_its_type(tmp_path, row):  # overflow warning / wrap
    path = tmp_path / "scan.ply"
    path.write_text("ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
                    "property float z\nproperty uchar red\nproperty uchar green\n"
                    "property uchar blue\nend_header\n" + "0 0 0 1 2 3\n1 0 0 1 2 3\n"
                    "0 1 0 1 2 3\n" + row + "\n")  # fmt: skip
    _raises(path, "point 3: field '(x|blue)' holds .* does not fit its type")


# -- NPY ---------------------------------------------------------------------------------------
def _npy_bytes(arr) -> bytes:
    buf = io.BytesIO()
    np.save(buf, arr)
    return buf.getvalue()


def test_npy_header_that_does_not_parse(tmp_path):  # was tokenize.TokenError
    blob = bytearray(_npy_bytes(np.zeros((4, 3))))
    blob[blob.index(b"}")] = ord("(")
    (tmp_path / "scan.npy").write_bytes(bytes(blob))
    _raises(tmp_path / "scan.npy", r"not a readable \.npy array")


def test_npy_header_with_a_backslash_escape(tmp_path):  # found by bench/fuzz.py: a warning
    blob = _npy_bytes(np.zeros((4, 3), "<f4")).replace(b"'<f4'", b"'<f4\\d'")
    (tmp_path / "scan.npy").write_bytes(blob)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        with pytest.raises(AffordError, match=r"not a readable \.npy array"):
            load_scene(tmp_path / "scan.npy", up=(0, 0, 1))
    assert not caught, [str(w.message) for w in caught]


def test_npy_header_claiming_1e9_rows(tmp_path):
    blob = _npy_bytes(np.zeros((4, 3))).replace(b"(4, 3)", b"(1000000000, 3)")
    (tmp_path / "scan.npy").write_bytes(blob)
    err = _raises(tmp_path / "scan.npy", r"shape \(1000000000, 3\).*the file holds \d+ bytes")
    assert err.field == "shape"


def test_npy_structured_with_subarray_xyz(tmp_path):  # was a reshape ValueError
    arr = np.zeros(4, dtype=[("x", "<f4", (2,)), ("y", "<f4"), ("z", "<f4")])
    np.save(tmp_path / "scan.npy", arr)
    _raises(tmp_path / "scan.npy", "field 'x'")


# -- raw .bin (issue 14) -----------------------------------------------------------------------
def _bin(tmp_path, n=5, k=4, name="scan.bin"):
    rows = np.column_stack([np.random.default_rng(1).uniform(0, 2, (n, 3)), np.arange(n)])
    path = tmp_path / name
    path.write_bytes(rows[:, :k].astype("<f4").tobytes())
    return path, rows[:, :k].astype("<f4")


def test_bin_needs_columns(tmp_path):
    path, _ = _bin(tmp_path)
    err = _raises(path, "does not say its columns: pass --columns x,y,z")
    assert err.field == "columns"


def test_bin_with_columns(tmp_path):
    path, rows = _bin(tmp_path)
    scene = load_scene(path, columns="x,y,z,intensity", up=(0, 0, 1))
    assert np.array_equal(scene.points, rows[:, :3].astype(np.float64))
    assert np.array_equal(scene.fields["intensity"], rows[:, 3])
    assert scene.source["format"] == "bin"
    cloud = read_bin(path, columns=("x", "y", "z", "_"))
    assert cloud.fields == {} and cloud.meta["columns"] == ["x", "y", "z", "_"]


def test_bin_colours(tmp_path):
    rows = np.array([[0, 0, 0, 255, 0, 0], [1, 0, 0, 0, 255, 0], [0, 1, 0, 0, 0, 255]], "<f4")
    (tmp_path / "c.bin").write_bytes(rows.tobytes())
    scene = load_scene(tmp_path / "c.bin", columns="x,y,z,r,g,b", up=(0, 0, 1))
    assert scene.colors.tolist() == [[255, 0, 0], [0, 255, 0], [0, 0, 255]]


@pytest.mark.parametrize(
    ("columns", "match"),
    [("x,y,z", "not a multiple of the row size 12 bytes"), ("x,y", "no 'z'"),
     ("x,y,z,x", "a name repeats"), ("x,y,z,in-tensity", "bad name"), ("", "bad name")],
)  # fmt: skip
def test_bin_bad_columns(tmp_path, columns, match):
    path, _ = _bin(tmp_path)
    _raises(path, match, columns=columns)


def test_columns_refused_for_a_format_with_a_header(tmp_path):
    (tmp_path / "a.xyz").write_text(ROWS)
    _raises(tmp_path / "a.xyz", "columns apply to raw .bin files only", columns="x,y,z")


def test_bin_columns_from_the_manifest_entry(tmp_path):
    path, rows = _bin(tmp_path)
    (tmp_path / "scene.yaml").write_text(
        "files:\n- path: scan.bin\n  role: cloud\n  columns: [x, y, z, intensity]\n"
    )
    for scene in (load_scene(tmp_path, up=(0, 0, 1)), load_scene(path, up=(0, 0, 1))):
        assert np.array_equal(scene.points, rows[:, :3].astype(np.float64))
    (tmp_path / "scene.yaml").write_text("files:\n- path: scan.bin\n  role: cloud\n  columns: 7\n")
    err = _raises(tmp_path, "columns must be names")
    assert err.field == "files[].columns"


# -- manifests ---------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("yaml_text", "match"),
    [
        (b"\xfbfiles: []\n", "not UTF-8"),  # was UnicodeDecodeError
        (b"coordinate_frame: camera\nfiles:\n- {path: a.xyz, role: cloud}\n", None),
        (b"up_direction: {status: known, vector: '0ascii 0, 1]'}\nfiles:\n"
         b"- {path: a.xyz, role: cloud}\n", "up_direction.vector must be"),  # was ValueError
        (b"files:\n- {path: a.xyz, role: cloud, frame: one}\n- {path: a.xyz, role: cloud}\n",
         r"files\[0\].frame must be an integer"),  # was a TypeError when sorting
        (b"files:\n- {path: [a.xyz], role: cloud}\n", r"files\[0\] \('cloud'\) needs a path"),
        (b"sensor: {camera_origins_world: [[0, 0, nan]]}\nfiles:\n- {path: a.xyz, role: cloud}\n",
         "camera_origins_world must be"),
    ],
)  # fmt: skip
def test_manifest_values_of_the_wrong_type(tmp_path, yaml_text, match):
    (tmp_path / "a.xyz").write_text(ROWS)
    (tmp_path / "scene.yaml").write_bytes(yaml_text)
    if match is None:  # a coordinate_frame that is not a mapping: no frame, still loads
        load_scene(tmp_path, up=(0, 0, 1))
    else:
        _raises(tmp_path, match)


# -- RGB-D frames, camera models, poses --------------------------------------------------------
def _frames(
    tmp_path, intrinsics_name="camera-intrinsics.txt", intrinsics=b"30 0 15.5\n0 30 11.5\n0 0 1\n"
):
    from PIL import Image

    Image.fromarray(np.full((24, 32), 1500, np.uint16)).save(tmp_path / "f.depth.png")
    (tmp_path / intrinsics_name).write_bytes(intrinsics)
    return tmp_path


@pytest.mark.parametrize(
    ("name", "text", "match"),
    [
        ("intrinsics.yaml", b"fx: 30\nfy: 30\ncx: 15.5\nf", "invalid YAML"),  # was ScannerError
        ("intrinsics.json", b'{"fx": 30, "fy": 30, "cx": 1e308, "cy": 11.5}', r"cx = 1e\+308"),
        ("intrinsics.json", b'{"fx": 1e-300, "fy": 30, "cx": 15.5, "cy": 11.5}', "fx = 1e-300"),
        ("intrinsics.json", b'{"fx": 30, "fy": 30, "cx": 15.5, "cy": 11.5, "width": 1e400}',
         "cannot read the camera model"),  # was OverflowError
        ("intrinsics.json", b'{"fx": 30, "fy": 30, "cx": 15.5, "cy": 11.5, "width": 100000, '
         b'"height": 100000}', r"camera model is for 100000 x 100000 px, the depth images are "
         r"32 x 24"),  # was a 10^10-pixel allocation
    ],
)  # fmt: skip
def test_bad_camera_models(tmp_path, name, text, match):
    _raises(_frames(tmp_path, name, text), match)


def test_read_intrinsics_refuses_absurd_image_size(tmp_path):
    (tmp_path / "k.json").write_text('{"fx": 30, "fy": 30, "cx": 1, "cy": 1, "width": 10000000}')
    with pytest.raises(AffordError, match=r"width must be 1 to 100000 px") as err:
        read_intrinsics(tmp_path / "k.json", width=32, height=24)
    assert err.value.field == "width"


@pytest.mark.parametrize(
    ("pose", "match"),
    [(b"", "4 x 4 matrix, got 0 rows"),  # was numpy's "input contained no data" UserWarning
     (b"1 0 0 1e5\n0 1 0 0\n0 0 1 0\n0 0 0 1\n", "beyond 10000 m"),
     (b"1 0 0 0\n0 1 0 0\n0 0 1 0\n", "got 3 rows"),
     # a mutant (session 5): R^T R overflowed, a RuntimeWarning
     (b"1.000000 0.000000 0.000000 0.100000\n1e11 1.000000 0.000000 0.000000\n"
      b"1e308 0.000000 1.000000 0.200000\n0.000000 0.000000 0.000000 1.000000\n",
      "not a rigid transform")],
)  # fmt: skip
def test_bad_pose_files(tmp_path, pose, match):
    _frames(tmp_path)
    (tmp_path / "f.pose.txt").write_bytes(pose)
    _raises(tmp_path, match)


def test_depth_beyond_range(tmp_path):
    import tifffile

    _frames(tmp_path)
    (tmp_path / "f.depth.png").unlink()
    tifffile.imwrite(tmp_path / "f.depth.tiff", np.full((24, 32), 3e38, np.float32))
    (tmp_path / "intrinsics.json").write_text('{"fx": 30, "fy": 30, "cx": 15.5, "cy": 11.5, '
                                              '"depth_scale": 1.0}')  # fmt: skip
    (tmp_path / "camera-intrinsics.txt").unlink()
    _raises(tmp_path, r"pixel \(row 0, column 0\): depth .* beyond 10000 m")


# A TIFF cut after its tags (found by bench/fuzz.py): tifffile logs "invalid value offset" and
# reads on; the log line went to the terminal.
CUT_TIFF = bytes.fromhex(
    "49492a00080000000e0000010400010000002000000001010400010000001800000002010300010000001000"
    "00000301030001000000010000000601030001000000010000000e01020014000000b6000000110104000100"
    "0000000100001501030001000000010000001601040001000000180000001701040001000000000600001a01"
    "050001000000da0000001b01050001000000e2000000280103000100000001000000310102000c000000ea00"
    "0000000000007b227368617065223a205b32"
)


def _tiff_frames(tmp_path, blob: bytes):
    _frames(tmp_path)
    (tmp_path / "f.depth.png").unlink()
    (tmp_path / "f_depth.tiff").write_bytes(blob)
    return tmp_path


def test_corrupt_tiff_is_an_error_not_a_log_line(tmp_path, caplog):
    _raises(_tiff_frames(tmp_path, CUT_TIFF), "cannot read the image|corrupt TIFF")
    assert not [r for r in caplog.records if r.name == "tifffile"]


# 262 bytes of a mutant: its page chain never ends (tifffile.imread walked it for minutes,
# gigabytes of pages); only the first page is read now
ENDLESS_TIFF = bytes.fromhex(
    "49492a00080000000e00000104000100000020afadaf33a7c2fbf03161b7afadaf33a7c2fbf03161b7afadaf"
    "33a7c2fbf03161b7000000010104000100000018000000020103000100000010000000030103000100000001"
    "0000000601030001000000010000000e01020014000000b60000001101040001000000000100001501030001"
    "000000010000001601040001000000180000001701040001000000000600001a01050001000000da0000001b"
    "01050001000000e2000000280103000100000001000000310102000c000000ea000000000000007b22736861"
    "7065223a205b32342c2033325d7d00000000000000000000000000000000000100000001000000010000"
)


def test_tiff_with_an_endless_page_chain_is_read_at_once(tmp_path):
    import time

    t0 = time.process_time()
    _raises(_tiff_frames(tmp_path, ENDLESS_TIFF), "corrupt TIFF")
    assert time.process_time() - t0 < 5.0  # was a hang


def test_one_dimensional_depth_image(tmp_path):  # was "not enough values to unpack"
    import tifffile

    buf = io.BytesIO()
    tifffile.imwrite(buf, np.zeros(4, np.uint16))
    # the first page is read, as TIFF describes it: one row of 4 zeros (0 = no depth)
    _raises(_tiff_frames(tmp_path, buf.getvalue()), r"no valid points: all 4 points")


# -- TUM trajectories --------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("text", "match"),
    [(b"\xff\xfe0 0 0 0 0 0 0 1\n", "not UTF-8"),  # was UnicodeDecodeError
     (b"0 0 0 0 1e200 1e200 0 0\n", r":1: quaternion .* norm"),  # was an overflow warning
     (b"0 1e9 0 0 0 0 0 1\n", ":1: position beyond 10000 m"),
     (b"0 nan 0 0 0 0 0 1\n", ":1: non-finite")],
)  # fmt: skip
def test_bad_tum_rows(tmp_path, text, match):
    (tmp_path / "traj.txt").write_bytes(text)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(AffordError, match=match):
            read_tum(tmp_path / "traj.txt")


# -- the command line: one line, exit 2 --------------------------------------------------------
@pytest.mark.parametrize(
    "make",
    [
        lambda p: _pcd(p, PCD_HEAD.format(n=4, enc="ascii").replace("POINTS 4", "POINTS")),
        lambda p: _pcd(p, PCD_HEAD.format(n=4, enc="ascii").replace("COUNT 1 1 1", "COUNT 1 1 9")),
        lambda p: _bin(p)[0],
    ],
    ids=["points-without-value", "count-beyond-data", "bin-without-columns"],
)
def test_cli_prints_one_line_and_exits_2(tmp_path, capsys, make):
    path = make(tmp_path)
    assert main(["extract", str(path), "-q"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"afford: error: {path}"), err


def test_cli_columns_option(tmp_path, capsys):
    rows = np.column_stack([np.random.default_rng(0).uniform(-1, 1, (4000, 2)),
                            np.zeros(4000), np.ones(4000)]).astype("<f4")  # fmt: skip
    (tmp_path / "floor.bin").write_bytes(rows.tobytes())
    out = tmp_path / "x.json"
    argv = ["extract", str(tmp_path / "floor.bin"), "--columns", "x,y,z,intensity", "-q"]
    assert main([*argv, "--json", str(out), "--up", "0,0,1"]) == 0
    assert '"format": "bin"' in out.read_text()
    assert main(["extract", str(tmp_path / "floor.bin"), "--columns", "x,y", "-q"]) == 2
    assert "no 'z'" in capsys.readouterr().err
