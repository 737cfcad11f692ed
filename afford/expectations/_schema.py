"""The ``afford.expect/1`` file: parsed into frozen dataclasses, every problem named by line.

A file::

    schema: afford.expect/1
    scene: ../../../shared/scenes/pcl_table_scene_mug   # relative to this file, or generated:NAME
    extract: {up: auto, seed: 0}                        # optional afford extract options
    expect:
      - name: the table top supports
        select: {shape: plane, normal: up, within: 10 deg, height: [0.70, 0.80]}
        must: [Support]
        must_not: [Push, Lift]

Quantities are written as in rule files (``3 cm``, ``0.5 m^2``, ``10 deg``); a bare number is in
the field's SI unit (m, m^2), except angles, which need their unit.
"""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any
from urllib.parse import parse_qsl

from afford.engine._units import ANGLE, AREA, LENGTH, UNITS, Dim, dim_name

from ._errors import ExpectationError
from ._yaml import MarkedDict, MarkedList, did_you_mean, load_marked

SCHEMA = "afford.expect/1"
DEFAULT_WITHIN_DEG = 15.0
DEFAULT_TOLERANCE_M = 0.05
SHAPES = ("plane", "cylinder", "sphere")
GENERATED_PREFIX = "generated:"

__all__ = [
    "SCHEMA",
    "Count",
    "Direction",
    "ExpectFile",
    "Expectation",
    "ExtractOptions",
    "Range",
    "SceneRef",
    "Selector",
    "load_expect_file",
    "parse_expect_text",
]


@dataclass(frozen=True)
class Range:
    """``lo <= value <= hi`` in SI; None is open."""

    lo: float | None
    hi: float | None

    def __contains__(self, value: float) -> bool:
        if not math.isfinite(value):
            return False
        return (self.lo is None or value >= self.lo) and (self.hi is None or value <= self.hi)


@dataclass(frozen=True)
class Direction:
    """``up``, ``down``, ``horizontal`` or ``vector`` (world frame), with a tolerance."""

    kind: str
    vector: tuple[float, float, float] | None
    within_rad: float


@dataclass(frozen=True)
class Selector:
    """Which primitives an expectation is about; every given criterion must hold."""

    line: int
    shape: str | None = None
    normal: Direction | None = None
    axis: Direction | None = None
    height: Range | None = None
    contains: tuple[float, float, float] | None = None
    tolerance_m: float = DEFAULT_TOLERANCE_M
    radius: Range | None = None
    area: Range | None = None
    extent: Range | None = None
    text: str = ""


@dataclass(frozen=True)
class Count:
    """``count: {select, with, at_least, at_most}``."""

    select: Selector
    with_: str | None
    at_least: int | None
    at_most: int | None


@dataclass(frozen=True)
class Expectation:
    """One item of ``expect:``; ``lines`` maps each field to its line."""

    name: str
    line: int
    select: Selector | None
    count: Count | None
    must: tuple[str, ...] = ()
    may: tuple[str, ...] = ()
    must_not: tuple[str, ...] = ()
    match: str = "any"
    min_confidence: float | None = None
    xfail: str | None = None
    lines: tuple[tuple[str, int], ...] = ()

    def line_of(self, field: str) -> int:
        return dict(self.lines).get(field, self.line)


@dataclass(frozen=True)
class SceneRef:
    """A scene on disk (``path``) or a generated one (``generated:NAME?seed=S&views=V``)."""

    text: str
    path: Path | None = None
    generated: str | None = None
    seed: int = 0
    views: int = 3


@dataclass(frozen=True)
class ExtractOptions:
    """Keyword arguments of :func:`afford.extract.run_extract` (``params`` as sorted pairs)."""

    up: str | tuple[float, float, float] | None = None
    scale: float | None = None
    seed: int = 0
    segmentation: str = "euclidean"
    params: tuple[tuple[str, Any], ...] = ()

    def key(self) -> dict[str, Any]:
        """Canonical JSON-able form, part of the cache key."""
        up = list(self.up) if isinstance(self.up, tuple) else self.up
        return {
            "up": up,
            "scale": self.scale,
            "seed": self.seed,
            "segmentation": self.segmentation,
            "params": [[k, v] for k, v in self.params],
        }


@dataclass(frozen=True)
class ExpectFile:
    """A parsed expectation file."""

    path: Path
    scene: SceneRef
    extract: ExtractOptions
    expectations: tuple[Expectation, ...]


# -- values -----------------------------------------------------------------------------------
_QUANTITY = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*([A-Za-z][\w^]*)?\s*$")


