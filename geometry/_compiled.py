"""The compiled kernels (Cython extension modules built by ``pip install``), imported by name.

There is no numpy fallback: a missing kernel is a broken install, so the error says how to
build it instead of running a slow path silently.
"""

from __future__ import annotations

import importlib
from types import ModuleType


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
