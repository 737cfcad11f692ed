"""Units of the rule language: SI factor and dimension (length, mass, time, angle) of each."""

from __future__ import annotations

import math

Dim = tuple[int, int, int, int]  # exponents of (m, kg, s, rad)

DIMENSIONLESS: Dim = (0, 0, 0, 0)
LENGTH: Dim = (1, 0, 0, 0)
AREA: Dim = (2, 0, 0, 0)
MASS: Dim = (0, 1, 0, 0)
TIME: Dim = (0, 0, 1, 0)
ANGLE: Dim = (0, 0, 0, 1)
FORCE: Dim = (1, 1, -2, 0)

#: unit -> (factor to SI, dimension). Angles are kept as their own dimension so that
#: `15 deg + 3 N` or comparing an angle with a length is caught at check time.
UNITS: dict[str, tuple[float, Dim]] = {
    "m": (1.0, LENGTH),
    "cm": (0.01, LENGTH),
    "mm": (0.001, LENGTH),
    "m^2": (1.0, AREA),
    "cm^2": (1e-4, AREA),
    "mm^2": (1e-6, AREA),
    "deg": (math.pi / 180.0, ANGLE),
    "rad": (1.0, ANGLE),
    "N": (1.0, FORCE),
    "kg": (1.0, MASS),
    "s": (1.0, TIME),
}

_NAMED: dict[Dim, str] = {
    DIMENSIONLESS: "a plain number",
    LENGTH: "m",
    AREA: "m^2",
    MASS: "kg",
    TIME: "s",
    ANGLE: "deg",
    FORCE: "N",
}

#: display unit -> factor from SI (angles are shown in degrees)
DISPLAY_FACTOR: dict[Dim, float] = {ANGLE: 180.0 / math.pi}


def dim_name(dim: Dim) -> str:
    """``m^2``, ``N``, ``deg``... or a product like ``m^3`` / ``kg m s^-2``."""
    if dim in _NAMED:
        return _NAMED[dim]
    parts = []
    for sym, exp in zip(("m", "kg", "s", "rad"), dim, strict=True):
        if exp == 1:
            parts.append(sym)
        elif exp:
            parts.append(f"{sym}^{exp}")
    return " ".join(parts)


def display_unit(dim: Dim) -> str:
    """Unit string used in explanations (``""`` for plain numbers)."""
    return "" if dim == DIMENSIONLESS else dim_name(dim)


def to_display(value: float, dim: Dim) -> float:
    """SI value -> the value in `display_unit` (radians become degrees)."""
    return value * DISPLAY_FACTOR.get(dim, 1.0)


def mul(a: Dim, b: Dim) -> Dim:
    # the sum of two Dims has a Dim's length; mypy reads a tuple of a generator as any length
    return tuple(x + y for x, y in zip(a, b, strict=True))  # type: ignore[return-value]


def div(a: Dim, b: Dim) -> Dim:
    # as in `mul`
    return tuple(x - y for x, y in zip(a, b, strict=True))  # type: ignore[return-value]
