"""``afford test RULES EXPECT...``: check a rule set against recorded scenes with expectations.

Exit status: 0 when every expectation passes (files whose scene is absent are skipped and the
last line says so), 1 when one fails (or an ``xfail`` passes), 2 on bad input. With ``--diff OLD
NEW EXPECT...``: 0 when the two rule sets give the same hypotheses and outcomes, 1 when they
differ. See ``docs/testing-rules.md``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from afford.cli._args import check_output, positive_int
from afford.cli._common import HelpFormatter, add_quiet
from afford.errors import AffordError
from afford.progress import Progress

__all__ = ["register", "run"]


class _Usage(AffordError):
    """A misuse of ``afford test`` itself."""


def register(subparsers: Any) -> None:
    """Add ``afford test``."""
    p = subparsers.add_parser(
        "test",
        help="check a rule set against recorded scenes with expectations (afford.expect/1)",
        description=(
            "Extract every scene the expectation files name (cached by scene content and "
            "extraction options, so a rule edit re-runs only the rules), check every "
            "expectation and print which failed, the primitive it matched and the failing "
            "condition, then precision and recall per affordance. With --diff OLD NEW "
            "EXPECT..., list every hypothesis that appears, disappears or changes between two "
            "rule sets. Exit status 0: all pass; 1: a failure (--diff: a difference); 2: bad "
            "input."
        ),
        formatter_class=HelpFormatter,
        usage=(
            "afford test RULES EXPECT... [--jobs N] [--junit OUT.xml] [--json OUT] "
            "[--cache DIR] [--ray ADDRESS]\n       afford test --diff OLD NEW EXPECT... "
            "[options]"
        ),
    )
    p.add_argument(
        "paths",
        nargs="+",
        metavar="PATH",
        help="the rule file (--diff: the old and the new one), then expectation files",
    )
    p.add_argument(
        "--diff",
        action="store_true",
        help="compare two rule sets: afford test --diff OLD NEW EXPECT...",
    )
    p.add_argument(
        "--jobs", "-j", type=positive_int, default=1, metavar="N", help="local worker processes"
    )
    p.add_argument("--junit", metavar="OUT.xml", default=None, help="write a JUnit XML report")
    p.add_argument(
        "--json", metavar="OUT", default=None, help="write the afford.test/1 JSON ('-': stdout)"
    )
    p.add_argument(
        "--cache",
        metavar="DIR",
        default=None,
        help="extraction cache (default $XDG_CACHE_HOME/afford/scenes or ~/.cache/afford/scenes)",
    )
    p.add_argument("--no-cache", action="store_true", help="extract every scene, store nothing")
    p.add_argument(
        "--ray",
        metavar="ADDRESS",
        default=None,
        help="run the scenes on a Ray cluster ('auto' or host:port; extra afford[ray])",
    )
    p.add_argument(
        "-v", "--verbose", action="store_true", help="also list passing expectations and details"
    )
    add_quiet(p)
    p.set_defaults(func=run)


def _cache_dir(args: argparse.Namespace) -> Path | None:
    from afford.expectations import default_cache_dir

    if args.no_cache:
        if args.cache is not None:
            raise _Usage("--cache and --no-cache exclude each other")
        return None
    cache = Path(args.cache) if args.cache is not None else default_cache_dir()
    if cache.exists() and not cache.is_dir():
        raise _Usage(f"--cache {cache}: not a folder")
    return cache


def _write_json(target: str, doc: dict[str, Any]) -> None:
    text = json.dumps(doc, indent=2, allow_nan=False) + "\n"
    if target == "-":
        sys.stdout.write(text)
    else:
        Path(target).write_text(text, encoding="utf-8")


def run(args: argparse.Namespace) -> int:
    """``afford test``."""
    from afford import expectations as ex

    json_out = check_output("--json", args.json)
    junit_out = check_output("--junit", args.junit)
    need = 3 if args.diff else 2
    if len(args.paths) < need:
        usage = "--diff OLD NEW EXPECT..." if args.diff else "RULES EXPECT..."
        raise _Usage(f"test: expected {usage}, got {len(args.paths)} path(s)")
    if args.diff and junit_out is not None:
        raise _Usage("--junit reports expectations; it does not apply to --diff")
    cache = _cache_dir(args)
    to_stdout = args.json == "-"
    out = sys.stderr if to_stdout else sys.stdout
    progress = Progress(enabled=not args.quiet, label="afford test")
    kw = {"jobs": args.jobs, "cache_dir": cache, "ray_address": args.ray, "progress": progress}
    try:
        if args.diff:
            old, new, *expect = args.paths
            diff = ex.diff_rules(old, new, expect, **kw)
        else:
            rules, *expect = args.paths
            result = ex.run_tests(rules, expect, **kw)
    finally:
        progress.close()
    if args.diff:
        print(diff.to_text(), file=out)
        if json_out is not None or to_stdout:
            _write_json(args.json, diff.to_json())
        return 1 if diff.changed else 0
    print(ex.to_text(result, verbose=args.verbose), file=out)
    if junit_out is not None:
        junit_out.write_bytes(ex.to_junit(result))
    if json_out is not None or to_stdout:
        _write_json(args.json, ex.to_json(result))
    return 1 if result.failed else 0
