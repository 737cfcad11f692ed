"""Rule engine timings; prints one JSON line per measurement.

- ``load``: parse + check + compile of a generated file with 500 affordances (3 clauses each,
  ~4 conditions per clause, 100 constants); target <= 100 ms.
- ``evaluate``: 50 of those affordances x 10 000 random primitives (1/3 of each shape);
  ``evaluate_masks`` is the vector core (columns + masks, target <= 50 ms), ``evaluate`` adds
  the Hypothesis objects, ``columns`` is building the per-property columns from pydantic models.

Run: ``.venv/bin/python bench/rules.py [--repeat 5]``. ``seconds`` is the median and
``min_seconds`` the minimum of ``--repeat`` runs, on whatever machine runs it (noisy on a shared
one: compare minima). ``load`` is cold: the parse cache is cleared (untimed) before each run;
``parse_`` is `parse_rules` alone and ``lex_`` its tokenizer; ``lark_parse_`` is lark's own
LALR parser building its tree for the same text, a yardstick of the machine's speed at the time
(``load_over_lark_parse``, of the minima, compares across machines and days);
``reload_unchanged_text`` (parse cached) is check + compile. ``after_load``: the worst pause
the program then meets in its next 20 000 small allocations, with the load's objects handed to
the oldest GC generation (``gc_promotion``, the default) and without (a middle-generation
collection then scans them all).
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import numpy as np
from afford.engine import (
    evaluate,
    evaluate_masks,
    load_rules_text,
    parse_rules,
)
from afford.engine._check import _PARSED
from afford.engine._eval import build_columns
from afford.engine._fastparse import tokenize
from afford.engine._parser import _set_gc_promotion, no_gc, parser
from afford.geometry.primitives import Cylinder, Plane, Sphere

PRELUDE = """class Affordance
class Stabilization is Affordance { validated_by = "1a, 2a" }
class Manipulation is Affordance { validated_by = "1b, 2b, 3" }
robot bench { hand_span = 10 cm  arm_reach = 70 cm  max_push = 80 N  max_lift = 60 N }
"""


def rule_file(n_affordances: int, n_consts: int = 100, seed: int = 0) -> str:
    rng = np.random.default_rng(seed)
    out = [PRELUDE]
    for k in range(n_consts):
        out.append(f"const c{k}_m = {rng.uniform(0.01, 1.0):.3f} * robot.arm_reach")
    for i in range(n_affordances):
        c = [f"c{j}_m" for j in rng.integers(0, n_consts, 6)]
        tilt = int(rng.integers(5, 40))
        out.append(
            f"affordance A{i} is Manipulation {{\n"
            f"  plane: normal perpendicular up within {tilt} deg and area >= {c[0]} * {c[1]}\n"
            f"    and height in [{c[2]} / 4, 2 m] and free_standing\n"
            f"  cylinder: radius in [1 cm, robot.hand_span / 2] and length >= {c[3]}\n"
            f"    and (axis aligned up within {tilt} deg or axis perpendicular up within 30 deg)\n"
            f"  sphere: radius <= {c[4]} and not height > {c[5]} + 1 m\n"
            f"  validate 1b: push, resistance <= 0.8 * robot.max_push\n"
            f"}}"
        )
    return "\n".join(out) + "\n"


def random_primitives(n: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    prims = []
    for i in range(n):
        v = rng.normal(size=3)
        v /= np.linalg.norm(v)
        k = i % 3
        common = {
            "id": i,
            "n_points": 500,
            "rms": 0.002,
            "seed": 0,
            "height": float(rng.uniform(0, 2)),
        }
        if k == 0:
            a = np.cross(v, [0.3, 0.5, 0.8])
            a /= np.linalg.norm(a)
            prims.append(
                Plane(
                    normal=tuple(v),
                    offset=0.0,
                    centroid=(0.0, 0.0, 0.0),
                    area=float(rng.uniform(0, 3)),
                    extent=(1.0, 0.5),
                    axes=(tuple(a), tuple(np.cross(v, a))),
                    **common,
                )
            )
        elif k == 1:
            prims.append(
                Cylinder(
                    axis=tuple(v),
                    center=(0.0, 0.0, 1.0),
                    radius=float(rng.uniform(0.005, 0.2)),
                    length=float(rng.uniform(0, 2)),
                    **common,
                )
            )
        else:
            prims.append(
                Sphere(center=(0.0, 0.0, 0.5), radius=float(rng.uniform(0.01, 0.4)), **common)
            )
    return prims


def timed(fn, repeat: int, setup=None) -> tuple[float, float]:
    """(min, median) wall-clock seconds of ``repeat`` calls of ``fn``.

    ``setup`` runs untimed before each call; the result is dropped after the clock stops, so
    freeing the previous run's objects is not counted either.
    """
    times = []
    for _ in range(repeat):
        if setup is not None:
            setup()
        t0 = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - t0)
        del result
    return _min_med(times)


def _worst_allocation_s() -> float:
    """Seconds of the slowest of 200 batches of 100 small GC-tracked allocations."""
    keep, worst = [], 0.0
    for _ in range(200):
        t0 = time.perf_counter()
        keep.append([[j] for j in range(100)])
        worst = max(worst, time.perf_counter() - t0)
    return worst


def _min_med(times: list[float]) -> tuple[float, float]:
    return min(times), statistics.median(times)


def figures(t: tuple[float, float], prefix: str = "") -> dict[str, float]:
    return {f"{prefix}seconds": round(t[1], 4), f"{prefix}min_seconds": round(t[0], 4)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()

    text500 = rule_file(500)
    load_rules_text(rule_file(5, seed=1), "warmup.aff")  # builds the LALR parser once
    n_tokens = sum(1 for _ in parser().lex(text500))

    t = timed(lambda: load_rules_text(text500, "bench500.aff"), args.repeat, setup=_PARSED.clear)
    t_parse = timed(lambda: parse_rules(text500, "bench500.aff"), args.repeat)

    def lex():
        with no_gc():  # as `parse_rules` runs it
            return tokenize(text500)

    t_lex = timed(lex, args.repeat)
    # a yardstick of the machine's speed at the time: lark's own LALR parser building its tree
    # for the same text (no AST, no check); the ratio is comparable across machines and days
    t_lark = timed(lambda: parser().parse(text500), args.repeat)
    print(
        json.dumps(
            {
                "bench": "load",
                "affordances": 500,
                "lines": text500.count("\n"),
                "tokens": n_tokens,
                **figures(t),
                **figures(t_parse, "parse_"),
                **figures(t_lex, "lex_"),
                **figures(t_lark, "lark_parse_"),
                "load_over_lark_parse": round(t[0] / t_lark[0], 3),
                "target_seconds": 0.100,
            }
        )
    )
    # reload: the big file is unchanged (parse cached by content), only check + compile run
    t_re = timed(lambda: load_rules_text(text500, "bench500.aff"), args.repeat)
    print(json.dumps({"bench": "reload_unchanged_text", "affordances": 500, **figures(t_re)}))

    # what the program pays after a load: the worst of 200 batches of 100 small allocations,
    # with the load's objects handed to the oldest GC generation (the default) and without
    for promote in (True, False):
        _set_gc_promotion(promote)
        worst = []
        for _ in range(args.repeat):
            _PARSED.clear()
            rs = load_rules_text(text500, "bench500.aff")
            worst.append(_worst_allocation_s())
            del rs
        print(
            json.dumps({"bench": "after_load", "gc_promotion": promote, **figures(_min_med(worst))})
        )
    _set_gc_promotion(True)

    rs50 = load_rules_text(rule_file(50), "bench50.aff")
    prims = random_primitives(10_000)
    up = np.array([0.0, 0.0, 1.0])
    planes = [p for p in prims if p.type == "plane"]
    t_cols = timed(lambda: build_columns("plane", planes, up=up), args.repeat)
    t_mask = timed(lambda: evaluate_masks(rs50, prims), args.repeat)
    hyps = evaluate(rs50, prims)
    t_eval = timed(lambda: evaluate(rs50, prims), args.repeat)
    print(
        json.dumps(
            {
                "bench": "columns",
                "primitives": len(planes),
                "shape": "plane",
                **figures(t_cols),
            }
        )
    )
    print(
        json.dumps(
            {
                "bench": "evaluate_masks",
                "affordances": 50,
                "primitives": len(prims),
                **figures(t_mask),
                "target_seconds": 0.050,
            }
        )
    )
    print(
        json.dumps(
            {
                "bench": "evaluate",
                "affordances": 50,
                "primitives": len(prims),
                "hypotheses": len(hyps),
                **figures(t_eval),
            }
        )
    )


if __name__ == "__main__":
    main()
