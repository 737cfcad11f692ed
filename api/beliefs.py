"""A hypothesis' belief (``afford.validation.Belief``) rebuilt from its stored evidence."""

from __future__ import annotations

import dataclasses
from typing import Any

from afford import validation as V
from sqlalchemy import select

from .storage.models import Evidence, Hypothesis


def belief_of(s: Any, h: Hypothesis) -> V.Belief:
    """The hypothesis' belief: its plan's policy and every evidence record so far.

    ``s`` is a session or a connection (in the transaction that will store the update)."""
    plan = V.plans_of(h.validation)[0]
    rows = s.execute(
        select(Evidence.evidence, Evidence.log_likelihood_ratio)
        .where(Evidence.hypothesis_id == h.id)
        .order_by(Evidence.id)
    ).all()
    history = tuple(V.Update(V.Evidence.from_json(ev, source="stored"), llr) for ev, llr in rows)
    belief = V.Belief.from_plan(h.key, plan, affordance=h.affordance, primitive=h.primitive)
    return dataclasses.replace(belief, history=history)
