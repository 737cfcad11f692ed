"""Where the robot should stand to use a contact (Sec. II-F), from its reachability map.

The floating hands of the simulation reach everywhere, but the robot they stand for does not:
for each contact the loop uses, the best floor placement of Talos' footprint from which that
hand reaches the hand pose is looked up in an inverse reachability map
(:func:`afford.geometry.robot.query_base_poses`) and written into the OAC's execution
specification (``base_placement``). The map is built once per robot, hand, sample count and seed
(:func:`afford.geometry.robot.build_map`) and cached in ``$AFFORD_CACHE`` (default
``$XDG_CACHE_HOME/afford`` or ``~/.cache/afford``). The placement is reported, not walked to.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["base_placement", "cache_dir", "reach_map"]

_MAPS: dict[tuple[str, str, int, int], Any] = {}


def cache_dir() -> Path:
    """Where built reachability maps are kept between runs."""
    env = os.environ.get("AFFORD_CACHE")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "afford"


def reach_map(ruleset: Any, hand: str, *, n_samples: int, seed: int = 0) -> Any:
    """The robot's reachability map for ``hand`` (built on first use, then cached)."""
    from afford.geometry.robot import ReachMap, RobotSpec, build_map, load_robot

    spec = RobotSpec.from_rules(ruleset)
    key = (spec.name, hand, int(n_samples), int(seed))
    if key in _MAPS:
        return _MAPS[key]
    path = cache_dir() / "reach" / f"{spec.name}-{hand}-{n_samples}-{seed}.npz"
    m = None
    if path.is_file():
        try:
            m = ReachMap.load(path)
            m.check_robot(spec, hand, path=str(path))
        except ValueError:
            m = None  # stale or foreign: rebuild
    if m is None:
        m = build_map(load_robot(spec, hand), n_samples=n_samples, seed=seed, processes=1)
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f".{path.name}.{os.getpid()}")
        m.save(tmp)
        os.replace(tmp, path)  # another process may race: both write the same map
    _MAPS[key] = m
    return m


def _hand_poses(position: np.ndarray, approach: np.ndarray, n_roll: int = 4) -> np.ndarray:
    """(n_roll, 4, 4) hand poses at ``position``, z along ``approach``, rolled about it."""
    from .hands import frame_facing

    rot = frame_facing(approach)
    out = np.zeros((n_roll, 4, 4))
    for k in range(n_roll):
        a = 2.0 * np.pi * k / n_roll
        roll = np.array([[np.cos(a), -np.sin(a), 0.0], [np.sin(a), np.cos(a), 0.0], [0, 0, 1]])
        out[k, :3, :3] = rot @ roll
        out[k, :3, 3] = position
        out[k, 3, 3] = 1.0
    return out


def base_placement(m: Any, position: np.ndarray, approach: np.ndarray) -> dict[str, Any] | None:
    """The best floor pose ``{"x", "y", "yaw", "score", "hand"}`` (world frame: the floor is
    z = 0, x and y as the world's) from which the map's hand reaches ``position`` with its
    approach axis along ``approach`` (any roll about it); None when nothing reaches it."""
    from afford.geometry.robot import query_base_poses_any

    poses, _ = query_base_poses_any(m, _hand_poses(position, approach), floor_m=0.0)
    best = poses.to_json(top=1)
    if not best:
        return None
    return {**best[0], "hand": m.header.get("hand")}
