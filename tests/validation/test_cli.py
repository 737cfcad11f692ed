"""``afford validate`` and ``afford oac``: contracts, state file, one-line errors."""

from __future__ import annotations

import json

import numpy as np
import pytest
from afford.cli import main
from validation_synth import plan, push_series

D = (-1.0, 0.0, 0.0)


def _extract(tmp_path):
    push = plan("1b", 80.0, D)
    push["alternatives"] = [dict(plan("3", 0.02, D))]
    doc = {
        "schema": "afford.extract/1",
        "primitives": [
            {
                "id": 4,
                "type": "plane",
                "n_points": 900,
                "params": {
                    "rms": 0.002,
                    "normal": [1.0, 0.0, 0.0],
                    "offset": -1.0,
                    "centroid": [1.0, 0.0, 0.5],
                    "extent": [0.3, 0.3],
                    "axes": [[0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
                },
            },
        ],
        "hypotheses": [
            {
                "id": "push-4",
                "affordance": "Push",
                "class": "Manipulation",
                "primitive": 4,
                "rule": "rules/table1.aff:110",
                "validation": push,
            },
            {
                "id": "support-4",
                "affordance": "Support",
                "class": "Stabilization",
                "primitive": 4,
                "validation": plan("1a", 100.0, (0, 0, -1)),
            },
        ],
    }
    p = tmp_path / "extract.json"
    p.write_text(json.dumps(doc))
    return p


def _forces(tmp_path, name, **kw):
    t, f = push_series(direction=D, bias_n=(2.0, -1.0, 3.0), **kw)
    p = tmp_path / name
    np.savetxt(p, np.column_stack([t, f]), delimiter=",", header="t,fx,fy,fz", comments="")
    return p


def validate_cli(extract, hyp, forces, *more):
    return main(["validate", str(extract), "--hypothesis", hyp, "--forces", str(forces), *more])


def test_validate_json_contract_and_state(tmp_path, capsys):
    ex, st = _extract(tmp_path), tmp_path / "state.json"
    f1 = _forces(tmp_path, "a.csv", peak_n=40.0, seed=1)
    assert validate_cli(ex, "push-4", f1, "--state", str(st), "--json", "-") == 0
    out = json.loads(capsys.readouterr().out)
    assert out["schema"] == "afford.validation/1"
    for key in (
        "hypothesis",
        "strategy",
        "decision",
        "resistance_N",
        "threshold_N",
        "confidence_before",
        "confidence_after",
        "reason",
    ):
        assert key in out
    assert (out["hypothesis"], out["strategy"], out["decision"]) == ("push-4", "1b", "validated")
    assert out["resistance_N"] == pytest.approx(40.0, abs=1.5) and out["threshold_N"] == 80.0
    assert (out["confidence_before"], out["confidence_after"]) == (0.5, pytest.approx(0.85))
    state = json.loads(st.read_text())
    assert state["hypotheses"]["push-4"]["history"][0]["evidence"]["source"] == str(f1)
    # the same recording again is not a second trial
    assert validate_cli(ex, "push-4", f1, "--state", str(st)) == 2
    assert "already counted" in capsys.readouterr().err
    f2 = _forces(tmp_path, "b.csv", peak_n=45.0, seed=2)
    assert validate_cli(ex, "push-4", f2, "--state", str(st)) == 0
    text = capsys.readouterr().out
    assert "validated — gave way at" in text and "0.850 → 0.970 (validated" in text


def test_oac_lifecycle(tmp_path, capsys):
    ex, st, oac = _extract(tmp_path), tmp_path / "state.json", tmp_path / "oac.json"
    base = ["oac", str(ex), "--hypothesis", "push-4", "--state", str(st), "-o", str(oac)]
    assert main(base) == 1
    assert "push-4 has no evidence yet" in capsys.readouterr().err and not oac.exists()
    for k in range(2):
        f = _forces(tmp_path, f"{k}.csv", peak_n=40.0 + k, seed=k)
        assert validate_cli(ex, "push-4", f, "--state", str(st)) == 0
    assert main(base) == 0
    doc = json.loads(oac.read_text())
    assert doc["schema"] == "afford.oac/1" and doc["execution"]["action"] == "push"
    assert main(["oac", "outcome", str(oac), "--failure", "--state", str(st)]) == 0
    after = json.loads(oac.read_text())["reliability"]
    assert after["failures"] == 1 and after["mean"] < doc["reliability"]["mean"]
    assert json.loads(st.read_text())["oacs"]["oac-push-4"]["failures"] == 1


def test_oac_carries_grasp_points_and_placement_from_a_robot_extract(tmp_path, capsys):
    ex, st, oac = _extract(tmp_path), tmp_path / "state.json", tmp_path / "oac.json"
    doc = json.loads(ex.read_text())  # as `afford extract --robot R --map M` writes it
    grasp = {"position": [1.0, 0.1, 0.6], "approach": [-1.0, 0.0, 0.0], "orientation": [0, 0, 0, 1]}
    doc["primitives"][0]["grasp_points"] = [grasp]
    place = {"x": 0.3, "y": 0.1, "yaw": 0.0, "score": 0.8, "grasp_point": 0, "hand": "right"}
    doc["hypotheses"][0]["placements"] = [place, {**place, "score": 0.5}]
    ex.write_text(json.dumps(doc))
    for k in range(2):
        f = _forces(tmp_path, f"{k}.csv", peak_n=40.0 + k, seed=k)
        assert validate_cli(ex, "push-4", f, "--state", str(st)) == 0
    assert main(["oac", str(ex), "--hypothesis", "push-4", "--state", str(st), "-o", str(oac)]) == 0
    execution = json.loads(oac.read_text())["execution"]
    assert execution["grasp_points"] == [grasp]
    assert execution["base_placement"] == place  # the best one


def test_refuted_hypothesis_gets_no_oac(tmp_path, capsys):
    ex, st = _extract(tmp_path), tmp_path / "state.json"
    for k in range(2):  # the support gives way at 50 N, twice
        f = _forces(tmp_path, f"s{k}.csv", peak_n=50.0, seed=k)
        assert validate_cli(ex, "support-4", f, "--direction=-1,0,0", "--state", str(st)) == 0
    assert main(["oac", str(ex), "--hypothesis", "support-4", "--state", str(st)]) == 1
    assert "support-4 is refuted" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--hypothesis", "nope", "--forces", "F"], "no hypothesis 'nope'"),
        (["--hypothesis", "push-4"], "give --forces FILE"),
        (["--hypothesis", "push-4", "--forces", "missing.csv"], "missing.csv: cannot read"),
        (["--hypothesis", "push-4", "--forces", "F", "--frame", "sensor"], "needs --orientation"),
        (["--hypothesis", "push-4", "--forces", "F", "--before", "x.ply"], "go together"),
        (["--hypothesis", "push-4", "--forces", "SHORT"], "too short"),
        (["--hypothesis", "push-4", "--forces", "F", "--state", "BADSTATE"], "invalid JSON"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys, argv, message):
    ex = _extract(tmp_path)
    f = _forces(tmp_path, "f.csv", peak_n=40.0)
    short = _forces(tmp_path, "short.csv", peak_n=40.0, duration_s=0.2)
    bad = tmp_path / "bad.json"
    bad.write_text("{")
    repl = {"F": str(f), "SHORT": str(short), "BADSTATE": str(bad)}
    argv = [repl.get(a, a) for a in argv]
    assert main(["validate", str(ex), *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1 and err.startswith("afford")


def test_strategy_3_from_two_scans(tmp_path, capsys):
    # a 30 x 30 cm board facing +x at x = 1 m, a floor, and the board pushed 5 cm along -x
    rng = np.random.default_rng(0)
    yz = rng.uniform(-0.15, 0.15, size=(900, 2))
    board = np.column_stack([np.full(900, 1.0), yz[:, 0], 0.5 + yz[:, 1]])
    floor = np.column_stack([rng.uniform(0.3, 2.0, 4000), rng.uniform(-1, 1, 4000), np.zeros(4000)])
    before = np.vstack([board, floor]) + rng.normal(0, 0.001, (4900, 3))
    after = before.copy()
    after[:900, 0] -= 0.05
    np.save(tmp_path / "before.npy", before)
    np.save(tmp_path / "after.npy", after)
    ex = _extract(tmp_path)
    argv = [
        "validate",
        str(ex),
        "--hypothesis",
        "push-4",
        "--before",
        str(tmp_path / "before.npy"),
        "--after",
        str(tmp_path / "after.npy"),
        "--same-frame",
        "--json",
        "-",
    ]
    assert main(argv) == 0
    out = json.loads(capsys.readouterr().out)
    assert (out["strategy"], out["decision"]) == ("3", "validated")
    assert out["displacement_m"] == pytest.approx(0.05, abs=0.003) and out["threshold_m"] == 0.02
    assert out["evidence"]["quality"]["registration"] == "given"
    argv[argv.index(str(tmp_path / "after.npy"))] = str(tmp_path / "before.npy")
    assert main(argv) == 0
    assert json.loads(capsys.readouterr().out)["decision"] == "refuted"
