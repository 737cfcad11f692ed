"""Long fuzz campaign over every reader; prints one JSON line per target.

The targets and mutations are those of the test suite (``tests/fuzz/fuzzlib.py``), with many
more examples: hypothesis draws a seed file (generated, or recorded under ``../shared/scenes``
when present) and 1-3 mutations, and each mutant is read with warnings and log records
recorded. A mutant that raises anything but afford's own error (or one that does not name the
file in one line) is a *crash*; one that emits a warning or a WARNING log record (even one a
reader then catches) a *leaked warning*. Both are grouped into *sites* (type + the innermost
frame in afford's code, or where the warning was emitted) and the smallest mutant of each site
is written to ``--out``.

Each line: ``target``, ``mutants``, ``seconds``, ``mutants_per_s``, ``loaded`` (mutants that
still loaded), ``rejected`` (afford errors), ``crash_sites``, ``leaked_warnings`` (sites that
were a warning), ``sites`` (site -> count, message and the smallest mutant's file).

Run: ``nice -n 10 .venv/bin/python bench/fuzz.py [--examples 10000] [--targets pcd_ascii,...]
[--out /tmp/afford-fuzz]``. Every crash it finds becomes a regression test in
``tests/fuzz/test_regressions.py``.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
import traceback
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests" / "fuzz"))

from fuzzlib import (  # noqa: E402
    MUTATIONS,
    TARGETS,
    LeakedWarning,
    apply_mutations,
    prepare,
    run_mutant,
    seeds_of,
)
from hypothesis import HealthCheck, Phase, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402


def _site(exc: BaseException) -> str:
    """``Type at file:line`` of the innermost frame in afford's code (else the innermost)."""
    frames = traceback.extract_tb(exc.__traceback__)
    ours = [
        f
        for f in frames
        if f.filename.startswith(str(REPO))
        and not any(part in f.filename for part in ("/.venv/", "/tests/fuzz/", "/bench/"))
    ]
    f = (ours or frames or [None])[-1]
    where = (
        "?"
        if f is None
        else f"{Path(f.filename).relative_to(REPO) if ours else f.filename}:{f.lineno}"
    )
    return f"{type(exc).__name__} at {where}"


def campaign(key: str, examples: int, root: Path, out: Path, *, every: int = 0) -> dict:
    """Run ``examples`` mutants of target ``key``; with ``every``, print a ``"partial": true``
    line every ``every`` mutants (a long campaign stopped early still says what it tried)."""
    path = prepare(key, root)
    seeds = seeds_of(key)
    stats = {"loaded": 0, "rejected": 0, "mutants": 0}
    sites: dict[str, dict] = {}

    @settings(
        max_examples=examples,
        derandomize=True,
        database=None,
        deadline=None,
        phases=[Phase.generate],
        suppress_health_check=list(HealthCheck),
    )
    @given(st.integers(0, len(seeds) - 1), MUTATIONS)
    def run(i: int, ops: list[tuple]) -> None:
        data = apply_mutations(seeds[i], ops)
        stats["mutants"] += 1
        try:
            err = run_mutant(key, path, data)
        except Exception as exc:  # a crash: record it, keep going
            site = _site(exc)
            if isinstance(exc, AssertionError):
                site = f"AssertionError ({str(exc)[:60]}) at {_site(exc).split(' at ')[-1]}"
            elif isinstance(exc, LeakedWarning):
                site = f"{exc.category} at {exc.site.replace(str(REPO) + '/', '')}"
            rec = sites.setdefault(
                site, {"count": 0, "warning": isinstance(exc, LeakedWarning), "index": len(sites)}
            )
            rec["count"] += 1
            if "size" not in rec or len(data) < rec["size"]:
                rec["size"] = len(data)
                rec["message"] = str(exc)[:200]
                f = out / f"{key}-{rec['index']}{Path(path.name).suffix}"
                f.write_bytes(data)
                rec["file"] = str(f)
            return
        stats["loaded" if err is None else "rejected"] += 1
        if every and stats["mutants"] % every == 0 and stats["mutants"] < examples:
            print(json.dumps(summary(partial=True)), flush=True)

    def summary(*, partial: bool = False) -> dict:
        dt = time.perf_counter() - t0
        return {
            "target": key,
            **({"partial": True} if partial else {}),
            "mutants": stats["mutants"],
            "seconds": round(dt, 1),
            "mutants_per_s": round(stats["mutants"] / dt, 1),
            "loaded": stats["loaded"],
            "rejected": stats["rejected"],
            "crash_sites": sum(not s["warning"] for s in sites.values()),
            "leaked_warnings": sum(s["warning"] for s in sites.values()),
            "sites": sites,
        }

    t0 = time.perf_counter()
    run()
    return summary()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--examples", type=int, default=10_000, help="mutants per target")
    ap.add_argument("--targets", default=",".join(TARGETS), help="comma-separated target names")
    ap.add_argument("--out", type=Path, default=Path(tempfile.gettempdir()) / "afford-fuzz")
    ap.add_argument(
        "--report-every", type=int, default=0, metavar="N", help="a partial line every N mutants"
    )
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as d:
        for key in args.targets.split(","):
            result = campaign(key, args.examples, Path(d), args.out, every=args.report_every)
            print(json.dumps(result), flush=True)


if __name__ == "__main__":
    main()
