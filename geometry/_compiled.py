"""The compiled kernels (Cython extension modules built by ``pip install``), imported by name.

There is no numpy fallback: a missing kernel is a broken install, so the error says how to
build it instead of running a slow path silently.
"""

from __future__ import annotations

import importlib
import os
from types import ModuleType

from ..errors import AffordError


def kernel(name: str) -> ModuleType:
    """The extension module ``afford.geometry.<name>`` (e.g. ``"fit._ransac_kernels"``)."""
    try:
        return importlib.import_module(f"afford.geometry.{name}")
    except ImportError as err:
        raise ImportError(
            f"afford's compiled kernel afford.geometry.{name} is not built ({err}); run "
            "`bash scripts/setup.sh` (or `pip install -e .`, which needs a C compiler and the "
            "Python headers: apt-get install gcc python3-dev) from the repository root"
        ) from err


def kernel_threads() -> int:
    """Threads the OpenMP kernels (normals, RANSAC scoring) share their work among: the cores
    this process may run on (as open3d's ``EstimateMaxThreads``), at most 8;
    ``AFFORD_THREADS`` overrides it (1: single-threaded). Their results do not depend on it."""
    wanted = os.environ.get("AFFORD_THREADS", "").strip()
    if wanted:
        if not (wanted.isdigit() and int(wanted) > 0):
            raise AffordError(
                f"AFFORD_THREADS={wanted!r}: expected a positive whole number of threads "
                "(1: single-threaded), or unset it to use every usable core"
            )
        return int(wanted)
    usable = os.sched_getaffinity(0) if hasattr(os, "sched_getaffinity") else None
    return max(1, min(len(usable) if usable else (os.cpu_count() or 1), 8))
