"""scipy's ``cKDTree`` without the rest of ``scipy.spatial``.

``from scipy.spatial import cKDTree`` runs ``scipy.spatial/__init__``, which also imports Qhull,
``distance`` (and through it ``scipy.special``), ``transform`` and more: ~0.1 s CPU of every
points-path process (after ``scipy.sparse``, which the tree itself needs), for a class that
lives in one extension module, ``scipy.spatial._ckdtree``. `cKDTree` here is that class,
loaded from the module's file under its own name and registered in ``sys.modules``, so a later
``import scipy.spatial`` finds and reuses it: one class, the same trees and answers. Should the
file not be found or not load, the ordinary import is made.

The module's own imports cost ~0.1 s CPU more for two names it hardly needs: ``import
scipy.sparse`` (used only by ``sparse_distance_matrix``, at call time, as the attribute
``scipy.sparse``) and ``from scipy._lib._util import copy_if_needed`` (``None`` with numpy >= 2,
what ``_util`` sets it to there); ``_util`` loads ``scipy._lib``'s array-API layer, which walks
every attribute of numpy and so imports ``numpy.f2py``, ``numpy.testing``, ``numpy.ma`` ...
While the module loads, ``sys.modules`` holds placeholders for the two (``_util``'s carrying
that one value), removed right after: the import statements then bind the name ``scipy`` and
the value ``None``, and a later ``scipy.sparse`` or ``scipy._lib._util`` is the real module
(``scipy.sparse`` through scipy's own lazy submodule import, ``scipy.__getattr__``).
"""

from __future__ import annotations

import importlib.machinery
import importlib.util
import sys
import types
from pathlib import Path
from typing import Any

__all__ = ["cKDTree"]

_NAME = "scipy.spatial._ckdtree"


def _placeholders() -> dict[str, dict[str, Any]]:
    """The modules to stand in for while the extension loads, with what each must hold."""
    import numpy as np

    stand_ins: dict[str, dict[str, Any]] = {"scipy.sparse": {}}
    if int(np.__version__.split(".")[0]) >= 2:  # scipy's own test, for released versions
        stand_ins["scipy._lib._util"] = {"copy_if_needed": None}
    return {name: attrs for name, attrs in stand_ins.items() if name not in sys.modules}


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
            placed = {}
            for name, attrs in _placeholders().items():
                placed[name] = sys.modules[name] = types.ModuleType(name)
                vars(placed[name]).update(attrs)
            try:
                loader.exec_module(module)
            finally:
                for name, placeholder in placed.items():
                    if sys.modules.get(name) is placeholder:
                        del sys.modules[name]
        except Exception:  # any other layout: the ordinary import
            sys.modules.pop(_NAME, None)
            from scipy.spatial import cKDTree as tree

            return tree
    return module.cKDTree


cKDTree = _load()
