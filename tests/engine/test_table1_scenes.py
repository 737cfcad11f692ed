"""Our rules (rules/whole_body.aff) and Table I as printed (rules/table1.aff) on the generated
scenes: expected affordances per part, precision / recall. The figures asserted are our rules';
the printed table's are reported beside them (``-s`` prints both tables).

Runs on the *ground-truth* primitives of `afford.geometry.synthetic` (exact parameters). The same
`score()` can be re-run on extracted primitives (match them to parts by label majority first):
``.venv/bin/pytest tests/engine/test_table1_scenes.py -s`` prints the table.

Whether a part is attached (wall, stairs, handles, fixed pipes) is not a geometric property of a
single primitive; the first test passes it as ``extra={"free_standing": ...}`` from the part names,
as a perception stage that knows contacts would. The second runs without it (everything counts
as free-standing) and asserts only the affordances that do not depend on it.
"""

from __future__ import annotations

import re

import pytest
from afford.engine import evaluate, load_rules
from engine_helpers import RULES

synthetic = pytest.importorskip(
    "afford.geometry.synthetic", reason="afford.geometry.synthetic (another helper) not importable"
)

AFFORDANCES = ("Support", "Lean", "Grasp", "Hold", "Push", "Lift")

#: part-name pattern -> affordances expected from Table I for a human-sized body
EXPECTED: list[tuple[str, set[str]]] = [
    (r"floor", {"Support"}),
    (r"wall", {"Lean"}),  # flat walls; the concave tunnel wall is a cylinder (below)
    (r"tunnel_wall", set()),  # Lean is planar-only in Table I
    (r"chair_seat", {"Support"}),
    (r"chair_back", {"Push", "Lift"}),
    (r"chair_leg_\d", {"Grasp", "Lift"}),
    (r"box_top", {"Support"}),
    (r"box_(front|left|right)", {"Push", "Lift"}),
    (r"pipe", {"Grasp", "Hold"}),  # obstacle: r = 4.5 cm at 1 m
    (r"pipe_0", set()),  # tunnel: r = 8 cm, too thick for a hand
    (r"pipe_1", {"Grasp", "Hold"}),  # tunnel: r = 5 cm at 1.4 m
    (r"(pipe_support|handrail_post)_\d", {"Grasp", "Hold"}),  # vertical posts up to ~1 m
    (r"handrail", {"Grasp", "Hold"}),  # horizontal (tunnel) or along the stairs (31°)
    (r"ball", {"Push", "Lift"}),  # r = 11 / 7 cm: bigger than one hand
    (r"riser_\d", set()),
    (r"tread_\d", {"Support"}),
    (r"stair_side", set()),
    (r"counter_top", {"Support"}),
    (r"sideboard_(front|left|right)", set()),  # heavy furniture against the wall; front below hip
    (r"door_\d", set()),
    (r"handle_\d", {"Grasp"}),
    (r"mug", {"Grasp", "Lift"}),
]
ATTACHED = re.compile(
    r"floor|wall|riser|tread|stair_side|handrail|pipe|counter_top|sideboard|door|handle"
)


def expected_for(part: str) -> set[str]:
    for pattern, affs in EXPECTED:
        if re.fullmatch(pattern, part):
            return affs
    raise KeyError(f"no expectation for part {part!r}: add it to EXPECTED")


def score(ruleset, scenes, *, attachment: bool):
    """Per-affordance (tp, fp, fn) over all parts of ``scenes``, and the mismatches."""
    counts = {a: [0, 0, 0] for a in AFFORDANCES}
    mismatches = []
    for s in scenes:
        extra = None
        if attachment:
            extra = {"free_standing": [not ATTACHED.search(p) for p in s.parts]}
        hs = evaluate(ruleset, s.primitives, up=(0.0, 0.0, 1.0), extra=extra)
        got: dict[int, set[str]] = {}
        for h in hs:
            got.setdefault(h.primitive, set()).add(h.affordance)
        for prim, part in zip(s.primitives, s.parts, strict=True):
            exp, pred = expected_for(part), got.get(prim.id, set())
            for a in AFFORDANCES:
                counts[a][0] += a in exp and a in pred
                counts[a][1] += a not in exp and a in pred
                counts[a][2] += a in exp and a not in pred
            if exp != pred:
                mismatches.append(f"{s.name}/{part}: expected {sorted(exp)}, got {sorted(pred)}")
    return counts, mismatches


