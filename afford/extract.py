"""One call from a scene to its ``afford.extract/1`` result: the CLI and the HTTP API both use it.

:func:`run_extract` loads a scene (any format :func:`afford.geometry.io.load_scene` reads, or an
already loaded :class:`~afford.geometry.scene.Scene`), runs Algorithm 1
(:func:`afford.geometry.decompose.extract_primitives`), optionally evaluates affordance rules on the
primitives (:mod:`afford.engine`), and returns an :class:`ExtractResult` whose
:meth:`~ExtractResult.to_json` is the output contract::

    {"schema": "afford.extract/1",
     "input": {"path", "format", "n_points", "n_valid", ...loader details},
     "up": [x, y, z], "up_source": "given" | "manifest" | "camera_poses" | "estimated" | "default",
     "timings_s": {"load": s, <extraction stages>: s, ["rules": s,] "total": s},
     "primitives": [{"id", "type", "n_points", "params": {...}}, ...],
     "hypotheses": [...]}

Per-point outputs (``extraction.labels``, ``extraction.segments``) are (N,) int32 arrays over the
input points in file order, invalid points included (label -1).
"""

from __future__ import annotations

import dataclasses
import math
import os
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from afford.errors import AffordError

if TYPE_CHECKING:  # heavy modules are imported when used
    from afford.geometry.decompose import Extraction, ExtractParams
    from afford.geometry.scene import Scene

SCHEMA = "afford.extract/1"
"""Schema string of :meth:`ExtractResult.to_json`; bump it on any incompatible change."""

TOP_LEVEL_KEYS = ("schema", "input", "up", "up_source", "timings_s", "primitives", "hypotheses")
"""The keys of the ``afford.extract/1`` document, in order."""

UpArg = None | str | Sequence[float]

__all__ = ["SCHEMA", "TOP_LEVEL_KEYS", "ExtractResult", "jsonable", "run_extract"]


@dataclass(frozen=True, eq=False)
class ExtractResult:
    """What :func:`run_extract` found in one scene.

    Attributes
    ----------
    scene : Scene
        The loaded scene (points in file order, up direction and how it was obtained).
    extraction : Extraction
        Algorithm 1's output: ``primitives``, per-point ``labels`` (and ``segments``), timings.
    hypotheses : tuple
        Affordance hypotheses from the rules (each with ``to_json()``); empty without rules.
    timings_s : dict of str to float
        Wall time per stage in seconds: ``load``, the extraction stages, ``rules`` (with rules)
        and ``total``.
    rules_path : str or None
        The rule file evaluated, if any.
    grasp_points : dict of int to GraspPoints, optional
        Per primitive id, with a robot (:func:`afford.geometry.grasp.grasp_points`).
    placements : dict of str to list, optional
        Per hypothesis id, with a robot and a map: the best floor placements
        (:func:`afford.grasping.placements_of`).
    reachable_grasp_points : dict of str to list of int, optional
        Per hypothesis id, with a robot, a map and where it stands: the indices of the
        primitive's grasp points the hand reaches from there.
    """

    scene: Scene
    extraction: Extraction
    hypotheses: tuple[Any, ...] = ()
    timings_s: dict[str, float] = field(default_factory=dict)
    rules_path: str | None = None
    grasp_points: dict[int, Any] | None = None
    placements: dict[str, list[dict[str, Any]]] | None = None
    reachable_grasp_points: dict[str, list[int]] | None = None

    @property
    def primitives(self) -> tuple[Any, ...]:
        """The extracted primitives (``Plane`` / ``Cylinder`` / ``Sphere``)."""
        return tuple(self.extraction.primitives)

    @property
    def labels(self) -> np.ndarray:
        """(N,) int32 primitive id per input point, -1 where none."""
        return np.asarray(self.extraction.labels, dtype=np.int32)

    def to_json(self) -> dict[str, Any]:
        """The ``afford.extract/1`` document (plain JSON types; non-finite floats become null)."""
        scene = self.scene
        source = dict(scene.source) if scene.source else {}
        inp: dict[str, Any] = {
            "path": source.pop("path", None),
            "format": source.pop("format", None),
            "n_points": scene.n_points,
            "n_valid": scene.n_valid,
        }
        source.pop("n_points", None)
        source.pop("n_valid", None)
        inp.update(source)
        inp["camera_origins_known"] = scene.camera_origins_known
        inp["extract_params"] = dataclasses.asdict(self.extraction.params)
        if self.rules_path is not None:
            inp.setdefault("rules", self.rules_path)
        doc = {
            "schema": SCHEMA,
            "input": inp,
            "up": [float(v) for v in np.asarray(scene.up, dtype=float).reshape(3)],
            "up_source": scene.up_source,
            "timings_s": {k: round(float(v), 6) for k, v in self.timings_s.items()},
            "primitives": [self._primitive_json(p) for p in self.extraction.primitives],
            "hypotheses": [self._hypothesis_json(h) for h in self.hypotheses],
        }
        return jsonable(doc)

    def _primitive_json(self, p: Any) -> dict[str, Any]:
        doc = p.to_json()
        if self.grasp_points is not None and p.id in self.grasp_points:
            doc["grasp_points"] = self.grasp_points[p.id].to_json()
        return doc

    def _hypothesis_json(self, h: Any) -> dict[str, Any]:
        doc = h.to_json()
        if self.placements is not None:
            doc["placements"] = self.placements.get(h.id, [])
        if self.reachable_grasp_points is not None:
            doc["reachable_grasp_points"] = self.reachable_grasp_points.get(h.id, [])
        return doc


