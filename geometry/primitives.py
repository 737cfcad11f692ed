"""Typed primitives: what geometry hands to the engine.

All quantities are SI (metres, square metres, radians) in the world frame of the scene, whose up
direction is known. These models hold parameters and derived properties only; the inlier points
stay with the caller as indices / per-point labels (never copied into the model).

The engine reads the properties by name (``normal``, ``area``, ``radius``, ...), so renaming a field
here is a schema change (``afford.extract/N``).

The classes are slotted dataclasses that validate like pydantic models (frozen, ``extra="forbid"``,
the constraints of each field's ``metadata``) without importing pydantic: a fresh ``afford
extract`` process then never loads it (the package, the models and its plugin scan of every
installed distribution at the first validation cost ~0.13 s of CPU, a quarter of the fixed cost of
a frame; issue 14). The values the geometry passes (exact ints, floats, bools, strings and tuples
of floats that meet the constraints) are checked here and kept as given, which is what pydantic
returns for them; anything else (a list, a numpy scalar or array, an int for a float, a missing
or unknown field, a failed constraint, NaN where a bound applies) goes to the pydantic model of
the same name and fields (`pydantic_model`, built on first use), which coerces it or raises its
``ValidationError``: the values accepted, their types and the errors are the pydantic model's.
The pydantic API the code base uses is kept: ``model_copy(update=...)``, ``model_dump(mode=...,
include=..., exclude=...)``, ``model_validate``, ``model_json_schema``, ``str`` and ``repr``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from functools import cache
from typing import Any, ClassVar, Literal, TypeVar

Vector = tuple[float, float, float]

_MISSING = dataclasses.MISSING


def _is_float(v: Any) -> bool:
    return type(v) is float


def _is_vector(v: Any) -> bool:
    return type(v) is tuple and len(v) == 3 and all(type(x) is float for x in v)


def _is_pair(v: Any) -> bool:
    return type(v) is tuple and len(v) == 2 and type(v[0]) is float and type(v[1]) is float


def _is_axes(v: Any) -> bool:
    return type(v) is tuple and len(v) == 2 and _is_vector(v[0]) and _is_vector(v[1])


#: the fast check of each field annotation (its text: the module uses postponed annotations)
_CHECKS: dict[str, Callable[[Any], bool]] = {
    "int": lambda v: type(v) is int,
    "float": _is_float,
    "bool": lambda v: type(v) is bool,
    "str": lambda v: type(v) is str,
    "Vector": _is_vector,
    "tuple[float, float]": _is_pair,
    "tuple[Vector, Vector]": _is_axes,
    "float | None": lambda v: v is None or type(v) is float,
}


def _check(f: dataclasses.Field) -> Callable[[Any], bool]:
    """The fast acceptance test of one field: its type exactly, its bound (``ge`` / ``gt``)."""
    if f.name == "type":  # Literal["plane"], ...: the class's own name only
        kind = f.default
        return lambda v: type(v) is str and v == kind
    is_type = _CHECKS[str(f.type)]
    if "ge" in f.metadata:
        ge = f.metadata["ge"]
        return lambda v: is_type(v) and v >= ge
    if "gt" in f.metadata:
        gt = f.metadata["gt"]
        return lambda v: is_type(v) and v > gt
    return is_type


def _desc(text: str, **bounds: float) -> dict[str, Any]:
    return {"description": text, **bounds}


_T = TypeVar("_T", bound=type)


def _checked(cls: _T) -> _T:
    """Give a primitive class its fields' fast checks (after ``dataclass`` made it)."""
    fs = dataclasses.fields(cls)
    cls._spec = tuple((f.name, _check(f), f.default) for f in fs)
    cls._names = tuple(f.name for f in fs)
    cls._name_set = frozenset(cls._names)
    return cls


def _restore(cls: type[_Primitive], values: tuple[Any, ...]) -> _Primitive:
    """Unpickle (and copy): the values as they were, not validated again."""
    obj = object.__new__(cls)
    for name, value in zip(cls._names, values, strict=True):
        object.__setattr__(obj, name, value)
    return obj


