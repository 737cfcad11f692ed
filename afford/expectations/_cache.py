"""The extraction cache: perception runs once per scene content and extraction options.

An entry is keyed by the SHA-256 of

- the scene's content: every byte of a cloud file, or of every file under a scene folder (with
  its relative path); for ``generated:NAME?seed=S&views=V`` the text itself;
- the extraction options (``extract:`` of the expectation file, canonical JSON);
- the afford version and the source of ``afford.geometry`` and ``afford.extract`` (a change of the
  perception code re-runs perception; a change of the rules never does).

It holds ``result.json`` (up direction, primitives, timings; written with ``json``, never
pickled: a cache folder another user can write to must not be able to run code) and
``inliers.npz`` (the labelled points, float32, sorted by primitive, for ``contains``).
Entries are written to a temporary folder and renamed into place, so parallel runs never see a
half-written one. Default folder: ``$XDG_CACHE_HOME/afford/scenes`` or ``~/.cache/afford/scenes``.
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
import shutil
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ._schema import ExpectFile, ExtractOptions, SceneRef

CACHE_SCHEMA = "afford.scenecache/1"

__all__ = ["CachedScene", "SceneMissing", "default_cache_dir", "get_scene", "scene_key"]

EXTRACTIONS = {"count": 0}
"""Perception runs in this process (tests assert on it; the report has the per-scene hit record)."""


class SceneMissing(Exception):
    """The scene of an expectation file does not exist: the file is skipped, not failed."""


def default_cache_dir() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "afford" / "scenes"


def _hash_path(h: Any, path: Path) -> None:
    with open(path, "rb") as fh:
        for block in iter(functools.partial(fh.read, 1 << 20), b""):
            h.update(block)


def content_hash(ref: SceneRef) -> str:
    """SHA-256 of the scene's content (raises :class:`SceneMissing`)."""
    h = hashlib.sha256()
    if ref.generated is not None:
        h.update(f"generated:{ref.generated}?seed={ref.seed}&views={ref.views}".encode())
        return h.hexdigest()
    path = ref.path
    if path is None or not path.exists():
        raise SceneMissing(f"scene not found: {path}")
    if path.is_file():
        _hash_path(h, path)
        return h.hexdigest()
    files = sorted(p for p in path.rglob("*") if p.is_file())
    if not files:
        raise SceneMissing(f"scene folder is empty: {path}")
    for p in files:
        h.update(p.relative_to(path).as_posix().encode() + b"\0")
        _hash_path(h, p)
        h.update(b"\0")
    return h.hexdigest()


@functools.cache
def code_hash() -> str:
    """Hash of the perception code (afford version, afford.geometry and afford.extract sources)."""
    import afford
    import afford.extract
    import afford.geometry

    h = hashlib.sha256(str(getattr(afford, "__version__", "")).encode())
    root = Path(afford.geometry.__file__).parent
    for p in sorted(root.rglob("*.py")):
        h.update(p.relative_to(root).as_posix().encode())
        _hash_path(h, p)
    _hash_path(h, Path(afford.extract.__file__))
    return h.hexdigest()


def scene_key(ref: SceneRef, opts: ExtractOptions) -> str:
    """The cache key of a scene under extraction options (raises :class:`SceneMissing`)."""
    body = json.dumps(
        {"scene": content_hash(ref), "options": opts.key(), "code": code_hash()}, sort_keys=True
    )
    return hashlib.sha256(body.encode()).hexdigest()


def file_key(ef: ExpectFile) -> str:
    return scene_key(ef.scene, ef.extract)


@dataclass(frozen=True, eq=False)
class CachedScene:
    """One extracted scene as the checks need it."""

    key: str
    primitives: tuple[Any, ...]
    up: np.ndarray
    folder: Path | None
    hit: bool
    extract_s: float
    _points: Any = None  # (points, offsets) when kept in memory

    def inliers(self, pid: int) -> np.ndarray:
        """(M, 3) float32 inlier points of primitive ``pid``."""
        points, starts, ids = self._inlier_arrays()
        k = int(np.searchsorted(ids, pid))
        if k >= len(ids) or ids[k] != pid:
            return np.zeros((0, 3), np.float32)
        return points[starts[k] : starts[k + 1]]

    def _inlier_arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if self._points is None:
            assert self.folder is not None  # a scene without a folder keeps them in memory
            with np.load(self.folder / "inliers.npz", allow_pickle=False) as z:
                arrays = (z["points"], z["starts"], z["ids"])
            object.__setattr__(self, "_points", arrays)
        return self._points