def jsonable(obj: Any) -> Any:
    """``obj`` with numpy scalars/arrays, paths and tuples turned into plain JSON types.

    Non-finite floats become ``None`` so that the document is strict JSON.
    """
    if isinstance(obj, Mapping):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (str, bool)) or obj is None:
        return obj
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        value = float(obj)
        return value if math.isfinite(value) else None
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, (list, tuple, set, frozenset)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, os.PathLike):
        return os.fspath(obj)
    if hasattr(obj, "to_json"):
        return jsonable(obj.to_json())
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return jsonable(dataclasses.asdict(obj))
    return str(obj)


def _parse_up(up: UpArg) -> str | tuple[float, float, float] | None:
    """Validate ``up``: None, ``"auto"``, a ``"x,y,z"`` string or three numbers (not all zero)."""
    if up is None:
        return None
    if isinstance(up, str):
        text = up.strip().lower()
        if text == "auto":
            return "auto"
        parts: list[str] | list[float] = text.replace(" ", "").split(",")
    else:
        parts = list(up)
    try:
        vec = tuple(float(p) for p in parts)
    except (TypeError, ValueError):
        raise AffordError(f"up: expected 'auto' or three numbers x,y,z, got {up!r}") from None
    if len(vec) != 3 or not all(math.isfinite(v) for v in vec):
        raise AffordError(f"up: expected 'auto' or three finite numbers x,y,z, got {up!r}")
    if math.hypot(*vec) < 1e-12:
        raise AffordError(f"up: the zero vector has no direction ({up!r})")
    return vec  # type: ignore[return-value]


def _with_up(scene: Scene, up: str | tuple[float, float, float] | None) -> Scene:
    """Apply an explicit up direction to an already loaded scene."""
    if up is None:
        return scene
    if up == "auto":
        from afford.geometry.up import resolve_up

        frame = scene.source.get("frame") if scene.source else None
        frame = frame if isinstance(frame, str) else None
        vec, source = resolve_up(scene.points, scene.valid, up="auto", frame=frame)
        return dataclasses.replace(scene, up=np.asarray(vec, dtype=float), up_source=source)
    vec = np.asarray(up, dtype=float)
    return dataclasses.replace(scene, up=vec / np.linalg.norm(vec), up_source="given")


def _load(path: Path, *, up, scale, columns, progress) -> Scene:
    """Load a scene; RGB-D frames without camera poses are registered first (afford register)."""
    from afford.geometry.io import SceneReadError, load_frames, load_scene

    frames = load_frames(path) if path.is_dir() else None
    if frames is None or frames.poses is not None or len(frames) < 2:
        return load_scene(path, up=up, scale=scale, columns=columns)
    if scale is not None:
        raise SceneReadError(
            path, "scale applies to cloud files; depth frames carry their own depth scale"
        )
    if columns is not None:
        raise SceneReadError(path, "columns apply to raw .bin cloud files, not to depth frames")
    from afford.geometry.register import fuse_registered, register_frames

    n = len(frames)
    result = register_frames(
        frames, progress=lambda i, total: progress("register", i / (total or n))
    )
    if not np.isfinite(result.poses).all(axis=(1, 2)).any():
        raise SceneReadError(path, "no frame could be tracked; see `afford register` for details")
    scene = fuse_registered(frames, result.poses)
    return _with_up(scene, up)


