"""The paper's obstacle scenarios (Sec. III-A, Fig. 8) as MuJoCo worlds.

World frame: z up, metres, floor at z = 0. The robot stands at the origin facing +y; the corridor
it wants to walk through is the strip ``|x| <= half_width_m`` between ``y_start_m`` and
``y_end_m``; a wall stands behind it. Each scenario puts one obstacle in the corridor:

- ``pipe``: a steel pipe (r = 3 cm, 55 cm long, ~3 kg) lying across the corridor on the floor;
- ``chair``: a chair (~5 kg; seat 44 x 44 cm at 45 cm, backrest facing -x, 4 legs on glides);
- ``box``: a box 40 x 50 x 40 cm, ~10 kg;
- ``fixed-box``: the same box, welded to the floor.

Sizes and masses follow the paper's description where it gives them and are plausible guesses
otherwise (``docs/experiment.md``). ``fix`` welds objects to the floor (a weld equality to the
world, active from the start: the physics then holds them), ``masses`` changes an object's total
mass (each geom keeps its share). Nothing here knows what the robot will find.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING

import numpy as np
from afford.errors import AffordError

if TYPE_CHECKING:
    import mujoco

__all__ = [
    "CORRIDOR",
    "SCENARIOS",
    "Corridor",
    "ExperimentInputError",
    "ObjectSpec",
    "Scenario",
    "World",
    "make_scenario",
    "make_world",
    "parse_fix",
    "parse_masses",
]

HAND_GROUP = 3
"""Geom group of the robot's own geoms; the head camera's rays skip it."""


class ExperimentInputError(AffordError):
    """A bad experiment argument (unknown scenario or object, a mass that is no number)."""


@dataclass(frozen=True)
class Corridor:
    """The strip of floor the robot wants to walk through (world frame, metres)."""

    half_width_m: float = 0.35
    y_start_m: float = 0.3
    y_end_m: float = 2.0

    def contains_xy(self, xy: np.ndarray) -> np.ndarray:
        """(N,) bool: which (N, 2) floor points lie in the corridor."""
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        return (np.abs(xy[:, 0]) <= self.half_width_m) & (
            (xy[:, 1] >= self.y_start_m) & (xy[:, 1] <= self.y_end_m)
        )


CORRIDOR = Corridor()


@dataclass(frozen=True)
class ObjectSpec:
    """One movable obstacle: a kind of body, where it stands, its mass and whether it is welded."""

    name: str
    kind: str  # "chair" | "box" | "pipe"
    x_m: float
    y_m: float
    yaw_deg: float = 0.0
    mass_kg: float = 1.0
    friction: float = 0.5
    fixed: bool = False


@dataclass(frozen=True)
class Scenario:
    """A named world: its obstacles and a one-line description."""

    name: str
    description: str
    objects: tuple[ObjectSpec, ...]
    corridor: Corridor = field(default=CORRIDOR)


_BASE: dict[str, Scenario] = {
    "pipe": Scenario(
        "pipe",
        "a 3 kg pipe lying across the corridor",
        (ObjectSpec("pipe", "pipe", 0.0, 1.0, 0.0, 3.0, 0.6),),
    ),
    "chair": Scenario(
        "chair",
        "a 5 kg chair in the corridor, backrest towards the robot's left",
        (ObjectSpec("chair", "chair", 0.0, 1.1, 0.0, 5.0, 0.3),),
    ),
    "box": Scenario(
        "box",
        "a 10 kg box in the corridor",
        (ObjectSpec("box", "box", 0.0, 1.1, 0.0, 10.0, 0.4),),
    ),
    "fixed-box": Scenario(
        "fixed-box",
        "the 10 kg box, welded to the floor",
        (ObjectSpec("box", "box", 0.0, 1.1, 0.0, 10.0, 0.4, fixed=True),),
    ),
}
SCENARIOS: tuple[str, ...] = tuple(_BASE)
OBJECT_NAMES: tuple[str, ...] = ("pipe", "chair", "box")


def parse_fix(text: str | Iterable[str] | None) -> tuple[str, ...]:
    """``"chair,box"`` -> ("chair", "box"); unknown names raise ExperimentInputError."""
    if text is None:
        return ()
    names = text.split(",") if isinstance(text, str) else list(text)
    out = tuple(n.strip() for n in names if n.strip())
    for n in out:
        if n not in OBJECT_NAMES:
            raise ExperimentInputError(
                f"--fix: unknown object {n!r}; objects are {', '.join(OBJECT_NAMES)}"
            )
    return out


def parse_masses(text: str | Mapping[str, float] | None) -> dict[str, float]:
    """``"box=60,chair=4.5"`` -> {"box": 60.0, "chair": 4.5}; bad input raises."""
    if text is None:
        return {}
    items: Iterable[tuple[str, float | str]]
    if isinstance(text, Mapping):
        items = text.items()
    else:
        pairs = []
        for part in str(text).split(","):
            if not part.strip():
                continue
            name, sep, kg_text = part.partition("=")
            if not sep:
                raise ExperimentInputError(f"--mass: expected NAME=KG, got {part.strip()!r}")
            pairs.append((name.strip(), kg_text.strip()))
        items = pairs
    out: dict[str, float] = {}
    for name, value in items:
        if name not in OBJECT_NAMES:
            raise ExperimentInputError(
                f"--mass: unknown object {name!r}; objects are {', '.join(OBJECT_NAMES)}"
            )
        try:
            kg = float(value)
        except (TypeError, ValueError):
            raise ExperimentInputError(
                f"--mass: {name}={value}: the mass must be a number of kilograms"
            ) from None
        if not (math.isfinite(kg) and 0.05 <= kg <= 1000.0):
            raise ExperimentInputError(f"--mass: {name}={value}: expected 0.05 to 1000 kg")
        out[name] = kg
    return out


def make_scenario(
    name: str, *, fix: Iterable[str] = (), masses: Mapping[str, float] | None = None
) -> Scenario:
    """The scenario ``name`` with ``fix`` objects welded and ``masses`` applied (by name)."""
    if name not in _BASE:
        raise ExperimentInputError(
            f"unknown scenario {name!r}; choose one of {', '.join(SCENARIOS)} or all"
        )
    fixed, masses = set(fix), dict(masses or {})
    objs = tuple(
        replace(
            o,
            fixed=o.fixed or o.name in fixed,
            mass_kg=float(masses.get(o.name, o.mass_kg)),
        )
        for o in _BASE[name].objects
    )
    return replace(_BASE[name], objects=objs)


# ---- MJCF --------------------------------------------------------------------------------


def _f(*v: float) -> str:
    return " ".join(f"{x:.6g}" for x in v)


def _geom(obj: ObjectSpec, shape: str, rgba: str, share: float, **attrs: str) -> str:
    """One geom of ``obj`` carrying ``share`` of its mass, with the object's friction."""
    extra = " ".join(f'{k}="{v}"' for k, v in attrs.items())
    return (
        f'<geom type="{shape}" {extra} friction="{obj.friction:.3g} 0.005 0.0001" '
        f'mass="{obj.mass_kg * share:.6g}" rgba="{rgba}"/>'
    )