def pr_table(counts) -> tuple[dict[str, tuple[float, float]], str]:
    rows, out = {}, ["affordance  tp  fp  fn  precision  recall"]
    for a, (tp, fp, fn) in counts.items():
        p = tp / (tp + fp) if tp + fp else 1.0
        r = tp / (tp + fn) if tp + fn else 1.0
        rows[a] = (p, r)
        out.append(f"{a:10s} {tp:3d} {fp:3d} {fn:3d}  {p:9.3f}  {r:6.3f}")
    return rows, "\n".join(out)


@pytest.fixture(scope="module")
def scenes():
    return [synthetic.make_scene(n, n_views=1, width=64, height=48) for n in synthetic.SCENES]


@pytest.fixture(scope="module")
def whole_body():
    return load_rules(RULES / "whole_body.aff")


def test_every_part_has_an_expectation(scenes):
    for s in scenes:
        for part in s.parts:
            expected_for(part)


def test_whole_body_precision_recall_with_attachment(scenes, whole_body):
    counts, mismatches = score(whole_body, scenes, attachment=True)
    rows, table = pr_table(counts)
    print("\nrules/whole_body.aff on ground-truth primitives (attachment given)\n" + table)
    print("\n".join(mismatches))
    for a, (p, r) in rows.items():
        assert p >= 0.9 and r >= 0.9, f"{a}: precision {p:.2f}, recall {r:.2f}\n{table}"
    assert sum(c[0] for c in counts.values()) >= 40  # the scenes really exercise the rules


def test_whole_body_without_attachment(scenes, whole_body):
    counts, mismatches = score(whole_body, scenes, attachment=False)
    rows, table = pr_table(counts)
    print(
        "\nrules/whole_body.aff on ground-truth primitives (no attachment: all free-standing)\n"
        + table
    )
    print("\n".join(mismatches))
    for a in ("Support", "Lean", "Grasp", "Hold"):  # no free_standing condition
        p, r = rows[a]
        assert p >= 0.9 and r >= 0.9, f"{a}: precision {p:.2f}, recall {r:.2f}\n{table}"
    # Push / Lift need attachment: without it they fire on risers, doors, handles
    assert rows["Push"][0] < 0.9


def test_printed_table_figures(scenes):
    """Table I as printed, for the record beside ours: what each of our changes buys.

    Measured (attachment given; precision / recall): Support 1.00 / 1.00, Lean 0.33 / 1.00
    (stair side, doors, sideboard: no height condition), Grasp 1.00 / 0.44 (the length cap
    misses pipes, posts, handrails), Hold 0.69 / 1.00 (chair legs: no height band), Push
    0.29 / 0.67 (risers, doors: no free-standing condition; balls: planes only), Lift
    0.42 / 1.00 (treads, seats, box tops: the planar cell bounds only the area). The printed
    table has no free-standing condition, so attachment changes nothing.
    """
    table1 = load_rules(RULES / "table1.aff")
    with_att, _ = score(table1, scenes, attachment=True)
    without, _ = score(table1, scenes, attachment=False)
    rows, table = pr_table(with_att)
    print("\nrules/table1.aff (as printed) on ground-truth primitives\n" + table)
    assert with_att == without
    assert rows["Support"] == (1.0, 1.0)  # the one cell our rules keep unchanged
    for a in ("Lean", "Hold", "Push", "Lift"):  # what whole_body.aff's changes fix
        assert rows[a][0] < 0.9, f"{a}: the printed table is now precise?\n{table}"
    assert rows["Grasp"][1] < 0.9
