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
