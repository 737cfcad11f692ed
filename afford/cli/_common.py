"""What every ``afford`` sub-command shares: the help layout, ``--quiet``, output helpers."""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

PROG = "afford"


class HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Show defaults, except ``None`` and ``False`` ones (they say nothing)."""

    def _get_help_string(self, action: argparse.Action) -> str:
        if action.default is None or action.default is False or action.default is argparse.SUPPRESS:
            return action.help or ""
        return super()._get_help_string(action) or ""


def process_age_s() -> float | None:
    """Seconds since this process started (Linux ``/proc``; None elsewhere).

    Python's own start-up and the imports before ``main`` run before any timer of ours can
    start; the kernel's record of when the process began covers them (10 ms resolution).
    """
    try:
        with open("/proc/self/stat", "rb") as fh:
            fields = fh.read().rsplit(b")", 1)[1].split()
        started_s = int(fields[19]) / os.sysconf("SC_CLK_TCK")  # field 22: start time in ticks
        return max(0.0, time.clock_gettime(time.CLOCK_BOOTTIME) - started_s)
    except (OSError, ValueError, IndexError, AttributeError):
        return None


def add_quiet(parser: argparse.ArgumentParser) -> None:
    """``-q/--quiet``: no progress display."""
    parser.add_argument("-q", "--quiet", action="store_true", help="no progress display on stderr")


def save_npy(path: Path, array: Any) -> None:
    import numpy as np

    with open(path, "wb") as fh:  # exact file name (np.save on a name would append .npy)
        np.save(fh, np.ascontiguousarray(array, dtype=np.int32))


@contextlib.contextmanager
def stdout_to_stderr() -> Iterator[None]:
    """Send everything written to stdout (Python or C level, e.g. open3d logs) to stderr."""
    sys.stdout.flush()
    saved = None
    try:
        saved = os.dup(1)
        os.dup2(2, 1)
    except OSError:
        saved = None
    try:
        with contextlib.redirect_stdout(sys.stderr):
            yield
    finally:
        sys.stderr.flush()
        if saved is not None:
            os.dup2(saved, 1)
            os.close(saved)
