"""The simulated world and hands: welds, masses, wrist-force signs, force-limited moves."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("mujoco")

from afford.errors import AffordError
from afford.experiment.hands import Hands
from afford.experiment.world import (
    ExperimentInputError,
    make_scenario,
    make_world,
    parse_fix,
    parse_masses,
)

G = 9.81


def _push_box(**kw):
    """Push the box's -x face along +x from 7 cm away, force-limited at 80 N."""
    world = make_world(make_scenario("box", **kw))
    hands = Hands(world)
    p0 = world.position("box")
    hands.place("right", np.array([-0.27, 1.1, 0.2]), np.array([1.0, 0.0, 0.0]))
    trace = hands.move("right", np.array([1.0, 0, 0]), 0.15, speed_mps=0.1, force_limit_N=80.0)
    return world, trace, world.position("box") - p0


def test_parse_fix_and_masses():
    assert parse_fix("chair, box") == ("chair", "box")
    assert parse_masses("box=60,pipe=2.5") == {"box": 60.0, "pipe": 2.5}
    for bad in ("box=abc", "sofa=3", "box", "box=-1", "box=nan"):
        with pytest.raises(ExperimentInputError):
            parse_masses(bad)
    with pytest.raises(AffordError, match="sofa"):
        parse_fix("sofa")
    with pytest.raises(ExperimentInputError, match="unknown scenario"):
        make_scenario("sofa")


def test_mass_and_fix_reach_the_model():
    world = make_world(make_scenario("box", masses={"box": 60.0}))
    assert world.model.body_subtreemass[world.body_id("box")] == pytest.approx(60.0)
    world = make_world(make_scenario("chair", fix=["chair"]))
    import mujoco

    eq = mujoco.mj_name2id(world.model, mujoco.mjtObj.mjOBJ_EQUALITY, "fix_chair")
    assert world.data.eq_active[eq] == 1


def test_free_box_slides_at_its_friction_force():
    _, trace, moved = _push_box()
    along = trace.along([1.0, 0, 0])
    sliding = along[trace.touching >= 0]
    assert not trace.saturated
    assert moved[0] > 0.05  # the box went along the push
    # Coulomb: mu m g = 0.4 * 10 kg * 9.81 = 39 N; the applied force's sign is the push's
    assert np.median(sliding) == pytest.approx(0.4 * 10.0 * G, rel=0.2)
    assert abs(np.median(along[trace.touching < 0])) < 1.0  # tared in free air


@pytest.mark.parametrize("kw", [{"fix": ["box"]}, {"masses": {"box": 60.0}}])
def test_fixed_or_heavy_box_stops_the_hand_at_its_limit(kw):
    _, trace, moved = _push_box(**kw)
    assert trace.saturated
    assert np.linalg.norm(moved) < 0.01
    assert trace.along([1.0, 0, 0]).max() >= 80.0


def test_grasped_pipe_weighs_m_g():
    world = make_world(make_scenario("pipe"))
    hands = Hands(world)
    z0 = world.position("pipe")[2]
    down = np.array([0.0, 0.0, -1.0])
    hands.place("right", np.array([0.0, 1.0, 0.12]), down)
    hands.move("right", down, 0.08, speed_mps=0.03, force_limit_N=3.0)
    assert world.model.body(hands.touching("right")).name == "pipe"
    hands.grasp("right", "pipe")
    trace = hands.move("right", -down, 0.1, speed_mps=0.05, force_limit_N=100.0, hold_s=0.3)
    assert world.position("pipe")[2] - z0 > 0.08
    assert np.median(trace.along(-down)[-100:]) == pytest.approx(3.0 * G, rel=0.15)
