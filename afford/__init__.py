"""afford: whole-body affordance hypotheses from depth data.

Pipeline stages and where they live:

1. scene in ............ ``afford.geometry.io``
2. segmentation ........ ``afford.geometry.segment``
3. primitive extraction  ``afford.geometry.decompose`` (Algorithm 1), fits in ``afford.geometry.fit``
4. affordance rules .... ``afford.engine``
6. validation .......... ``afford.validation``
7. service ............. ``afford.api``; the CLI is ``afford.cli``

Importing ``afford`` is cheap: no stage is imported until used.
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("afford")
except PackageNotFoundError:  # running from a source tree without installing
    __version__ = "0+unknown"

__all__ = ["__version__"]
