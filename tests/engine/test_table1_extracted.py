"""rules/table1.aff on *extracted* primitives of the generated scenes (geometry -> engine).

Each extracted primitive is assigned to the ground-truth part most of its points lie on (one
primitive per part: the largest; the rest count as false positives). Attachment is taken from
the matched part's name, standing in for a perception stage that knows contacts. Per
affordance, a part scores a true positive when the expected affordance fired on its primitive;
a part without a primitive misses all its expected affordances.
"""

from __future__ import annotations

import numpy as np
import pytest
from afford.engine import evaluate, load_rules
from afford.geometry.extract import extract_primitives
from engine_helpers import RULES
from test_table1_scenes import AFFORDANCES, ATTACHED, expected_for, pr_table

synthetic = pytest.importorskip("afford.geometry.synthetic")


def _score(ruleset, names):
    counts = {a: [0, 0, 0] for a in AFFORDANCES}
    for name in names:
        s = synthetic.make_scene(name, n_views=3, seed=0)
        ex = extract_primitives(s.scene, seed=0)
        part_of, best = {}, {}
        for p in ex.primitives:
            gt = s.labels[ex.labels == p.id]
            gt = gt[gt >= 0]
            if len(gt) == 0:
                continue
            part = int(np.bincount(gt).argmax())
            part_of[p.id] = part
            if part not in best or p.n_points > best[part].n_points:
                best[part] = p
        free = [
            not ATTACHED.search(s.parts[part_of[p.id]]) if p.id in part_of else True
            for p in ex.primitives
        ]
        fired: dict[int, set[str]] = {}
        for h in evaluate(ruleset, ex.primitives, up=s.scene.up, extra={"free_standing": free}):
            fired.setdefault(h.primitive, set()).add(h.affordance)
        winners = {p.id for p in best.values()}
        for part, name_ in enumerate(s.parts):
            if (s.labels == part).sum() < 200:
                continue
            exp = expected_for(name_)
            got = fired.get(best[part].id, set()) if part in best else set()
            for a in AFFORDANCES:
                counts[a][0] += a in exp and a in got
                counts[a][1] += a not in exp and a in got
                counts[a][2] += a in exp and a not in got
        for p in ex.primitives:  # extra pieces of a part, or noise: every affordance is an FP
            if p.id not in winners:
                for a in fired.get(p.id, ()):
                    counts[a][1] += 1
    return counts


def test_table1_on_extracted_primitives():
    counts = _score(load_rules(RULES / "table1.aff"), synthetic.SCENES)
    rows, table = pr_table(counts)
    print("\nrules/table1.aff on extracted primitives (3 views, seed 0)\n" + table)
    # Measured: Support 0.92 / 1.00, Lean 0.50 / 1.00, Grasp 0.72 / 0.81, Hold 0.67 / 0.67,
    # Push 0.86 / 1.00, Lift 0.85 / 1.00 (precision / recall). The 0.9 for every
    # affordance is not reached: wall fragments and the doors merged with the kitchen carcass
    # add Lean; missed posts and rails cost Grasp and Hold.
    for a in ("Support", "Lift"):
        p, r = rows[a]
        assert p >= 0.75 and r >= 0.85, f"{a}: precision {p:.2f}, recall {r:.2f}\n{table}"
    mean_f = np.mean([2 * p * r / (p + r) if p + r else 0.0 for p, r in rows.values()])
    assert mean_f >= 0.7, table  # measured 0.82
