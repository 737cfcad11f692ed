"""The runner on real (tiny, generated) scenes: the cache, --jobs, Ray, the CLI, the diff."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from afford.cli import main
from afford.expectations import _cache, diff_rules, run_tests, to_text
from expect_helpers import REPO

EXPECT = """schema: afford.expect/1
scene: {scene}
expect:
  - name: the floor supports
    select: {{shape: plane, normal: up, within: 10 deg, height: [-0.05, 0.05]}}
    must: [Support]
    must_not: [Manipulation]
  - name: the wall is not pushed
    select: {{shape: plane, normal: horizontal, area: [1 m^2, null]}}
    must_not: [Push, Lift]
"""


@pytest.fixture(scope="module")
def scenes(tmp_path_factory):
    """Two tiny generated obstacle scenes (one 160 x 120 view each) saved as scene folders,
    an expectation file for each, and a rule folder with whole_body.aff (and the files it
    includes) and an edited version of it."""
    from afford.geometry.synthetic import make_scene, save_scene

    root = tmp_path_factory.mktemp("scenetest")
    files = []
    for seed in (0, 1):
        folder = root / "scenes" / f"obstacle{seed}"
        save_scene(make_scene("obstacle", n_views=1, width=160, height=120, seed=seed), folder)
        f = root / "expect" / f"obstacle{seed}.yaml"
        f.parent.mkdir(exist_ok=True)
        f.write_text(EXPECT.format(scene=f"../scenes/obstacle{seed}"))
        files.append(f)
    rules = root / "rules"
    rules.mkdir()
    for name in ("whole_body.aff", "table1.aff", "ontology.aff"):
        shutil.copy(REPO / "rules" / name, rules / name)
    edited = rules / "edited.aff"  # no plane is level enough to support any more
    edited.write_text(
        (rules / "whole_body.aff").read_text() + "\noverride up_tolerance = 0.0001 deg\n"
    )
    cache = root / "cache"
    return {"root": root, "files": files, "rules": rules / "whole_body.aff", "edited": edited,
            "cache": cache}  # fmt: skip


def outcomes(run):
    return [(r.name, r.outcome) for r in run.results]


def test_a_rule_edit_does_not_rerun_perception_a_scene_change_does(scenes, tmp_path):
    cache = tmp_path / "cache"
    f = scenes["files"][0]
    before = _cache.EXTRACTIONS["count"]
    first = run_tests(scenes["rules"], [f], cache_dir=cache)
    assert _cache.EXTRACTIONS["count"] == before + 1 and first.files[0].cache == "miss"
    assert outcomes(first) == [
        ("the floor supports", "passed"),
        ("the wall is not pushed", "passed"),
    ]

    again = run_tests(scenes["edited"], [f], cache_dir=cache)  # the rules changed
    assert _cache.EXTRACTIONS["count"] == before + 1 and again.files[0].cache == "hit"
    assert outcomes(again)[0] == ("the floor supports", "failed")  # the edit took effect
    assert "`normal aligned up within up_tolerance`" in "\n".join(again.results[0].details)

    # the scene file changed: perception runs again
    scene_dir = scenes["root"] / "scenes" / "changed"
    shutil.copytree(f.parent.parent / "scenes" / "obstacle0", scene_dir)
    g = f.parent / "changed.yaml"
    g.write_text(EXPECT.format(scene="../scenes/changed"))
    run_tests(scenes["rules"], [g], cache_dir=cache)
    assert _cache.EXTRACTIONS["count"] == before + 1  # same bytes, same entry
    cloud = np.load(scene_dir / "cloud.npy")
    k = int(np.flatnonzero(np.isfinite(cloud[:, 0]))[0])
    cloud[k, :3] += 0.001  # one valid point moves by a millimetre
    np.save(scene_dir / "cloud.npy", cloud)
    changed = run_tests(scenes["rules"], [g], cache_dir=cache)
    assert _cache.EXTRACTIONS["count"] == before + 2 and changed.files[0].cache == "miss"


def test_extraction_options_are_part_of_the_key(scenes, tmp_path):
    f = scenes["files"][0]
    g = tmp_path / "seed.yaml"
    g.write_text(
        f.read_text().replace("expect:\n", "extract: {seed: 7}\nexpect:\n")
        .replace("../scenes/obstacle0", str(f.parent.parent / "scenes" / "obstacle0"))
    )  # fmt: skip
    from afford.expectations import load_expect_file, scene_key

    a, b = load_expect_file(f), load_expect_file(g)
    assert scene_key(a.scene, a.extract) != scene_key(b.scene, b.extract)
    assert a.scene.path.resolve() == b.scene.path.resolve()


def test_jobs_2_gives_the_serial_answer(scenes):
    serial = run_tests(scenes["rules"], scenes["files"], cache_dir=scenes["cache"])
    parallel = run_tests(scenes["rules"], scenes["files"], cache_dir=scenes["cache"], jobs=2)
    assert outcomes(parallel) == outcomes(serial)
    assert [f.path for f in parallel.files] == [str(p) for p in scenes["files"]]
    assert all(f.cache == "hit" for f in parallel.files)  # the workers read the same cache


def test_jobs_2_extracting_in_workers(scenes, tmp_path):
    run = run_tests(scenes["rules"], scenes["files"], cache_dir=tmp_path / "c", jobs=2)
    assert [f.cache for f in run.files] == ["miss", "miss"]
    assert len(list((tmp_path / "c").glob("*/*/result.json"))) == 2
    assert not list((tmp_path / "c").glob("*/.tmp-*"))


def test_a_missing_scene_is_skipped_not_failed(scenes, tmp_path, capsys):
    f = tmp_path / "absent.yaml"
    f.write_text(EXPECT.format(scene="../no/such/scene"))
    code = main(["test", str(scenes["rules"]), str(f), str(scenes["files"][0]),
                 "--cache", str(scenes["cache"]), "-q"])  # fmt: skip
    out = capsys.readouterr().out
    assert code == 0
    assert f"SKIPPED {f}: scene not found" in out
    assert "SKIPPED: 1 of 2 expectation file(s) not run" in out.splitlines()[-1]


def test_cli_exit_status_and_reports(scenes, tmp_path, capsys):
    f = scenes["files"][0]
    junit, js = tmp_path / "r.xml", tmp_path / "r.json"
    argv = ["test", str(scenes["rules"]), str(f), "--cache", str(scenes["cache"]), "-q"]
    assert main([*argv, "--junit", str(junit), "--json", str(js)]) == 0
    assert "OK: 2 passed" in capsys.readouterr().out
    doc = json.loads(js.read_text())
    assert doc["schema"] == "afford.test/1" and doc["summary"]["passed"] == 2
    assert doc["metrics"]["Support"] == {"tp": 1, "fn": 0, "fp": 0, "tn": 0, "precision": 1.0,
                                         "recall": 1.0}  # fmt: skip
    suite = ET.parse(junit).getroot().find("testsuite")
    assert suite.get("tests") == "2" and suite.get("failures") == "0"

    argv[1] = str(scenes["edited"])
    assert main([*argv, "--junit", str(junit)]) == 1
    out = capsys.readouterr().out
    assert f"FAIL  {f}:4: the floor supports" in out
    assert "[missing] must Support" in out and "margin -" in out
    assert "Support" in out.split("precision")[1] and out.splitlines()[-1].startswith("FAILED")
    case = ET.parse(junit).getroot().find("testsuite/testcase/failure")
    assert case is not None and case.get("type") == "missing"


def test_cli_bad_input_is_exit_2_with_file_line(scenes, tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text(EXPECT.format(scene="x").replace("must_not: [Push, Lift]", "mustnot: [Push]"))
    assert main(["test", str(scenes["rules"]), str(bad), "--cache", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert err == (f"afford: error: {bad}:10: expect[1].mustnot: unknown key; did you mean "
                   "`must_not`? (keys: name, select, count, must, may, must_not, match, "
                   "min_confidence, xfail)")  # fmt: skip
    assert main(["test", str(tmp_path / "none.aff"), str(scenes["files"][0])]) == 2
    assert main(["test", str(scenes["rules"])]) == 2
    assert "expected RULES EXPECT..." in capsys.readouterr().err
    assert main(["test", str(scenes["rules"]), str(scenes["files"][0]), "--jobs", "0"]) == 2


def test_diff_lists_what_appears_disappears_and_outcomes(scenes, capsys):
    d = diff_rules(
        scenes["rules"], scenes["edited"], scenes["files"][:1], cache_dir=scenes["cache"]
    )
    (scene,) = d.scenes
    gone = [h for h in scene["hypotheses"] if h["change"] == "disappears"]
    assert gone and all(h["affordance"] == "Support" for h in gone)
    assert all("fails `normal aligned up within up_tolerance`" in h["why"] for h in gone)
    want = {"file": str(scenes["files"][0]), "line": 4, "name": "the floor supports"}
    assert scene["outcomes"] == [{**want, "old": "passed", "new": "failed"}]
    text = d.to_text()
    assert "  - Support on plane #" in text and "'the floor supports': passed -> failed" in text
    argv = ["test", "--diff", str(scenes["rules"]), str(scenes["edited"]), str(scenes["files"][0]),
            "--cache", str(scenes["cache"]), "-q"]  # fmt: skip
    assert main(argv) == 1
    argv[3] = argv[2]
    assert main(argv) == 0
    assert "no change" in capsys.readouterr().out


def test_diff_reports_appearing_and_changed_hypotheses(scenes, tmp_path):
    old = scenes["rules"].parent / "table1.aff"  # the table as printed, and a variant of it
    new = old.parent / "changed.aff"
    text = old.read_text()
    changed_text = text.replace("confidence prior = 0.5,", "confidence prior = 0.6,").replace(
        "const up_tolerance = 15 deg", "const up_tolerance = 91 deg"
    )
    assert changed_text.count("0.6,") == text.count("0.6,") + 1 and "91 deg" in changed_text
    new.write_text(changed_text)
    d = diff_rules(old, new, scenes["files"][:1], cache_dir=scenes["cache"])
    kinds = {h["change"] for h in d.scenes[0]["hypotheses"]}
    assert kinds == {"appears", "changes"}
    changed = [h for h in d.scenes[0]["hypotheses"] if h["change"] == "changes"]
    assert all("confidence 0.5 -> 0.6" in h["what"] for h in changed)
    assert "~ Support on plane #" in d.to_text() and "+ Support on plane #" in d.to_text()


def test_text_report_lists_every_file(scenes):
    run = run_tests(scenes["rules"], scenes["files"], cache_dir=scenes["cache"])
    text = to_text(run, verbose=True)
    for f in scenes["files"]:
        assert str(f) in text
    assert "ok    " in text


def test_ray_local_instance(scenes, capsys):
    ray = pytest.importorskip("ray", reason="ray is not installed (pip install 'afford[ray]')")
    run_tests(scenes["rules"], scenes["files"], cache_dir=scenes["cache"])  # warm the cache
    info = ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        address = info.address_info["gcs_address"]
        via_ray = run_tests(scenes["rules"], scenes["files"], cache_dir=scenes["cache"],
                            ray_address=address)  # fmt: skip
        serial = run_tests(scenes["rules"], scenes["files"], cache_dir=scenes["cache"])
        assert outcomes(via_ray) == outcomes(serial)
        assert [f.cache for f in via_ray.files] == ["hit", "hit"]
        # the command line connects to the running instance as a second driver
        files = [str(f) for f in scenes["files"]]
        cmd = [sys.executable, "-m", "afford", "test", str(scenes["rules"]), *files]
        cmd += ["--cache", str(scenes["cache"]), "--ray", address, "-q"]
        done = subprocess.run(cmd, capture_output=True, text=True, timeout=300, check=False)
        assert done.returncode == 0, done.stderr
        assert "OK: 4 passed; 2 scene(s) from the cache" in done.stdout
    finally:
        ray.shutdown()


@pytest.mark.parametrize("jobs", [1, 2])
def test_a_scene_that_does_not_load_is_bad_input(scenes, tmp_path, capsys, jobs):
    files = []
    for k in range(2):  # two scenes, so that --jobs 2 runs them in two workers
        bad = tmp_path / f"two_points{k}.npy"
        np.save(bad, np.full((2, 2), float(k)))
        f = tmp_path / f"e{k}.yaml"
        f.write_text(EXPECT.format(scene=bad.name))
        files.append(str(f))
    argv = ["test", str(scenes["rules"]), *files, "--cache", str(tmp_path / "c"), "-q"]
    assert main([*argv, "--jobs", str(jobs)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"afford: error: {tmp_path}/two_points")
