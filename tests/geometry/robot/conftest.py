"""Shared helpers of the robot tests."""

from __future__ import annotations

from pathlib import Path

import pytest

TALOS = str(Path(__file__).resolve().parents[3] / "rules" / "robots" / "talos.aff")


@pytest.fixture(scope="session")
def build_cli():
    """``build_cli(out, samples, seed=0)``: ``afford reach build`` of the Talos left hand."""
    from afford.cli import main

    def build(out, samples: int, seed: int = 0) -> Path:
        argv = ["reach", "build", "--robot", TALOS, "--hand", "left", "-o", str(out)]
        assert main([*argv, "--samples", str(samples), "--seed", str(seed), "-q"]) == 0
        return Path(out)

    return build
