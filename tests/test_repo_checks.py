"""The habits CI enforces on the whole tree: ruff's lint and format, types of the public API.

These run the same tools a maintainer runs before committing (both come with the ``test``
extra), so a clean local ``pytest`` means a clean CI.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

# The engine and the modules a user imports first: their annotations are part of the API.
TYPED_PACKAGES = (
    "afford.errors",
    "afford.extract",
    "afford.cli",
    "afford.engine",
    "afford.validation",
    "afford.expectations",
    "afford.geometry.robot",
    "afford.experiment",
)


def _run(*args: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", *args],
        cwd=ROOT,
        capture_output=True,
        text=True,
        env=env,
        timeout=600,
    )


def test_ruff_check_is_clean() -> None:
    proc = _run("ruff", "check", "--no-cache", ".")
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_ruff_format_is_clean() -> None:
    proc = _run("ruff", "format", "--check", "--no-cache", ".")
    assert proc.returncode == 0, "run `ruff format .`:\n" + proc.stdout + proc.stderr


@pytest.mark.slow
def test_public_api_type_checks() -> None:
    # mypy cannot run the editable install's import hook: scripts/typing_tree.py lays out the
    # installed package as links (build/typing), which [tool.mypy] mypy_path points at.
    subprocess.run([sys.executable, str(ROOT / "scripts" / "typing_tree.py")], check=True)
    args = ["mypy"]
    for name in TYPED_PACKAGES:
        args += ["-p", name]
    env = dict(os.environ, MYPY_CACHE_DIR=str(ROOT / "build" / "mypy_cache"))
    proc = _run(*args, env=env)
    assert proc.returncode == 0, proc.stdout + proc.stderr
