"""Base placements for the loop's contacts from Talos' reachability map (built once, cached)."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("pinocchio")

from afford import engine
from afford.experiment.placement import base_placement, reach_map
from afford.resources import builtin_rules

pytestmark = pytest.mark.slow  # the first run builds a 50 000-sample map (~15 s), then cached


@pytest.fixture(scope="module")
def right_map():
    rules = engine.load_rules(builtin_rules("robots/talos.aff"))
    return reach_map(rules, "right", n_samples=50_000)


def test_a_chest_high_contact_has_a_placement_a_high_one_none(right_map):
    near = base_placement(right_map, np.array([0.0, 1.0, 1.0]), np.array([0.0, 1.0, 0.0]))
    assert near is not None and 0 < near["score"] <= 1 and near["hand"] == "right"
    # the robot stands in front of the contact, within an arm's reach of it
    assert np.hypot(near["x"] - 0.0, near["y"] - 1.0) < 1.0
    assert base_placement(right_map, np.array([0.0, 1.0, 3.0]), np.array([0.0, 1.0, 0.0])) is None
