"""Our rules (rules/whole_body.aff) on *extracted* primitives of the generated scenes
(geometry -> engine), and Table I as printed (rules/table1.aff) reported beside them.

Each extracted primitive is assigned to the ground-truth part most of its points lie on (one
primitive per part: the largest; the rest count as false positives). Attachment
(``free_standing``) is what the extraction decided from contacts. Per
affordance, a part scores a true positive when the expected affordance fired on its primitive;
a part without a primitive misses all its expected affordances.
"""

from __future__ import annotations

import numpy as np
import pytest
from afford.engine import evaluate, load_rules
from engine_helpers import RULES
from test_table1_scenes import AFFORDANCES, expected_for, pr_table

synthetic = pytest.importorskip("afford.geometry.synthetic")


def score_extracted(ruleset, names, seeds, extracted):
    counts = {a: [0, 0, 0] for a in AFFORDANCES}
    for name, seed in ((n, sd) for n in names for sd in seeds):
        s, ex = extracted(name, seed)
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
        fired: dict[int, set[str]] = {}
        # free_standing is the extraction's own (afford.geometry.attachment), not the truth
        for h in evaluate(ruleset, ex.primitives, up=s.scene.up):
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


def test_whole_body_on_extracted_primitives(generated):
    rules = load_rules(RULES / "whole_body.aff")
    counts = score_extracted(rules, synthetic.SCENES, (0, 1), generated)
    rows, table = pr_table(counts)
    print("\nrules/whole_body.aff on extracted primitives (3 views, seeds 0-1)\n" + table)
    # Measured on seeds 0-1 (precision / recall): Support, Lean, Push, Lift 1.00 / 1.00,
    # Grasp 0.94 / 1.00, Hold 0.90 / 1.00; held-out seeds 2-3: Grasp 0.97 / 0.97, Hold
    # 0.94 / 0.94, Lift 0.96 / 1.00, the rest 1.00 / 1.00. The false positives are the
    # kitchen's 4 cm carcass rail taken for a cylinder (Grasp, Hold).
    for a, (p, r) in rows.items():
        assert p >= 0.9 and r >= 0.9, f"{a}: precision {p:.2f}, recall {r:.2f}\n{table}"


def test_printed_table_on_extracted_primitives(generated):
    """Table I as printed on the same extractions, for the record (figures in the README)."""
    counts = score_extracted(load_rules(RULES / "table1.aff"), synthetic.SCENES, (0, 1), generated)
    rows, table = pr_table(counts)
    print("\nrules/table1.aff (as printed) on extracted primitives (3 views, seeds 0-1)\n" + table)
    assert sum(c[0] for c in counts.values()) >= 40  # it fires: the scenes exercise it
    assert min(p for p, _ in rows.values()) < 0.9  # and our changes are needed
