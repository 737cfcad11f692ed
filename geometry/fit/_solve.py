"""``scipy.optimize.least_squares``, imported on first use: scipy.optimize costs ~0.4 s of a
fresh process, which the organised-frame path (:mod:`afford.geometry.organised`) never needs."""

from __future__ import annotations

from typing import Any


def least_squares(*args: Any, **kwargs: Any) -> Any:
    """:func:`scipy.optimize.least_squares` with the same arguments."""
    from scipy.optimize import least_squares as solve

    return solve(*args, **kwargs)
