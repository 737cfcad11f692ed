"""Crash sites the fuzzers found in the command line's other inputs (issue 16), as minimal files.

Reachability maps (``afford reach query MAP.npz``) raised zipfile's BadZipFile, EOFError and
zlib.error, leaked numpy's open file handle (a ResourceWarning at some later line), and took a
header that is not an object or a grid of two numbers to an AttributeError or IndexError; an
expectation file holding a control character raised yaml's ReaderError. Each must now be one
line of `AffordError` naming the file (and the field or line), exit 2, no warning.
"""

from __future__ import annotations

import gc
import io
import json
import struct
import warnings
import zipfile

import numpy as np
import pytest
from afford.cli import main
from afford.errors import AffordError
from afford.expectations import load_expect_file
from afford.geometry.robot import MAP_SCHEMA, ReachGrid, ReachMap, orientation_bins

GRID = {"lo_m": [-1.0, -1.0, 0.0], "voxel_m": 0.1, "shape": [20, 20, 20]}


def _arrays(header: object = None) -> dict[str, np.ndarray]:
    q = orientation_bins(4)
    head = {"schema": MAP_SCHEMA, "robot": "r", "hand": "right", "grid": GRID}
    return {
        "keys": np.array([3, 70, 900], np.int64),
        "hits": np.array([1, 5, 2], np.uint32),
        "orientations": q,
        "header": np.array(json.dumps(head if header is None else header)),
    }


def _stored(header: object = None) -> bytes:
    buf = io.BytesIO()
    np.savez(buf, **_arrays(header))
    return buf.getvalue()


def _compressed(tmp_path) -> bytes:
    a = _arrays()
    grid = ReachGrid(tuple(GRID["lo_m"]), GRID["voxel_m"], tuple(GRID["shape"]), a["orientations"])
    ReachMap(grid, a["keys"], a["hits"], json.loads(str(a["header"]))).save(tmp_path / "ok.npz")
    return (tmp_path / "ok.npz").read_bytes()


def _query(path, capsys) -> str:
    """``afford reach query PATH``: exit 2, one line naming the file, no warning (a handle
    left open shows as a ResourceWarning when it is collected)."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert main(["reach", "query", str(path), "--grasp", "0.3,0.2,0.9"]) == 2
        gc.collect()
    err = capsys.readouterr().err.strip()
    assert str(path) in err and "\n" not in err and "internal error" not in err
    return err


def _corrupt_first_deflate_block(data: bytes) -> bytes:
    """BTYPE 11 (reserved) in the first entry's deflate stream: zlib 'invalid block type'."""
    n, m = struct.unpack("<HH", data[26:30])
    start = 30 + n + m
    return data[:start] + b"\xff" + data[start + 1 :]


@pytest.mark.parametrize(
    ("content", "message"),
    [
        (b"", "No data left in file"),  # was EOFError
        (b"PK\x03\x04", "not a reachability map"),  # was BadZipFile, and a leaked handle
        (b"\x00\n^\xc2X\xff\xff\xff\xff\xff\xff\xff\xff\x08\x00\x14\x00key\xc5.npy\x01\x00\x10",
         "not a reachability map"),  # a mutant's 28 bytes: was a ResourceWarning
    ],
)  # fmt: skip
def test_map_that_is_not_a_zip(tmp_path, capsys, content, message):
    path = tmp_path / "map.npz"
    path.write_bytes(content)
    assert message in _query(path, capsys)


