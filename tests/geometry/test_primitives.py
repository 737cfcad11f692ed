"""The primitive classes (slotted dataclasses) against the pydantic models they stand for.

`afford.geometry.primitives` checks the values the geometry passes itself and hands everything
else to the pydantic model of the same fields (`pydantic_model`): constructing either must give
the same fields, the same types, the same dumps, or the same error.
"""

from __future__ import annotations

import copy
import math
import pickle
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from afford.geometry.primitives import KINDS, Cylinder, Plane, Sphere, pydantic_model
from pydantic import ValidationError

NAN, INF = float("nan"), float("inf")
BASE = {"id": 0, "n_points": 10, "rms": 0.01, "seed": 0}
VALID = {
    Plane: dict(
        BASE,
        normal=(0.0, 0.0, 1.0),
        offset=0.5,
        centroid=(1.0, 2.0, 3.0),
        area=1.5,
        extent=(2.0, 1.0),
        axes=((1.0, 0.0, 0.0), (0.0, 1.0, 0.0)),
    ),
    Cylinder: dict(BASE, axis=(0.0, 0.0, 1.0), center=(0.0, 1.0, 0.0), radius=0.1, length=1.0),
    Sphere: dict(BASE, center=(0.0, 1.0, 0.0), radius=0.2),
}
CHANGES = [
    {},
    {"camera_distance": NAN, "height": INF, "segment": -3},
    {"free_standing": False, "attachment": "wall"},
    {"rms": -1.0},  # a bound
    {"rms": NAN},  # NaN where a bound applies
    {"rms": 0},  # an int for a float
    {"id": -1},
    {"id": 1.0},
    {"id": True},
    {"id": np.int64(4)},
    {"n_points": "5"},
    {"seed": 2.5},
    {"extra": 1},  # extra="forbid"
    {"type": "sphere"},
    {"free_standing": 1},
    {"attachment": 3},
    {"height": np.float64(0.3)},
    {"height": np.float32(0.3)},
    {"height": "1.5"},
    {"height": None},
]
PLANE_CHANGES = [
    {"normal": [0, 0, 1]},
    {"normal": np.array([0.0, 0.0, 1.0])},
    {"normal": (0.0, 0.0)},
    {"area": -0.1},
    {"area": INF},
    {"extent": [1, 2]},
    {"axes": [[1, 0, 0], [0, 1, 0]]},
    {"top_height": 1.0, "bottom_height": 0.2},
    {"top_height": NAN},
]
ROUND_CHANGES = [{"radius": 0.0}, {"radius": -1.0}, {"radius": NAN}, {"radius": INF}]


def _outcome(make, kw):
    try:
        p = make(**kw)
    except (ValidationError, TypeError) as exc:
        return ("error", type(exc).__name__, str(exc))
    dump = p.model_dump()
    return (
        repr(p),
        str(p),
        repr(dump),
        [type(v) for v in dump.values()],
        repr(p.model_dump(mode="json")),
        repr(p.model_dump(exclude={"id", "type", "n_points"}, mode="json")),
        repr(p.model_dump(include={"id", "rms"})),
    )


def _cases():
    for cls, valid in VALID.items():
        extra = PLANE_CHANGES if cls is Plane else ROUND_CHANGES
        for change in CHANGES + extra:
            yield cls, dict(valid, **change)
        for missing in valid:
            yield cls, {k: v for k, v in valid.items() if k != missing}


@pytest.mark.parametrize(("cls", "kw"), list(_cases()))
def test_construction_is_the_pydantic_models(cls, kw):
    assert _outcome(cls, kw) == _outcome(pydantic_model(cls), kw)


def test_schema_is_the_pydantic_models():
    for cls in KINDS.values():
        schema = cls.model_json_schema()
        assert schema == pydantic_model(cls).model_json_schema()
        assert schema["title"] == cls.__name__ and schema["additionalProperties"] is False
        assert schema["description"] == cls.__doc__
        assert "fit residual" in schema["properties"]["rms"]["description"]


def test_frozen_copy_pickle_and_equality():
    p = Plane(**VALID[Plane])
    model = pydantic_model(Plane)(**VALID[Plane])
    for change in (lambda x: setattr(x, "area", 2.0), lambda x: delattr(x, "area")):
        with pytest.raises(ValidationError) as ours:
            change(p)
        with pytest.raises(ValidationError) as theirs:
            change(model)
        assert str(ours.value) == str(theirs.value)
    q = p.model_copy(update={"free_standing": False, "attachment": "x"})
    assert (q.free_standing, q.attachment, q.area) == (False, "x", p.area) and p.free_standing
    assert repr(q) == repr(model.model_copy(update={"free_standing": False, "attachment": "x"}))
    for twin in (pickle.loads(pickle.dumps(p)), copy.copy(p), copy.deepcopy(p)):
        assert twin == p and hash(twin) == hash(p) and type(twin) is Plane
    assert p != q and p != model and {p, Plane(**VALID[Plane])} == {p}
    nan_kw = dict(VALID[Plane], camera_distance=float("nan"))
    assert Plane(**nan_kw) == Plane(**nan_kw)  # the same NaN object, as pydantic's models
    assert Plane(**nan_kw) != Plane(**dict(nan_kw, camera_distance=float("nan")))
    assert math.isnan(Plane.model_validate(nan_kw).camera_distance)
    assert Plane.model_validate(p) == p
    with pytest.raises(TypeError):
        Plane(0, 10)  # keyword arguments only, as pydantic's models


def test_to_json_keeps_nan_for_the_writer():
    p = Sphere(**dict(VALID[Sphere], camera_distance=NAN))
    doc = p.to_json()
    assert doc["type"] == "sphere" and doc["id"] == 0 and doc["n_points"] == 10
    assert set(doc["params"]) == set(Sphere._names) - {"id", "type", "n_points"}
    assert math.isnan(doc["params"]["camera_distance"]) and doc["params"]["center"] == [0, 1, 0]


def test_grid_extraction_imports_no_pydantic():
    # pydantic (the package, the models, the plugin scan) is ~0.13 s of a fresh process; the
    # grid path's primitives are built from exact floats and tuples, which need none of it
    code = (
        "import sys; from afford.extract import run_extract; from afford.geometry import synthetic;"
        "scene = synthetic.make_scene('obstacle', n_views=1, width=320, height=240).scene;"
        "r = run_extract(scene, params={'path': 'grid'}, rules='rules/table1.aff');"
        "doc = r.to_json();"
        "print(len(doc['primitives']), len(doc['hypotheses']), 'pydantic' in sys.modules)"
    )
    root = Path(__file__).resolve().parents[2]
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=root, timeout=300
    )
    assert proc.returncode == 0, proc.stderr
    n_primitives, n_hypotheses, imported = proc.stdout.split()[-3:]
    assert int(n_primitives) > 0 and int(n_hypotheses) > 0
    assert imported == "False"