class _Ctx:
    """Where we are in the file, for errors."""

    def __init__(self, file: Path) -> None:
        self.file = file

    def fail(self, line: int | None, field: str | None, what: str) -> ExpectationError:
        return ExpectationError(self.file, line, field, what)


def _quantity(ctx: _Ctx, value: Any, dim: Dim, line: int, field: str) -> float:
    """A number (SI of ``dim``; not for angles) or ``"NUMBER UNIT"`` -> SI float."""
    if isinstance(value, bool):
        raise ctx.fail(line, field, f"expected a quantity in {dim_name(dim)}, got {value!r}")
    if isinstance(value, (int, float)):
        if dim == ANGLE:
            raise ctx.fail(line, field, f"an angle needs its unit (`{value} deg`)")
        number, factor = float(value), 1.0
    elif isinstance(value, str) and (m := _QUANTITY.match(value)):
        number = float(m.group(1))
        unit = m.group(2)
        if unit is None:
            if dim == ANGLE:
                raise ctx.fail(line, field, f"an angle needs its unit (`{value} deg`)")
            factor = 1.0
        elif unit not in UNITS:
            raise ctx.fail(line, field, f"unknown unit `{unit}`" + did_you_mean(unit, UNITS))
        else:
            factor, unit_dim = UNITS[unit]
            if unit_dim != dim:
                raise ctx.fail(
                    line, field, f"`{value}` is {dim_name(unit_dim)}, expected {dim_name(dim)}"
                )
    else:
        raise ctx.fail(line, field, f"expected a quantity in {dim_name(dim)}, got {value!r}")
    if not math.isfinite(number):
        raise ctx.fail(line, field, f"expected a finite number, got {value!r}")
    return number * factor


def _range(ctx: _Ctx, value: Any, dim: Dim, line: int, field: str) -> Range:
    if not isinstance(value, list) or len(value) != 2:
        raise ctx.fail(line, field, f"expected a range [lo, hi], got {value!r}")
    lo, hi = (
        None if v is None else _quantity(ctx, v, dim, line, field) for v in value
    )  # null leaves a side open
    if lo is not None and hi is not None and lo > hi:
        raise ctx.fail(line, field, f"empty range: {value[0]} > {value[1]}")
    return Range(lo, hi)


def _vector(ctx: _Ctx, value: Any, line: int, field: str) -> tuple[float, float, float]:
    if not isinstance(value, list) or len(value) != 3:
        raise ctx.fail(line, field, f"expected three numbers [x, y, z], got {value!r}")
    return tuple(_quantity(ctx, v, LENGTH, line, field) for v in value)  # type: ignore[return-value]


def _int(ctx: _Ctx, value: Any, line: int, field: str, lo: int = 0) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < lo:
        raise ctx.fail(line, field, f"expected a whole number >= {lo}, got {value!r}")
    return value


def _names(ctx: _Ctx, value: Any, line: int, field: str) -> tuple[str, ...]:
    items = [value] if isinstance(value, str) else value
    if not isinstance(items, list) or not all(isinstance(v, str) and v for v in items):
        raise ctx.fail(line, field, f"expected a list of affordance names, got {value!r}")
    return tuple(items)


def _mapping(ctx: _Ctx, value: Any, line: int, field: str, keys: tuple[str, ...]) -> MarkedDict:
    if not isinstance(value, MarkedDict):
        raise ctx.fail(line, field, f"expected a mapping, got {value!r}")
    for key in value:
        if key not in keys:
            raise ctx.fail(
                value.lines[key],
                f"{field}.{key}" if field else str(key),
                "unknown key" + did_you_mean(str(key), keys) + f" (keys: {', '.join(keys)})",
            )
    return value


# -- selectors --------------------------------------------------------------------------------
_SELECT_KEYS = (
    "shape",
    "normal",
    "axis",
    "within",
    "height",
    "contains",
    "tolerance",
    "radius",
    "area",
    "extent",
)
_ONLY = {"normal": ("plane",), "axis": ("cylinder",), "area": ("plane",)}
_NOT = {"radius": ("plane",)}


def _direction(ctx: _Ctx, value: Any, within: float, line: int, field: str) -> Direction:
    if isinstance(value, str):
        if value not in ("up", "down", "horizontal"):
            raise ctx.fail(
                line,
                field,
                f"expected up, down, horizontal or [x, y, z], got {value!r}"
                + did_you_mean(value, ("up", "down", "horizontal")),
            )
        return Direction(value, None, within)
    vec = _vector(ctx, value, line, field)
    norm = math.sqrt(sum(v * v for v in vec))
    if norm < 1e-12:
        raise ctx.fail(line, field, "the zero vector has no direction")
    return Direction("vector", tuple(v / norm for v in vec), within)  # type: ignore[arg-type]


