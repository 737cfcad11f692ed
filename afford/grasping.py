"""Grasp points of an extraction and, with a reachability map, where the robot should stand.

Used by :func:`afford.extract.run_extract` when a robot is given: every primitive gets its grasp
points (:func:`afford.geometry.grasp.grasp_points`, spaced by the robot block's
``grasp_spacing``), and with a map each hypothesis gets the best floor placements from which
one hand reaches one of its primitive's grasp points (Kaiser et al. 2015, Sec. II-F, Fig. 7).

Placements are given in the scene's world frame (``position`` on the floor, ``heading`` the
robot's forward axis) and in a floor frame F (``x``, ``y``, ``yaw``): F's origin is the world
origin dropped onto the floor, its z axis the scene's up, its x axis the world x axis (the world
y axis when x is nearly vertical) made horizontal.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = [
    "RobotContext",
    "floor_frame",
    "grasp_points_of",
    "placements_of",
    "reachable_grasp_points",
]


@dataclass(frozen=True)
class RobotContext:
    """A robot block read for extraction, and optionally one hand's map (checked against it)."""

    spec: Any  # afford.geometry.robot.RobotSpec
    reach_map: Any = None  # afford.geometry.robot.ReachMap
    map_path: str | None = None

    @classmethod
    def load(cls, rules: Any, map_path: str | None = None) -> RobotContext:
        from afford.geometry.robot import ReachMap, RobotSpec

        spec = RobotSpec.from_rules(rules)
        m = None
        if map_path is not None:
            m = ReachMap.load(map_path)
            m.check_robot(spec, m.header.get("hand"), path=str(map_path))
        return cls(spec, m, None if map_path is None else str(map_path))


def grasp_points_of(scene: Any, extraction: Any, *, spacing_m: float) -> dict[int, Any]:
    """``{primitive id: GraspPoints}`` for every primitive of ``extraction``."""
    from afford.geometry.grasp import grasp_points

    labels = np.asarray(extraction.labels)
    pts = np.asarray(scene.points, float)
    views = scene.viewpoints()
    out = {}
    for p in extraction.primitives:
        inl = pts[labels == p.id]
        inl = inl[np.isfinite(inl).all(axis=1)]
        view = None
        if p.type == "sphere":
            c = np.asarray(p.center, float)
            view = views[np.argmin(np.linalg.norm(views - c, axis=1))]
        out[p.id] = grasp_points(p, inl, spacing_m=spacing_m, viewpoint=view)
    return out


def floor_frame(up: np.ndarray, primitives: Any) -> tuple[np.ndarray, float]:
    """``T_world_floor`` (F as in the module doc) and the floor's offset along ``up``, metres."""
    up = np.asarray(up, float) / np.linalg.norm(up)
    offset = 0.0
    for p in primitives:  # height = centre above the floor, so centre · up - height is the floor
        c = np.asarray(getattr(p, "centroid", None) or getattr(p, "center", None), float)
        offset = float(c @ up - p.height)
        break
    x = np.array([1.0, 0.0, 0.0]) if abs(up[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = x - (x @ up) * up
    x /= np.linalg.norm(x)
    T = np.eye(4)
    T[:3, :3] = np.column_stack([x, np.cross(up, x), up])
    T[:3, 3] = offset * up
    return T, offset


def placements_of(
    grasps: Any, reach_map: Any, T_world_floor: np.ndarray, *, top: int = 5
) -> list[dict[str, Any]]:
    """The best ``top`` floor placements from which the map's hand reaches one of ``grasps``."""
    from afford.geometry.robot import query_base_poses_any

    if len(grasps) == 0:
        return []
    T_floor_grasp = np.linalg.inv(T_world_floor) @ grasps.transforms()
    poses, which = query_base_poses_any(reach_map, T_floor_grasp, floor_m=0.0)
    out = []
    R = T_world_floor[:3, :3]
    for i, b in enumerate(poses.to_json(top=top)):
        pos = T_world_floor @ np.array([b["x"], b["y"], 0.0, 1.0])
        head = R @ np.array([np.cos(b["yaw"]), np.sin(b["yaw"]), 0.0])
        out.append(
            {
                **b,
                "grasp_point": int(which[i]),
                "hand": reach_map.header.get("hand"),
                "position": [round(float(v), 4) for v in pos[:3]],
                "heading": [round(float(v), 4) for v in head],
            }
        )
    return out


def reachable_grasp_points(
    grasps: Any, reach_map: Any, T_world_floor: np.ndarray, base_xy_yaw: tuple[float, float, float]
) -> list[int]:
    """Indices of ``grasps`` the map's hand reaches with the robot standing at ``base_xy_yaw``
    (x, y in metres and yaw in radians of its footprint in the floor frame F, as placements)."""
    from afford.geometry.robot import base_transform, reachable_from

    if len(grasps) == 0:
        return []
    T_floor_grasp = np.linalg.inv(T_world_floor) @ grasps.transforms()
    ok = reachable_from(reach_map, base_transform(*base_xy_yaw), T_floor_grasp)
    return [int(i) for i in np.flatnonzero(ok)]
