"""Running expectation files: load and check everything first, then one work item per scene.

Bad input (a rule file that does not check, an expectation file with a typo, a class the rules
do not define) is raised before any extraction. Files sharing a scene and extraction options
share one work item, so a scene is extracted once. Work items run in this process
(``jobs=1``), in ``jobs`` local processes (spawned, so that no OpenMP state is forked), or on a
Ray cluster (``ray_address``; the optional extra ``afford[ray]``).
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ._cache import SceneMissing, file_key, get_scene
from ._check import Result, SceneFacts, check_file, class_names_ok
from ._errors import SceneError, UsageError
from ._schema import ExpectFile, load_expect_file

__all__ = ["FileReport", "TestRun", "load_all", "map_work", "run_tests"]


@dataclass(frozen=True)
class FileReport:
    """One expectation file: ``status`` ``ran`` or ``skipped`` (scene absent), its results."""

    path: str
    scene: str
    status: str
    reason: str = ""
    cache: str | None = None  # "hit" or "miss"
    extract_s: float = 0.0
    check_s: float = 0.0
    results: tuple[Result, ...] = ()

    def to_json(self) -> dict[str, Any]:
        return {
            "path": self.path,
            "scene": self.scene,
            "status": self.status,
            "reason": self.reason,
            "cache": self.cache,
            "extract_s": round(self.extract_s, 4),
            "check_s": round(self.check_s, 4),
            "results": [r.to_json() for r in self.results],
        }


@dataclass(frozen=True)
class TestRun:
    """Everything one ``afford test`` run found."""

    __test__ = False  # not a pytest class

    rules: str
    files: tuple[FileReport, ...]
    wall_s: float = 0.0
    counts: dict[str, int] = field(default_factory=dict)

    @property
    def results(self) -> list[Result]:
        return [r for f in self.files for r in f.results]

    @property
    def failed(self) -> bool:
        return any(r.bad for r in self.results)

    @property
    def skipped(self) -> list[FileReport]:
        return [f for f in self.files if f.status == "skipped"]


_RULESETS: dict[tuple[str, int, int], Any] = {}


def ruleset_for(path: str | os.PathLike[str]) -> Any:
    """The rule set at ``path``, loaded once per process while the file is unchanged."""
    from afford.engine import load_rules

    p = Path(path)
    st = p.stat()
    key = (str(p.resolve()), st.st_mtime_ns, st.st_size)
    if key not in _RULESETS:
        if len(_RULESETS) >= 4:  # old and new of a diff, and a reload after an edit
            _RULESETS.pop(next(iter(_RULESETS)))
        _RULESETS[key] = load_rules(p)
    return _RULESETS[key]


def load_all(rules: str | os.PathLike[str], paths: Sequence[str | os.PathLike[str]]):
    """Load the rules and every expectation file; raise on the first bad one."""
    from afford.engine import load_rules

    if not paths:
        raise UsageError("no expectation files given")
    ruleset = load_rules(rules)  # RuleError: one line with file:line
    files = [load_expect_file(p) for p in paths]
    for ef in files:
        class_names_ok(ef, ruleset)
    return ruleset, files


def scene_facts(ruleset: Any, scene: Any) -> SceneFacts:
    from afford.engine import evaluate

    hyps = evaluate(ruleset, scene.primitives, up=scene.up)
    return SceneFacts(scene.primitives, scene.up, hyps, ruleset, inliers=scene.inliers)


def check_group(rules: str, key: str, files: list[ExpectFile], cache_dir: str | None):
    """Work item: extract (or read from the cache) one scene, check the files that use it."""
    ruleset = ruleset_for(rules)
    ef0 = files[0]
    scene = get_scene(
        ef0.scene, ef0.extract, None if cache_dir is None else Path(cache_dir), key=key
    )
    out = []
    for ef in files:
        t0 = time.perf_counter()
        results = check_file(ef, lambda: scene_facts(ruleset, scene))
        out.append(
            FileReport(
                str(ef.path),
                ef.scene.text,
                "ran",
                cache="hit" if scene.hit else "miss",
                extract_s=0.0 if scene.hit else scene.extract_s,
                check_s=time.perf_counter() - t0,
                results=tuple(results),
            )
        )
    return out


def group_files(files: Iterable[ExpectFile]):
    """``(groups: {key: [files]}, skipped: [FileReport])``."""
    groups: dict[str, list[ExpectFile]] = {}
    skipped = []
    for ef in files:
        try:
            key = file_key(ef)
        except SceneMissing as exc:
            skipped.append(FileReport(str(ef.path), ef.scene.text, "skipped", reason=str(exc)))
            continue
        groups.setdefault(key, []).append(ef)
    return groups, skipped


def _guarded(fn: Callable[..., Any], *item: Any) -> tuple[str | None, Any]:
    """``(None, fn(*item))``, or ``(message, None)`` for bad input found in a worker (a scene
    that does not load): afford's errors do not all survive pickling back to the parent."""
    from afford.errors import AffordError

    try:
        return None, fn(*item)
    except AffordError as exc:
        return str(exc), None


