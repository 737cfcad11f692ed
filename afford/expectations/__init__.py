"""afford.expectations: testing rule sets against recorded scenes (``afford test``).

An ``afford.expect/1`` file names a scene and states what a person expects there, selecting
primitives by geometry (``docs/testing-rules.md``). :func:`run_tests` extracts every scene once
(cached by scene content and extraction options, so a rule edit re-runs only rule evaluation),
checks every expectation and returns a :class:`TestRun`; :func:`diff_rules` lists what changes
between two rule sets.
"""

from __future__ import annotations

from ._cache import CachedScene, SceneMissing, default_cache_dir, get_scene, scene_key
from ._check import Result
from ._diff import DIFF_SCHEMA, DiffRun, diff_rules
from ._errors import ExpectationError, UsageError
from ._report import TEST_SCHEMA, metrics, to_json, to_junit, to_text
from ._run import FileReport, TestRun, run_tests
from ._schema import SCHEMA, ExpectFile, load_expect_file, parse_expect_text

__all__ = [
    "DIFF_SCHEMA",
    "SCHEMA",
    "TEST_SCHEMA",
    "CachedScene",
    "DiffRun",
    "ExpectFile",
    "ExpectationError",
    "FileReport",
    "Result",
    "SceneMissing",
    "TestRun",
    "UsageError",
    "default_cache_dir",
    "diff_rules",
    "get_scene",
    "load_expect_file",
    "metrics",
    "parse_expect_text",
    "run_tests",
    "scene_key",
    "to_json",
    "to_junit",
    "to_text",
]
