"""Every script in ``examples/`` runs to the end, as a user would start it (small inputs)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"

# Arguments that keep each example small; ``{tmp}`` is a fresh folder. A new example must be
# listed here, so that CI runs it.
ARGS: dict[str, list[str]] = {
    "extract_scene.py": ["--out", "{tmp}"],
    "synthetic_scenes.py": ["--views", "1", "--width", "160", "--height", "120"],
}


def test_every_example_is_listed() -> None:
    assert sorted(p.name for p in EXAMPLES.glob("*.py")) == sorted(ARGS)


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(ARGS))
def test_example_runs(name: str, tmp_path: Path) -> None:
    args = [a.replace("{tmp}", str(tmp_path)) for a in ARGS[name]]
    proc = subprocess.run(
        [sys.executable, str(EXAMPLES / name), *args],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.strip(), f"{name} printed nothing"