@_checked
@dataclass(init=False, eq=True, unsafe_hash=True, kw_only=True, slots=True)
class _Primitive:
    """The fields every primitive has (its pydantic model has no description of its own)."""

    id: int = field(metadata=_desc("index of the primitive in its scene", ge=0))
    n_points: int = field(metadata=_desc("input points assigned to the primitive", ge=0))
    rms: float = field(
        metadata=_desc("fit residual: RMS point-to-surface distance of the inliers, m", ge=0)
    )
    seed: int = field(metadata=_desc("RANSAC seed used for this fit"))
    segment: int = field(
        default=-1,
        metadata=_desc(
            "segment the primitive came from (the id in --segments); -1: none or the "
            "pool of segments too small to fit alone; -2, -3, ...: a group of left-over points of "
            "the fine pass for thin cylinders"
        ),
    )
    camera_distance: float = field(
        default=0.0,
        metadata=_desc(
            "distance of the centroid / centre from the nearest camera, m "
            "(NaN, null in JSON, when the sensor positions are unknown)"
        ),
    )
    height: float = field(
        default=0.0,
        metadata=_desc("height of the centroid above the lowest support plane (floor), m"),
    )
    free_standing: bool = field(
        default=True,
        metadata=_desc(
            "whether the primitive can be pushed or lifted as a whole, judged from its "
            "contacts (afford.geometry.attachment); True when not judged"
        ),
    )
    attachment: str = field(
        default="", metadata=_desc("why free_standing holds or not (the deciding contact)")
    )

    #: per field, in order: name, fast check, default (`_MISSING`: required); set per class
    _spec: ClassVar[tuple[tuple[str, Callable[[Any], bool], Any], ...]] = ()
    _names: ClassVar[tuple[str, ...]] = ()
    _name_set: ClassVar[frozenset[str]] = frozenset()

    def __init__(self, /, **data: Any) -> None:
        values = []
        for name, ok, default in self._spec:
            v = data.get(name, default)
            if v is _MISSING or not ok(v):
                values = None
                break
            values.append(v)
        if values is None or not data.keys() <= self._name_set:
            model = pydantic_model(type(self))(**data)  # coerces, or raises ValidationError
            values = [getattr(model, name) for name in self._names]
        for name, v in zip(self._names, values, strict=True):
            object.__setattr__(self, name, v)

    def __setattr__(self, name: str, value: Any) -> None:
        self._frozen(name, value)

    def __delattr__(self, name: str) -> None:
        self._frozen(name, None)

    def _frozen(self, name: str, value: Any) -> None:
        """pydantic's error for assigning to a frozen model (``frozen_instance``)."""
        model = pydantic_model(type(self)).model_construct(**self._values())
        setattr(model, name, value)  # raises
        raise AssertionError(f"{type(self).__name__} is frozen")  # pragma: no cover

    def __reduce__(self) -> tuple[Any, ...]:
        return _restore, (type(self), tuple(getattr(self, n) for n in self._names))

    def __str__(self) -> str:
        return " ".join(f"{n}={getattr(self, n)!r}" for n in self._names)

    def _values(self) -> dict[str, Any]:
        return {n: getattr(self, n) for n in self._names}

    def model_copy(self, *, update: Mapping[str, Any] | None = None, deep: bool = False) -> Any:
        """A copy with ``update`` applied, not validated (as pydantic's ``model_copy``)."""
        import copy

        values = self._values()
        if deep:
            values = copy.deepcopy(values)
        unknown = set(update or ()) - self._name_set
        if unknown:
            raise ValueError(f"{type(self).__name__} has no field(s) {sorted(unknown)}")
        values.update(update or {})
        return _restore(type(self), tuple(values[n] for n in self._names))

    def model_dump(
        self,
        *,
        mode: str = "python",
        include: Any = None,
        exclude: Any = None,
        **kwargs: Any,
    ) -> dict[str, Any]:
        """The fields as a dict (``mode="json"``: tuples as lists), as pydantic's
        ``model_dump``; its other options are passed to the pydantic model."""
        if kwargs or mode not in ("python", "json") or isinstance(include, Mapping):
            model = pydantic_model(type(self)).model_construct(**self._values())
            return model.model_dump(mode=mode, include=include, exclude=exclude, **kwargs)
        names = [n for n in self._names if (include is None or n in include)]
        if exclude is not None:
            if isinstance(exclude, Mapping):
                exclude = {k for k, v in exclude.items() if v is True}
            names = [n for n in names if n not in exclude]
        if mode == "python":
            return {n: getattr(self, n) for n in names}
        return {n: _json_value(getattr(self, n)) for n in names}

    @classmethod
    def model_validate(cls, obj: Any) -> Any:
        """Validate a mapping (or a primitive) with the pydantic model; a primitive of ``cls``."""
        if isinstance(obj, _Primitive):
            obj = obj._values()
        model = pydantic_model(cls).model_validate(obj)
        return _restore(cls, tuple(getattr(model, n) for n in cls._names))

    @classmethod
    def model_json_schema(cls, **kwargs: Any) -> dict[str, Any]:
        """The JSON schema of the pydantic model of the same name and fields."""
        return pydantic_model(cls).model_json_schema(**kwargs)

    def to_json(self) -> dict[str, object]:
        """``{"id", "type", "n_points", "params"}`` as in the ``afford.extract/1`` JSON."""
        params = self.model_dump(mode="json", exclude={"id", "type", "n_points"})
        return {"id": self.id, "type": self.type, "n_points": self.n_points, "params": params}


