"""Reachability maps: where (and in which orientation) a robot's tool frame can be.

Zacharias, Borst, Hirzinger, "Capturing robot workspace structure: representing robot
capabilities", IROS 2007; Vahrenkamp, Asfour, Dillmann, "Robot placement based on reachability
inversion", ICRA 2013 (Simox's ``WorkspaceRepresentation``). Joint configurations are sampled
uniformly within the limits; self-colliding ones are dropped; the tool pose ``T_footprint_tcp``
of each is binned in a 6-D grid of position voxels × orientation bins and hits are counted.

Departures: orientations are binned to the nearest of K near-uniform SO(3) prototypes (a
super-Fibonacci spiral, Alexa, CVPR 2022) by ``|q · p|`` instead of Simox's Euler-angle cells,
whose volume varies and which gimbal-lock. Collisions (Pinocchio / coal, the SRDF's disabled
pairs removed, a broad phase first) are checked only for samples that would fill a new cell —
one collision check costs tens of forward kinematics, so checking every sample would dominate;
hits in an already filled cell therefore include the few colliding samples (about 8 % for the
Talos arm). Sampling leaves holes at the workspace boundary.

The map is sparse: sorted cell keys ``((o · nz + iz) · nx + ix) · ny + iy`` (orientation and
height first, so an inverse query reads one contiguous run per yaw) with their hit counts.
"""

from __future__ import annotations

import json
import os
import zipfile
import zlib
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from ._model import Robot, RobotError, RobotSpec, load_robot

__all__ = ["MAP_SCHEMA", "ReachGrid", "ReachMap", "build_map", "orientation_bins"]

MAP_SCHEMA = "afford.reachmap/1"
_CHUNK = 25_000


def orientation_bins(n: int) -> np.ndarray:
    """(≈n, 4) near-uniform unit quaternions x, y, z, w with w ≥ 0 (one per rotation).

    A super-Fibonacci spiral of 2n points on S³ (Alexa, "Super-Fibonacci Spirals: Fast,
    Low-Discrepancy Sampling of SO(3)", CVPR 2022), of which the half with w ≥ 0 is kept.
    """
    m = 2 * int(n)
    s = np.arange(m) + 0.5
    phi, psi = np.sqrt(2.0), 1.533751168755204288118041
    r, R = np.sqrt(s / m), np.sqrt(1.0 - s / m)
    a, b = 2 * np.pi * s / phi, 2 * np.pi * s / psi
    q = np.column_stack([r * np.sin(a), r * np.cos(a), R * np.sin(b), R * np.cos(b)])
    return np.ascontiguousarray(q[q[:, 3] >= 0])


@dataclass(frozen=True, slots=True)
class ReachGrid:
    """The 6-D grid: voxels of ``voxel_m`` from ``lo_m`` (footprint frame), × orientation bins."""

    lo_m: tuple[float, float, float]
    voxel_m: float
    shape: tuple[int, int, int]  # nx, ny, nz
    orientations: np.ndarray  # (K, 4) x, y, z, w

    @property
    def n_orientations(self) -> int:
        return int(self.orientations.shape[0])

    def orientation_index(self, R: np.ndarray) -> np.ndarray:
        """(M,) bin of (M, 3, 3) rotations (q ≡ -q)."""
        q = Rotation.from_matrix(R).as_quat()
        return np.argmax(np.abs(q @ self.orientations.T), axis=1)

    def keys(self, T: np.ndarray) -> np.ndarray:
        """(M,) cell keys of (M, 4, 4) poses; -1 outside the grid."""
        ijk = np.floor((T[:, :3, 3] - np.asarray(self.lo_m)) / self.voxel_m).astype(np.int64)
        nx, ny, nz = self.shape
        ok = np.all((ijk >= 0) & (ijk < np.array(self.shape)), axis=1)
        out = np.full(len(T), -1, dtype=np.int64)
        if ok.any():
            o = self.orientation_index(T[ok, :3, :3])
            i, j, k = ijk[ok].T
            out[ok] = ((o * nz + k) * nx + i) * ny + j
        return out

    def to_header(self) -> dict[str, Any]:
        return {
            "lo_m": list(self.lo_m),
            "voxel_m": self.voxel_m,
            "shape": list(self.shape),
            "n_orientations": self.n_orientations,
            "orientation_bins": "super-fibonacci, w >= 0",
        }


