"""Fuzz targets shared by ``tests/fuzz`` (bounded, fixed seed) and ``bench/fuzz.py`` (long).

A *target* is one reader fed one kind of file: seed files (small ones generated here, plus the
recorded scenes under ``../shared/scenes`` when present: read in place, never copied), a file
name to write a mutant to, and the call that reads it. A *mutant* is a seed after 1-3 mutations
drawn by hypothesis (so failures shrink): byte flips, cuts, deletions, inserts, a header or data
token replaced by garbage (huge counts, NaN/inf, missing values, glued tokens), a line dropped or
repeated. `run_mutant` asserts the contract of every reader: it loads, or raises afford's own
error naming the file; no warning is emitted.
"""

from __future__ import annotations

import json
import logging
import sys
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path

import numpy as np
from afford.errors import AffordError
from hypothesis import strategies as st

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "geometry" / "io"))
from _io_writers import pack_rgb_float, write_pcd, write_ply

sys.path.insert(0, str(Path(__file__).resolve().parent))
import fuzz_cli_inputs as cli_in

REPO = Path(__file__).resolve().parents[2]
SCENES = REPO.parent / "shared" / "scenes"

AFFORD_ERRORS: tuple[type[BaseException], ...] = (AffordError,)
"""What a reader may raise: afford's one error base class, nothing else."""

# ------------------------------------------------------------------------------------ mutations
GARBAGE = (
    "", "nan", "NaN", "inf", "-inf", "-1", "0", "1", "99999999999", "1e308", "1e11", "-1e11",
    "0ascii", "x", "2147483648", "4294967296", "18446744073709551616", "1.5", "-0", "0x10",
    "1_000", "ascii", "binary", "binary_compressed", "F", "U", "I", "8", "3", "rgb", "\x00", "#",
    "1e-320", "[1, 2]", "{a: 1}", "~", "'", ": :", "\t", "null", "true",
)  # fmt: skip

_pos = st.integers(0, 1 << 30)  # taken modulo the length of the data
flip = st.tuples(st.just("flip"), _pos, st.integers(1, 255))
cut = st.tuples(st.just("cut"), _pos)
delete = st.tuples(st.just("delete"), _pos, st.integers(1, 64))
insert = st.tuples(st.just("insert"), _pos, st.binary(min_size=1, max_size=16))
token = st.tuples(
    st.just("token"), st.integers(0, 40), st.integers(0, 12), st.sampled_from(GARBAGE)
)
dropline = st.tuples(st.just("dropline"), st.integers(0, 40))
dupline = st.tuples(st.just("dupline"), st.integers(0, 40))
glue = st.tuples(st.just("glue"), st.integers(0, 40))
anyline = st.tuples(st.just("anytoken"), _pos, st.integers(0, 12), st.sampled_from(GARBAGE))
MUTATION = st.one_of(flip, cut, delete, insert, token, dropline, dupline, glue, anyline)
MUTATIONS = st.lists(MUTATION, min_size=1, max_size=3)


def _line_op(data: bytes, index: int, op: Callable[[list[bytes], int], None]) -> bytes:
    lines = data.split(b"\n")
    # header lines: the first 40, but only those that are text (a binary body has few b"\n")
    text_lines = [i for i, ln in enumerate(lines[:41]) if len(ln) < 200]
    if not text_lines:
        return data
    op(lines, text_lines[index % len(text_lines)])
    return b"\n".join(lines)


def _replace_token(lines: list[bytes], i: int, tok_index: int, garbage: str) -> None:
    tokens = lines[i].split(b" ")
    tokens[tok_index % len(tokens)] = garbage.encode("utf-8")
    lines[i] = b" ".join(tokens)


def _glue(lines: list[bytes], i: int) -> None:  # "VIEWPOINT 0 0 0 1 0 0 0ascii"
    if i + 1 < len(lines):
        lines[i : i + 2] = [lines[i] + lines[i + 1]]


