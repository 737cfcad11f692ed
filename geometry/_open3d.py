"""open3d imported without loading its plotly/dash viewer until that viewer is called.

``import open3d`` runs ``open3d.visualization``, whose ``draw_plotly`` module imports plotly and
dash (a web server): 0.3-0.6 s of every ``afford extract``'s start-up for a viewer afford never
opens. `import_open3d` imports open3d with that one module replaced by a stand-in whose three
functions (``get_plotly_fig``, ``draw_plotly``, ``draw_plotly_server``) import the real module
on their first call and then hand over to it, so open3d behaves as before for any caller.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.machinery
import sys
from collections.abc import Callable
from types import ModuleType
from typing import Any

__all__ = ["import_open3d"]

_DEFERRED = "open3d.visualization.draw_plotly"
_NAMES = ("get_plotly_fig", "draw_plotly", "draw_plotly_server")


def _real_viewer() -> ModuleType:
    """Import the real ``draw_plotly`` module in place of the stand-in and return it."""
    current = sys.modules.get(_DEFERRED)
    if current is not None and getattr(current, "_afford_deferred", False):
        del sys.modules[_DEFERRED]
    real = importlib.import_module(_DEFERRED)
    visualization = sys.modules["open3d.visualization"]
    for name in _NAMES:  # the import bound the module itself to its parent's attribute
        setattr(visualization, name, getattr(real, name))
    return real


def _forward(name: str) -> Callable[..., Any]:
    def call(*args: Any, **kwargs: Any) -> Any:
        return getattr(_real_viewer(), name)(*args, **kwargs)

    call.__name__ = call.__qualname__ = name
    call.__doc__ = f"open3d.visualization.{name}, imported on this first call."
    return call


class _StandIn(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    def find_spec(self, fullname: str, path: Any, target: Any = None) -> Any:
        return importlib.machinery.ModuleSpec(fullname, self) if fullname == _DEFERRED else None

    def create_module(self, spec: Any) -> None:
        return None

    def exec_module(self, module: ModuleType) -> None:
        module._afford_deferred = True  # type: ignore[attr-defined]
        for name in _NAMES:
            setattr(module, name, _forward(name))


def import_open3d() -> ModuleType:
    """The ``open3d`` module, imported (once) without its plotly/dash viewer."""
    if "open3d" in sys.modules:
        return sys.modules["open3d"]
    stand_in = _StandIn()
    sys.meta_path.insert(0, stand_in)
    try:
        import open3d
    finally:
        sys.meta_path.remove(stand_in)
    return open3d
