"""A falsy fit result that says why the fit failed (scikit-image's ``FailedEstimation`` idea)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class FitFailure:
    """Returned instead of a model when a fit is impossible; ``bool(failure)`` is False."""

    reason: str

    def __bool__(self) -> bool:
        return False
