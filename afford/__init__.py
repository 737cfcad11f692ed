"""afford: whole-body affordance hypotheses from depth data.

Pipeline stages and where they live (``docs/architecture.md`` has the data between them):

1. scene in ............. ``afford.geometry.io``; registration: ``afford.geometry.register``
2. segmentation ......... ``afford.geometry.segment``
3. primitive extraction . ``afford.geometry.decompose`` (Algorithm 1); fits: ``afford.geometry.fit``
4. affordance rules ..... ``afford.engine`` (rule files in ``afford.rules``)
5. grasp points ......... ``afford.geometry.grasp``; robot placement: ``afford.geometry.robot``
6. validation ........... ``afford.validation``; OACs: ``afford.engine.oac``
7. service .............. ``afford.api``
8. rule-set tests ....... ``afford.expectations``
9. the paper's experiment ``afford.experiment`` (MuJoCo)

One call from a scene to its result is ``afford.extract.run_extract``; the command line is
``afford.cli``. Importing ``afford`` is cheap: no stage is imported until used.
"""

__all__ = ["__version__"]

_VERSION: list[str] = []


def __getattr__(name: str) -> str:
    """``afford.__version__``, read from the installed metadata on first use: importing
    importlib.metadata takes 50-70 ms of every fresh process, which needs the version only
    for ``--version`` and the service's health route."""
    if name != "__version__":
        raise AttributeError(f"module 'afford' has no attribute {name!r}")
    if not _VERSION:
        from importlib.metadata import PackageNotFoundError, version

        try:
            _VERSION.append(version("afford"))
        except PackageNotFoundError:  # running from a source tree without installing
            _VERSION.append("0+unknown")
    return _VERSION[0]
