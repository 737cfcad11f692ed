"""Scenes made without extraction: synthetic primitives, the real rules, inserted directly.

For tests and ``bench/serve.py`` (a 500-primitive scene in a fraction of a second): the
primitives are generated on a grid (floors, walls, box faces, pipes, balls), the hypotheses come
from `afford.engine.evaluate` on them, and the result is stored through the same repository
function as an extraction job's (`repo.store_result`).
"""

from __future__ import annotations

import math
import uuid
from typing import Any

from afford import engine
from afford.geometry.primitives import Cylinder, Plane, Sphere

from . import repo
from .db import Database


def synthetic_primitives(n: int) -> list[Plane | Cylinder | Sphere]:
    """``n`` primitives in five kinds, on a 2 m grid (deterministic)."""
    out: list[Plane | Cylinder | Sphere] = []
    side = max(1, math.ceil(math.sqrt(n)))
    for i in range(n):
        x, y = 2.0 * (i % side), 2.0 * (i // side)
        kind = i % 5
        common: dict[str, Any] = {"id": i, "n_points": 500 + i, "rms": 0.003, "seed": i}
        if kind == 0:  # a floor patch
            out.append(
                Plane(
                    **common,
                    normal=(0.0, 0.0, 1.0),
                    offset=0.0,
                    centroid=(x, y, 0.0),
                    area=1.5,
                    extent=(1.5, 1.0),
                    axes=((1.0, 0.0, 0.0), (0.0, 1.0, 0.0)),
                    free_standing=False,
                )
            )
        elif kind == 1:  # a wall
            out.append(
                Plane(
                    **common,
                    normal=(0.0, -1.0, 0.0),
                    offset=y,
                    centroid=(x, y, 1.0),
                    area=2.0,
                    extent=(2.0, 1.0),
                    axes=((1.0, 0.0, 0.0), (0.0, 0.0, 1.0)),
                    height=1.0,
                    free_standing=False,
                )
            )
        elif kind == 2:  # the front face of a box
            out.append(
                Plane(
                    **common,
                    normal=(0.0, -1.0, 0.0),
                    offset=y,
                    centroid=(x, y, 0.2),
                    area=0.16,
                    extent=(0.4, 0.4),
                    axes=((1.0, 0.0, 0.0), (0.0, 0.0, 1.0)),
                    height=0.2,
                    top_height=0.4,
                    bottom_height=0.0,
                )
            )
        elif kind == 3:  # a horizontal pipe
            out.append(
                Cylinder(
                    **common,
                    axis=(1.0, 0.0, 0.0),
                    center=(x, y, 1.0),
                    radius=0.03,
                    length=1.2,
                    height=1.0,
                    free_standing=False,
                )
            )
        else:  # a ball on the floor
            out.append(Sphere(**common, center=(x, y, 0.11), radius=0.11, height=0.11))
    return out


def synthetic_doc(n: int, ruleset: engine.RuleSet) -> dict[str, Any]:
    """An ``afford.extract/1``-shaped document for ``n`` synthetic primitives."""
    prims = synthetic_primitives(n)
    hyps = engine.evaluate(ruleset, prims, up=(0.0, 0.0, 1.0))
    from afford.extract import jsonable

    return jsonable(
        {
            "schema": "afford.extract/1",
            "input": {"path": None, "format": "synthetic", "n_points": 0, "n_valid": 0},
            "up": [0.0, 0.0, 1.0],
            "up_source": "given",
            "timings_s": {},
            "primitives": [p.to_json() for p in prims],
            "hypotheses": [h.to_json() for h in hyps],
        }
    )


def insert_scene(
    db: Database, doc: dict[str, Any], *, name: str, ruleset: str, ruleset_version: int
) -> int:
    """Register a ready scene holding ``doc``; returns its id."""
    with db.write() as s:
        scene_id, job_id = repo.create_scene(
            s,
            key=uuid.uuid4().hex,
            name=name,
            kind="cloud",
            input_path="",
            options={},
            ruleset=ruleset,
        )
        repo.store_result(
            s, job_id, scene_id, doc, ruleset=ruleset, ruleset_version=ruleset_version
        )
    return scene_id


def seed_database(db_url: str, n_primitives: int = 20, *, rules: Any = None) -> int:
    """Upgrade the schema at ``db_url``, seed its rule sets and insert one synthetic scene of
    ``n_primitives`` (before a server starts on it); returns the scene's id."""
    from ..rules import RuleRegistry

    db = Database(db_url)
    try:
        db.upgrade()
        registry = RuleRegistry(rules)
        registry.seed(db)
        compiled = registry.get(db)
        assert compiled is not None
        doc = synthetic_doc(n_primitives, compiled.ruleset)
        return insert_scene(
            db, doc, name="grid", ruleset=compiled.name, ruleset_version=compiled.version
        )
    finally:
        db.dispose()
