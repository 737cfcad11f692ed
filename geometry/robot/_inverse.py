"""Inverse reachability: floor poses of the robot from which desired tool poses are reachable.

Vahrenkamp, Asfour, Dillmann, "Robot placement based on reachability inversion", ICRA 2013:
the reachability map, inverted through a desired grasp pose ``T_world_grasp``, gives the base
poses ``T_world_footprint = T_world_grasp · T_tcp_footprint`` of every reached cell; they are
binned on a floor grid (x, y, yaw of the footprint frame, its z on the floor) and scored.

Departure: instead of precomputing an inverse map, each yaw bin ψ of the floor grid turns the
grasp into the footprint frame (``Rz(-ψ) · R_world_grasp``) and reads the one contiguous run of
map cells with that orientation bin at the grasp's height above the floor; their voxel centres
give the base positions. A cell's score is its hit count over the map's largest (0, 1]; for a
position alone (``free_orientation``) the hits of every orientation bin that reaches the cell
are summed and scaled by the best cell's sum (Reuleaux's reachability index in spirit); several
grasps (a bimanual action, one map per hand) combine by the geometric mean over the floor cells
that all of them reach.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TypedDict

import numpy as np

from ._map import ReachMap

__all__ = ["BasePoses", "query_base_poses", "query_base_poses_any"]

_OFF = 1 << 20  # floor-cell index offset (keys stay non-negative)


@dataclass(frozen=True, slots=True)
class BasePoses:
    """Scored floor poses of the footprint frame, best first (only reaching ones).

    ``x_m``, ``y_m`` are floor-cell centres, ``yaw_rad`` the yaw-bin centre in (-π, π],
    ``score`` in (0, 1]; ``cell_m`` and ``yaw_step_rad`` give the grid.
    """

    x_m: np.ndarray
    y_m: np.ndarray
    yaw_rad: np.ndarray
    score: np.ndarray
    cell_m: float
    yaw_step_rad: float

    def __len__(self) -> int:
        return int(self.score.shape[0])

    def to_json(self, top: int | None = None) -> list[dict[str, float]]:
        """``[{"x", "y", "yaw", "score"}, ...]`` best first (``afford.reach/1``'s base_poses)."""
        n = len(self) if top is None else min(int(top), len(self))
        return [
            {
                "x": round(float(self.x_m[i]), 4),
                "y": round(float(self.y_m[i]), 4),
                "yaw": round(float(self.yaw_rad[i]), 4),
                "score": round(float(self.score[i]), 6),
            }
            for i in range(n)
        ]


def _rz(yaw: np.ndarray) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    R = np.zeros((len(yaw), 3, 3))
    R[:, 0, 0], R[:, 0, 1], R[:, 1, 0], R[:, 1, 1], R[:, 2, 2] = c, -s, s, c, 1.0
    return R


class _OneOptions(TypedDict):
    """The keywords of `_one` shared by every grasp."""

    floor_m: float
    cell_m: float
    n_yaw: int
    free_orientation: bool


def _one(
    m: ReachMap,
    T_world_grasp: np.ndarray,
    *,
    floor_m: float,
    cell_m: float,
    n_yaw: int,
    free_orientation: bool = False,
) -> tuple[np.ndarray, np.ndarray]:
    """Floor-cell keys and scores (sorted by key, max over coinciding cells) for one grasp."""
    g = m.grid
    nx, ny, nz = g.shape
    h = T_world_grasp[2, 3] - floor_m
    iz = int(np.floor((h - g.lo_m[2]) / g.voxel_m))
    empty = np.zeros(0, np.int64), np.zeros(0)
    if not 0 <= iz < nz or len(m.keys) == 0:
        return empty
    yaw = np.arange(n_yaw) * (2 * np.pi / n_yaw)
    if free_orientation:  # every orientation bin at that height, seen from every yaw
        start = (np.arange(g.n_orientations) * nz + iz) * nx * ny
    else:
        Rz = _rz(yaw)
        start = (
            (g.orientation_index(np.transpose(Rz, (0, 2, 1)) @ T_world_grasp[:3, :3]) * nz + iz)
            * nx
            * ny
        )
    lo = np.searchsorted(m.keys, start)
    n = np.searchsorted(m.keys, start + nx * ny) - lo
    if n.sum() == 0:
        return empty
    run = np.repeat(np.arange(len(start)), n)
    idx = np.repeat(lo - np.cumsum(n) + n, n) + np.arange(n.sum())
    rem = m.keys[idx] - start[run]
    if free_orientation:
        k_yaw = np.repeat(np.arange(n_yaw)[None, :], len(idx), axis=0).ravel()
        idx, rem = np.repeat(idx, n_yaw), np.repeat(rem, n_yaw)
    else:
        k_yaw = run
    tcp_xy = np.asarray(g.lo_m[:2]) + (np.column_stack([rem // ny, rem % ny]) + 0.5) * g.voxel_m
    c, s = np.cos(yaw[k_yaw]), np.sin(yaw[k_yaw])
    bx = T_world_grasp[0, 3] - (c * tcp_xy[:, 0] - s * tcp_xy[:, 1])
    by = T_world_grasp[1, 3] - (s * tcp_xy[:, 0] + c * tcp_xy[:, 1])
    fx = np.floor(bx / cell_m).astype(np.int64) + _OFF
    fy = np.floor(by / cell_m).astype(np.int64) + _OFF
    key = (fx * (2 * _OFF) + fy) * n_yaw + k_yaw
    hits = m.hits[idx].astype(np.float64)
    if free_orientation:  # a floor cell's score: hits summed over the orientations it reaches
        order = np.argsort(key, kind="stable")
        key, hits = key[order], hits[order]
        first = np.flatnonzero(np.r_[True, key[1:] != key[:-1]])
        key, total = key[first], np.add.reduceat(hits, first)
        return key, total / total.max()
    score = hits / float(m.hits.max())
    order = np.lexsort((-score, key))  # per floor cell, the best map cell first
    key, score = key[order], score[order]
    first = np.r_[True, key[1:] != key[:-1]]
    return key[first], score[first]


def query_base_poses(
    maps: ReachMap | Sequence[ReachMap],
    T_world_grasps: np.ndarray | Sequence[np.ndarray],
    *,
    floor_m: float = 0.0,
    cell_m: float | None = None,
    n_yaw: int = 64,
    free_orientation: bool = False,
) -> BasePoses:
    """Floor poses from which every grasp is reachable, best first.

    Parameters
    ----------
    maps : ReachMap or sequence of ReachMap
        One map, used for every grasp, or one per grasp (left and right hand of a bimanual
        action).
    T_world_grasps : (4, 4) or sequence of (4, 4) arrays
        Desired tool poses (the grasp points' hand poses) in a frame with z up; the robot
        stands on the floor ``z = floor_m``.
    floor_m : float
        Height of the floor in that frame, metres.
    cell_m : float, optional
        Floor-grid cell, metres; default the first map's voxel.
    n_yaw : int
        Yaw bins over the full turn (64: 5.6°).
    free_orientation : bool
        Only the grasps' positions count (any hand orientation): the best orientation bin.

    Returns
    -------
    BasePoses
        Empty when no floor pose reaches every grasp (a pose 3 m up, for example).
    """
    T = np.asarray(T_world_grasps, float)
    T = T.reshape(-1, 4, 4)
    maps = [maps] * len(T) if isinstance(maps, ReachMap) else list(maps)
    if len(maps) != len(T):
        raise ValueError(f"{len(maps)} maps for {len(T)} grasps")
    cell = float(cell_m or maps[0].grid.voxel_m)
    opts: _OneOptions = {
        "floor_m": floor_m,
        "cell_m": cell,
        "n_yaw": n_yaw,
        "free_orientation": free_orientation,
    }
    key, score = _one(maps[0], T[0], **opts)
    logsum = np.log(np.maximum(score, 1e-300))
    for m, Tg in zip(maps[1:], T[1:], strict=True):
        k2, s2 = _one(m, Tg, **opts)
        common, i1, i2 = np.intersect1d(key, k2, assume_unique=True, return_indices=True)
        key, logsum = common, logsum[i1] + np.log(s2[i2])
    score = np.exp(logsum / len(T)) if len(key) else np.zeros(0)
    order = np.lexsort((key, -score))
    key, score = key[order], score[order]
    return _poses(key, score, cell, n_yaw)


def query_base_poses_any(
    reach_map: ReachMap,
    T_world_grasps: np.ndarray,
    *,
    floor_m: float = 0.0,
    cell_m: float | None = None,
    n_yaw: int = 64,
) -> tuple[BasePoses, np.ndarray]:
    """Floor poses from which *any one* of several grasps is reachable (one hand), best first.

    Returns the poses and, per pose, the index of the grasp that scores best there. A floor
    cell's score is its best grasp's (:func:`query_base_poses` for each grasp alone).
    """
    T = np.asarray(T_world_grasps, float).reshape(-1, 4, 4)
    cell = float(cell_m or reach_map.grid.voxel_m)
    parts = [_one(reach_map, t, floor_m=floor_m, cell_m=cell, n_yaw=n_yaw) for t in T]
    key = np.concatenate([p[0] for p in parts]) if parts else np.zeros(0, np.int64)
    score = np.concatenate([p[1] for p in parts]) if parts else np.zeros(0)
    which = np.repeat(np.arange(len(parts)), [len(p[0]) for p in parts])
    order = np.lexsort((which, -score, key))
    key, score, which = key[order], score[order], which[order]
    first = np.r_[True, key[1:] != key[:-1]] if len(key) else np.zeros(0, bool)
    key, score, which = key[first], score[first], which[first]
    order = np.lexsort((key, -score))
    key, score, which = key[order], score[order], which[order]
    return _poses(key, score, cell, n_yaw), which


def _poses(key: np.ndarray, score: np.ndarray, cell: float, n_yaw: int) -> BasePoses:
    k_yaw = key % n_yaw
    fxy = key // n_yaw
    fx, fy = fxy // (2 * _OFF) - _OFF, fxy % (2 * _OFF) - _OFF
    yaw = k_yaw * (2 * np.pi / n_yaw)
    yaw = np.where(yaw > np.pi, yaw - 2 * np.pi, yaw)
    return BasePoses((fx + 0.5) * cell, (fy + 0.5) * cell, yaw, score, cell, 2 * np.pi / n_yaw)


def base_transform(x_m: float, y_m: float, yaw_rad: float) -> np.ndarray:
    """``T_floor_base`` of a robot standing at (x, y) on the floor, facing ``yaw`` about up."""
    T = np.eye(4)
    T[:3, :3] = _rz(np.array([yaw_rad]))[0]
    T[:2, 3] = (x_m, y_m)
    return T


def reachable_from(m: ReachMap, T_floor_base: np.ndarray, T_floor_grasp: np.ndarray) -> np.ndarray:
    """(M,) bool: which of (M, 4, 4) grasp poses the map's hand reaches with the robot's
    footprint at ``T_floor_base`` (the forward question; :func:`query_base_poses` asks the
    inverse one). A grasp is reached when its cell of the map was reached by a sample."""
    T_base_grasp = np.linalg.inv(np.asarray(T_floor_base, float)) @ np.asarray(T_floor_grasp, float)
    return m.reachable(T_base_grasp.reshape(-1, 4, 4))
