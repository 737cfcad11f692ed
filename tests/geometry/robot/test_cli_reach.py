"""``afford reach build|query``: the afford.reach/1 contract, errors as one line with exit 2."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pinocchio")
pytest.importorskip("example_robot_data")

from afford.cli import main
from afford.geometry.robot import ReachMap

RULES = str(Path(__file__).resolve().parents[3] / "rules" / "robots" / "talos.aff")


@pytest.fixture(scope="module")
def map_path(tmp_path_factory, build_cli):
    return build_cli(tmp_path_factory.mktemp("reach") / "left.npz", 3000, seed=4)


def test_build_writes_a_map_with_its_header(map_path):
    m = ReachMap.load(map_path)
    assert m.header["robot"] == "talos" and m.header["hand"] == "left"
    assert m.header["n_samples"] == 3000 and m.header["seed"] == 4
    assert len(m.keys) > 1000


def test_query_json_contract(map_path, tmp_path, capsys):
    # a grasp the arm reached: one of the map's own cells, seen from a base at the origin
    m = ReachMap.load(map_path)
    g = m.grid
    nx, ny, nz = g.shape
    key = int(m.keys[np.argmax(m.hits)])
    j, rest = key % ny, key // ny
    i, rest = rest % nx, rest // nx
    k, o = rest % nz, rest // nz
    p = np.asarray(g.lo_m) + (np.array([i, j, k]) + 0.5) * g.voxel_m
    q = g.orientations[o]
    grasp = ",".join(f"{v:.6f}" for v in [*p, *q])
    out = tmp_path / "q.json"
    fig = tmp_path / "q.png"
    rc = main(
        [
            "reach",
            "query",
            str(map_path),
            "--grasp",
            grasp,
            "--top",
            "3",
            "--json",
            str(out),
            "--figure",
            str(fig),
        ]
    )
    assert rc == 0
    doc = json.loads(out.read_text())
    assert doc["schema"] == "afford.reach/1"
    poses = doc["base_poses"]
    assert 1 <= len(poses) <= 3
    assert all(set(b) == {"x", "y", "yaw", "score"} for b in poses)
    assert [b["score"] for b in poses] == sorted((b["score"] for b in poses), reverse=True)
    assert fig.stat().st_size > 10_000
    assert "floor poses reach" in capsys.readouterr().out  # the table, besides the file
    # nothing reaches 3 m up: an empty list, not an error
    rc = main(["reach", "query", str(map_path), "--grasp", "0.3,0.2,3.0", "--json", "-"])
    assert rc == 0
    assert json.loads(capsys.readouterr().out)["base_poses"] == []


def test_errors_are_one_line(map_path, tmp_path, capsys):
    assert main(["reach", "query", str(tmp_path / "none.npz"), "--grasp", "0,0,1"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("afford: error:") and "none.npz: no such file" in err
    assert "\n" not in err
    bad = tmp_path / "bad.aff"
    bad.write_text('robot r {\n  urdf = "missing.urdf"\n  hands = left: "h"\n}\n')
    assert (
        main(
            [
                "reach",
                "build",
                "--robot",
                str(bad),
                "--hand",
                "left",
                "-o",
                str(tmp_path / "m.npz"),
                "-q",
            ]
        )
        == 2
    )
    err = capsys.readouterr().err.strip()
    assert "bad.aff:2: robot field `urdf`: no file" in err and "\n" not in err
    assert main(["reach", "query", str(map_path), "--grasp", "1,2"]) == 2
    assert "--grasp: expected 3 or 7 finite numbers" in capsys.readouterr().err