def test_map_with_a_flipped_byte_fails_its_crc(tmp_path, capsys):  # was BadZipFile
    data = bytearray(_stored())
    data[len(data) // 3] ^= 0x40
    path = tmp_path / "map.npz"
    path.write_bytes(bytes(data))
    assert "not a reachability map" in _query(path, capsys)


def test_map_with_a_broken_deflate_stream(tmp_path, capsys):  # was zlib.error
    path = tmp_path / "map.npz"
    path.write_bytes(_corrupt_first_deflate_block(_compressed(tmp_path)))
    assert "not a reachability map" in _query(path, capsys)


@pytest.mark.parametrize(
    ("header", "field"),
    [
        (1e-320, "field `header`"),  # a mutant: was AttributeError 'float' has no 'get'
        ({"schema": MAP_SCHEMA, "grid": {**GRID, "lo_m": [-1.0, 0.0]}}, "grid.lo_m"),  # IndexError
        ({"schema": MAP_SCHEMA, "grid": {**GRID, "voxel_m": 0}}, "grid.voxel_m"),
        ({"schema": MAP_SCHEMA, "grid": {**GRID, "voxel_m": "nan"}}, "grid.voxel_m"),
        ({"schema": MAP_SCHEMA, "grid": {**GRID, "shape": [20, 0, 20]}}, "grid.shape"),
        ({"schema": MAP_SCHEMA, "grid": {**GRID, "shape": [1e300, 1, 1]}}, "grid"),
        ({"schema": MAP_SCHEMA, "grid": [1, 2]}, "field `grid`"),
    ],
)
def test_map_header_that_is_not_a_grid(tmp_path, capsys, header, field):
    path = tmp_path / "map.npz"
    path.write_bytes(_stored(header))
    assert field in _query(path, capsys)


def test_map_orientations_that_are_not_unit_quaternions(tmp_path, capsys):
    a = _arrays()
    a["orientations"] = np.zeros((4, 4))
    path = tmp_path / "map.npz"
    with open(path, "wb") as fh:
        np.savez(fh, **a)
    assert "orientations" in _query(path, capsys)


def test_valid_stored_map_still_answers(tmp_path, capsys):
    path = tmp_path / "map.npz"
    path.write_bytes(_stored())
    assert main(["reach", "query", str(path), "--grasp", "0.3,0.2,0.9"]) == 0
    assert zipfile.is_zipfile(path)


def test_expectation_file_with_a_nul_character(tmp_path, capsys):  # was yaml's ReaderError
    path = tmp_path / "kitchen.yaml"
    path.write_bytes(b"schema: afford.expect/1\nscene: generated:kitchen\n\x00expect: []\n")
    with pytest.raises(AffordError, match=r"kitchen.yaml:3: character #x0000 is not allowed"):
        load_expect_file(path)
    rules = tmp_path / "r.aff"
    rules.write_text("")
    assert main(["test", str(rules), str(path), "--no-cache", "-q"]) == 2
    err = capsys.readouterr().err.strip()
    assert "kitchen.yaml:3" in err and "\n" not in err


def test_expectation_scene_options_without_a_value(tmp_path):  # was parse_qsl's ValueError
    path = tmp_path / "kitchen.yaml"
    path.write_text(
        "schema: afford.expect/1\nscene: generated:kitchen?seed=0&views\nexpect:\n"
        "  - name: x\n    select: {shape: plane}\n    must: [Support]\n"
    )
    with pytest.raises(AffordError, match=r"kitchen.yaml:2: scene: options 'seed=0&views'"):
        load_expect_file(path)


def test_rule_file_including_a_path_with_a_nul(tmp_path, capsys):  # was ValueError from resolve
    from afford.engine import load_rules

    path = tmp_path / "r.aff"
    path.write_bytes(b'include "ta\x00ble1.aff"\n')
    with pytest.raises(AffordError, match=r"r.aff:1:1: error\[include-not-found\].*NUL"):
        load_rules(path)
    assert main(["rules", "check", str(path)]) == 1
    assert "the path holds a NUL character" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"up": [{"id": 4}]}, "field `up`: expected 3 numbers"),  # a mutant: was a TypeError
        ({"up": [0, 0, 0]}, "field `up`: expected a finite non-zero vector"),
        ({"primitives": {"id": 4}}, "field `primitives`: expected a list"),
        ({"primitives": [{"id": 4, "type": "plane", "n_points": 9, "params": [1]}]},
         r"primitives\[0\]: field `params`: expected an object"),  # was an AttributeError
    ],
)  # fmt: skip
def test_rules_explain_of_a_damaged_extract_json(tmp_path, capsys, change, message):
    from pathlib import Path

    rules = Path(__file__).resolve().parents[2] / "rules" / "table1.aff"
    path = tmp_path / "extract.json"
    path.write_text(json.dumps({"schema": "afford.extract/1", "primitives": [], **change}))
    argv = ["rules", "explain", str(rules), "--scene", str(path), "--primitive", "4"]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert str(path) in err and "\n" not in err and "internal error" not in err
    assert __import__("re").search(message, err)