def _grid_from_header(g: Any, orientations: Any, path: str) -> ReachGrid:
    """The grid of a map file's header; RobotError naming the field when it is not one."""
    if not isinstance(g, dict):
        raise RobotError(f"{path}: header field `grid`: expected an object")
    try:
        lo = tuple(float(v) for v in g["lo_m"])
        voxel = float(g["voxel_m"])
        shape = tuple(int(v) for v in g["shape"])
        q = np.asarray(orientations, float).reshape(-1, 4)
    except (KeyError, TypeError, ValueError, OverflowError) as exc:
        raise RobotError(f"{path}: header field `grid`: incomplete ({exc})") from None
    if len(lo) != 3 or not all(np.isfinite(lo)):
        raise RobotError(f"{path}: header field `grid.lo_m`: expected 3 finite numbers")
    if not (np.isfinite(voxel) and voxel > 0):
        raise RobotError(f"{path}: header field `grid.voxel_m`: {voxel!r}, expected > 0")
    if len(shape) != 3 or min(shape) < 1 or np.prod(shape, dtype=float) > 2.0**40:
        raise RobotError(f"{path}: header field `grid.shape`: {shape}, expected 3 counts >= 1")
    norms = np.linalg.norm(q, axis=1) if q.size else np.zeros(0)
    if len(q) == 0 or not np.all(np.abs(norms - 1.0) < 1e-3):
        raise RobotError(f"{path}: field `orientations`: expected unit quaternions (K, 4)")
    return ReachGrid(lo, voxel, shape, q)  # type: ignore[arg-type]


