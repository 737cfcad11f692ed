"""Argument types and output checks shared by the ``afford`` sub-commands."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from afford.errors import AffordError


class CliError(AffordError):
    """A usage problem found by the CLI itself (an output folder that does not exist, ...)."""


def up(text: str) -> str | tuple[float, float, float]:
    """``--up``: ``auto`` or ``X,Y,Z`` (validated as :func:`afford.extract.run_extract` does)."""
    from afford.extract import _parse_up

    try:
        return _parse_up(text)  # type: ignore[return-value]
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc).removeprefix("up: ")) from None


def finite_float(text: str) -> float:
    """A finite number."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return value


def positive_float(text: str) -> float:
    """A finite number > 0."""
    value = finite_float(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}")
    return value


def count(text: str) -> int:
    """A whole number >= 0."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected a number >= 0, got {text!r}")
    return value


def positive_int(text: str) -> int:
    """A whole number >= 1."""
    value = count(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a number >= 1, got {text!r}")
    return value


def check_output(option: str, path: str | None) -> Path | None:
    """Fail before the run if an output cannot be written (missing folder, a directory)."""
    if path is None or path == "-":
        return None
    out = Path(path)
    parent = out.parent if str(out.parent) else Path(".")
    if not parent.is_dir():
        raise CliError(f"{option} {path}: folder {parent} does not exist")
    if out.is_dir():
        raise CliError(f"{option} {path}: is a folder, expected a file name")
    return out


def numbers(text: str, counts: tuple[int, ...], form: str) -> tuple[float, ...]:
    """Comma-separated finite numbers, as many as one of ``counts`` (``form`` names them)."""
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected {form}, got {text!r}") from None
    if len(values) not in counts or not all(math.isfinite(v) for v in values):
        n = " or ".join(str(c) for c in counts)
        raise argparse.ArgumentTypeError(f"expected {n} finite numbers {form}, got {text!r}")
    return values


def base_pose(text: str) -> tuple[float, float, float]:
    """``X,Y,YAW``: three finite numbers (metres, metres, radians)."""
    x, y, yaw = numbers(text, (3,), "X,Y,YAW")
    return x, y, yaw
