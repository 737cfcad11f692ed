"""Fuzz every reader: mutants of real and generated seed files load, or raise afford's error.

One hypothesis test per target (``fuzzlib.TARGETS``: PLY, PCD, XYZ/TXT, NPY, raw .bin,
manifests, RGB-D frames, camera models, poses, TUM trajectories, rule files, and through the
commands that read them force series, extract / state / OAC JSON, expectation files and
reachability maps: ``fuzz_cli_inputs``), with a fixed seed
(``derandomize``), a bounded number of examples and a deadline per example, so CI stays fast
and reproducible. Each mutant must load or raise `afford.errors.AffordError` naming the file in
one line, and must not emit any warning (warnings are errors inside `fuzzlib.run_mutant`).
``bench/fuzz.py`` runs the same targets with many more examples.
"""

from __future__ import annotations

from datetime import timedelta

import pytest
from fuzzlib import MUTATIONS, TARGETS, apply_mutations, prepare, run_mutant, seeds_of
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

EXAMPLES = 40  # per target; 28 targets stay under the minute of CI time the issue allows

SETTINGS = settings(
    max_examples=EXAMPLES,
    derandomize=True,  # the same mutants on every run
    database=None,
    deadline=timedelta(seconds=5),  # a hang or a pathological slowdown fails the example
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)


@pytest.fixture(scope="module")
def root(tmp_path_factory):
    return tmp_path_factory.mktemp("fuzz")


@pytest.mark.parametrize("key", sorted(TARGETS))
def test_seeds_load(key, root):
    """The seeds themselves are valid (else mutants of them test little); warms the imports."""
    path = prepare(key, root)
    for data in seeds_of(key):
        assert run_mutant(key, path, data) is None


@pytest.mark.parametrize("key", sorted(TARGETS))
def test_mutants_load_or_raise_afford_error(key, root):
    path = prepare(key, root)
    seeds = seeds_of(key)
    # hypothesis' first example, outside the deadline: a reader's error path may import or
    # compile something once (the rule parser's diagnostics took 7 s under load, then 4 ms)
    run_mutant(key, path, apply_mutations(seeds[0], [("flip", 0, 1)]))

    @SETTINGS
    @given(st.integers(0, len(seeds) - 1), MUTATIONS)
    def check(i, ops):
        run_mutant(key, path, apply_mutations(seeds[i], ops))

    check()


def test_mutations_change_the_data():
    """The mutators are not no-ops (a fuzz test of unchanged seeds could not fail)."""
    seed = b"VERSION 0.7\nFIELDS x y z\nPOINTS 3\nDATA ascii\n1 2 3\n"
    assert apply_mutations(seed, [("flip", 0, 1)]) == b"W" + seed[1:]
    assert apply_mutations(seed, [("cut", 5)]) == seed[:5]
    assert apply_mutations(seed, [("token", 2, 1, "99999999999")]).count(b"POINTS 99999999999")
    assert b"DATA ascii1 2 3" in apply_mutations(seed, [("glue", 3)])
    assert apply_mutations(seed, [("dropline", 1)]).count(b"FIELDS") == 0
