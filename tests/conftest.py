"""Shared fixtures: the recorded scenes under ../shared/scenes, skipped cleanly when absent."""

from __future__ import annotations

import functools
from pathlib import Path

import pytest

SCENES_DIR = Path(__file__).resolve().parents[1].parent / "shared" / "scenes"


@pytest.fixture(scope="session")
def scenes_dir() -> Path:
    """The real DEV scenes folder; tests that use it skip when it is absent."""
    if not (SCENES_DIR / "INDEX.yaml").is_file():
        pytest.skip(f"recorded scenes not found at {SCENES_DIR}")
    return SCENES_DIR


@pytest.fixture(scope="session")
def scene_path(scenes_dir: Path):
    """``scene_path("pcl_office1")`` -> that scene's folder, skipping if it is missing."""

    def get(scene_id: str) -> Path:
        path = scenes_dir / scene_id
        if not path.is_dir():
            pytest.skip(f"scene {scene_id} not found in {scenes_dir}")
        return path

    return get


@pytest.fixture(scope="session")
def generated():
    """``generated(name, seed)`` -> ``(SyntheticScene, Extraction)`` of a built-in scene seen
    by 3 views, extracted with the same seed; cached for the session (several test files score
    the same extractions)."""

    synthetic = pytest.importorskip("afford.geometry.synthetic")
    from afford.geometry.decompose import extract_primitives

    @functools.cache
    def get(name: str, seed: int):
        synth = synthetic.make_scene(name, n_views=3, seed=seed)
        return synth, extract_primitives(synth.scene, seed=seed)

    return get


@pytest.fixture(scope="session")
def depth_frame(tmp_path_factory) -> Path:
    """One generated RGB-D view on disk as a depth frame only (its manifest without the fused
    cloud and labels): one organised frame of 160 x 120, what the default path sends to the
    grid path. Shared: tests read it, never write into it."""
    import yaml

    synthetic = pytest.importorskip("afford.geometry.synthetic")
    folder = tmp_path_factory.mktemp("depth_frame")
    synthetic.save_scene(synthetic.make_scene("obstacle", n_views=1, width=160, height=120), folder)
    manifest = yaml.safe_load((folder / "scene.yaml").read_text())
    manifest["files"] = [f for f in manifest["files"] if f["role"] not in ("cloud", "labels")]
    (folder / "scene.yaml").write_text(yaml.safe_dump(manifest))
    for name in ("cloud.npy", "labels.npy"):
        (folder / name).unlink()
    return folder