def _selector(ctx: _Ctx, value: Any, line: int, field: str) -> Selector:
    sel = _mapping(ctx, value, line, field, _SELECT_KEYS)
    if not sel:
        raise ctx.fail(line, field, "an empty selector would match everything; name a shape")
    at = lambda key: sel.lines[key]  # noqa: E731
    name = lambda key: f"{field}.{key}"  # noqa: E731
    shape = sel.get("shape")
    if shape is not None and shape not in SHAPES:
        raise ctx.fail(
            at("shape"),
            name("shape"),
            f"expected one of {', '.join(SHAPES)}, got {shape!r}"
            + did_you_mean(str(shape), SHAPES),
        )
    for key, shapes in _ONLY.items():
        if key in sel and shape is not None and shape not in shapes:
            raise ctx.fail(at(key), name(key), f"applies to {' and '.join(shapes)}s, not {shape}s")
    for key, shapes in _NOT.items():
        if key in sel and shape in shapes:
            raise ctx.fail(at(key), name(key), f"does not apply to {shape}s")
    if "normal" in sel and "axis" in sel:
        raise ctx.fail(at("axis"), name("axis"), "give `normal` (planes) or `axis` (cylinders)")
    within = math.radians(DEFAULT_WITHIN_DEG)
    if "within" in sel:
        if "normal" not in sel and "axis" not in sel:
            raise ctx.fail(at("within"), name("within"), "needs `normal` or `axis`")
        within = _quantity(ctx, sel["within"], ANGLE, at("within"), name("within"))
        if not 0.0 <= within <= math.pi:
            raise ctx.fail(at("within"), name("within"), "expected an angle in [0 deg, 180 deg]")
    kw: dict[str, Any] = {}
    for key in ("normal", "axis"):
        if key in sel:
            kw[key] = _direction(ctx, sel[key], within, at(key), name(key))
    if "height" in sel:
        kw["height"] = _range(ctx, sel["height"], LENGTH, at("height"), name("height"))
    for key, dim in (("radius", LENGTH), ("area", AREA), ("extent", LENGTH)):
        if key in sel:
            kw[key] = _range(ctx, sel[key], dim, at(key), name(key))
    if "contains" in sel:
        kw["contains"] = _vector(ctx, sel["contains"], at("contains"), name("contains"))
    if "tolerance" in sel:
        if "contains" not in sel:
            raise ctx.fail(at("tolerance"), name("tolerance"), "needs `contains`")
        tol = _quantity(ctx, sel["tolerance"], LENGTH, at("tolerance"), name("tolerance"))
        if tol <= 0:
            raise ctx.fail(at("tolerance"), name("tolerance"), "expected a length > 0")
        kw["tolerance_m"] = tol
    text = "{" + ", ".join(f"{k}: {_show(v)}" for k, v in sel.items()) + "}"
    return Selector(line=line, shape=shape, text=text, **kw)


def _show(value: Any) -> str:
    if isinstance(value, list):
        return "[" + ", ".join(_show(v) for v in value) + "]"
    return str(value)


# -- expectations -----------------------------------------------------------------------------
_EXPECT_KEYS = (
    "name",
    "select",
    "count",
    "must",
    "may",
    "must_not",
    "match",
    "min_confidence",
    "xfail",
)
_COUNT_KEYS = ("select", "with", "at_least", "at_most")


