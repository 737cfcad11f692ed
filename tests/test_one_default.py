"""One default path (issue 14): ``ExtractParams()`` is what ``afford extract`` runs without
flags, so the library (`run_extract`, `extract_primitives`), the HTTP service and ``afford
test`` give the same primitives as the command on the same frame."""

from __future__ import annotations

import json

import numpy as np
from afford.cli import main
from afford.extract import run_extract
from afford.geometry.decompose import ExtractParams, extract_primitives
from afford.geometry.synthetic import make_scene


def test_the_library_default_is_auto_with_clutter():
    params = ExtractParams()
    assert (params.path, params.grid_clutter) == ("auto", True)


def _prims(doc):
    return [(p["type"], p["n_points"], p["params"]) for p in doc["primitives"]]


def test_command_and_library_run_the_same_without_flags(depth_frame, tmp_path):
    out = tmp_path / "out.json"
    assert main(["extract", str(depth_frame), "--no-rules", "--json", str(out), "-q"]) == 0
    command = json.loads(out.read_text())
    library = run_extract(depth_frame).to_json()
    ran = command["input"]["extract_params"]
    assert (ran["path"], ran["grid_clutter"]) == ("grid", True)
    assert library["input"]["extract_params"] == ran
    assert _prims(library) == _prims(command)
    # extract_primitives without params takes the same path
    from afford.geometry.io import load_scene

    ex = extract_primitives(load_scene(depth_frame))
    assert ex.stats.get("path") == "grid"
    assert len(ex.primitives) == len(command["primitives"])


def test_points_pinned_is_the_old_library_default(depth_frame):
    pinned = run_extract(depth_frame, params={"path": "points"})
    ran = pinned.to_json()["input"]["extract_params"]
    assert (ran["path"], ran["grid_clutter"]) == ("points", False)
    assert "voxel" in pinned.timings_s and "cells" not in pinned.timings_s
    # a cloud that is no organised frame takes the points path by default, as before
    cloud = make_scene("obstacle", n_views=2, width=160, height=120).scene
    default = run_extract(cloud)
    points = run_extract(cloud, params={"path": "points"})
    assert default.to_json()["input"]["extract_params"]["path"] == "points"
    assert np.array_equal(default.labels, points.labels)
    assert _prims(default.to_json()) == _prims(points.to_json())
