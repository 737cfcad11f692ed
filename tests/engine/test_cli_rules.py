"""`afford rules ...` / `afford ontology export` through `afford.cli.rules.register`."""

from __future__ import annotations

import argparse
import json

import pytest
from afford.cli.rules import register
from engine_helpers import PRELUDE, RULES


def run(argv, capsys):
    ap = argparse.ArgumentParser(prog="afford")
    register(ap.add_subparsers(dest="command"))
    args = ap.parse_args(argv)
    rc = args.func(args)
    out = capsys.readouterr()
    return rc, out.out, out.err


def test_check_ok_and_errors(tmp_path, capsys):
    rc, out, _ = run(["rules", "check", str(RULES / "table1.aff")], capsys)
    assert rc == 0 and out.strip().endswith("table1.aff: ok")
    bad = tmp_path / "bad.aff"
    bad.write_text(PRELUDE + "affordance A is Manipulation { plane: radius < 1 m }\n")
    rc, out, err = run(["rules", "check", str(bad)], capsys)
    assert rc == 1
    assert "error[wrong-shape]: `radius` is not a property of a plane" in out
    assert "    affordance A is Manipulation { plane: radius < 1 m }" in out
    assert "1 error(s), 1 warning(s)" in err
    rc, out, _ = run(["rules", "check", "--format", "json", str(bad)], capsys)
    assert rc == 1 and json.loads(out)["diagnostics"][0]["code"] == "wrong-shape"


def test_check_strict_fails_on_warnings(tmp_path, capsys):
    f = tmp_path / "w.aff"
    f.write_text(PRELUDE + "const unused = 1 m\n")
    assert run(["rules", "check", str(f)], capsys)[0] == 0
    assert run(["rules", "check", "--strict", str(f)], capsys)[0] == 1


def test_fmt_modes(tmp_path, capsys):
    f = tmp_path / "f.aff"
    f.write_text("const  a=1 cm\n")
    rc, out, _ = run(["rules", "fmt", str(f)], capsys)
    assert rc == 0 and out == "const a = 1 cm\n"
    rc, out, _ = run(["rules", "fmt", "--check", str(f)], capsys)
    assert rc == 1 and "would reformat" in out and f.read_text() == "const  a=1 cm\n"
    rc, out, _ = run(["rules", "fmt", "--write", str(f)], capsys)
    assert rc == 0 and f.read_text() == "const a = 1 cm\n"
    assert run(["rules", "fmt", "--check", str(f)], capsys)[0] == 0
    f.write_text("const = \n")
    rc, _, err = run(["rules", "fmt", str(f)], capsys)
    assert rc == 2 and "error[syntax-error]" in err
    rc, _, err = run(["rules", "fmt", str(tmp_path / "none.aff")], capsys)
    assert rc == 2 and "cannot read" in err


def test_fmt_check_passes_on_shipped_rules(capsys):
    files = [str(p) for p in sorted(RULES.rglob("*.aff"))]
    assert run(["rules", "fmt", "--check", *files], capsys)[0] == 0


def _extract_json(tmp_path):
    from engine_helpers import cylinder, plane

    prims = [
        plane(0, normal=(0, 0, 1), area=10.0, extent=(4, 2.5)),
        cylinder(1, axis=(1, 0, 0), radius=0.02, length=1.5, height=1.0),
    ]
    path = tmp_path / "scene.json"
    path.write_text(
        json.dumps(
            {
                "schema": "afford.extract/1",
                "up": [0, 0, 1],
                "primitives": [p.to_json() for p in prims],
            }
        )
    )
    return path


def test_explain_from_extract_json(tmp_path, capsys):
    scene = _extract_json(tmp_path)
    rc, out, _ = run(
        [
            "rules",
            "explain",
            str(RULES / "whole_body.aff"),
            "--scene",
            str(scene),
            "--primitive",
            "1",
        ],
        capsys,
    )
    assert rc == 0
    assert "Hold (Stabilization): FIRED" in out
    assert "Push (Manipulation): not fired" in out
    assert "-> fails `axis aligned up within vertical_tolerance` by 70 deg" in out
    rc, out, _ = run(
        [
            "rules",
            "explain",
            str(RULES / "table1.aff"),
            "--scene",
            str(scene),
            "--primitive",
            "0",
            "--json",
        ],
        capsys,
    )
    data = json.loads(out)
    assert rc == 0 and {d["affordance"] for d in data if d["fired"]} == {"Support"}


def test_explain_errors(tmp_path, capsys):
    scene = _extract_json(tmp_path)
    rc, _, err = run(
        ["rules", "explain", str(RULES / "table1.aff"), "--scene", str(scene), "--primitive", "7"],
        capsys,
    )
    assert rc == 2 and "no primitive with id 7" in err
    bad = tmp_path / "bad.json"
    bad.write_text('{"schema": "afford.extract/1", "primitives": [{"id": 0, "type": "cone"}]}')
    rc, _, err = run(
        ["rules", "explain", str(RULES / "table1.aff"), "--scene", str(bad), "--primitive", "0"],
        capsys,
    )
    assert rc == 2 and "primitives[0]" in err and "Traceback" not in err
    bad.write_text("{}")
    rc, _, err = run(
        ["rules", "explain", str(RULES / "table1.aff"), "--scene", str(bad), "--primitive", "0"],
        capsys,
    )
    assert rc == 2 and "not an afford.extract JSON" in err


def test_explain_scene_without_extract_module(tmp_path, capsys, monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "afford.extract", None)  # import fails
    rc, _, err = run(
        [
            "rules",
            "explain",
            str(RULES / "table1.aff"),
            "--scene",
            str(tmp_path / "scene_dir"),
            "--primitive",
            "0",
        ],
        capsys,
    )
    assert rc == 2 and "afford.extract is not available" in err


def test_ontology_export(tmp_path, capsys):
    rc, out, _ = run(["ontology", "export"], capsys)
    assert rc == 0 and "afford:Lift a owl:Class" in out
    dest = tmp_path / "o.ttl"
    rc, out, _ = run(
        ["ontology", "export", "-o", str(dest), "--rules", str(RULES / "robots" / "talos.aff")],
        capsys,
    )
    assert rc == 0 and out == "" and dest.read_text().startswith("@prefix afford:")


@pytest.mark.parametrize(
    "argv",
    [
        ["rules", "--help"],
        ["rules", "check", "--help"],
        ["rules", "fmt", "--help"],
        ["rules", "explain", "--help"],
        ["ontology", "--help"],
        ["ontology", "export", "--help"],
    ],
)
def test_help(argv, capsys):
    ap = argparse.ArgumentParser(prog="afford")
    register(ap.add_subparsers(dest="command"))
    with pytest.raises(SystemExit) as exc:
        ap.parse_args(argv)
    assert exc.value.code == 0 and "usage: afford" in capsys.readouterr().out