def _json_value(v: Any) -> Any:
    """pydantic's JSON mode for these fields: tuples become lists (floats stay, NaN too)."""
    return [_json_value(x) for x in v] if type(v) is tuple else v


@_checked
@dataclass(init=False, eq=True, unsafe_hash=True, kw_only=True, slots=True)
class Plane(_Primitive):
    """A planar patch: ``normal · x + offset = 0``, normal pointing to the free (observed) side."""

    type: Literal["plane"] = "plane"
    normal: Vector = field(metadata=_desc("unit normal, towards the side the sensor saw"))
    offset: float = field(metadata=_desc("plane offset d in n·x + d = 0, m"))
    centroid: Vector = field(metadata=_desc("mean of the inliers, m"))
    area: float = field(metadata=_desc("area of the inlier region (occupied cells), m²", ge=0))
    extent: tuple[float, float] = field(
        metadata=_desc("in-plane lengths (major, minor) of the tightest bounding rectangle, m")
    )
    axes: tuple[Vector, Vector] = field(
        metadata=_desc("in-plane unit axes of extent (major, minor)")
    )
    top_height: float | None = field(
        default=None,
        metadata=_desc(
            "height of the highest inliers above the floor (99.5th percentile), m; "
            "None: derive it from height and extent"
        ),
    )
    bottom_height: float | None = field(
        default=None,
        metadata=_desc("height of the lowest inliers above the floor (0.5th percentile), m"),
    )


@_checked
@dataclass(init=False, eq=True, unsafe_hash=True, kw_only=True, slots=True)
class Cylinder(_Primitive):
    """A cylinder segment around an axis through ``center``."""

    type: Literal["cylinder"] = "cylinder"
    axis: Vector = field(metadata=_desc("unit axis direction; sign chosen so that axis · up ≥ 0"))
    center: Vector = field(
        metadata=_desc("point on the axis at the middle of the inlier extent, m")
    )
    radius: float = field(metadata=_desc("radius, m", gt=0))
    length: float = field(metadata=_desc("extent of the inliers along the axis, m", ge=0))


@_checked
@dataclass(init=False, eq=True, unsafe_hash=True, kw_only=True, slots=True)
class Sphere(_Primitive):
    """A sphere (cap)."""

    type: Literal["sphere"] = "sphere"
    center: Vector = field(metadata=_desc("centre, m"))
    radius: float = field(metadata=_desc("radius, m", gt=0))


Primitive = Plane | Cylinder | Sphere
"""Any primitive; the ``type`` field tells which (``"plane"``, ``"cylinder"``, ``"sphere"``)."""

KINDS: dict[str, type[Plane] | type[Cylinder] | type[Sphere]] = {
    "plane": Plane,
    "cylinder": Cylinder,
    "sphere": Sphere,
}
"""The primitive class of each ``type``."""


@cache
def pydantic_model(cls: type[_Primitive]) -> Any:
    """The pydantic model with ``cls``'s name, fields, defaults, bounds and descriptions
    (frozen, ``extra="forbid"``): what validates every value the fast checks leave to it, and
    what the field errors name. Built once per class, when first needed."""
    import typing

    from pydantic import BaseModel, ConfigDict, Field, create_model

    hints = typing.get_type_hints(cls)
    if cls is _Primitive:
        base: Any = BaseModel
        own = dataclasses.fields(cls)
    else:
        base = pydantic_model(_Primitive)
        own = [f for f in dataclasses.fields(cls) if f.name not in base.model_fields]
    config = ConfigDict(frozen=True, extra="forbid") if cls is _Primitive else None
    spec: dict[str, Any] = {}
    for f in own:
        default = ... if f.default is _MISSING else f.default
        spec[f.name] = (hints[f.name], Field(default, **f.metadata) if f.metadata else default)
    if config is not None:
        return create_model(cls.__name__, __config__=config, __module__=__name__, **spec)
    return create_model(
        cls.__name__, __base__=base, __module__=__name__, __doc__=cls.__doc__, **spec
    )


__all__ = ["KINDS", "Cylinder", "Plane", "Primitive", "Sphere", "Vector", "pydantic_model"]
