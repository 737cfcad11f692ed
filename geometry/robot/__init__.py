"""Reachability and robot placement from a robot's own kinematics (Pinocchio).

- :func:`load_robot` reads the URDF named by a rule file's robot block (:class:`RobotSpec`) and
  reduces it to one arm chain, every other joint held in the reference pose;
- :func:`build_map` samples that chain into a :class:`ReachMap` (Zacharias et al. 2007,
  Vahrenkamp et al. 2013), saved and loaded as compressed ``.npz``;
- :func:`query_base_poses` inverts one or more maps: the floor poses (x, y, yaw) from which the
  desired tool poses are reachable, scored (the paper's Sec. II-F and Fig. 7).

``docs/reachability.md`` describes the map format and how to build one for another robot.
"""

from __future__ import annotations

from ._inverse import (
    BasePoses,
    base_transform,
    query_base_poses,
    query_base_poses_any,
    reachable_from,
)
from ._map import MAP_SCHEMA, ReachGrid, ReachMap, build_map, orientation_bins
from ._model import Robot, RobotError, RobotSpec, load_robot

__all__ = [
    "MAP_SCHEMA",
    "BasePoses",
    "ReachGrid",
    "ReachMap",
    "Robot",
    "RobotError",
    "RobotSpec",
    "base_transform",
    "build_map",
    "load_robot",
    "orientation_bins",
    "query_base_poses",
    "query_base_poses_any",
    "reachable_from",
]