@dataclass(frozen=True)
class ReachMap:
    """Sparse hit counts of one tool frame over a :class:`ReachGrid`, with where it came from.

    ``header`` holds ``robot``, ``hand``, ``hand_frame``, ``urdf``, ``chain``, ``T_hand_tcp``,
    ``grid``, ``seed``, ``n_samples``, ``n_collision_checks``, ``n_colliding`` and ``schema``.
    """

    grid: ReachGrid
    keys: np.ndarray  # (C,) int64, sorted
    hits: np.ndarray  # (C,) uint32
    header: dict[str, Any]

    @property
    def robot(self) -> str:
        return str(self.header["robot"])

    def hits_at(self, T_footprint_tcp: np.ndarray) -> np.ndarray:
        """(M,) hit counts of the cells holding (M, 4, 4) or (4, 4) tool poses (0: unreached)."""
        T = np.asarray(T_footprint_tcp, float).reshape(-1, 4, 4)
        k = self.grid.keys(T)
        pos = np.clip(np.searchsorted(self.keys, k), 0, max(len(self.keys) - 1, 0))
        found = (k >= 0) & (len(self.keys) > 0) & (self.keys[pos] == k)
        return np.where(found, self.hits[pos] if len(self.keys) else 0, 0).astype(np.int64)

    def reachable(self, T_footprint_tcp: np.ndarray) -> np.ndarray:
        """(M,) bool: the tool pose's cell was reached by at least one sample."""
        return self.hits_at(T_footprint_tcp) > 0

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write a compressed ``.npz`` (``keys``, ``hits``, ``orientations``, ``header`` JSON)."""
        header = json.dumps(self.header, sort_keys=True)
        with open(path, "wb") as fh:  # exact file name (np.savez would append .npz)
            np.savez_compressed(
                fh,
                keys=self.keys,
                hits=self.hits,
                orientations=self.grid.orientations,
                header=np.array(header),
            )

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> ReachMap:
        """Read a map written by :meth:`save`; RobotError naming the file and field otherwise."""
        path = os.fspath(path)
        try:
            # our own handle: np.load leaks the one it opens when the zip directory is bad
            with open(path, "rb") as fh, np.load(fh, allow_pickle=False) as z:
                arrays = {k: z[k] for k in z.files}
        except FileNotFoundError:
            raise RobotError(f"{path}: no such file") from None
        except (OSError, ValueError, EOFError, zipfile.BadZipFile, zlib.error) as exc:
            why = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise RobotError(f"{path}: not a reachability map (.npz): {why}") from None
        except (NotImplementedError, RuntimeError) as exc:  # zipfile: unknown method, encrypted
            raise RobotError(f"{path}: not a reachability map (.npz): {exc}") from None
        for name in ("keys", "hits", "orientations", "header"):
            if name not in arrays:
                raise RobotError(f"{path}: not a reachability map: no array `{name}`")
        try:
            header = json.loads(str(arrays["header"]))
        except json.JSONDecodeError as exc:
            raise RobotError(f"{path}: field `header`: not JSON ({exc})") from None
        if not isinstance(header, dict):
            raise RobotError(f"{path}: field `header`: expected a JSON object")
        if header.get("schema") != MAP_SCHEMA:
            raise RobotError(
                f"{path}: header field `schema`: {header.get('schema')!r}, expected {MAP_SCHEMA}"
            )
        grid = _grid_from_header(header.get("grid"), arrays["orientations"], path)
        keys, hits = np.asarray(arrays["keys"], np.int64), np.asarray(arrays["hits"], np.uint32)
        if keys.shape != hits.shape or (len(keys) > 1 and np.any(np.diff(keys) <= 0)):
            raise RobotError(f"{path}: field `keys`: not sorted unique keys matching `hits`")
        return cls(grid, keys, hits, header)

    def check_robot(self, spec: RobotSpec, hand: str | None, *, path: str) -> None:
        """RobotError when the map was built for another robot, hand frame or tool offset."""
        want = {"robot": spec.name}
        if hand is not None:
            want["hand_frame"] = spec.hands.get(hand, "")
        for name, value in want.items():
            if self.header.get(name) != value:
                raise RobotError(
                    f"{path}: header field `{name}`: map built for {self.header.get(name)!r}, "
                    f"{spec.file} has {value!r}"
                )


# ----------------------------------------------------------------------------- building


def _grid_for(robot: Robot, *, voxel_m: float, n_orientations: int) -> ReachGrid:
    """A box around the first chain joint, as big as the chain can reach, on voxel multiples."""
    import pinocchio as pin

    m = robot.model
    data = m.createData()
    pin.forwardKinematics(m, data, pin.neutral(m))
    p0 = (robot.T_footprint_root @ np.append(data.oMi[1].translation, 1.0))[:3]
    links = [m.jointPlacements[j].translation for j in range(2, m.njoints)]
    reach = float(sum(np.linalg.norm(t) for t in links))
    reach += float(np.linalg.norm(m.frames[robot.hand_frame_id].placement.translation))
    reach += float(np.linalg.norm(robot.T_hand_tcp[:3, 3])) + voxel_m
    lo = np.floor((p0 - reach) / voxel_m) * voxel_m
    hi = np.ceil((p0 + reach) / voxel_m) * voxel_m
    shape = tuple(int(v) for v in np.round((hi - lo) / voxel_m))
    lo_m = (float(lo[0]), float(lo[1]), float(lo[2]))
    return ReachGrid(lo_m, float(voxel_m), shape, orientation_bins(n_orientations))  # type: ignore[arg-type]


class _Worker:
    """One process's robot, Pinocchio ``Data`` and collision state."""

    def __init__(self, robot: Robot) -> None:
        import pinocchio as pin

        self.pin = pin
        self.robot = robot
        self.data = robot.model.createData()
        self.gdata = pin.GeometryData(robot.collision_model)
        self.manager = pin.BroadPhaseManager_DynamicAABBTreeCollisionManager(
            robot.model, robot.collision_model, self.gdata
        )

    def fk(self, Q: np.ndarray) -> np.ndarray:
        pin, m, d, f = self.pin, self.robot.model, self.data, self.robot.hand_frame_id
        out = np.zeros((len(Q), 4, 4))
        for n, q in enumerate(Q):  # pin has no batched FK in Python: ~1.5 µs a call
            pin.forwardKinematics(m, d, q)
            out[n] = pin.updateFramePlacement(m, d, f).homogeneous
        return self.robot.T_footprint_root @ out @ self.robot.T_hand_tcp

    def collides(self, Q: np.ndarray) -> np.ndarray:
        pin, m, d = self.pin, self.robot.model, self.data
        return np.array([pin.computeCollisions(m, d, self.manager, q, True) for q in Q], bool)


_WORKER: _Worker | None = None
_PARENT_ROBOT: Robot | None = None  # inherited by forked workers: no second URDF load


def _init(spec: RobotSpec, hand: str) -> None:
    global _WORKER
    r = _PARENT_ROBOT
    if r is None or r.spec != spec or r.hand != hand:  # a spawned worker loads its own
        r = load_robot(spec, hand)
    _WORKER = _Worker(r)


def _fk(Q: np.ndarray) -> np.ndarray:
    assert _WORKER is not None
    return _WORKER.fk(Q)


def _collides(Q: np.ndarray) -> np.ndarray:
    assert _WORKER is not None
    return _WORKER.collides(Q)