def _ray_map(fn: Callable[..., Any], items: list[tuple], address: str):
    try:
        import ray
    except ImportError:
        raise UsageError("--ray needs Ray, an optional extra: pip install 'afford[ray]'") from None
    if not ray.is_initialized():
        ray.init(address=address, log_to_driver=False)
    remote = ray.remote(_guarded)
    pending = {remote.remote(fn, *item): k for k, item in enumerate(items)}
    while pending:
        done, _ = ray.wait(list(pending), num_returns=1)
        for ref in done:
            yield pending.pop(ref), ray.get(ref)


def map_work(
    fn: Callable[..., Any],
    items: list[tuple],
    *,
    jobs: int = 1,
    ray_address: str | None = None,
) -> Iterable[tuple[int, Any]]:
    """``(index, fn(*item))`` for every item, in completion order; bad input found while
    running an item (a scene that does not load) raises :class:`SceneError`."""
    for k, (error, value) in _map_guarded(fn, items, jobs=jobs, ray_address=ray_address):
        if error is not None:
            raise SceneError(error)
        yield k, value


def _map_guarded(fn, items, *, jobs, ray_address):
    if ray_address is not None:
        yield from _ray_map(fn, items, ray_address)
        return
    if jobs <= 1 or len(items) <= 1:
        for k, item in enumerate(items):
            yield k, _guarded(fn, *item)
        return
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed

    ctx = multiprocessing.get_context("spawn")  # no forked OpenMP / open3d state
    with ProcessPoolExecutor(max_workers=min(jobs, len(items)), mp_context=ctx) as pool:
        futures = {pool.submit(_guarded, fn, *item): k for k, item in enumerate(items)}
        for fut in as_completed(futures):
            yield futures[fut], fut.result()


def run_tests(
    rules: str | os.PathLike[str],
    paths: Sequence[str | os.PathLike[str]],
    *,
    jobs: int = 1,
    cache_dir: str | os.PathLike[str] | None = None,
    ray_address: str | None = None,
    progress: Callable[[str, float], None] | None = None,
) -> TestRun:
    """Check every expectation file against ``rules``; see ``docs/testing-rules.md``.

    Raises
    ------
    ExpectationError, RuleError, UsageError
        Bad input, before any extraction.
    """
    t0 = time.perf_counter()
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise UsageError(f"--jobs: expected a whole number >= 1, got {jobs!r}")
    _, files = load_all(rules, paths)
    groups, skipped = group_files(files)
    cache = None if cache_dir is None else os.fspath(cache_dir)
    items = [(os.fspath(rules), key, efs, cache) for key, efs in groups.items()]
    report = progress or (lambda stage, done: None)
    reports: list[FileReport] = list(skipped)
    report("scenes", 0.0)
    for n, (_, out) in enumerate(map_work(check_group, items, jobs=jobs, ray_address=ray_address)):
        reports += out
        report("scenes", (n + 1) / max(len(items), 1))
    order = {str(ef.path): k for k, ef in enumerate(files)}
    reports.sort(key=lambda r: order[r.path])
    return TestRun(os.fspath(rules), tuple(reports), time.perf_counter() - t0)
