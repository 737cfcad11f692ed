"""Reports of a test run: readable text, per-affordance precision/recall, JUnit XML, JSON.

The JSON document is ``afford.test/1``::

    {"schema": "afford.test/1", "rules": "rules/table1.aff",
     "summary": {"passed", "failed", "xfailed", "xpassed", "files", "skipped_files", "wall_s"},
     "metrics": {"Support": {"tp", "fn", "fp", "tn", "precision", "recall"}, ...},
     "files": [{"path", "scene", "status", "reason", "cache", "extract_s", "check_s",
                "results": [{"name", "line", "outcome", "kind", "message", "details",
                             "primitives", "conditions", "xfail"}]}]}
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections import Counter
from typing import Any

from ._run import TestRun

TEST_SCHEMA = "afford.test/1"

__all__ = ["TEST_SCHEMA", "metrics", "summary", "to_json", "to_junit", "to_text"]


def metrics(run: TestRun) -> dict[str, dict[str, Any]]:
    """Per class named in ``must`` / ``must_not``: tp, fn (a must that failed), fp (a must_not
    that fired), tn, precision tp / (tp + fp) and recall tp / (tp + fn) (None when undefined)."""
    tally: dict[str, Counter] = {}
    for r in run.results:
        for name, what in r.tallies:
            tally.setdefault(name, Counter())[what] += 1
    out = {}
    for name in sorted(tally):
        c = tally[name]
        tp, fn, fp, tn = c["tp"], c["fn"], c["fp"], c["tn"]
        out[name] = {
            "tp": tp,
            "fn": fn,
            "fp": fp,
            "tn": tn,
            "precision": tp / (tp + fp) if tp + fp else None,
            "recall": tp / (tp + fn) if tp + fn else None,
        }
    return out


def summary(run: TestRun) -> dict[str, Any]:
    c = Counter(r.outcome for r in run.results)
    return {
        "passed": c["passed"],
        "failed": c["failed"],
        "xfailed": c["xfailed"],
        "xpassed": c["xpassed"],
        "files": len(run.files),
        "skipped_files": len(run.skipped),
        "cache_hits": sum(f.cache == "hit" for f in run.files),
        "cache_misses": sum(f.cache == "miss" for f in run.files),
        "wall_s": round(run.wall_s, 3),
    }


def _pct(v: float | None) -> str:
    return "  n/a" if v is None else f"{100 * v:4.0f}%"


def to_text(run: TestRun, *, verbose: bool = False) -> str:
    """The readable report: per file its outcomes, details of every failure, then metrics."""
    lines: list[str] = []
    for f in run.files:
        if f.status == "skipped":
            lines.append(f"SKIPPED {f.path}: {f.reason}")
            continue
        c = Counter(r.outcome for r in f.results)
        parts = [f"{c[k]} {k}" for k in ("passed", "failed", "xfailed", "xpassed") if c[k]]
        cache = "cached" if f.cache == "hit" else f"extracted in {f.extract_s:.1f} s"
        lines.append(f"{f.path} ({f.scene}, {cache}): {', '.join(parts)}")
        for r in f.results:
            if r.outcome == "passed" and not verbose:
                continue
            tag = {"passed": "ok", "failed": "FAIL", "xfailed": "xfail", "xpassed": "XPASS"}
            lines.append(f"  {tag[r.outcome]:<5} {f.path}:{r.line}: {r.name}")
            if r.outcome == "xfailed":
                lines.append(f"        expected to fail: {r.xfail}")
            kind = f"[{r.kind}] " if r.kind and r.outcome != "xpassed" else ""
            lines.append(f"        {kind}{r.message}")
            if r.outcome == "failed" or verbose:
                lines += [f"        {d}" for d in r.details]
    m = metrics(run)
    if m:
        lines.append("")
        lines.append(
            f"{'affordance':<16} {'tp':>4} {'fn':>4} {'fp':>4} {'tn':>4}  precision  recall"
        )
        for name, v in m.items():
            lines.append(
                f"{name:<16} {v['tp']:>4} {v['fn']:>4} {v['fp']:>4} {v['tn']:>4}  "
                f"{_pct(v['precision']):>9}  {_pct(v['recall']):>6}"
            )
    s = summary(run)
    lines.append("")
    words = [f"{s[k]} {k}" for k in ("passed", "failed", "xfailed", "xpassed") if s[k]]
    head = "FAILED" if run.failed else "OK"
    tail = f"; {s['cache_hits']} scene(s) from the cache, {s['cache_misses']} extracted"
    lines.append(f"{head}: {', '.join(words) or 'nothing checked'}{tail}; {run.wall_s:.1f} s")
    if run.skipped:
        lines.append(
            f"SKIPPED: {len(run.skipped)} of {len(run.files)} expectation file(s) not run "
            "(scene not found); their expectations were not checked"
        )
    return "\n".join(lines)


def to_json(run: TestRun) -> dict[str, Any]:
    return {
        "schema": TEST_SCHEMA,
        "rules": run.rules,
        "summary": summary(run),
        "metrics": metrics(run),
        "files": [f.to_json() for f in run.files],
    }


def to_junit(run: TestRun) -> bytes:
    """JUnit XML: a testsuite per expectation file, a testcase per expectation."""
    root = ET.Element("testsuites", name="afford test", time=f"{run.wall_s:.3f}")
    for f in run.files:
        c = Counter(r.outcome for r in f.results)
        suite = ET.SubElement(
            root,
            "testsuite",
            name=f.path,
            tests=str(max(len(f.results), 1 if f.status == "skipped" else 0)),
            failures=str(c["failed"] + c["xpassed"]),
            errors="0",
            skipped=str(c["xfailed"] + (1 if f.status == "skipped" else 0)),
            time=f"{f.extract_s + f.check_s:.3f}",
        )
        if f.status == "skipped":
            case = ET.SubElement(suite, "testcase", classname=f.path, name="(scene)")
            ET.SubElement(case, "skipped", message=f.reason)
            continue
        for r in f.results:
            case = ET.SubElement(
                suite, "testcase", classname=f.path, name=r.name, file=f.path, line=str(r.line)
            )
            if r.outcome == "xfailed":
                ET.SubElement(case, "skipped", message=f"xfail: {r.xfail}")
            elif r.bad:
                el = ET.SubElement(case, "failure", message=r.message, type=r.kind or r.outcome)
                el.text = "\n".join(r.details)
    ET.indent(root)
    return ET.tostring(root, encoding="utf-8", xml_declaration=True)