def _make_params(params: ExtractParams | Mapping[str, Any] | None) -> ExtractParams:
    """``params`` as :class:`ExtractParams`; None gives its defaults (``path="auto"`` with the
    grid path's clutter stages: what ``afford extract`` runs without flags)."""
    from afford.geometry.decompose import ExtractParams

    if params is None:
        return ExtractParams()
    if not isinstance(params, Mapping):
        return params

    names = {f.name for f in dataclasses.fields(ExtractParams)}
    unknown = sorted(set(params) - names)
    if unknown:
        raise AffordError(f"unknown extraction parameter(s): {', '.join(unknown)}")
    try:
        return ExtractParams(**dict(params))
    except (TypeError, ValueError) as exc:  # a bad value: the message names the field
        raise AffordError(f"extraction parameter {exc}") from None


def _decomposition(scene: Scene, params: ExtractParams, segments) -> Callable[..., Any]:
    """The extraction ``params.path`` picks for ``scene``, importing only what it needs: the
    organised-frame path (:mod:`afford.geometry.organised`) leaves open3d and most of scipy
    unloaded. A given segmentation (``segmentation="lccp"``) always takes the points path."""
    from afford.geometry.organised import takes_grid  # light: the grid's shape, no pipeline

    try:
        grid = takes_grid(scene, params.path, segments)
    except ValueError as exc:
        where = scene.source.get("path") if scene.source else None
        raise AffordError(f"{where}: {exc}" if where else str(exc)) from None
    if grid:  # segments is None here: the grid path takes none
        from afford.geometry.organised import extract_organised

        return lambda scene, *, segments, **kw: extract_organised(scene, **kw)
    from afford.geometry.decompose import extract_primitives

    return extract_primitives


def _what_runs(scene: Scene, params: ExtractParams, segments) -> ExtractParams:
    """``params`` as the extraction runs them, for the JSON's ``extract_params``: ``path`` the
    decomposition chosen (``"auto"`` resolved), ``grid_clutter`` false off the grid path."""
    from afford.geometry.organised import takes_grid

    path = "grid" if takes_grid(scene, params.path, segments) else "points"
    clutter = params.grid_clutter and path == "grid"
    if (path, clutter) == (params.path, params.grid_clutter):
        return params
    return dataclasses.replace(params, path=path, grid_clutter=clutter)