def _sorted_inliers(points: np.ndarray, labels: np.ndarray, valid: np.ndarray):
    keep = (labels >= 0) & valid
    lab = labels[keep]
    order = np.argsort(lab, kind="stable")
    pts = np.ascontiguousarray(points[keep][order], dtype=np.float32)
    ids, counts = np.unique(lab[order], return_counts=True)
    starts = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    return pts, starts, ids.astype(np.int64)


def _primitives_from(docs: list[dict[str, Any]]) -> tuple[Any, ...]:
    """The primitives of a cache entry (``model_dump`` dicts), validated; a doc of no known
    ``type`` raises KeyError, a faulty one pydantic's ValidationError (a ValueError)."""
    from afford.geometry.primitives import KINDS

    return tuple(KINDS[d["type"]](**d) for d in docs)


def _extract(ef_scene: SceneRef, opts: ExtractOptions, progress: Any) -> Any:
    from afford.extract import run_extract

    EXTRACTIONS["count"] += 1
    params = dict(opts.params) or None
    if ef_scene.generated is not None:
        from afford.geometry.synthetic import make_scene

        scene = make_scene(ef_scene.generated, n_views=ef_scene.views, seed=ef_scene.seed).scene
        return run_extract(
            scene,
            progress=progress,
            up=opts.up,
            seed=opts.seed,
            segmentation=opts.segmentation,
            params=params,
        )
    assert ef_scene.path is not None  # a scene is generated or on disk (the schema checks)
    return run_extract(
        ef_scene.path,
        scale=opts.scale,
        progress=progress,
        up=opts.up,
        seed=opts.seed,
        segmentation=opts.segmentation,
        params=params,
    )


def _read(folder: Path, key: str) -> CachedScene | None:
    try:
        doc = json.loads((folder / "result.json").read_text(encoding="utf-8"))
        if doc.get("schema") != CACHE_SCHEMA or doc.get("key") != key:
            return None
        if not (folder / "inliers.npz").is_file():
            return None
        prims = _primitives_from(doc["primitives"])
    except (OSError, ValueError, KeyError, TypeError):
        return None  # unreadable or from another version: extract again
    up = np.asarray(doc["up"], dtype=float)
    return CachedScene(key, prims, up, folder, True, float(doc.get("extract_s", 0.0)))


def get_scene(
    ref: SceneRef, opts: ExtractOptions, cache_dir: Path | None, *, key: str | None = None,
    progress: Any = None,
) -> CachedScene:  # fmt: skip
    """The extracted scene from the cache, or extracted now and stored (``cache_dir=None``: no
    cache). Raises :class:`SceneMissing` when the scene is absent."""
    key = key or scene_key(ref, opts)
    folder = None if cache_dir is None else Path(cache_dir) / key[:2] / key
    if folder is not None and folder.is_dir():
        cached = _read(folder, key)
        if cached is not None:
            return cached
    t0 = time.perf_counter()
    result = _extract(ref, opts, progress)
    extract_s = time.perf_counter() - t0
    prims = tuple(result.primitives)
    up = np.asarray(result.scene.up, dtype=float)
    arrays = _sorted_inliers(result.scene.points, result.labels, result.scene.valid)
    if folder is not None:
        _store(folder, key, ref, opts, prims, up, arrays, extract_s)
    return CachedScene(key, prims, up, folder, False, extract_s, arrays)


def _store(folder, key, ref, opts, prims, up, arrays, extract_s) -> None:
    tmp = folder.parent / f".tmp-{key}-{os.getpid()}"
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    doc = {
        "schema": CACHE_SCHEMA,
        "key": key,
        "scene": ref.text,
        "options": opts.key(),
        "up": up.tolist(),
        "extract_s": extract_s,
        "primitives": [p.model_dump() for p in prims],
    }
    (tmp / "result.json").write_text(json.dumps(doc), encoding="utf-8")  # NaN kept as NaN
    points, starts, ids = arrays
    with open(tmp / "inliers.npz", "wb") as fh:
        np.savez(fh, points=points, starts=starts, ids=ids)
    shutil.rmtree(folder, ignore_errors=True)  # a stale or corrupt entry
    try:
        os.replace(tmp, folder)
    except OSError:  # another process stored it first
        shutil.rmtree(tmp, ignore_errors=True)