def _geoms(obj: ObjectSpec) -> list[str]:
    """The geoms of one object in its body frame (the shares of the mass add up to 1)."""
    if obj.kind == "box":  # 40 cm along x (the face the robot sees from its left), 50 cm along y
        return [_geom(obj, "box", ".7 .5 .3 1", 1.0, size=_f(0.2, 0.25, 0.2), pos="0 0 0.2")]
    if obj.kind == "pipe":  # along x, resting on the floor
        return [
            _geom(obj, "cylinder", ".6 .6 .65 1", 1.0, size=_f(0.03, 0.275), pos="0 0 0.03",
                  euler="0 90 0")
        ]  # fmt: skip
    if obj.kind == "chair":  # seat at 45 cm, backrest on the -x side, legs on glides
        blue, black = ".3 .4 .7 1", ".2 .2 .2 1"
        out = [
            _geom(obj, "box", blue, 0.44, size=_f(0.22, 0.22, 0.015), pos="0 0 0.45"),
            _geom(obj, "box", blue, 0.24, size=_f(0.01, 0.21, 0.2), pos="-0.21 0 0.7"),
        ]
        for sx, sy in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
            x, y = 0.19 * sx, 0.19 * sy
            leg = _f(x, y, 0.02, x, y, 0.43)
            out.append(_geom(obj, "capsule", black, 0.08, fromto=leg, size="0.02"))
        return out
    raise ExperimentInputError(f"unknown object kind {obj.kind!r}")


def _object_xml(obj: ObjectSpec) -> str:
    geoms = "\n      ".join(_geoms(obj))
    pose = f'pos="{_f(obj.x_m, obj.y_m, 0.0)}" euler="0 0 {obj.yaw_deg:.6g}"'
    return (
        f'    <body name="{obj.name}" {pose}>\n'
        f'      <freejoint name="{obj.name}_free"/>\n      {geoms}\n    </body>'
    )


