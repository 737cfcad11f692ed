"""The four scenarios of Fig. 8 end to end, outcomes asserted from the simulation state.

Each run perceives with the full pipeline (3 head-camera views at 400 x 300), validates by
touch with afford.validation and acts; ~20-40 s a scenario on the shared 2-core machine, so
they are marked slow (the module: ~3-4 minutes).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

pytest.importorskip("mujoco")

from afford.cli import main
from afford.experiment.loop import run_scenario
from afford.experiment.report import SCHEMA
from afford.experiment.world import make_scenario

pytestmark = pytest.mark.slow

_RUNS: dict = {}


def run(name: str, **kw):
    key = (name, repr(sorted(kw.items())))
    if key not in _RUNS:
        _RUNS[key] = run_scenario(make_scenario(name, **kw))
    return _RUNS[key]


def moved(r, obj: str) -> np.ndarray:
    return r.positions_after[obj] - r.positions_before[obj]


def steps_on(r, obj: str, affordance: str):
    return [
        s for s in r.steps if s.touched == obj and s.candidate.hypothesis.affordance == affordance
    ]


def test_pipe_is_lifted_and_set_aside():
    r = run("pipe")
    d = moved(r, "pipe")
    assert d[2] >= 0.10 or not r.world.in_corridor("pipe")
    (lift,) = steps_on(r, "pipe", "Lift")
    assert lift.belief_after.status == "validated"
    assert lift.outcome == "success"
    assert r.stop_reason == "corridor clear"


@pytest.mark.parametrize("obj", ["chair", "box"])
def test_chair_and_box_are_pushed_away(obj):
    r = run(obj)
    assert np.linalg.norm(moved(r, obj)[:2]) >= 0.20
    assert not r.world.in_corridor(obj)
    pushes = steps_on(r, obj, "Push")
    assert pushes and pushes[0].belief_after.status == "validated"
    # the resistance the wrist measured is the object's sliding friction, below ϑ2 = 64 N
    assert all(t.evidence.value < 64.0 for t in pushes[0].trials)


@pytest.mark.parametrize(
    ("name", "kw", "obj"),
    [
        ("fixed-box", {}, "box"),
        ("chair", {"fix": ["chair"]}, "chair"),
        ("box", {"masses": {"box": 60.0}}, "box"),
    ],
)
def test_fixed_or_heavy_obstacle_is_refuted_and_stays(name, kw, obj):
    r = run(name, **kw)
    assert np.linalg.norm(moved(r, obj)) < 0.01
    pushes = steps_on(r, obj, "Push")
    assert pushes
    assert all(s.belief_after.status == "refuted" for s in pushes)
    assert all(s.oac is None and s.outcome is None for s in pushes)  # never executed
    assert r.world.in_corridor(obj)
    assert r.stop_reason == "nothing movable remains in the corridor"


def test_cli_writes_the_report(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["experiment", "--scenario", "fixed-box", "--out", str(out), "-q"]) == 0
    doc = json.loads((out / "report.json").read_text())
    assert doc["schema"] == SCHEMA
    (s,) = doc["scenarios"]
    assert s["name"] == "fixed-box"
    step = s["steps"][0]
    for key in ("primitive", "hypothesis", "affordance", "decision", "resistance_N",
                "threshold_N", "confidence_before", "confidence_after", "oac"):  # fmt: skip
        assert key in step
    assert step["decision"] == "refuted" and step["confidence_after"] < step["confidence_before"]
    (box,) = s["objects"]
    assert box["fixed"] is True and box["mass_kg"] == 10.0
    assert np.linalg.norm(np.subtract(box["position_after"], box["position_before"])) < 0.01
    for fig in [p["figure"] for p in s["perceptions"]] + [t["figure"] for t in step["trials"]]:
        assert (out / fig).stat().st_size > 1000
    assert (out / "report.md").read_text().startswith("# afford experiment")
