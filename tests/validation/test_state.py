"""The state file: beliefs and evidence history, written atomically."""

from __future__ import annotations

import json
import os

import pytest
from afford.validation import (
    Belief,
    Evidence,
    ValidationInputError,
    ValidationState,
    load_state,
    save_state,
    update_confidence,
)


def _state():
    b = Belief("push-4", affordance="Push", primitive=4)
    b = update_confidence(b, Evidence("1b", "validated", "gave way at 40 N", value=40.0))
    return ValidationState().with_belief(b).with_oac("oac-push-4", {"successes": 1})


def test_round_trip(tmp_path):
    p = tmp_path / "state.json"
    assert load_state(p) == ValidationState()  # absent: empty
    save_state(_state(), p)
    back = load_state(p)
    assert back.hypotheses["push-4"] == _state().hypotheses["push-4"]
    assert back.oacs == {"oac-push-4": {"successes": 1}}
    doc = json.loads(p.read_text())
    assert doc["schema"] == "afford.validation-state/1"
    assert doc["hypotheses"]["push-4"]["history"][0]["evidence"]["reason"] == "gave way at 40 N"


def test_a_crash_while_writing_leaves_the_old_file(tmp_path, monkeypatch):
    p = tmp_path / "state.json"
    save_state(ValidationState(), p)
    before = p.read_bytes()

    def crash(src, dst):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "replace", crash)
    with pytest.raises(OSError):
        save_state(_state(), p)
    assert p.read_bytes() == before
    assert [q.name for q in tmp_path.iterdir()] == ["state.json"]  # temp file removed


def test_bad_state_files_name_file_and_place(tmp_path):
    p = tmp_path / "state.json"
    p.write_text('{"schema": "afford.validation-state/1",\n "hypotheses": {]}')
    with pytest.raises(ValidationInputError, match=r"state.json:2:17: invalid JSON"):
        load_state(p)
    p.write_text('{"schema": "something/2"}')
    with pytest.raises(ValidationInputError, match="field 'schema'"):
        load_state(p)
    doc = _state().to_json()
    doc["hypotheses"]["push-4"]["history"][0]["evidence"]["decision"] = "maybe"
    p.write_text(json.dumps(doc))
    with pytest.raises(ValidationInputError, match=r"hypotheses.push-4.history\[0\].evidence"):
        load_state(p)
