"""The organised-frame (grid) path: accuracy on a generated depth frame and on recorded frames,
dispatch, and an import chain without open3d / scipy.ndimage / scipy.optimize (a run imports
scipy's KD-tree for the residual pass, never open3d)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from _generated_parts import part_of
from afford.errors import AffordError
from afford.extract import TOP_LEVEL_KEYS, run_extract
from afford.geometry.decompose import ExtractParams, extract_primitives
from afford.geometry.organised import (
    GridParams,
    chosen_path,
    extract_organised,
    grid_shape,
    takes_grid,
)
from afford.geometry.primitives import Cylinder, Plane

synthetic = pytest.importorskip("afford.geometry.synthetic")
SCENES = Path(__file__).resolve().parents[3].parent / "shared" / "scenes"
NO_ATT = ExtractParams(attachment=False)


@pytest.fixture(scope="module")
def kitchen():
    synth = synthetic.make_scene("kitchen", n_views=1, seed=0)
    return synth, extract_organised(synth.scene, params=NO_ATT)


def _angle_deg(a, b) -> float:
    return float(np.rad2deg(np.arccos(min(1.0, abs(float(np.dot(a, b)))))))


def test_kitchen_frame_labels_every_point_and_finds_its_surfaces(kitchen):
    synth, ex = kitchen
    scene = synth.scene
    assert ex.labels.shape == (scene.n_points,)
    assert (ex.labels[~scene.valid] == -1).all()
    ids = {p.id for p in ex.primitives}
    assert set(np.unique(ex.labels[ex.labels >= 0]).tolist()) == ids
    assert all(p.n_points == int((ex.labels == p.id).sum()) for p in ex.primitives)
    assert (ex.labels >= 0).sum() >= 0.9 * scene.n_valid
    assert ex.stats["path"] == "grid"
    up = scene.up
    found = {}
    for p in ex.primitives:
        part, share = part_of(synth, ex, p)
        if share >= 0.9 and isinstance(p, Plane):
            found.setdefault(part, []).append(p)
    floor = max(found["floor"], key=lambda p: p.n_points)
    assert _angle_deg(floor.normal, up) < 1.0
    assert abs(floor.height) < 0.02
    doors = [synth.parts.index("door_0"), synth.parts.index("door_1")]
    for (
        door
    ) in doors:  # the plane holding most of a door: a door plane, not the carcass 2 cm behind
        ids, n = np.unique(ex.labels[synth.labels == door], return_counts=True)
        pid = int(ids[np.argmax(np.where(ids >= 0, n, 0))])
        d = ex.primitives[pid]
        assert isinstance(d, Plane)
        assert _angle_deg(d.normal, (0.0, 1.0, 0.0)) < 1.5
        # measured 0.90: the carcass 2 cm behind the doors is within the noise threshold at
        # 2 m and joins the door plane along its edges (the points path splits such steps)
        assert np.isin(synth.labels[ex.labels == pid], doors).mean() >= 0.85
        assert n[ids == pid][0] >= 0.8 * (synth.labels == door).sum()
    wall = max(found["wall"], key=lambda p: p.n_points)
    assert _angle_deg(wall.normal, (0.0, 1.0, 0.0)) < 1.0


def test_kitchen_counter_top_is_a_support_at_its_height(kitchen):
    synth, ex = kitchen
    # measured 0.79 counter top: the pixels of the wall just above its back edge have normals
    # that span the crease and lie within the counter plane's distance threshold
    tops = [p for p in ex.primitives if isinstance(p, Plane) and part_of(synth, ex, p)[0]
            == "counter_top" and part_of(synth, ex, p)[1] >= 0.75]  # fmt: skip
    assert tops, "no plane on the counter top"
    top = max(tops, key=lambda p: p.n_points)
    assert _angle_deg(top.normal, synth.scene.up) < 2.0
    assert abs(top.height - 0.9) < 0.03


def test_dispatch_auto_grid_points():
    organised = synthetic.make_scene("obstacle", n_views=1, width=160, height=120).scene
    fused = synthetic.make_scene("obstacle", n_views=2, width=160, height=120).scene
    assert grid_shape(organised) == (120, 160)
    assert grid_shape(fused) is None
    assert chosen_path(organised, "auto") == "grid"
    assert chosen_path(organised, "points") == "points"
    assert chosen_path(fused, "auto") == "points"
    with pytest.raises(ValueError, match="organised frame"):
        chosen_path(fused, "grid")
    with pytest.raises(AffordError, match="organised frame"):
        run_extract(fused, params={"path": "grid"})
    ex = extract_primitives(organised, params=ExtractParams(path="grid", attachment=False))
    assert ex.stats["path"] == "grid"
    with pytest.raises(ValueError, match="path"):
        ExtractParams(path="pixels")
    with pytest.raises(ValueError, match="cell_px"):
        GridParams(cell_px=1)


def test_one_predicate_decides_the_dispatch():
    organised = synthetic.make_scene("obstacle", n_views=1, width=160, height=120).scene
    fused = synthetic.make_scene("obstacle", n_views=2, width=160, height=120).scene
    assert takes_grid(organised, "auto") and takes_grid(organised, "grid")
    assert not takes_grid(organised, "points") and not takes_grid(fused, "auto")
    segments = np.zeros(organised.n_points, dtype=np.int32)  # a given segmentation: points path
    assert not takes_grid(organised, "grid", segments)
    with pytest.raises(ValueError, match="organised frame"):
        takes_grid(fused, "grid")
    ex = extract_primitives(organised, params=ExtractParams(path="auto", attachment=False),
                            segments=segments)  # fmt: skip
    assert ex.stats.get("path") != "grid"


def test_grid_json_is_the_same_document():
    scene = synthetic.make_scene("obstacle", n_views=1, width=320, height=240).scene
    doc = run_extract(scene, params={"path": "grid", "attachment": False}).to_json()
    assert tuple(doc) == TOP_LEVEL_KEYS
    assert doc["input"]["extract_params"]["path"] == "grid"
    assert doc["primitives"] and {p["type"] for p in doc["primitives"]} <= {
        "plane",
        "cylinder",
        "sphere",
    }


def test_import_chain_leaves_open3d_and_heavy_scipy_out():
    code = (
        "import sys, afford.extract, afford.geometry.organised, afford.geometry.decompose.params;"
        "print([m for m in ('open3d', 'scipy.ndimage', 'scipy.optimize') if m in sys.modules])"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert json.loads(out.stdout.replace("'", '"')) == []


def _recorded(name: str):
    folder = SCENES / name
    if not folder.is_dir():
        pytest.skip(f"recorded scene {name} not found in {SCENES}")
    from afford.geometry.io import load_scene

    return load_scene(folder)


def test_recorded_mosd_table_and_cylinders():
    scene = _recorded("mosd_learn33")
    ex = extract_organised(scene, params=NO_ATT)
    planes = [p for p in ex.primitives if isinstance(p, Plane)]
    table = max(planes, key=lambda p: p.n_points)
    assert _angle_deg(table.normal, scene.up) < 1.0
    assert (ex.labels >= 0).sum() >= 0.9 * scene.n_valid
    cylinders = [p for p in ex.primitives if isinstance(p, Cylinder)]
    assert len(cylinders) >= 2
    # the objects stand on the table: their axes are within 15° of up
    assert all(_angle_deg(c.axis, scene.up) < 15.0 for c in cylinders)


def test_recorded_mug_is_a_cylinder_of_its_radius():
    scene = _recorded("pcl_table_scene_mug")
    ex = extract_organised(scene, params=NO_ATT)
    table = max((p for p in ex.primitives if isinstance(p, Plane)), key=lambda p: p.n_points)
    assert _angle_deg(table.normal, scene.up) < 1.0
    mugs = [p for p in ex.primitives if isinstance(p, Cylinder) and abs(p.radius - 0.04) < 0.01]
    assert mugs, [(p.type, getattr(p, "radius", None)) for p in ex.primitives]
    assert _angle_deg(mugs[0].axis, scene.up) < 15.0


def test_cli_path_grid_on_a_recorded_frame(tmp_path):
    folder = SCENES / "mosd_test24"
    if not folder.is_dir():
        pytest.skip(f"recorded scene mosd_test24 not found in {SCENES}")
    out = tmp_path / "out.json"
    cmd = [sys.executable, "-m", "afford", "extract", str(folder), "--path", "grid",
           "--json", str(out), "--labels", str(tmp_path / "l.npy"), "-q"]  # fmt: skip
    proc = subprocess.run(cmd, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(out.read_text())
    assert tuple(doc) == TOP_LEVEL_KEYS and doc["schema"] == "afford.extract/1"
    assert doc["input"]["extract_params"]["path"] == "grid"
    assert {"cells", "grow", "pixels", "properties"} <= set(doc["timings_s"])
    labels = np.load(tmp_path / "l.npy")
    assert labels.shape == (doc["input"]["n_points"],)
    assert doc["hypotheses"]  # the default rules find the table's support at least
    bad = subprocess.run(
        [sys.executable, "-m", "afford", "extract", str(folder), "--path", "pixels", "-q"],
        capture_output=True, text=True,
    )  # fmt: skip
    assert bad.returncode == 2 and "--path" in bad.stderr


def test_cli_default_is_the_grid_path_with_clutter_on_an_organised_frame(tmp_path):
    folder = SCENES / "mosd_test24"
    if not folder.is_dir():
        pytest.skip(f"recorded scene mosd_test24 not found in {SCENES}")
    runs = {}
    for flags in ((), ("--path", "grid", "--no-clutter"), ("--path", "grid", "--clutter"),
                  ("--path", "points")):  # fmt: skip
        out = tmp_path / f"out{len(runs)}.json"
        cmd = [sys.executable, "-m", "afford", "extract", str(folder), *flags, "--no-rules",
               "--json", str(out), "-q"]  # fmt: skip
        proc = subprocess.run(cmd, capture_output=True, text=True)
        assert proc.returncode == 0, proc.stderr
        runs[flags] = json.loads(out.read_text())
    default, fast, clutter, points = runs.values()
    assert not {"residual", "thin"} & set(fast["timings_s"])
    assert {"residual", "rims"} <= set(clutter["timings_s"])
    assert "thin" not in clutter["timings_s"]  # the component fits need no thin pass
    assert len(clutter["primitives"]) >= len(fast["primitives"])
    # what ran is recorded: the default is the grid path with its clutter stages
    said = [d["input"]["extract_params"] for d in runs.values()]
    names = ("default", "fast", "clutter", "points")
    ran = {k: (e["path"], e["grid_clutter"]) for k, e in zip(names, said, strict=True)}
    assert ran == {"default": ("grid", True), "fast": ("grid", False),
                   "clutter": ("grid", True), "points": ("points", False)}  # fmt: skip
    assert set(default["timings_s"]) == set(clutter["timings_s"])
    assert "voxel" in points["timings_s"] and "cells" not in points["timings_s"]
    for flag in ("--clutter", "--no-clutter"):
        bad = subprocess.run(
            [sys.executable, "-m", "afford", "extract", str(folder), "--path", "points", flag,
             "-q"], capture_output=True, text=True,
        )  # fmt: skip
        assert bad.returncode == 2 and flag in bad.stderr and "Traceback" not in bad.stderr


@pytest.mark.parametrize("clutter, expected", [(False, []), (True, [])])
def test_grid_path_on_a_small_recorded_frame_imports_no_scipy_or_open3d(clutter, expected):
    folder = SCENES / "mosd_test24"
    if not folder.is_dir():
        pytest.skip(f"recorded scene mosd_test24 not found in {SCENES}")
    rules = Path(__file__).resolve().parents[3] / "rules" / "whole_body.aff"
    params = {"path": "grid", "grid_clutter": clutter}
    code = (
        "import json, sys; from afford.extract import run_extract;"
        f"r = run_extract({str(folder)!r}, params={params!r}, rules={str(rules)!r});"
        "heavy = sorted({m.split('.')[0] for m in sys.modules} & {'scipy', 'open3d'});"
        "print(json.dumps([len(r.extraction.primitives), len(r.hypotheses), heavy]))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    n_primitives, n_hypotheses, heavy = json.loads(out.stdout.strip().splitlines()[-1])
    # the grid stages need neither, nor does the clutter pass (image components, moment
    # normals, compiled MSAC scoring): no scipy KD-tree, no open3d (~1.2 s CPU to import)
    assert heavy == expected
    assert n_primitives > 0 and n_hypotheses > 0


def test_recorded_office_clutter_between_planes_is_labelled():
    # pixels of no planar cell that lie on a plane (clutter, rims) join it from up to
    # refine_cells cells away: 83.9 % of the valid points labelled with one cell, 92.8 % with 4
    scene = _recorded("pcl_office1")
    near = extract_organised(scene, params=NO_ATT, grid=GridParams(refine_cells=1))
    ex = extract_organised(scene, params=NO_ATT)
    assert (ex.labels >= 0).sum() >= 0.9 * scene.n_valid
    assert (ex.labels >= 0).sum() > (near.labels >= 0).sum()
    with pytest.raises(ValueError, match="refine_cells"):
        GridParams(refine_cells=-1)
