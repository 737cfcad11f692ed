"""CI runs `afford test` on the shipped expectation files (examples/expectations/).

The generated scenes always run; the recorded ones need ../shared/scenes and skip without it.
Extraction dominates (about 15 s of CPU per generated scene at 3 views, 5-15 s per recorded
frame); both tests share one cache, so the second costs only its own scenes.
"""

from __future__ import annotations

import json

import pytest
from afford.cli import main
from expect_helpers import REPO

SHIPPED = REPO / "examples" / "expectations"
GENERATED = sorted(SHIPPED.glob("generated_*.yaml"))
RECORDED = sorted(set(SHIPPED.glob("*.yaml")) - set(GENERATED))


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("shipped-cache")


def run_cli(files, cache, tmp_path, capsys):
    out = tmp_path / "report.json"
    argv = ["test", str(REPO / "rules" / "whole_body.aff"), *map(str, files), "--cache", str(cache),
            "--jobs", "2", "--json", str(out), "-q"]  # fmt: skip
    code = main(argv)
    text = capsys.readouterr().out
    return code, text, json.loads(out.read_text())


def test_there_are_shipped_files():
    assert len(GENERATED) == 4 and len(RECORDED) >= 5


@pytest.mark.slow
def test_shipped_generated_scenes_pass(cache, tmp_path, capsys):
    code, text, doc = run_cli(GENERATED, cache, tmp_path, capsys)
    assert code == 0, text
    assert doc["summary"]["failed"] == 0 and doc["summary"]["xpassed"] == 0
    assert doc["summary"]["skipped_files"] == 0 and doc["summary"]["passed"] >= 25


@pytest.mark.slow
@pytest.mark.scenes
def test_shipped_recorded_scenes_pass(scenes_dir, cache, tmp_path, capsys):
    for f in RECORDED:
        text = f.read_text()
        assert "../../../shared/scenes/" in text  # by path: the data stays out of the repo
        scene = text.split("scene: ../../../shared/scenes/")[1].split()[0]
        if not (scenes_dir / scene).is_dir():
            pytest.skip(f"scene {scene} not found in {scenes_dir}")
    code, text, doc = run_cli(RECORDED, cache, tmp_path, capsys)
    assert code == 0, text
    assert doc["summary"]["failed"] == 0 and doc["summary"]["xpassed"] == 0
    assert doc["summary"]["skipped_files"] == 0