def _samples(robot: Robot, seed: int, n_samples: int) -> list[np.ndarray]:
    """Joint configurations per chunk; chunk i draws from the i-th spawned seed (any process
    count gives the same samples)."""
    lo, hi = robot.lower_limits, robot.upper_limits
    sizes = [min(_CHUNK, n_samples - s) for s in range(0, n_samples, _CHUNK)]
    seqs = np.random.SeedSequence(seed).spawn(len(sizes))
    return [
        np.random.default_rng(s).uniform(lo, hi, (n, len(lo)))
        for s, n in zip(seqs, sizes, strict=True)
    ]


def build_map(
    robot: Robot,
    *,
    n_samples: int = 1_000_000,
    seed: int = 0,
    voxel_m: float = 0.05,
    n_orientations: int = 128,
    processes: int | None = None,
    progress: Any = None,
) -> ReachMap:
    """Sample ``n_samples`` configurations of ``robot``'s chain and count tool poses per cell.

    Parameters
    ----------
    robot : Robot
        From :func:`load_robot` (one hand's chain).
    n_samples : int, > 0
        Joint configurations drawn uniformly within the limits.
    seed : int
        The same seed builds the same map, whatever ``processes``.
    voxel_m : float, > 0
        Position voxel edge, metres (Simox uses about 5 cm).
    n_orientations : int, > 0
        Orientation bins (near-uniform over SO(3)); 128 bins: a bin reaches about 0.5 rad.
    processes : int, optional
        Worker processes (one Pinocchio ``Data`` each); default ``os.cpu_count()``; 1 runs in
        this process.
    progress : callable(stage, done), optional
        Called with ``("reach", fraction)``.
    """
    if n_samples <= 0 or voxel_m <= 0 or n_orientations <= 0:
        raise ValueError("n_samples, voxel_m and n_orientations must be > 0")
    grid = _grid_for(robot, voxel_m=voxel_m, n_orientations=n_orientations)
    chunks = _samples(robot, seed, n_samples)
    processes = processes or os.cpu_count() or 1
    keys = np.zeros(0, np.int64)
    hits = np.zeros(0, np.int64)
    checks = colliding = 0
    pool = None
    if processes > 1:
        global _PARENT_ROBOT
        _PARENT_ROBOT = robot
        pool = ProcessPoolExecutor(processes, initializer=_init, initargs=(robot.spec, robot.hand))
        fk_jobs = [pool.submit(_fk, Q) for Q in chunks]
        fk_result = lambda i: fk_jobs[i].result()  # noqa: E731
    else:
        local = _Worker(robot)
        fk_result = lambda i: local.fk(chunks[i])  # noqa: E731
    try:
        for i, Q in enumerate(chunks):
            k_all = grid.keys(fk_result(i))
            in_grid = np.flatnonzero(k_all >= 0)
            ck, first, count = np.unique(k_all[in_grid], return_index=True, return_counts=True)
            pos = np.clip(np.searchsorted(keys, ck), 0, max(len(keys) - 1, 0))
            old = (keys[pos] == ck) if len(keys) else np.zeros(len(ck), bool)
            hits[pos[old]] += count[old]
            new = np.flatnonzero(~old)
            if len(new):  # a cell's first sample decides whether the chunk fills it
                reps = Q[in_grid[first[new]]]
                if pool is not None:
                    jobs = [pool.submit(_collides, p) for p in np.array_split(reps, processes)]
                    hit = np.concatenate([j.result() for j in jobs])
                else:
                    hit = local.collides(reps)
                checks += len(reps)
                colliding += int(hit.sum())
                free = new[~hit]
                keys = np.concatenate([keys, ck[free]])
                hits = np.concatenate([hits, count[free]])
                order = np.argsort(keys, kind="stable")
                keys, hits = keys[order], hits[order]
            if progress is not None:
                progress("reach", (i + 1) / len(chunks))
    finally:
        if pool is not None:
            pool.shutdown(cancel_futures=True)
            _PARENT_ROBOT = None
    header = {
        "schema": MAP_SCHEMA,
        "robot": robot.spec.name,
        "rules": robot.spec.file,
        "urdf": robot.spec.urdf,
        "hand": robot.hand,
        "hand_frame": robot.hand_frame,
        "root": robot.spec.root,
        "chain": list(robot.chain),
        "T_hand_tcp": robot.T_hand_tcp.tolist(),
        "grid": grid.to_header(),
        "seed": int(seed),
        "n_samples": int(n_samples),
        "n_collision_checks": int(checks),
        "n_colliding": int(colliding),
    }
    return ReachMap(grid, keys, hits.astype(np.uint32), header)