def _hand_xml(side: str, x_m: float) -> str:
    # mocap target -> free hand welded to it -> palm (contact geom) with the wrist F/T site
    g = f'group="{HAND_GROUP}"'
    return f"""    <body name="{side}_target" mocap="true" pos="{_f(x_m, 0.2, 1.0)}"/>
    <body name="{side}_hand" pos="{_f(x_m, 0.2, 1.0)}">
      <freejoint name="{side}_hand_free"/>
      <inertial pos="0 0 0" mass="0.2" diaginertia="1e-4 1e-4 1e-4"/>
      <body name="{side}_palm">
        <geom name="{side}_palm" type="box" size="0.04 0.04 0.01" pos="0 0 0.01" mass="0.1"
              friction="0.3 0.005 0.0001" rgba=".9 .8 .7 1" {g}/>
        <site name="{side}_ft" pos="0 0 0"/>
      </body>
    </body>"""


def build_mjcf(scn: Scenario) -> str:
    """The MJCF text of a scenario's world with the robot's two floating hands."""
    objects = "\n".join(_object_xml(o) for o in scn.objects)
    welds = "\n".join(
        f'    <weld name="fix_{o.name}" body1="{o.name}" active="{str(o.fixed).lower()}" '
        f'solref="0.004 1"/>'
        for o in scn.objects
    )
    grasps = "\n".join(
        f'    <weld name="grasp_{side}_{o.name}" body1="{side}_palm" body2="{o.name}" '
        'active="false"/>'
        for side in ("left", "right")
        for o in scn.objects
    )
    return f"""<mujoco model="afford-{scn.name}">
  <option timestep="0.002" integrator="implicitfast" cone="elliptic"/>
  <worldbody>
    <light pos="0 0 3" dir="0 0 -1"/>
    <geom name="floor" type="plane" size="4 4 0.1" friction="0.3 0.005 0.0001" rgba=".8 .8 .8 1"/>
    <geom name="wall" type="box" size="3 0.05 1.25" pos="0 2.55 1.25" rgba=".9 .9 .85 1"/>
{objects}
{_hand_xml("left", -0.3)}
{_hand_xml("right", 0.3)}
  </worldbody>
  <equality>
    <weld name="hold_left" body1="left_target" body2="left_hand" solref="0.02 1"/>
    <weld name="hold_right" body1="right_target" body2="right_hand" solref="0.02 1"/>
{welds}
{grasps}
  </equality>
  <sensor>
    <force name="left_ft" site="left_ft"/>
    <force name="right_ft" site="right_ft"/>
  </sensor>
</mujoco>
"""


@dataclass(eq=False)
class World:
    """A compiled scenario: MuJoCo model and data, and the names to find things by."""

    scenario: Scenario
    model: mujoco.MjModel
    data: mujoco.MjData
    xml: str

    def body_id(self, name: str) -> int:
        import mujoco

        i = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, name)
        if i < 0:
            raise KeyError(name)
        return int(i)

    def position(self, name: str) -> np.ndarray:
        """Current position of body ``name`` (its frame origin), world frame, m."""
        return np.array(self.data.xpos[self.body_id(name)], dtype=float)

    def object_names(self) -> tuple[str, ...]:
        return tuple(o.name for o in self.scenario.objects)

    def object_footprint_xy(self, name: str) -> np.ndarray:
        """(K, 2) floor projection of the corners of the object's geoms' bounding boxes, m."""
        import mujoco

        b = self.body_id(name)
        m, d = self.model, self.data
        out = []
        for g in range(m.ngeom):
            if m.geom_bodyid[g] != b:
                continue
            half = np.array(m.geom_aabb[g][3:])
            centre = np.array(m.geom_aabb[g][:3])
            signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
            local = centre + signs * half
            rot = d.geom_xmat[g].reshape(3, 3)
            out.append(local @ rot.T + d.geom_xpos[g])
        del mujoco
        return np.concatenate(out)[:, :2]

    def in_corridor(self, name: str) -> bool:
        """Whether any part of the object's footprint overlaps the corridor (sampled densely)."""
        xy = self.object_footprint_xy(name)
        lo, hi = xy.min(axis=0), xy.max(axis=0)
        c = self.scenario.corridor
        return bool(
            hi[0] >= -c.half_width_m
            and lo[0] <= c.half_width_m
            and hi[1] >= c.y_start_m
            and lo[1] <= c.y_end_m
        )


def make_world(scn: Scenario) -> World:
    """Compile a scenario and settle it (objects come to rest on the floor in 0.3 s)."""
    import mujoco

    xml = build_mjcf(scn)
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    for _ in range(150):
        mujoco.mj_step(model, data)
    mujoco.mj_forward(model, data)
    return World(scn, model, data, xml)