def apply_mutations(data: bytes, ops: list[tuple]) -> bytes:
    """Apply mutations drawn from `MUTATIONS` to ``data``, in order."""
    for op in ops:
        kind, n = op[0], max(len(data), 1)
        if kind == "flip" and data:
            pos = op[1] % n
            data = data[:pos] + bytes((data[pos] ^ op[2],)) + data[pos + 1 :]
        elif kind == "cut":
            data = data[: op[1] % n]
        elif kind == "delete":
            pos = op[1] % n
            data = data[:pos] + data[pos + op[2] :]
        elif kind == "insert":
            pos = op[1] % (n + 1)
            data = data[:pos] + op[2] + data[pos:]
        elif kind == "token":
            data = _line_op(data, op[1], lambda ls, i, o=op: _replace_token(ls, i, o[2], o[3]))
        elif kind == "dropline":
            data = _line_op(data, op[1], lambda ls, i: ls.pop(i))
        elif kind == "dupline":
            data = _line_op(data, op[1], lambda ls, i: ls.insert(i, ls[i]))
        elif kind == "glue":
            data = _line_op(data, op[1], _glue)
        elif kind == "anytoken":
            lines = data.split(b"\n")
            _replace_token(lines, op[1] % len(lines), op[2], op[3])
            data = b"\n".join(lines)
    return data


