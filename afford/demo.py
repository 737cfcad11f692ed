"""``afford demo``: the pipeline on a built-in synthetic scene, scored against its ground truth.

:func:`run_demo` generates one of the paper's scenes (:mod:`afford.geometry.synthetic`, default the
Sec. III obstacle arrangement), saves it as a ``scene.yaml`` folder, runs
:func:`afford.extract.run_extract` on that folder exactly as ``afford extract`` would (with our
Table I rules, ``rules/whole_body.aff``, when :mod:`afford.engine` is available), and writes::

    OUT/scene/            the generated scene (scene.yaml + cloud.npy), for ``afford extract``
    OUT/extract.json      the afford.extract/1 document
    OUT/labels.npy        (N,) int32 primitive id per point of OUT/scene, -1 for none
    OUT/primitives.png    Fig. 3c-style figure
    OUT/segments.png      Fig. 3b-style figure (when the extraction reports segments)
    OUT/recovery.json     primitive recovery against the ground truth (precision, recall, F1)
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from afford.errors import AffordError
from afford.resources import default_rules_path

if TYPE_CHECKING:  # numpy and the extraction are imported by run_demo: `afford COMMAND` builds
    from afford.extract import ExtractResult  # its parser from this module's defaults

DEFAULT_SCENE = "obstacle"
DEFAULT_OUT = Path("demo-out")
GT_MIN_POINTS = 200
"""Ground-truth primitives with fewer input points than this are not counted (barely seen)."""

__all__ = ["DEFAULT_OUT", "DEFAULT_SCENE", "DemoResult", "default_rules_path", "run_demo"]


@dataclass(frozen=True, eq=False)
class DemoResult:
    """Outputs of :func:`run_demo`: the extraction, its recovery scores and the files written."""

    result: ExtractResult
    recovery: Any  # afford.geometry.recovery.Recovery
    files: dict[str, Path]
    scene_name: str


def _gt_types(synth: Any) -> list[str]:
    """Ground-truth type per ground-truth id (ids index ``synth.primitives``)."""
    prims = list(synth.primitives)
    ids = [int(getattr(p, "id", i)) for i, p in enumerate(prims)]
    types = ["none"] * (max(ids, default=-1) + 1)
    for i, p in zip(ids, prims, strict=True):
        types[i] = str(p.type)
    return types


def pred_types(primitives: Any) -> list[str]:
    """Predicted type per primitive id (labels hold ids)."""
    prims = list(primitives)
    types = ["none"] * (max((int(p.id) for p in prims), default=-1) + 1)
    for p in prims:
        types[int(p.id)] = str(p.type)
    return types


def run_demo(
    out: str | os.PathLike[str] = DEFAULT_OUT,
    *,
    scene: str = DEFAULT_SCENE,
    views: int = 3,
    seed: int = 0,
    width: int = 640,
    height: int = 480,
    rules: str | os.PathLike[str] | bool | None = True,
    figure: bool = True,
    progress: Callable[[str, float], None] | None = None,
    bare: bool = False,
) -> DemoResult:
    """Generate a synthetic scene, extract its primitives and score them against ground truth.

    Parameters
    ----------
    out : path
        Output folder, created if missing (its parent must exist).
    scene : str
        Name of a built-in scene (``afford.geometry.synthetic.SCENES``).
    views : int, >= 1
        Number of simulated RGB-D camera poses.
    seed : int
        Seed of the scene generator and of the extraction.
    width, height : int
        Simulated depth image size, pixels (640 x 480, Kinect v1).
    rules : path, True or None
        Rule file; True takes :func:`default_rules_path` when available, None/False none.
    figure : bool
        Write the PNG figures.
    progress : callable(stage, done), optional
        Progress callback.
    bare : bool
        Write and extract the scene as a bare fused cloud (``cloud.ply``, x y z only, no sensor
        positions: ``make_scene(..., bare=True)``), as a SLAM system hands it over.
    """
    import numpy as np
    from afford.extract import jsonable, run_extract
    from afford.geometry import synthetic
    from afford.geometry.recovery import primitive_recovery

    names = list(getattr(synthetic, "SCENES", []))
    if names and scene not in names:
        raise AffordError(f"--scene: unknown scene {scene!r}; choose from {', '.join(names)}")
    if isinstance(views, bool) or not isinstance(views, int) or views < 1:
        raise AffordError(f"--views: expected a positive integer, got {views!r}")
    out = Path(out)
    if not out.parent.is_dir():
        raise AffordError(f"--out {out}: folder {out.parent} does not exist")
    out.mkdir(exist_ok=True)

    report = progress if progress is not None else (lambda stage, done: None)
    report("generate", 0.0)
    synth = synthetic.make_scene(
        scene, n_views=views, width=width, height=height, seed=seed, bare=bare
    )
    scene_dir = out / "scene"
    synthetic.save_scene(synth, scene_dir)
    report("generate", 1.0)

    rules_path = default_rules_path() if rules is True else (rules or None)
    result = run_extract(scene_dir, seed=seed, rules=rules_path, progress=progress)
    labels = result.labels
    gt_labels = np.asarray(synth.labels)
    if gt_labels.shape != labels.shape:
        raise RuntimeError(
            f"ground truth has {gt_labels.shape[0]} labels but {scene_dir} loaded "
            f"{labels.shape[0]} points: the saved scene does not round-trip"
        )
    recovery = primitive_recovery(
        labels,
        pred_types(result.primitives),
        gt_labels,
        _gt_types(synth),
        gt_min_points=GT_MIN_POINTS,
    )

    files: dict[str, Path] = {"scene": scene_dir}
    files["json"] = out / "extract.json"
    files["json"].write_text(json.dumps(result.to_json(), indent=2, allow_nan=False) + "\n")
    files["labels"] = out / "labels.npy"
    with open(files["labels"], "wb") as fh:
        np.save(fh, labels.astype(np.int32))
    segments = getattr(result.extraction, "segments", None)
    if segments is not None:
        files["segments"] = out / "segments.npy"
        with open(files["segments"], "wb") as fh:
            np.save(fh, np.asarray(segments, dtype=np.int32))
    files["recovery"] = out / "recovery.json"
    files["recovery"].write_text(
        json.dumps(
            jsonable(
                {
                    "scene": scene,
                    "views": views,
                    "seed": seed,
                    "bare": bare,
                    "min_iou": 0.5,
                    "gt_min_points": GT_MIN_POINTS,
                    "precision": recovery.precision,
                    "recall": recovery.recall,
                    "f1": recovery.f1,
                    "n_predicted": recovery.n_predicted,
                    "n_ground_truth": recovery.n_ground_truth,
                    "matches": [
                        {"predicted": p, "ground_truth": g, "iou": iou}
                        for p, g, iou in recovery.matches
                    ],
                }
            ),
            indent=2,
        )
        + "\n"
    )
    if figure:
        from afford.figures import save_primitive_figure, save_segment_figure

        report("figure", 0.0)
        files["figure"] = out / "primitives.png"
        save_primitive_figure(
            result.scene,
            labels,
            result.primitives,
            files["figure"],
            title=f"afford demo: {scene} scene, {views} views, {len(result.primitives)} primitives "
            f"(F1 {recovery.f1:.2f} vs ground truth)",
        )
        if segments is not None:
            files["segments_figure"] = out / "segments.png"
            save_segment_figure(
                result.scene,
                segments,
                files["segments_figure"],
                title=f"afford demo: {scene} scene, segments",
            )
        report("figure", 1.0)
    return DemoResult(result=result, recovery=recovery, files=files, scene_name=scene)