def run_extract(
    scene: str | os.PathLike[str] | Scene,
    *,
    up: UpArg = None,
    scale: float | None = None,
    columns: str | Sequence[str] | None = None,
    seed: int = 0,
    rules: str | os.PathLike[str] | Any | None = None,
    params: ExtractParams | Mapping[str, Any] | None = None,
    segmentation: str = "euclidean",
    progress: Callable[[str, float], None] | None = None,
    startup_s: float | None = None,
    robot: str | os.PathLike[str] | Any | None = None,
    reach_map: str | os.PathLike[str] | None = None,
    robot_base: Sequence[float] | None = None,
) -> ExtractResult:
    """Load a scene, extract its primitives (Algorithm 1) and, with rules, its hypotheses.

    Parameters
    ----------
    scene : path or Scene
        A cloud file (PLY, PCD, XYZ/TXT, NPY), a folder with a ``scene.yaml`` manifest, or an
        already loaded scene.
    up : None, "auto", "x,y,z" or (3,) floats
        Up direction: None takes the manifest's / camera poses' / loader default, ``"auto"``
        estimates it from the dominant horizontal support plane, a vector is used as given.
    scale : float, optional
        Factor from file units to metres (0.001 for millimetres); only with a path.
    columns : str or sequence of str, optional
        Column layout of a raw little-endian float32 ``.bin`` cloud, e.g. ``"x,y,z,intensity"``
        (see :func:`afford.geometry.io.load_scene`); only with a path.
    seed : int
        RANSAC seed; the same seed gives the same output.
    rules : path or rule set, optional
        Affordance rules (``.aff``) evaluated on the primitives; None gives no hypotheses.
    params : ExtractParams or mapping, optional
        Tuning parameters of Algorithm 1 (a mapping is passed to ``ExtractParams(**params)``);
        None takes the documented defaults, the same as ``afford extract`` without flags:
        ``path="auto"`` (the grid path with its clutter stages on one organised frame, the
        points path on every other scene). ``{"path": "points"}`` takes the points path
        everywhere.
    segmentation : {"euclidean", "lccp"}
        The segments Algorithm 1 runs on: Euclidean connected components of the voxel cloud
        (default; measured best on the generated scenes), or LCCP part segmentation
        (:func:`afford.geometry.segment.lccp`, Stein et al. 2014).
    progress : callable(stage, done), optional
        Called with a stage name and its completion in [0, 1].
    startup_s : float, optional
        Seconds the calling process spent before this call (interpreter start, imports); the
        command line passes it so that ``timings_s["total"]`` is what the user waited. It is
        recorded as ``timings_s["startup"]``; ``timings_s["setup"]`` is this call's own time
        before loading (argument checks, imports) outside ``rules``.
    robot : path or rule set, optional
        A rule file with a robot block (``rules/robots/talos.aff``): every primitive gets
        ``grasp_points``; without ``rules`` its rules are the ones evaluated.
    reach_map : path, optional
        A map from ``afford reach build`` for that robot (needs ``robot``): every hypothesis gets
        ``placements``, the best floor poses from which the hand reaches one of its grasp points.
    robot_base : (x, y, yaw), optional
        Where the robot stands now (metres and radians of its footprint in the floor frame of
        ``placements``; needs ``reach_map``): every hypothesis gets ``reachable_grasp_points``,
        the indices of its primitive's grasp points the hand reaches from there.

    Returns
    -------
    ExtractResult
        Use ``.to_json()`` for the ``afford.extract/1`` document.

    Raises
    ------
    afford.geometry.io.SceneReadError
        The scene cannot be read (names the file, line and field).
    afford.engine.RuleError
        The rule file does not parse or check.
    afford.errors.AffordError
        Bad parameters (``up``, ``scale``, ``params``); every error above derives from it.
    """
    t_start = time.perf_counter()
    report = progress if progress is not None else (lambda stage, done: None)
    up_arg = _parse_up(up)
    if scale is not None and not (
        isinstance(scale, (int, float)) and math.isfinite(scale) and scale > 0
    ):
        raise AffordError(f"scale: expected a positive number, got {scale!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
        raise AffordError(f"seed: expected an integer, got {seed!r}")
    extract_params = _make_params(params)
    if segmentation not in ("euclidean", "lccp"):
        raise AffordError(f"segmentation: expected 'euclidean' or 'lccp', got {segmentation!r}")

    # Rules first: a typo in the rule file should not cost a whole extraction.
    ruleset, rules_path = None, None
    t_rules_load = 0.0
    if rules is not None:
        from afford import engine

        t0 = time.perf_counter()
        if isinstance(rules, (str, os.PathLike)):
            rules_path = os.fspath(rules)
            ruleset = engine.load_rules(rules_path)
        else:
            ruleset = rules
            rules_path = getattr(rules, "path", None)
            rules_path = None if rules_path is None else os.fspath(rules_path)
        t_rules_load = time.perf_counter() - t0
    robot_ctx = None
    if robot_base is not None:
        values = [float(v) for v in robot_base]
        if len(values) != 3 or not all(math.isfinite(v) for v in values):
            raise AffordError(
                f"robot_base: expected x, y, yaw (3 finite numbers), got {robot_base!r}"
            )
        if reach_map is None:
            raise AffordError("robot_base: where the robot stands needs a reachability map (--map)")
        base = (values[0], values[1], values[2])
    if reach_map is not None and robot is None:
        raise AffordError(f"{os.fspath(reach_map)}: a reachability map needs a robot (--robot)")
    if robot is not None:
        from afford import engine
        from afford.grasping import RobotContext

        robot_rules = (
            engine.load_rules(os.fspath(robot)) if isinstance(robot, (str, os.PathLike)) else robot
        )
        robot_ctx = RobotContext.load(
            robot_rules, None if reach_map is None else os.fspath(reach_map)
        )
        if ruleset is None:
            ruleset, rules_path = robot_rules, getattr(robot_rules, "path", None)

    # Checks, the parameter classes' imports and the rule engine's: what no stage below counts.
    timings: dict[str, float] = {"setup": time.perf_counter() - t_start - t_rules_load}
    report("load", 0.0)
    t0 = time.perf_counter()
    if isinstance(scene, (str, os.PathLike)):
        loaded = _load(Path(scene), up=up_arg, scale=scale, columns=columns, progress=report)
    else:
        if scale is not None:
            raise AffordError("scale applies when reading a file; this scene is already loaded")
        if columns is not None:
            raise AffordError("columns apply when reading a file; this scene is already loaded")
        loaded = _with_up(scene, up_arg)
    timings["load"] = time.perf_counter() - t0
    report("load", 1.0)

    segments = None
    if segmentation == "lccp":
        from afford.geometry.segment import lccp

        report("segment", 0.0)
        t0 = time.perf_counter()
        segments = lccp(loaded.points, camera_origins=loaded.viewpoints())
        timings["segment"] = time.perf_counter() - t0
        report("segment", 1.0)

    report("prepare", 0.0)  # importing the fitting stack (scipy, open3d) takes a moment
    t0 = time.perf_counter()
    extract_primitives = _decomposition(loaded, extract_params, segments)
    timings["prepare"] = time.perf_counter() - t0
    extract_params = _what_runs(loaded, extract_params, segments)

    try:
        extraction = extract_primitives(
            loaded, params=extract_params, seed=int(seed), segments=segments, progress=progress
        )
    except ValueError as exc:
        # Algorithm 1 rejects the scene itself (too few valid points, ...): name the input.
        where = loaded.source.get("path") if loaded.source else None
        if type(exc) is ValueError and where and str(where) not in str(exc):
            raise AffordError(f"{where}: {exc}") from exc
        raise
    for stage, seconds in dict(getattr(extraction, "timings_s", {}) or {}).items():
        if stage in ("load", "total", "rules"):
            stage = f"extract_{stage}"
        timings[str(stage)] = float(seconds)

    hypotheses: tuple[Any, ...] = ()
    if ruleset is not None:
        from afford import engine

        report("rules", 0.0)
        t0 = time.perf_counter()
        hypotheses = tuple(engine.evaluate(ruleset, extraction.primitives, up=loaded.up))
        timings["rules"] = t_rules_load + time.perf_counter() - t0
        report("rules", 1.0)
    grasps, placements, reachable = None, None, None
    if robot_ctx is not None:
        from afford.grasping import floor_frame, grasp_points_of, placements_of

        report("grasp points", 0.0)
        t0 = time.perf_counter()
        grasps = grasp_points_of(loaded, extraction, spacing_m=robot_ctx.spec.grasp_spacing_m)
        timings["grasp_points"] = time.perf_counter() - t0
        if robot_ctx.reach_map is not None:
            report("placements", 0.0)
            t0 = time.perf_counter()
            T_world_floor, _ = floor_frame(loaded.up, extraction.primitives)
            per_primitive: dict[int, list[dict[str, Any]]] = {}
            placements = {}
            for h in hypotheses:
                if h.primitive not in per_primitive:
                    per_primitive[h.primitive] = placements_of(
                        grasps[h.primitive], robot_ctx.reach_map, T_world_floor
                    )
                placements[h.id] = per_primitive[h.primitive]
            if robot_base is not None:
                from afford.grasping import reachable_grasp_points

                per_primitive_reach = {  # hypotheses of one primitive share its grasp points
                    pid: reachable_grasp_points(
                        grasps[pid], robot_ctx.reach_map, T_world_floor, base
                    )
                    for pid in {h.primitive for h in hypotheses}
                }
                reachable = {h.id: per_primitive_reach[h.primitive] for h in hypotheses}
            timings["placements"] = time.perf_counter() - t0
    timings["total"] = time.perf_counter() - t_start
    if startup_s is not None:
        timings = {"startup": float(startup_s), **timings}
        timings["total"] += float(startup_s)
    return ExtractResult(
        scene=loaded,
        extraction=extraction,
        hypotheses=hypotheses,
        timings_s=timings,
        rules_path=rules_path,
        grasp_points=grasps,
        placements=placements,
        reachable_grasp_points=reachable,
    )
