"""What perception says about the corridor: obstacle clusters, their primitives, candidates.

From one extraction (points, per-point primitive labels, hypotheses) the loop needs

- the *obstacles*: points above the floor that belong to no structure (floor, walls), grouped
  into connected clusters on a 2 cm voxel grid (26-neighbourhood); a primitive belongs to the
  cluster that holds most of its inliers;
- how much each cluster *disturbs* the corridor: its occupied voxels inside the corridor strip;
- the *candidates*: Push and Lift hypotheses on primitives of disturbing clusters, best first
  (most disturbing cluster; then a push that leads out of the corridor before a lift; then the
  nearest).

Only perceived data is used here: no simulation state.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from scipy import ndimage

from .world import Corridor

if TYPE_CHECKING:
    from afford.engine import Hypothesis
    from afford.geometry.primitives import Cylinder, Plane, Sphere

__all__ = ["Candidate", "Obstacles", "centre_of", "find_candidates", "find_obstacles"]

VOXEL_M = 0.02
FLOOR_CLEARANCE_M = 0.015
"""Points lower than this above the floor are floor (noise and all)."""
MIN_CLUSTER_VOXELS = 8
LATERAL_MIN = 0.7
"""A push counts as leading out of the corridor when its direction's sideways component is at
least this (cos 45°)."""


@dataclass(frozen=True, eq=False)
class Obstacles:
    """Obstacle clusters of one perception.

    Attributes
    ----------
    cluster : (N,) int32
        Cluster per input point (-1: floor, structure, invalid or too small a cluster).
    in_corridor_voxels : (K,) int
        Occupied voxels of each cluster inside the corridor.
    """

    cluster: np.ndarray
    in_corridor_voxels: np.ndarray

    @property
    def n_clusters(self) -> int:
        return len(self.in_corridor_voxels)

    @property
    def corridor_blocked(self) -> bool:
        return bool((self.in_corridor_voxels > 0).any())


def _structure_ids(primitives) -> set[int]:
    out = set()
    for p in primitives:
        att = getattr(p, "attachment", "") or ""
        if att.startswith("structure") or (p.type == "plane" and getattr(p, "area", 0) > 2.0):
            out.add(int(p.id))
    return out


def find_obstacles(points: np.ndarray, valid: np.ndarray, labels: np.ndarray, primitives,
                   corridor: Corridor) -> Obstacles:  # fmt: skip
    """Cluster the non-structure points above the floor (see the module text)."""
    labels = np.asarray(labels)
    struct = _structure_ids(primitives)
    keep = valid & (points[:, 2] > FLOOR_CLEARANCE_M)
    if struct:
        keep &= ~np.isin(labels, list(struct))
    idx = np.flatnonzero(keep)
    cluster = np.full(len(points), -1, dtype=np.int32)
    if idx.size == 0:
        return Obstacles(cluster, np.zeros(0, dtype=int))
    ijk = np.floor(points[idx] / VOXEL_M).astype(np.int64)
    lo = ijk.min(axis=0)
    ijk -= lo
    shape = tuple(ijk.max(axis=0) + 1)
    grid = np.zeros(shape, dtype=bool)
    grid[tuple(ijk.T)] = True
    lab, n = ndimage.label(grid, structure=np.ones((3, 3, 3), dtype=bool))
    sizes = np.bincount(lab.ravel(), minlength=n + 1)
    good = np.flatnonzero(sizes >= MIN_CLUSTER_VOXELS)
    good = good[good > 0]
    remap = np.full(n + 1, -1, dtype=np.int32)
    remap[good] = np.arange(len(good), dtype=np.int32)
    cluster[idx] = remap[lab[tuple(ijk.T)]]
    occ = np.argwhere(grid)
    occ_lab = remap[lab[tuple(occ.T)]]
    centres = (occ + lo + 0.5) * VOXEL_M
    inside = corridor.contains_xy(centres[:, :2]) & (occ_lab >= 0)
    counts = np.bincount(occ_lab[inside], minlength=len(good)) if len(good) else np.zeros(0)
    return Obstacles(cluster, np.asarray(counts, dtype=int))


@dataclass(frozen=True)
class Candidate:
    """A Push or Lift hypothesis on a primitive of an obstacle cluster."""

    hypothesis: Hypothesis
    primitive: Plane | Cylinder | Sphere
    cluster: int
    disturbance_voxels: int
    action: str  # "push" | "lift"
    direction: tuple[float, float, float]
    rank: int


def find_candidates(result, obstacles: Obstacles, *, skip=()) -> list[Candidate]:
    """Push/Lift candidates, best first; ``skip(hypothesis, primitive) -> bool`` drops some."""
    labels = np.asarray(result.labels)
    prims = {int(p.id): p for p in result.primitives}
    out = []
    for h in result.hypotheses:
        if h.affordance not in ("Push", "Lift"):
            continue
        p = prims[int(h.primitive)]
        own = obstacles.cluster[labels == p.id]
        own = own[own >= 0]
        if own.size == 0:
            continue
        c = int(np.bincount(own).argmax())
        dist = int(obstacles.in_corridor_voxels[c])
        if dist <= 0 or any(s(h, p) for s in skip):
            continue
        d = np.asarray(h.validation.get("direction") or (0.0, 0.0, 1.0), dtype=float)
        if h.affordance == "Push":
            if p.type != "plane":  # the hand pushes a face (`_push_point`); none on a curve
                continue
            flat = d.copy()
            flat[2] = 0.0
            if np.linalg.norm(flat) < 1e-6:
                continue
            flat /= np.linalg.norm(flat)
            if abs(flat[0]) < LATERAL_MIN:  # along the corridor: the object would stay in it
                continue
            action, rank, d = "push", 0, flat
        else:
            if p.type != "cylinder":  # a bimanual box lift is not simulated (docs/experiment.md)
                continue
            action, rank = "lift", 1
        out.append(Candidate(h, p, c, dist, action, (float(d[0]), float(d[1]), float(d[2])), rank))
    centre = {id(c): centre_of(c.primitive) for c in out}
    out.sort(key=lambda c: (-c.disturbance_voxels, c.rank, float(np.hypot(*centre[id(c)][:2]))))
    return out


def centre_of(p) -> np.ndarray:
    """A primitive's centroid (plane) or centre (cylinder, sphere), world frame, m."""
    return np.asarray(getattr(p, "centroid", None) or p.center, dtype=float)
