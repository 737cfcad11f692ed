"""``afford.extract.run_extract`` and its ``afford.extract/1`` JSON document (a contract)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from afford.extract import SCHEMA, TOP_LEVEL_KEYS, ExtractResult, jsonable, run_extract

RADIUS_M = 0.10
FLOOR_Z_M = -1.2


def plane_and_cylinder(
    *, n_plane: int = 30_000, n_cyl: int = 12_000, n_nan: int = 7, seed: int = 0
):
    """A floor (z = -1.2 m) and a horizontal pipe (r = 0.1 m) seen from the origin, NaN rows.

    Returns the (N, 3) cloud, the indices of the NaN rows and the ground-truth part per row
    (0 floor, 1 pipe, -1 NaN).
    """
    rng = np.random.default_rng(seed)
    floor = np.c_[
        rng.uniform(-1, 1, n_plane),
        rng.uniform(1, 3, n_plane),
        FLOOR_Z_M + rng.normal(0, 0.002, n_plane),
    ]
    th = rng.uniform(0, 2 * np.pi, n_cyl)
    r = RADIUS_M + rng.normal(0, 0.0015, n_cyl)
    cyl = np.c_[rng.uniform(-0.4, 0.4, n_cyl), 2.0 + r * np.cos(th), -0.85 + r * np.sin(th)]
    facing = np.einsum("ij,ij->i", np.c_[np.zeros(n_cyl), np.cos(th), np.sin(th)], -cyl) > 0
    cyl = cyl[facing]  # the half a camera at the origin sees
    pts = np.vstack([floor, cyl])
    part = np.r_[np.zeros(len(floor), int), np.ones(len(cyl), int)]
    order = rng.permutation(len(pts))
    pts, part = pts[order], part[order]
    nan_rows = np.sort(rng.choice(len(pts), n_nan, replace=False))
    pts[nan_rows] = np.nan
    part[nan_rows] = -1
    return pts, nan_rows, part


@pytest.fixture(scope="module")
def cloud(tmp_path_factory) -> tuple[Path, np.ndarray, np.ndarray, np.ndarray]:
    pts, nan_rows, part = plane_and_cylinder()
    path = tmp_path_factory.mktemp("extract_json") / "plane_cylinder.npy"
    np.save(path, pts)
    return path, pts, nan_rows, part


@pytest.fixture(scope="module")
def result(cloud) -> ExtractResult:
    return run_extract(cloud[0], up=(0, 0, 1), seed=3)


@pytest.fixture(scope="module")
def doc(result) -> dict:
    return result.to_json()


def test_top_level_keys_are_exactly_the_contract(doc):
    assert tuple(doc) == TOP_LEVEL_KEYS
    assert doc["schema"] == SCHEMA == "afford.extract/1"
    assert doc["hypotheses"] == []


def test_document_is_strict_json_and_round_trips(doc):
    text = json.dumps(doc, allow_nan=False)
    assert json.loads(text) == doc


def test_input_counts_include_invalid_rows(doc, cloud):
    path, pts, nan_rows, _ = cloud
    inp = doc["input"]
    assert {"path", "format", "n_points", "n_valid"} <= set(inp)
    assert inp["path"] == str(path)
    assert inp["format"] == "npy"
    assert inp["n_points"] == len(pts)
    assert inp["n_valid"] == len(pts) - len(nan_rows)


def test_up_and_its_source(doc):
    assert doc["up"] == pytest.approx([0.0, 0.0, 1.0])
    assert doc["up_source"] == "given"


def test_timings_have_load_total_and_stages(doc):
    t = doc["timings_s"]
    assert "load" in t and "total" in t
    assert len(t) > 2, "the extraction's own stages are reported"
    assert all(isinstance(v, float) and v >= 0 for v in t.values())
    assert t["total"] >= t["load"]


def test_primitive_entries_and_labels_agree(doc, result, cloud):
    _, pts, nan_rows, _ = cloud
    labels = result.labels
    assert labels.dtype == np.int32 and labels.shape == (len(pts),)
    assert (labels[nan_rows] == -1).all()
    ids = [p["id"] for p in doc["primitives"]]
    assert len(set(ids)) == len(ids)
    for p in doc["primitives"]:
        assert set(p) == {"id", "type", "n_points", "params"}
        assert p["type"] in {"plane", "cylinder", "sphere"}
        assert p["n_points"] == int((labels == p["id"]).sum())
        assert {"rms", "seed"} <= set(p["params"])
    assert set(np.unique(labels)) <= {-1, *ids}


def test_plane_and_cylinder_are_found_with_their_parameters(doc, result, cloud):
    _, _, _, part = cloud
    planes = [p for p in doc["primitives"] if p["type"] == "plane"]
    cylinders = [p for p in doc["primitives"] if p["type"] == "cylinder"]
    assert planes and cylinders
    floor = max(planes, key=lambda p: p["n_points"])
    cos = abs(float(np.dot(floor["params"]["normal"], [0, 0, 1])))
    assert math.degrees(math.acos(min(cos, 1.0))) < 2.0
    for key in ("normal", "offset", "centroid", "area", "extent", "axes"):
        assert key in floor["params"]
    pipe = max(cylinders, key=lambda p: p["n_points"])
    assert pipe["params"]["radius"] == pytest.approx(RADIUS_M, rel=0.05)
    for key in ("axis", "center", "radius", "length"):
        assert key in pipe["params"]
    # the labels point at the right input rows
    labels = result.labels
    assert np.mean(labels[part == 0] == floor["id"]) > 0.9
    assert np.mean(labels[part == 1] == pipe["id"]) > 0.8


def test_same_seed_same_output_and_scene_object_input(cloud, doc, result):
    again = run_extract(result.scene, seed=3)  # an already loaded Scene is accepted too
    assert again.to_json()["primitives"] == doc["primitives"]
    np.testing.assert_array_equal(again.labels, result.labels)
    assert again.timings_s["load"] >= 0


def test_params_override_and_unknown_params(cloud):
    with pytest.raises(ValueError, match="unknown extraction parameter"):
        run_extract(cloud[0], up=(0, 0, 1), params={"voxel_size": 0.02})
    with pytest.raises(ValueError):
        run_extract(cloud[0], up=(0, 0, 1), params={"tau_min": 50, "tau_max": 10})


@pytest.mark.parametrize("up", ["1,2", (0, 0, 0), "north", (0, float("nan"), 1)])
def test_bad_up_is_a_value_error(cloud, up):
    with pytest.raises(ValueError, match="up"):
        run_extract(cloud[0], up=up)


def test_scale_needs_a_path(result):
    with pytest.raises(ValueError, match="scale"):
        run_extract(result.scene, scale=0.001)
    with pytest.raises(ValueError, match="scale"):
        run_extract("whatever.npy", scale=-1.0)


def test_too_few_points_for_algorithm1_names_the_file(tmp_path):
    path = tmp_path / "twenty.npy"
    np.save(path, np.random.default_rng(0).uniform(0, 1, (20, 3)) + np.array([0.0, 0.0, 1.0]))
    with pytest.raises(ValueError, match=r"twenty\.npy"):
        run_extract(path, up=(0, 0, 1))


def test_jsonable_plain_types():
    out = jsonable(
        {
            "a": np.float32(1.5),
            "b": np.arange(3),
            "c": float("nan"),
            "d": (np.int64(2),),
            "e": Path("/x"),
            "f": np.bool_(True),
        }
    )
    assert out == {"a": 1.5, "b": [0, 1, 2], "c": None, "d": [2], "e": "/x", "f": True}
    json.dumps(out, allow_nan=False)