def _expectation(ctx: _Ctx, item: Any, line: int, k: int) -> Expectation:
    field = f"expect[{k}]"
    exp = _mapping(ctx, item, line, field, _EXPECT_KEYS)
    at = lambda key: exp.lines[key]  # noqa: E731
    name = exp.get("name")
    if not isinstance(name, str) or not name.strip():
        raise ctx.fail(line, f"{field}.name", "every expectation needs a `name` (text)")
    if ("select" in exp) == ("count" in exp):
        raise ctx.fail(line, field, "give exactly one of `select` or `count`")
    kw: dict[str, Any] = {"name": name.strip(), "line": line, "select": None, "count": None}
    for key in ("must", "may", "must_not"):
        if key in exp:
            kw[key] = _names(ctx, exp[key], at(key), f"{field}.{key}")
    if "select" in exp:
        kw["select"] = _selector(ctx, exp["select"], at("select"), f"{field}.select")
        if not (kw.get("must") or kw.get("must_not")):
            raise ctx.fail(line, field, "a `select` expectation needs `must` or `must_not`")
    else:
        cnt = _mapping(ctx, exp["count"], at("count"), f"{field}.count", _COUNT_KEYS)
        for key in ("must", "may", "must_not", "match"):
            if key in exp:
                raise ctx.fail(at(key), f"{field}.{key}", "not used with `count` (use `with`)")
        if "select" not in cnt:
            raise ctx.fail(at("count"), f"{field}.count.select", "missing")
        bounds = {}
        for key in ("at_least", "at_most"):
            if key in cnt:
                bounds[key] = _int(ctx, cnt[key], cnt.lines[key], f"{field}.count.{key}")
        if not bounds:
            raise ctx.fail(at("count"), f"{field}.count", "needs `at_least` or `at_most`")
        if bounds.get("at_least", 0) > bounds.get("at_most", math.inf):
            raise ctx.fail(at("count"), f"{field}.count", "at_least > at_most")
        with_ = cnt.get("with")
        if with_ is not None and not isinstance(with_, str):
            raise ctx.fail(cnt.lines["with"], f"{field}.count.with", "expected one class name")
        kw["count"] = Count(
            _selector(ctx, cnt["select"], cnt.lines["select"], f"{field}.count.select"),
            with_,
            bounds.get("at_least"),
            bounds.get("at_most"),
        )
    if "match" in exp:
        if exp["match"] not in ("any", "all"):
            raise ctx.fail(
                at("match"), f"{field}.match", f"expected any or all, got {exp['match']!r}"
            )
        kw["match"] = exp["match"]
    if "min_confidence" in exp:
        value = exp["min_confidence"]
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 <= value <= 1:
            raise ctx.fail(at("min_confidence"), f"{field}.min_confidence", "expected 0..1")
        kw["min_confidence"] = float(value)
    if "xfail" in exp:
        reason = exp["xfail"]
        if not isinstance(reason, str) or not reason.strip():
            raise ctx.fail(at("xfail"), f"{field}.xfail", "give the reason as text")
        kw["xfail"] = reason.strip()
    both = set(kw.get("must", ())) & set(kw.get("must_not", ()))
    if both:
        raise ctx.fail(line, field, f"{', '.join(sorted(both))} in both must and must_not")
    kw["lines"] = tuple((str(key), ln) for key, ln in exp.lines.items())
    return Expectation(**kw)


def _scene(ctx: _Ctx, value: Any, line: int) -> SceneRef:
    if not isinstance(value, str) or not value.strip():
        raise ctx.fail(line, "scene", "expected a path or generated:NAME")
    text = value.strip()
    if not text.startswith(GENERATED_PREFIX):
        path = Path(text)
        return SceneRef(text, path=path if path.is_absolute() else ctx.file.parent / path)
    from afford.geometry.synthetic import SCENES

    name, _, query = text[len(GENERATED_PREFIX) :].partition("?")
    if name not in SCENES:
        raise ctx.fail(
            line, "scene", f"no generated scene {name!r} ({', '.join(SCENES)})"
            + did_you_mean(name, SCENES),
        )  # fmt: skip
    args = {"seed": 0, "views": 3}
    try:
        options = parse_qsl(query, keep_blank_values=True, strict_parsing=bool(query))
    except ValueError:  # "seed=0&views": a field without `=`
        raise ctx.fail(line, "scene", f"options {query!r}: expected seed=N&views=N") from None
    for key, raw in options:
        if key not in args:
            raise ctx.fail(line, "scene", f"unknown option `{key}`" + did_you_mean(key, args))
        if not raw.isdigit() or (key == "views" and int(raw) < 1):
            raise ctx.fail(line, "scene", f"{key}: expected a whole number, got {raw!r}")
        args[key] = int(raw)
    return SceneRef(text, generated=name, seed=args["seed"], views=args["views"])


_EXTRACT_KEYS = (
    "up",
    "scale",
    "seed",
    "segmentation",
    "sensor",
    "voxel",
    "tau_min",
    "tau_max",
    "attachment",
    "path",
    "clutter",
)

_PATHS = ("auto", "grid", "points")  # ExtractParams.path


