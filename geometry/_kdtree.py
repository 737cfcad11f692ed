"""scipy's ``cKDTree`` without the rest of ``scipy.spatial``.

``from scipy.spatial import cKDTree`` runs ``scipy.spatial/__init__``, which also imports Qhull,
``distance`` (and through it ``scipy.special``), ``transform`` and more: ~0.1 s CPU of every
points-path process (after ``scipy.sparse``, which the tree itself needs), for a class that
lives in one extension module, ``scipy.spatial._ckdtree``. `cKDTree` here is that class,
loaded from the module's file under its own name and registered in ``sys.modules``, so a later
``import scipy.spatial`` finds and reuses it: one class, the same trees and answers. Should the
file not be found or not load, the ordinary import is made.
"""

from __future__ import annotations

import importlib.machinery
import importlib.util
import sys
from pathlib import Path
from typing import Any

__all__ = ["cKDTree"]

_NAME = "scipy.spatial._ckdtree"


def _load() -> Any:
    module = sys.modules.get(_NAME)
    if module is None:
        try:
            import scipy

            folder = Path(scipy.__file__).parent / "spatial"
            found = [
                folder / f"_ckdtree{suffix}"
                for suffix in importlib.machinery.EXTENSION_SUFFIXES
                if (folder / f"_ckdtree{suffix}").is_file()
            ]
            loader = importlib.machinery.ExtensionFileLoader(_NAME, str(found[0]))
            spec = importlib.util.spec_from_file_location(_NAME, found[0], loader=loader)
            assert spec is not None
            module = importlib.util.module_from_spec(spec)
            sys.modules[_NAME] = module
            loader.exec_module(module)
        except Exception:  # any other layout: the ordinary import
            sys.modules.pop(_NAME, None)
            from scipy.spatial import cKDTree as tree

            return tree
    return module.cKDTree


cKDTree = _load()
