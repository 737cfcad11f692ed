"""Reachability maps and inverse reachability on the Talos left arm (rules/robots/talos.aff)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pinocchio")
pytest.importorskip("example_robot_data")

from afford.engine import load_rules
from afford.geometry.robot import (
    ReachMap,
    RobotError,
    RobotSpec,
    base_transform,
    build_map,
    load_robot,
    query_base_poses,
    reachable_from,
)
from afford.geometry.robot._map import _Worker

RULES = Path(__file__).resolve().parents[3] / "rules" / "robots" / "talos.aff"
COARSE = {"voxel_m": 0.15, "n_orientations": 32}  # a test-sized grid: 60 k samples fill it


@pytest.fixture(scope="module")
def robot():
    return load_robot(RobotSpec.from_rules(load_rules(RULES)), "left")


@pytest.fixture(scope="module")
def coarse_map(robot):
    return build_map(robot, n_samples=60_000, seed=3, processes=1, **COARSE)


def _free_configs(robot, n, seed):
    """n random configurations within the limits that do not self-collide."""
    w = _Worker(robot)
    rng = np.random.default_rng(seed)
    Q = rng.uniform(robot.lower_limits, robot.upper_limits, (4 * n, len(robot.lower_limits)))
    return Q[~w.collides(Q)][:n], w


def _T_world_fp(x, y, yaw):
    T = np.eye(4)
    T[:2, :2] = [[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]]
    T[:2, 3] = x, y
    return T


def test_chain_and_frames(robot):
    assert robot.chain == tuple(f"arm_left_{i}_joint" for i in range(1, 8))
    Q, w = _free_configs(robot, 5, 0)
    T = w.fk(Q)
    # the hand is above the floor and within an arm's length of the left shoulder
    assert np.all(T[:, 2, 3] > 0.3)
    assert np.all(T[:, 1, 3] > -0.6)
    # the tool frame: 12 cm along -z of gripper_left_base_link
    np.testing.assert_allclose(robot.T_hand_tcp[:3, 3], [0, 0, -0.12], atol=1e-12)


def test_fk_pose_reachable_and_ranked_by_inverse_query(robot, coarse_map):
    Q, w = _free_configs(robot, 12, seed=11)
    T_fp_tcp = w.fk(Q)
    assert coarse_map.reachable(T_fp_tcp).mean() >= 11 / 12
    rng = np.random.default_rng(5)
    ranks = []
    for T in T_fp_tcp[coarse_map.reachable(T_fp_tcp)]:
        x0, y0, yaw0 = rng.uniform(-3, 3), rng.uniform(-3, 3), rng.uniform(-np.pi, np.pi)
        T_world_grasp = _T_world_fp(x0, y0, yaw0) @ T
        res = query_base_poses(coarse_map, T_world_grasp)
        assert len(res) > 0
        # the producing base pose: within one cell and one yaw bin, plus the voxel's lever
        d_xy = np.hypot(res.x_m - x0, res.y_m - y0)
        d_yaw = np.abs(np.angle(np.exp(1j * (res.yaw_rad - yaw0))))
        near = (d_xy <= 1.5 * res.cell_m + 0.7 * res.yaw_step_rad) & (d_yaw <= res.yaw_step_rad)
        assert near.any()
        ranks.append(np.flatnonzero(near)[0] / len(res))
    # ranked among the best: in the top fifth for most grasps (scores are hit counts)
    assert np.median(ranks) <= 0.2, ranks


def test_forward_question_from_where_the_robot_stands(robot, coarse_map):
    # grasps given in the floor frame are reached from the base pose that produced them, and not
    # from a base pose 5 m away
    Q, w = _free_configs(robot, 12, seed=12)
    T_fp_tcp = w.fk(Q)
    T_floor_base = base_transform(1.2, -0.4, 0.7)
    T_floor_grasp = T_floor_base @ T_fp_tcp
    np.testing.assert_array_equal(
        reachable_from(coarse_map, T_floor_base, T_floor_grasp), coarse_map.reachable(T_fp_tcp)
    )
    assert reachable_from(coarse_map, T_floor_base, T_floor_grasp).mean() >= 11 / 12
    assert not reachable_from(coarse_map, base_transform(6.2, -0.4, 0.7), T_floor_grasp).any()


def test_pose_3m_up_is_unreachable(robot, coarse_map):
    Q, w = _free_configs(robot, 1, seed=2)
    T = w.fk(Q)[0]
    T[2, 3] = 3.0
    assert not coarse_map.reachable(T)[0]
    assert len(query_base_poses(coarse_map, T)) == 0
    assert query_base_poses(coarse_map, T).to_json() == []


def test_bimanual_needs_both(robot, coarse_map):
    Q, w = _free_configs(robot, 1, seed=4)
    T = w.fk(Q)[0]
    far = T.copy()
    far[2, 3] = 3.0
    assert len(query_base_poses(coarse_map, [T, T])) > 0
    assert len(query_base_poses([coarse_map, coarse_map], [T, far])) == 0


def test_same_seed_same_map_any_process_count(robot):
    a = build_map(robot, n_samples=4000, seed=9, processes=1, **COARSE)
    b = build_map(robot, n_samples=4000, seed=9, processes=2, **COARSE)
    c = build_map(robot, n_samples=4000, seed=10, processes=1, **COARSE)
    np.testing.assert_array_equal(a.keys, b.keys)
    np.testing.assert_array_equal(a.hits, b.hits)
    assert a.header == b.header
    assert len(a.keys) != len(c.keys) or not np.array_equal(a.keys, c.keys)
    assert 0 < a.header["n_colliding"] < a.header["n_collision_checks"]


def test_save_load_round_trip_and_header(tmp_path, robot, coarse_map):
    path = tmp_path / "left.npz"
    coarse_map.save(path)
    m = ReachMap.load(path)
    np.testing.assert_array_equal(m.keys, coarse_map.keys)
    np.testing.assert_array_equal(m.hits, coarse_map.hits)
    assert m.header["robot"] == "talos" and m.header["seed"] == 3
    assert m.header["chain"][0] == "arm_left_1_joint"
    assert m.grid.shape == coarse_map.grid.shape
    m.check_robot(robot.spec, "left", path=str(path))
    with pytest.raises(RobotError, match=r"left.npz: header field `hand_frame`"):
        m.check_robot(robot.spec, "right", path=str(path))


def test_map_for_another_robot(tmp_path, robot, coarse_map):
    other = tmp_path / "other.aff"
    other.write_text('robot armar {\n  urdf = "x.urdf"\n  hands = left: "h"\n}\n')
    spec = RobotSpec.from_rules(load_rules(other))
    with pytest.raises(RobotError) as exc:
        coarse_map.check_robot(spec, "left", path="talos_left.npz")
    msg = str(exc.value)
    assert msg.startswith("talos_left.npz: header field `robot`") and "armar" in msg
    assert "\n" not in msg


def test_bad_map_files(tmp_path):
    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"not a zip")
    with pytest.raises(RobotError, match=r"junk.npz: not a reachability map"):
        ReachMap.load(junk)
    np.savez(tmp_path / "arr.npz", keys=np.zeros(3))
    with pytest.raises(RobotError, match=r"arr.npz: not a reachability map: no array `hits`"):
        ReachMap.load(tmp_path / "arr.npz")
    with pytest.raises(RobotError, match=r"missing.npz: no such file"):
        ReachMap.load(tmp_path / "missing.npz")


def _rule(tmp_path, body):
    f = tmp_path / "bot.aff"
    f.write_text("robot bot {\n" + body + "\n}\n")
    return RobotSpec.from_rules(load_rules(f)), f


def test_urdf_that_does_not_parse(tmp_path):
    (tmp_path / "bad.urdf").write_text("<robot name='x'><link name='a'/><joint")
    spec, f = _rule(tmp_path, '  urdf = "bad.urdf"\n  hands = left: "a"')
    with pytest.raises(RobotError) as exc:
        load_robot(spec, "left")
    msg = str(exc.value)
    assert msg.startswith(f"{f}:2: robot field `urdf`:") and "bad.urdf does not parse" in msg
    assert "\n" not in msg
    spec, f = _rule(tmp_path, '  urdf = "none.urdf"\n  hands = left: "a"')
    with pytest.raises(RobotError, match=r"bot.aff:2: robot field `urdf`: no file"):
        load_robot(spec, "left")


def test_unknown_frame_names(tmp_path):
    spec = RobotSpec.from_rules(load_rules(RULES))
    bad = RobotSpec(**{**{k: getattr(spec, k) for k in spec.__slots__}, "hands": {"left": "nope"}})
    with pytest.raises(RobotError, match=r"talos.aff:11: robot field `hands`: no frame `nope`"):
        load_robot(bad, "left")
    with pytest.raises(RobotError, match=r"robot field `hands`: no hand `middle`"):
        load_robot(spec, "middle")
    with pytest.raises(RobotError, match=r"bot.aff:4: robot field `hand_approach`: `w`"):
        _rule(tmp_path, '  urdf = "x.urdf"\n  hands = left: "a"\n  hand_approach = "w"')
