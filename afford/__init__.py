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

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("afford")
except PackageNotFoundError:  # running from a source tree without installing
    __version__ = "0+unknown"

__all__ = ["__version__"]