# ---------------------------------------------------------------------------------------- seeds
def _cloud(n: int = 150, seed: int = 0) -> np.ndarray:
    """A floor and a wall corner, metres (a tiny but plausible scene)."""
    rng = np.random.default_rng(seed)
    floor = np.column_stack([rng.uniform(0, 2, n), rng.uniform(0, 2, n), rng.normal(0, 0.002, n)])
    wall = np.column_stack([rng.uniform(0, 2, n // 2), rng.normal(2, 0.002, n // 2),
                            rng.uniform(0, 1, n // 2)])  # fmt: skip
    return np.vstack([floor, wall])


def _rgb(n: int) -> np.ndarray:
    return (np.arange(n * 3).reshape(n, 3) % 256).astype(np.uint8)


def _tmp_bytes(write: Callable[[Path], object], name: str) -> bytes:
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / name
        write(p)
        return p.read_bytes()


def _pcd_seed(encoding: str, *, organized: bool = False) -> bytes:
    xyz = _cloud()
    n = len(xyz)
    cols = {
        "x": xyz[:, 0].astype(np.float32),
        "y": xyz[:, 1].astype(np.float32),
        "z": xyz[:, 2].astype(np.float32),
        "rgb": pack_rgb_float(_rgb(n)),
        "label": (np.arange(n) % 3).astype(np.uint32),
    }
    if organized:  # a camera-frame cloud: y down, so the floor is y = const
        cols["y"], cols["z"] = cols["z"] + np.float32(1.0), cols["y"]
        cols["x"][:5] = np.nan
        kw = {"width": n // 5, "height": 5}
    else:
        kw = {}
    return _tmp_bytes(lambda p: write_pcd(p, cols, encoding=encoding, **kw), "s.pcd")


def _ply_seed(encoding: str, float_type: str = "float", faces: bool = False) -> bytes:
    xyz = _cloud()
    return _tmp_bytes(
        lambda p: write_ply(
            p, xyz, encoding=encoding, float_type=float_type, colors=_rgb(len(xyz)),
            with_faces=faces,
        ),
        "s.ply",
    )  # fmt: skip


def _xyz_seed(sep: str = " ", rgb: bool = True) -> bytes:
    xyz = _cloud(60)
    rows = [sep.join(f"{v:.4f}" for v in p) for p in xyz]
    if rgb:
        rows = [r + sep + sep.join(str(int(c)) for c in col) for r, col in
                zip(rows, _rgb(len(xyz)), strict=True)]  # fmt: skip
    return ("# x y z r g b\n" + "\n".join(rows) + "\n").encode()


def _npy_seed(kind: str) -> bytes:
    import io

    xyz = _cloud(60)
    if kind == "n3":
        arr = xyz.astype(np.float32)
    elif kind == "n6":
        arr = np.hstack([xyz, _rgb(len(xyz)).astype(np.float64)])
    else:
        arr = np.zeros(len(xyz), dtype=[("x", "<f4"), ("y", "<f4"), ("z", "<f4"),
                                         ("intensity", "<f4")])  # fmt: skip
        arr["x"], arr["y"], arr["z"] = xyz.T
    buf = io.BytesIO()
    np.save(buf, arr, allow_pickle=False)
    return buf.getvalue()


def _bin_seed() -> bytes:
    xyz = _cloud(60)
    return np.hstack([xyz, np.ones((len(xyz), 1))]).astype("<f4").tobytes()  # x y z intensity


# RGB-D frame folder: one 32 x 24 depth image of a tilted plane, its colour, intrinsics, a pose.
_W, _H = 32, 24
_K = np.array([[30.0, 0.0, 15.5], [0.0, 30.0, 11.5], [0.0, 0.0, 1.0]])


def _depth_png() -> bytes:
    import io

    from PIL import Image

    # a wall 3 m ahead above a floor 1 m below the camera (y down): rows below the horizon
    # see the floor at z = 1 m * fy / (v - cy) where that is nearer than the wall
    v = np.arange(_H, dtype=np.float64)[:, None] - _K[1, 2]
    with np.errstate(divide="ignore"):
        floor = np.where(v > 0, _K[1, 1] / v, np.inf)
    d = (1000 * np.minimum(floor, 3.0) + np.zeros((1, _W))).astype(np.uint16)
    d[0, 0] = 0
    buf = io.BytesIO()
    Image.fromarray(d).save(buf, format="PNG")
    return buf.getvalue()


def _depth_tiff() -> bytes:
    import io

    import tifffile
    from PIL import Image

    buf = io.BytesIO()
    tifffile.imwrite(buf, np.asarray(Image.open(io.BytesIO(_depth_png()))))
    return buf.getvalue()


def _color_png() -> bytes:
    import io

    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray(np.full((_H, _W, 3), 90, np.uint8)).save(buf, format="PNG")
    return buf.getvalue()


def _k_text() -> bytes:
    return "".join(" ".join(f"{v:g}" for v in row) + "\n" for row in _K).encode()


def _pose_text() -> bytes:
    T = np.eye(4)
    T[:3, 3] = [0.1, 0.0, 0.2]
    return "".join(" ".join(f"{v:.6f}" for v in row) + "\n" for row in T).encode()


_INTR_JSON = json.dumps(
    {
        "fx": 30.0,
        "fy": 30.0,
        "cx": 15.5,
        "cy": 11.5,
        "width": _W,
        "height": _H,
        "depth_scale": 0.001,
    }
).encode()
_INTR_YAML = (
    b"fx: 30.0\nfy: 30.0\ncx: 15.5\ncy: 11.5\nwidth: 32\nheight: 24\ndepth_scale_m: 0.001\n"
)
_INTR_O3D = json.dumps(
    {"width": _W, "height": _H, "intrinsic_matrix": [30.0, 0, 0, 0, 30.0, 0, 15.5, 11.5, 1]}
).encode()
_INTR_XML_OPENCV = (
    b'<?xml version="1.0"?>\n<opencv_storage>\n<IR_intrinsic_params type_id="opencv-matrix">\n'
    b"  <rows>3</rows>\n  <cols>3</cols>\n  <dt>d</dt>\n  <data>\n    30. 0. 15.5 0. 30. 11.5 0. 0."
    b" 1.</data></IR_intrinsic_params>\n</opencv_storage>\n"
)
_INTR_XML_PCL = (
    b"<?xml version='1.0'?>\n<calibration>\n<depth>\n<focal_length_x>30</focal_length_x>\n"
    b"<focal_length_y>30</focal_length_y>\n<principal_point_x>15.5</principal_point_x>\n"
    b"<principal_point_y>11.5</principal_point_y>\n<z_multiplication_factor>0.001"
    b"</z_multiplication_factor>\n</depth>\n</calibration>\n"
)


def _frames_files(*, with_pose: bool = True, intrinsics: bool = True) -> dict[str, bytes]:
    files = {
        "frame-000000.depth.png": _depth_png(),
        "frame-000000.color.png": _color_png(),
    }
    if intrinsics:  # else the mutated camera model file is the folder's only one
        files["camera-intrinsics.txt"] = _k_text()
    if with_pose:
        files["frame-000000.pose.txt"] = _pose_text()
    return files


_MANIFEST_CLOUD = b"""id: fuzz_cloud
coordinate_frame:
  name: world
  units: m
up_direction:
  status: known
  vector: [0, 0, 1]
sensor:
  camera_origins_world: [[1.0, 1.0, 1.5]]
files:
- path: cloud.xyz
  role: cloud
  frame: 0
  format:
    type: XYZ
"""
_MANIFEST_RGBD = b"""id: fuzz_rgbd
coordinate_frame:
  name: camera_optical
up_direction:
  status: estimated
  vector: [0, -1, 0]
intrinsics:
  fx: 30.0
  fy: 30.0
  cx: 15.5
  cy: 11.5
  depth_scale_m_per_unit: 0.001
files:
- path: d0.png
  role: depth
  frame: 0
  format:
    depth_scale: 0.001 m per unit
    invalid_values: 0 and 65535
- path: c0.png
  role: color
  frame: 0
- path: p0.txt
  role: pose
  frame: 0
"""

_TUM = b"# timestamp tx ty tz qx qy qz qw\n" + b"".join(
    f"{t:.4f} {0.1 * t:.4f} 0.0 {0.05 * t:.4f} 0.0 0.0 {np.sin(t / 20):.6f} "
    f"{np.cos(t / 20):.6f}\n".encode()
    for t in range(8)
)


def _real(*patterns: str) -> list[Path]:
    """Recorded seed files (read in place), smallest first; none when the folder is absent."""
    if not SCENES.is_dir():
        return []
    found = {p for pat in patterns for p in SCENES.glob(pat) if p.is_file()}
    return sorted(found, key=lambda p: p.stat().st_size)


# -------------------------------------------------------------------------------------- targets
@dataclass(frozen=True)
class Target:
    """One reader and the files it is fed.

    ``name`` is the mutated file's name inside its folder; ``seeds`` the generated seed files;
    ``real`` recorded seed files (paths, read in place); ``folder`` other files written beside
    it (name -> bytes; a name -> Path entry is linked to a recorded file, not copied);
    ``load(path)`` reads it.
    """

    key: str
    name: str
    seeds: Callable[[], list[bytes]]
    load: Callable[[Path], object]
    real: Callable[[], list[Path]] = list
    folder: Callable[[], dict[str, bytes | Path]] = dict
    names_file: bool = True  # the error must name the mutated file (or its folder)
    extras: dict[str, object] = field(default_factory=dict)


def _load_scene(path: Path, **kw) -> object:
    """`load_scene` with an explicit up: estimating it (`afford.geometry.up`, not a reader)
    takes up to a second on a mutant without a second horizontal plane (its RANSAC draws until
    it gives up), which would cost the fuzz tests their speed and say nothing of the readers."""
    from afford.geometry.io import load_scene

    return load_scene(path, up=(0.0, -1.0, 0.0), **kw)


def _load_folder(path: Path) -> object:
    return _load_scene(path.parent)


def _read_tum(path: Path) -> object:
    from afford.geometry.register import read_tum

    return read_tum(path)


def _check_rules(path: Path) -> object:
    from afford.engine import check_rules_text

    text = path.read_bytes().decode("utf-8", errors="replace")
    return check_rules_text(text, name=str(REPO / "rules" / "table1.aff"))


def _scene_links(scene: str) -> dict[str, bytes | Path]:
    folder = SCENES / scene
    if not folder.is_dir():
        return {}
    return {p.name: p for p in folder.iterdir() if p.is_file() and p.name != "scene.yaml"}


def _camera_target(key: str, name: str, seeds: list[bytes], real: str = "") -> Target:
    """A camera model file, the only one in a folder with one RGB-D frame."""
    return Target(
        key, name, lambda: seeds, _load_folder,
        folder=lambda: _frames_files(intrinsics=False),
        real=lambda: _real(real) if real else [],
    )  # fmt: skip


TARGETS: dict[str, Target] = {
    t.key: t
    for t in [
        Target("pcd_ascii", "scan.pcd", lambda: [_pcd_seed("ascii")], _load_scene),
        Target(
            "pcd_binary",
            "scan.pcd",
            lambda: [_pcd_seed("binary"), _pcd_seed("binary", organized=True)],
            _load_scene,
            real=lambda: _real("bobkov_room1/*.pcd"),
        ),
        Target(
            "pcd_compressed",
            "scan.pcd",
            lambda: [_pcd_seed("binary_compressed")],
            _load_scene,
            real=lambda: _real("pcl_room_scans/room_scan1.pcd"),
        ),
        Target("ply_ascii", "scan.ply", lambda: [_ply_seed("ascii", faces=True)], _load_scene),
        Target(
            "ply_binary",
            "scan.ply",
            lambda: [
                _ply_seed("binary_little_endian", "double"),
                _ply_seed("binary_big_endian", "float", faces=True),
            ],
            _load_scene,
            real=lambda: _real("sewer_pipe_340mm_1453/*.ply"),
        ),
        Target("xyz", "scan.xyz", lambda: [_xyz_seed(" "), _xyz_seed(" ", rgb=False)], _load_scene),
        Target("csv", "scan.txt", lambda: [_xyz_seed(",")], _load_scene),
        Target(
            "npy",
            "scan.npy",
            lambda: [_npy_seed("n3"), _npy_seed("n6"), _npy_seed("structured")],
            _load_scene,
            real=lambda: _real("geotransformer_3dmatch_pair/src.npy"),
        ),
        Target(
            "bin",
            "scan.bin",
            lambda: [_bin_seed()],
            lambda p: _load_scene(p, columns=("x", "y", "z", "intensity")),
        ),
        Target(
            "manifest_cloud",
            "scene.yaml",
            lambda: [_MANIFEST_CLOUD],
            _load_folder,
            folder=lambda: {"cloud.xyz": _xyz_seed(" ")},
            real=lambda: _real("geotransformer_3dmatch_pair/scene.yaml"),
            extras={"links": "geotransformer_3dmatch_pair"},
        ),
        Target(
            "manifest_rgbd",
            "scene.yaml",
            lambda: [_MANIFEST_RGBD],
            _load_folder,
            folder=lambda: {"d0.png": _depth_png(), "c0.png": _color_png(), "p0.txt": _pose_text()},
            real=lambda: _real("cape_tunnel/scene.yaml"),
            extras={"links": "cape_tunnel"},
        ),
        Target(
            "depth_tiff",
            "frame_depth.tiff",
            lambda: [_depth_tiff()],
            _load_folder,
            folder=lambda: {"camera-intrinsics.txt": _k_text()},
            real=lambda: _real("pcl_grabber_sequence/tiff/frame_20121214T142255.814212_depth.tiff"),
        ),
        Target(
            "depth_png",
            "frame-000000.depth.png",
            lambda: [_depth_png()],
            _load_folder,
            folder=lambda: {k: v for k, v in _frames_files().items() if "depth" not in k},
        ),
        _camera_target(
            "intrinsics_txt",
            "camera-intrinsics.txt",
            [_k_text(), b"30 30 15.5 11.5\n"],
            "sevenscenes_redkitchen/camera-intrinsics.txt",
        ),
        _camera_target("intrinsics_json", "intrinsics.json", [_INTR_JSON, _INTR_O3D]),
        _camera_target("intrinsics_yaml", "intrinsics.yaml", [_INTR_YAML]),
        _camera_target(
            "intrinsics_xml",
            "calib_params.xml",
            [_INTR_XML_OPENCV, _INTR_XML_PCL],
            "cape_tunnel/calib_params.xml",
        ),
        Target(
            "pose",
            "frame-000000.pose.txt",
            lambda: [_pose_text()],
            _load_folder,
            folder=lambda: _frames_files(with_pose=False),
            real=lambda: _real("sevenscenes_redkitchen/frame-000000.pose.txt"),
        ),
        Target("tum", "traj.txt", lambda: [_TUM], _read_tum),
        Target(
            "rules",
            "table1.aff",
            lambda: [(REPO / "rules" / n).read_bytes() for n in ("table1.aff", "whole_body.aff")],
            _check_rules,
            names_file=False,
        ),
        # the command line's other inputs (fuzz_cli_inputs): each read by its command's code
        Target(
            "forces_csv",
            "forces.csv",
            lambda: [cli_in.forces_csv(), cli_in.forces_csv(95.0, seed=1, torque=True)],
            cli_in.validate_forces,
            folder=lambda: {"extract.json": cli_in.extract_doc()},
        ),
        Target(
            "forces_json",
            "forces.json",
            lambda: [cli_in.forces_json(), cli_in.forces_json(nested=True)],
            cli_in.validate_forces,
            folder=lambda: {"extract.json": cli_in.extract_doc()},
        ),
        Target(
            "extract_json",
            "extract.json",
            lambda: [cli_in.extract_doc(), cli_in.extract_doc(robot=True)],
            cli_in.read_extract,
            folder=lambda: {"forces.csv": cli_in.forces_csv(), "state.json": cli_in.state_doc()},
        ),
        Target(
            "state",
            "state.json",
            lambda: [cli_in.state_doc()],
            cli_in.read_state,
            folder=lambda: {
                "extract.json": cli_in.extract_doc(robot=True),
                "forces.csv": cli_in.forces_csv(50.0, seed=7),
            },
        ),
        Target(
            "oac",
            "oac.json",
            lambda: [cli_in.oac_doc()],
            cli_in.oac_outcome,
            folder=lambda: {"state.json": cli_in.state_doc()},
        ),
        Target(
            "expect",
            "expect.yaml",
            list,
            cli_in.check_expectations,
            real=cli_in.expectation_files,
        ),
        Target(
            "reach_map",
            "map.npz",
            lambda: [cli_in.reach_map(), cli_in.reach_map(4, seed=1, stored=True)],
            cli_in.query_map,
        ),
        Target(
            "reach_header", "header.json", lambda: [cli_in.reach_header()], cli_in.query_map_header
        ),
    ]
}


@cache
def seeds_of(key: str, *, real: bool = True) -> tuple[bytes, ...]:
    """Generated seeds of a target, then (``real``) its recorded seeds' bytes."""
    t = TARGETS[key]
    out = list(t.seeds())
    if real:
        out += [p.read_bytes() for p in t.real()]
    return tuple(out)


def prepare(key: str, root: Path) -> Path:
    """Create the target's folder under ``root``; returns the path mutants are written to."""
    t = TARGETS[key]
    folder = root / key
    folder.mkdir(parents=True, exist_ok=True)
    files = dict(t.folder())
    link = t.extras.get("links")
    if link:  # a recorded manifest's data files, linked (read in place)
        files.update(_scene_links(str(link)))
    for name, content in files.items():
        dest = folder / name
        if isinstance(content, Path):
            if not dest.exists():
                dest.symlink_to(content)
        else:
            dest.write_bytes(content)
    return folder / t.name


class LeakedWarning(Exception):
    """A warning (or a log record of level WARNING and up) emitted while reading a mutant: it
    would reach the user's terminal. ``site`` is ``file:line`` of where it was emitted."""

    def __init__(self, category: str, message: str, filename: str, lineno: int) -> None:
        self.category, self.site = category, f"{filename}:{lineno}"
        super().__init__(f"{category}: {message} ({self.site})")


class _Records(logging.Handler):
    def __init__(self) -> None:
        super().__init__(logging.WARNING)
        self.records: list[logging.LogRecord] = []

    def emit(self, record: logging.LogRecord) -> None:
        self.records.append(record)


def run_mutant(key: str, path: Path, data: bytes) -> BaseException | None:
    """Write ``data`` to ``path`` and read it as target ``key``.

    Returns the afford error raised (None when it loaded). Anything else propagates: a crash
    (another exception type, an error that does not name the file or is not one line), or
    `LeakedWarning` when the read emitted a warning or logged one, even if the reader caught
    it (warnings are recorded, not turned into exceptions that a broad ``except`` could hide).
    """
    t = TARGETS[key]
    path.write_bytes(data)
    handler = _Records()
    root = logging.getLogger()
    root.addHandler(handler)
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                t.load(path)
            except AFFORD_ERRORS as exc:
                if t.names_file:
                    text = str(exc)
                    assert str(path.parent) in text or path.name in text, (
                        f"error does not name the file: {text}"
                    )
                assert "\n" not in str(exc), f"error is not one line: {exc!r}"
                result: BaseException | None = exc
            else:
                result = None
    finally:
        root.removeHandler(handler)
    if caught:
        w = caught[0]
        raise LeakedWarning(w.category.__name__, str(w.message), w.filename, w.lineno)
    if handler.records:
        r = handler.records[0]
        raise LeakedWarning(f"log {r.levelname}", r.getMessage(), r.pathname, r.lineno)
    return result
