"""``afford extract --robot FILE.aff [--map MAP.npz]``: grasp points and placements in the JSON."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pinocchio")
pytest.importorskip("example_robot_data")

from afford.cli import main

RULES = str(Path(__file__).resolve().parents[3] / "rules" / "robots" / "talos.aff")


@pytest.mark.scenes
def test_extract_with_robot_and_map(scene_path, tmp_path, capsys, build_cli):
    scene = str(scene_path("pcl_table_scene_mug"))
    m = build_cli(tmp_path / "left.npz", 5000)
    out = tmp_path / "x.json"
    fig = tmp_path / "x.png"
    assert (
        main(
            [
                "extract",
                scene,
                "--robot",
                RULES,
                "--map",
                str(m),
                "--json",
                str(out),
                "--figure",
                str(fig),
                "-q",
            ]
        )
        == 0
    )
    doc = json.loads(out.read_text())
    assert doc["schema"] == "afford.extract/1"
    prims = {p["id"]: p for p in doc["primitives"]}
    assert all("grasp_points" in p for p in prims.values())
    mug = next(p for p in prims.values() if p["type"] == "cylinder" and p["n_points"] > 5000)
    assert len(mug["grasp_points"]) >= 4
    for g in mug["grasp_points"]:
        assert len(g["position"]) == 3 and len(g["orientation"]) == 4
        assert abs(np.linalg.norm(g["approach"]) - 1) < 1e-5
        # the palm faces the mug: the approach points towards the axis
        c, a = np.array(mug["params"]["center"]), np.array(mug["params"]["axis"])
        r = np.array(g["position"]) - c
        r -= (r @ a) * a
        assert np.dot(g["approach"], r) < 0
    hyps = doc["hypotheses"]
    assert hyps and all("placements" in h for h in hyps)  # talos.aff's rules ran
    placed = [p for h in hyps for p in h["placements"]]
    assert placed
    for p in placed:
        assert {"x", "y", "yaw", "score", "grasp_point", "hand", "position", "heading"} <= set(p)
        assert 0 < p["score"] <= 1 and p["hand"] == "left"
    # a placement stands on the floor the heights are measured from: its height there is 0
    up = np.array(doc["up"])
    floor = next(
        np.dot(q["params"].get("centroid", q["params"].get("center")), up) - q["params"]["height"]
        for q in doc["primitives"]
    )
    assert abs(np.dot(placed[0]["position"], up) - floor) < 1e-3
    capsys.readouterr()

    # standing where the robot is told it stands: a far base reaches nothing, and the grasps
    # reached are indices of the primitive's grasp points
    far = tmp_path / "far.json"
    argv = ["extract", scene, "--robot", RULES, "--map", str(m), "--json", str(far), "-q"]
    assert main([*argv, "--base", "40,40,0"]) == 0
    far_doc = json.loads(far.read_text())
    assert far_doc["hypotheses"] and all(
        h["reachable_grasp_points"] == [] for h in far_doc["hypotheses"]
    )
    best = max(placed, key=lambda q: q["score"])
    assert main([*argv, f"--base={best['x']},{best['y']},{best['yaw']}"]) == 0  # x may be < 0
    near_doc = json.loads(far.read_text())
    by_prim = {q["id"]: len(q["grasp_points"]) for q in near_doc["primitives"]}
    reached = [
        (h["primitive"], i) for h in near_doc["hypotheses"] for i in h["reachable_grasp_points"]
    ]
    assert all(0 <= i < by_prim[pid] for pid, i in reached)
    assert main(["extract", scene, "--robot", RULES, "--base", "0,0,0", "-q"]) == 2
    assert "--base" in capsys.readouterr().err

    # a map built for another robot: one line naming the map and the header field
    other = tmp_path / "other.aff"
    other.write_text('robot armar {\n  urdf = "a.urdf"\n  hands = left: "h"\n}\n')
    assert main(["extract", scene, "--robot", str(other), "--map", str(m), "-q"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("afford: error:") and "left.npz: header field `robot`" in err
    assert "\n" not in err


def test_map_needs_robot(tmp_path, capsys):
    assert main(["extract", "scene.ply", "--map", str(tmp_path / "m.npz"), "-q"]) == 2
    assert "--map" in capsys.readouterr().err
