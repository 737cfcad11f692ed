"""``afford test --diff OLD NEW EXPECT...``: what a rule change does to the recorded scenes.

Both rule sets are evaluated on the same cached extraction of every scene the expectation files
name, so primitive ids are the same on both sides. A hypothesis is identified by (primitive,
affordance); it *appears*, *disappears*, or *changes* (confidence, or its validation plan:
strategy, action, direction, measure, threshold; the rule's file:line is not compared, so a
moved line is no change). The expectations whose outcome differs are listed too.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ._cache import get_scene
from ._check import check_file
from ._run import group_files, load_all, map_work, ruleset_for, scene_facts
from ._schema import ExpectFile
from ._select import describe

DIFF_SCHEMA = "afford.testdiff/1"

__all__ = ["DIFF_SCHEMA", "DiffRun", "diff_rules"]

_PLAN_KEYS = ("strategy", "action", "along", "direction", "measure", "op", "threshold", "unit")


@dataclass(frozen=True)
class DiffRun:
    """Per scene, the hypothesis changes and the expectation outcome changes."""

    old: str
    new: str
    scenes: tuple[dict[str, Any], ...]
    skipped: tuple[dict[str, str], ...]
    wall_s: float

    @property
    def changed(self) -> bool:
        return any(s["hypotheses"] or s["outcomes"] for s in self.scenes)

    def to_json(self) -> dict[str, Any]:
        return {
            "schema": DIFF_SCHEMA,
            "old": self.old,
            "new": self.new,
            "scenes": list(self.scenes),
            "skipped": list(self.skipped),
        }

    def to_text(self) -> str:
        lines = [f"--- {self.old}", f"+++ {self.new}"]
        n_h = n_o = 0
        for s in self.scenes:
            if not (s["hypotheses"] or s["outcomes"]):
                lines.append(f"{s['scene']}: no change")
                continue
            lines.append(f"{s['scene']} ({', '.join(s['files'])}):")
            for h in s["hypotheses"]:
                n_h += 1
                sign = {"appears": "+", "disappears": "-", "changes": "~"}[h["change"]]
                text = f"  {sign} {h['affordance']} on {h['describe']}"
                if h["change"] == "changes":
                    text += ": " + "; ".join(h["what"])
                elif h.get("why"):
                    text += f": {h['why']}"
                lines.append(text)
            for o in s["outcomes"]:
                n_o += 1
                lines.append(
                    f"  expectation {o['file']}:{o['line']} {o['name']!r}: {o['old']} -> {o['new']}"
                )
        for sk in self.skipped:
            lines.append(f"SKIPPED {sk['path']}: {sk['reason']}")
        lines.append(
            f"{n_h} hypothesis change(s), {n_o} expectation outcome change(s) in "
            f"{len(self.scenes)} scene(s)"
        )
        return "\n".join(lines)


def _plan(h: Any) -> dict[str, Any]:
    v = h.validation
    return {k: v.get(k) for k in _PLAN_KEYS}


def _failing(explanations: list[Any], affordance: str) -> str:
    for e in explanations:
        if e.affordance == affordance:
            bad = [c for c in e.failing if c.get("margin") is not None]
            if bad:
                c = bad[0]
                unit = f" {c['unit']}" if c.get("unit") else ""
                return f"fails `{c['condition']}` by {-c['margin']:.4g}{unit}"
            return e.note or ""
    return ""


def diff_group(old: str, new: str, key: str, files: list[ExpectFile], cache_dir: str | None):
    """Work item: one scene under both rule sets."""
    scene = get_scene(
        files[0].scene, files[0].extract, None if cache_dir is None else Path(cache_dir), key=key
    )
    facts = {
        side: scene_facts(ruleset_for(path), scene) for side, path in (("old", old), ("new", new))
    }
    hyps = {
        side: {(int(h.primitive), h.affordance): h for h in f.hypotheses}
        for side, f in facts.items()
    }
    by_id = {p.id: p for p in scene.primitives}
    changes = []
    for k in sorted(set(hyps["old"]) | set(hyps["new"])):
        a, b = hyps["old"].get(k), hyps["new"].get(k)
        item = {"primitive": k[0], "affordance": k[1], "describe": describe(by_id[k[0]])}
        if a is None or b is None:
            side = "new" if b is None else "old"  # explain why it does not fire on that side
            item["change"] = "appears" if a is None else "disappears"
            item["why"] = _failing(facts[side].explain(k[0]), k[1])
            changes.append(item)
            continue
        what = []
        if a.confidence != b.confidence:
            what.append(f"confidence {a.confidence:g} -> {b.confidence:g}")
        pa, pb = _plan(a), _plan(b)
        what += [f"{key} {pa[key]} -> {pb[key]}" for key in _PLAN_KEYS if pa[key] != pb[key]]
        if what:
            changes.append({**item, "change": "changes", "what": what})
    outcomes = []
    for ef in files:
        olds = check_file(ef, lambda: facts["old"])
        news = check_file(ef, lambda: facts["new"])
        for ro, rn in zip(olds, news, strict=True):
            if ro.outcome != rn.outcome:
                outcomes.append(
                    {
                        "file": str(ef.path),
                        "line": ro.line,
                        "name": ro.name,
                        "old": ro.outcome,
                        "new": rn.outcome,
                    }
                )
    return {
        "scene": files[0].scene.text,
        "files": [str(ef.path) for ef in files],
        "cache": "hit" if scene.hit else "miss",
        "hypotheses": changes,
        "outcomes": outcomes,
    }


def diff_rules(
    old: str | os.PathLike[str],
    new: str | os.PathLike[str],
    paths: Sequence[str | os.PathLike[str]],
    *,
    jobs: int = 1,
    cache_dir: str | os.PathLike[str] | None = None,
    ray_address: str | None = None,
    progress: Callable[[str, float], None] | None = None,
) -> DiffRun:
    """Every hypothesis that appears, disappears or changes from ``old`` to ``new`` rules."""
    t0 = time.perf_counter()
    _, files = load_all(old, paths)
    _, files_new = load_all(new, paths)  # the expectations must make sense for both rule sets
    del files_new
    groups, skipped = group_files(files)
    cache = None if cache_dir is None else os.fspath(cache_dir)
    items = [(os.fspath(old), os.fspath(new), key, efs, cache) for key, efs in groups.items()]
    report = progress or (lambda stage, done: None)
    out: list[Any] = [None] * len(items)
    for n, (k, res) in enumerate(map_work(diff_group, items, jobs=jobs, ray_address=ray_address)):
        out[k] = res
        report("scenes", (n + 1) / max(len(items), 1))
    skips = tuple({"path": f.path, "reason": f.reason} for f in skipped)
    return DiffRun(os.fspath(old), os.fspath(new), tuple(out), skips, time.perf_counter() - t0)
