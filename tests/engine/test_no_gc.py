"""`no_gc`: the collector is paused during a load and restored after, whatever happens."""

from __future__ import annotations

import gc
import weakref

import pytest
from afford.engine import RuleError, load_rules_text
from afford.engine._parser import no_gc


class _Node:
    def __init__(self) -> None:
        self.me = self  # a reference cycle: only the cyclic collector frees it


def _rules(n: int) -> str:
    head = 'class Affordance\nclass M is Affordance { validated_by = "1b" }\n'
    body = "".join(
        f"affordance A{i} is M {{\n  plane: area >= {i + 1} cm^2 and normal aligned up within 5 deg"
        "\n  validate 1b: push, resistance <= 10 N\n}\n"
        for i in range(n)
    )
    return head + body


def test_collector_is_restored_and_still_collects_after_a_large_load():
    assert gc.isenabled()
    ruleset = load_rules_text(_rules(400), "big.aff")
    assert len(ruleset.affordances) == 400
    assert gc.isenabled() and gc.get_freeze_count() == 0
    node = _Node()
    ref = weakref.ref(node)
    del node
    gc.collect()
    assert ref() is None


def test_a_load_leaves_no_cyclic_garbage():
    """Everything a load builds is freed by reference counting once dropped (no tree waits for
    the cyclic collector: the include walk used to be a closure referring to itself)."""
    from afford.engine._check import _PARSED

    gc.collect()
    gc.disable()  # no automatic collection may tidy up behind the test's back
    try:
        ruleset = load_rules_text(_rules(50), "fifty.aff")
        _PARSED.clear()
        del ruleset
        assert gc.collect() == 0
    finally:
        gc.enable()


def test_a_large_load_goes_to_the_oldest_generation_and_nothing_else_does():
    from afford.engine._check import _PARSED

    _PARSED.clear()  # a cold load (an earlier test parsed this text)
    node = _Node()  # the program's garbage from before the load: collected, not promoted
    ref = weakref.ref(node)
    del node
    ruleset = load_rules_text(_rules(400), "big.aff")  # promotion is the default
    assert ref() is None  # found by the young collection run before the load
    assert any(o is ruleset for o in gc.get_objects(generation=2))
    small = load_rules_text(_rules(2), "small.aff")  # below the threshold: left to the collector
    assert not any(o is small for o in gc.get_objects(generation=2))


def test_promotion_can_be_turned_off():
    from afford.engine._check import _PARSED
    from afford.engine._parser import _set_gc_promotion

    _PARSED.clear()
    _set_gc_promotion(False)
    try:
        ruleset = load_rules_text(_rules(400), "big.aff")
        assert not any(o is ruleset for o in gc.get_objects(generation=2))
        assert gc.get_freeze_count() == 0
    finally:
        _set_gc_promotion(True)


def test_collector_is_restored_after_an_error():
    with pytest.raises(RuleError):
        load_rules_text("const x = (", "bad.aff")
    assert gc.isenabled()


def test_nested_and_disabled_states_are_kept():
    gc.disable()
    try:
        with no_gc():
            assert not gc.isenabled()
        assert not gc.isenabled()  # it was off before: stays off
    finally:
        gc.enable()
    with no_gc():
        with no_gc():
            pass
        assert not gc.isenabled()  # the inner one does not re-enable it
    assert gc.isenabled()


def test_objects_the_program_froze_stay_frozen():
    gc.freeze()
    try:
        frozen = gc.get_freeze_count()
        assert frozen > 0
        load_rules_text(_rules(400), "big.aff")
        # a load must not release them (`gc.unfreeze`); a few may be freed meanwhile
        assert gc.get_freeze_count() > frozen - 1000
    finally:
        gc.unfreeze()