def _extract(ctx: _Ctx, value: Any, line: int) -> ExtractOptions:
    opts = _mapping(ctx, value, line, "extract", _EXTRACT_KEYS)
    at = lambda key: opts.lines[key]  # noqa: E731
    kw: dict[str, Any] = {}
    params: dict[str, Any] = {}
    if "up" in opts:
        up = opts["up"]
        if up == "auto":
            kw["up"] = "auto"
        else:
            vec = _vector(ctx, up, at("up"), "extract.up")
            if math.sqrt(sum(v * v for v in vec)) < 1e-12:
                raise ctx.fail(at("up"), "extract.up", "the zero vector has no direction")
            kw["up"] = vec
    if "scale" in opts:
        scale = opts["scale"]
        if isinstance(scale, bool) or not isinstance(scale, (int, float)) or not scale > 0:
            raise ctx.fail(at("scale"), "extract.scale", "expected a positive number")
        kw["scale"] = float(scale)
    if "seed" in opts:
        kw["seed"] = _int(ctx, opts["seed"], at("seed"), "extract.seed")
    if "segmentation" in opts:
        if opts["segmentation"] not in ("euclidean", "lccp"):
            raise ctx.fail(at("segmentation"), "extract.segmentation", "euclidean or lccp")
        kw["segmentation"] = opts["segmentation"]
    if "sensor" in opts:
        if opts["sensor"] not in ("kinect", "realsense", "stereo", "laser"):
            raise ctx.fail(at("sensor"), "extract.sensor", "kinect, realsense, stereo or laser")
        params["sensor"] = opts["sensor"]
    if "voxel" in opts:
        voxel = _quantity(ctx, opts["voxel"], LENGTH, at("voxel"), "extract.voxel")
        if voxel <= 0:
            raise ctx.fail(at("voxel"), "extract.voxel", "expected a length > 0")
        params["voxel_m"] = voxel
    for key in ("tau_min", "tau_max"):
        if key in opts:
            params[key] = _int(ctx, opts[key], at(key), f"extract.{key}", 1)
    if "attachment" in opts:
        if not isinstance(opts["attachment"], bool):
            raise ctx.fail(at("attachment"), "extract.attachment", "expected true or false")
        if not opts["attachment"]:
            params["attachment"] = False
    if "path" in opts:  # absent: ExtractParams' default, auto (as afford extract)
        if opts["path"] not in _PATHS:
            raise ctx.fail(at("path"), "extract.path", "auto, grid or points")
        params["path"] = opts["path"]
    if "clutter" in opts:
        if not isinstance(opts["clutter"], bool):
            raise ctx.fail(at("clutter"), "extract.clutter", "expected true or false")
        if params.get("path") == "points":
            raise ctx.fail(
                at("clutter"), "extract.clutter", "applies to the grid path (path grid or auto)"
            )
        if not opts["clutter"]:
            params["grid_clutter"] = False
    kw["params"] = tuple(sorted(params.items()))
    return ExtractOptions(**kw)


_TOP_KEYS = ("schema", "scene", "extract", "expect")


def parse_expect_text(text: str, file: str | os.PathLike[str]) -> ExpectFile:
    """Parse ``afford.expect/1`` text; raises :class:`ExpectationError` naming file:line."""
    path = Path(file)
    ctx = _Ctx(path)
    doc = load_marked(text, path)
    if not isinstance(doc, MarkedDict):
        raise ctx.fail(None, None, f"expected a mapping with `schema: {SCHEMA}`")
    _mapping(ctx, doc, doc.line, "", _TOP_KEYS)
    schema = doc.get("schema")
    if schema != SCHEMA:
        where = doc.lines.get("schema", doc.line)
        raise ctx.fail(where, "schema", f"expected {SCHEMA}, got {schema!r}")
    if "scene" not in doc:
        raise ctx.fail(doc.line, "scene", "missing")
    scene = _scene(ctx, doc["scene"], doc.lines["scene"])
    extract = _extract(ctx, doc["extract"], doc.lines["extract"]) if "extract" in doc else None
    items = doc.get("expect")
    if not isinstance(items, MarkedList) or not items:
        raise ctx.fail(doc.lines.get("expect", doc.line), "expect", "expected a non-empty list")
    exps = tuple(_expectation(ctx, item, items.lines[k], k) for k, item in enumerate(items))
    names = [e.name for e in exps]
    for k, e in enumerate(exps):
        if names.index(e.name) != k:
            raise ctx.fail(e.line, f"expect[{k}].name", f"duplicate name {e.name!r}")
    return ExpectFile(path, scene, extract or ExtractOptions(), exps)


def load_expect_file(path: str | os.PathLike[str]) -> ExpectFile:
    """Read and parse an expectation file."""
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        reason = getattr(exc, "strerror", None) or str(exc)
        raise ExpectationError(path, None, None, f"cannot read: {reason}") from None
    return parse_expect_text(text, path)
