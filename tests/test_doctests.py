"""Every module of the installed ``afford`` package imports, and its docstring examples run."""

from __future__ import annotations

import doctest
import importlib
import pkgutil

import afford
import pytest

# Modules that need an optional extra; they are checked when the extra is installed.
OPTIONAL = {"ray": "afford[ray]"}


def _modules() -> list[str]:
    names = ["afford"]
    for info in pkgutil.walk_packages(afford.__path__, prefix="afford."):
        if info.name.endswith("__main__"):
            continue
        names.append(info.name)
    return sorted(names)


@pytest.mark.parametrize("name", _modules())
def test_module_imports_and_its_examples_run(name: str) -> None:
    try:
        module = importlib.import_module(name)
    except ImportError as exc:
        missing = getattr(exc, "name", None) or ""
        if missing.split(".")[0] in OPTIONAL:
            pytest.skip(f"{name} needs {OPTIONAL[missing.split('.')[0]]}")
        raise
    finder = doctest.DocTestFinder(exclude_empty=True)
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    for test in finder.find(module, name):
        if test.examples:
            runner.run(test)
    result = runner.summarize(verbose=False)
    assert result.failed == 0, f"{result.failed} of {result.attempted} examples failed in {name}"
