"""A robot arm for reachability: the URDF named by a rule file's robot block, reduced to one chain.

The robot block (``rules/robots/talos.aff``) names what is needed; fields read here:

========================  ======================================================================
``urdf``                  a path (relative to the rule file) or ``example-robot-data:<subpath>``
``srdf``                  optional: disabled collision pairs and the reference pose (same forms)
``pose``                  optional: the SRDF reference configuration that holds every joint off
                          the chain (default ``half_sitting`` when the SRDF has it, else the
                          first one, else the neutral configuration)
``root``                  frame the arm chain starts after (default: the URDF root); joints from
                          it to the hand move, every other joint is held at ``pose``
``hands``                 ``left: "FRAME", right: "FRAME"``: the hand frame per hand
``feet``                  optional ``left: "FRAME", right: "FRAME"``: the base frame on the floor
                          (footprint) is their mean; without it, the URDF root
``hand_approach``         optional, default ``"+z"``: the hand-frame axis pointing out of the palm
``hand_depth``            optional length, default 0: the tool centre point along that axis
``grasp_spacing``         optional length, default 5 cm: spacing of grasp points
========================  ======================================================================

The tool frame (TCP) used everywhere in :mod:`afford.geometry.robot` is the hand frame turned so
that its z axis is ``hand_approach`` and moved ``hand_depth`` along it: the same convention as
:mod:`afford.geometry.grasp` (hand z = approach, against the surface normal).
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from afford.errors import AffordError

__all__ = ["Robot", "RobotError", "RobotSpec", "load_robot"]

_ERD = "example-robot-data:"


class RobotError(AffordError):
    """A robot block, URDF, SRDF or map that cannot be used; the message names file and field."""


@dataclass(frozen=True, slots=True)
class RobotSpec:
    """What a rule file's robot block says about the robot's kinematics (see the module doc)."""

    name: str
    file: str  # the rule file with the robot block (for messages)
    urdf: str
    srdf: str | None = None
    pose: str | None = None
    root: str | None = None
    hands: dict[str, str] = field(default_factory=dict)
    feet: dict[str, str] = field(default_factory=dict)
    hand_approach: str = "+z"
    hand_depth_m: float = 0.0
    grasp_spacing_m: float = 0.05
    lines: dict[str, int] = field(default_factory=dict)  # field -> line in ``file``

    def where(self, name: str) -> str:
        """``file:line`` of robot field ``name`` (``file`` alone when not found)."""
        line = self.lines.get(name)
        return f"{self.file}:{line}" if line else self.file

    def error(self, name: str, what: str) -> RobotError:
        return RobotError(f"{self.where(name)}: robot field `{name}`: {what}")

    @classmethod
    def from_rules(cls, ruleset: Any) -> RobotSpec:
        """Read the robot block of a loaded rule set (``afford.engine.load_rules``)."""
        prof = ruleset.robot
        if prof.name is None:
            raise RobotError(f"{ruleset.path}: no robot block (add `robot NAME {{ urdf = ... }}`)")
        file, lines = _locate(ruleset, prof.name)
        texts, lists, qty = prof.texts, dict(prof.lists), prof.quantities
        spec_err = cls(prof.name, file, "", lines=lines).error
        if "urdf" not in texts:
            raise spec_err("urdf", "missing: name the robot's URDF file")

        def length(name: str, default: float) -> float:
            if name not in qty:
                return default
            value, dim = qty[name]  # the checker stores quantities in SI units
            if tuple(dim) != (1, 0, 0, 0):
                raise spec_err(name, "must be a length (m, cm, mm)")
            return float(value)

        approach = texts.get("hand_approach", "+z").strip()
        if not re.fullmatch(r"[+-]?[xyz]", approach):
            raise spec_err("hand_approach", f"`{approach}` is not an axis (+x, -x, ..., -z)")
        if "hands" in texts:
            raise spec_err("hands", 'write `hands = left: "FRAME", right: "FRAME"`')
        spacing = length("grasp_spacing", 0.05)
        if not spacing > 0:
            raise spec_err("grasp_spacing", f"must be > 0, got {spacing} m")
        return cls(
            name=prof.name,
            file=file,
            urdf=texts["urdf"],
            srdf=texts.get("srdf"),
            pose=texts.get("pose"),
            root=texts.get("root"),
            hands=dict(lists.get("hands", ())),
            feet=dict(lists.get("feet", ())),
            hand_approach=approach if approach[0] in "+-" else "+" + approach,
            hand_depth_m=length("hand_depth", 0.0),
            grasp_spacing_m=spacing,
            lines=lines,
        )


def _locate(ruleset: Any, robot_name: str) -> tuple[str, dict[str, int]]:
    """The file holding ``robot NAME {`` among the rule set's files, and its fields' lines."""
    head = re.compile(rf"^\s*robot\s+{re.escape(robot_name)}\s*\{{", re.M)
    for f in ruleset.files:
        try:
            text = Path(f).read_text(encoding="utf-8")
        except OSError:
            continue
        m = head.search(text)
        if not m:
            continue
        end = text.find("}", m.end())
        body = text[m.end() : end if end >= 0 else len(text)]
        first = text.count("\n", 0, m.end()) + 1
        lines = {}
        for k, row in enumerate(body.split("\n")):
            fm = re.match(r"\s*([A-Za-z_]\w*)\s*=", row)
            if fm and fm.group(1) not in lines:
                lines[fm.group(1)] = first + k
        return f, lines
    return str(ruleset.path), {}


def resolve_path(spec: RobotSpec, name: str, value: str) -> Path:
    """A file named in the robot block: ``example-robot-data:<subpath>`` or relative to the file."""
    if value.startswith(_ERD):
        sub = value[len(_ERD) :].lstrip("/")
        try:
            import example_robot_data as erd
        except ImportError:
            raise spec.error(name, "needs the example-robot-data-loaders package") from None
        path = Path(erd.getModelPath(sub)) / sub
    else:
        path = Path(value)
        if not path.is_absolute():
            path = Path(spec.file).resolve().parent / path
    if not path.is_file():
        raise spec.error(name, f"no file {path}")
    return path


def _package_dirs(urdf: Path) -> list[str]:
    """Folders that may hold ``package://<pkg>/`` roots: the URDF's ancestors (up to six)."""
    return [str(p) for p in list(urdf.resolve().parents)[:6]]


def _axis_rotation(approach: str) -> np.ndarray:
    """R_hand_tcp: tcp z = the hand's approach axis, tcp x = the next axis in cyclic order."""
    k = "xyz".index(approach[1])
    sign = -1.0 if approach[0] == "-" else 1.0
    z = np.zeros(3)
    z[k] = sign
    x = np.zeros(3)
    x[(k + 1) % 3] = 1.0
    return np.column_stack([x, np.cross(z, x), z])


@dataclass(frozen=True)
class Robot:
    """One arm chain of a robot, every other joint held fixed (Pinocchio reduced model).

    ``model`` and ``collision_model`` are Pinocchio's; build one ``model.createData()`` per
    process. ``T_footprint_root`` places the reduced model's root (its universe) in the base frame
    on the floor; ``T_hand_tcp`` is the tool frame in the hand frame.
    """

    spec: RobotSpec
    hand: str
    hand_frame: str
    urdf_path: str
    chain: tuple[str, ...]  # joint names from root to hand
    model: Any
    collision_model: Any
    hand_frame_id: int
    T_footprint_root: np.ndarray
    T_hand_tcp: np.ndarray

    @property
    def lower_limits(self) -> np.ndarray:
        return np.asarray(self.model.lowerPositionLimit, float)

    @property
    def upper_limits(self) -> np.ndarray:
        return np.asarray(self.model.upperPositionLimit, float)


def load_robot(spec: RobotSpec, hand: str) -> Robot:
    """Load ``spec``'s URDF with Pinocchio and reduce it to the chain from ``root`` to ``hand``."""
    import pinocchio as pin

    if hand not in spec.hands:
        known = ", ".join(spec.hands) or "none"
        raise spec.error("hands", f"no hand `{hand}` (known: {known})")
    urdf = resolve_path(spec, "urdf", spec.urdf)
    try:
        model, coll, _ = pin.buildModelsFromUrdf(str(urdf), _package_dirs(urdf))
    except (RuntimeError, ValueError, OSError) as exc:
        why = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
        raise spec.error("urdf", f"{urdf} does not parse: {why}") from None
    srdf = resolve_path(spec, "srdf", spec.srdf) if spec.srdf else None
    q_ref = pin.neutral(model)
    coll.addAllCollisionPairs()
    if srdf is not None:
        try:
            pin.loadReferenceConfigurations(model, str(srdf), False)
            pin.removeCollisionPairs(model, coll, str(srdf), False)
        except (RuntimeError, ValueError, OSError) as exc:
            why = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
            raise spec.error("srdf", f"{srdf} does not parse: {why}") from None
        poses = {k.key(): np.array(k.data()) for k in model.referenceConfigurations}
        name = spec.pose or ("half_sitting" if "half_sitting" in poses else next(iter(poses), None))
        if spec.pose and spec.pose not in poses:
            raise spec.error("pose", f"no reference pose `{spec.pose}` in {srdf}")
        if name is not None:
            q_ref = poses[name]
    elif spec.pose:
        raise spec.error("pose", "needs an `srdf` that defines it")

    def frame(field_name: str, frame_name: str) -> int:
        if not model.existFrame(frame_name):
            raise spec.error(field_name, f"no frame `{frame_name}` in {urdf}")
        return int(model.getFrameId(frame_name))

    hand_id = frame("hands", spec.hands[hand])
    root_joint = model.frames[frame("root", spec.root)].parentJoint if spec.root else 0
    hand_joint = model.frames[hand_id].parentJoint
    above = set(model.supports[root_joint])
    free = [int(j) for j in model.supports[hand_joint] if j not in above and j > 0]
    if not free:
        raise spec.error("root", f"no joint moves between `{spec.root}` and `{spec.hands[hand]}`")
    # the footprint: mean of the feet frames in the reference pose (soles on the floor)
    data = model.createData()
    pin.framesForwardKinematics(model, data, q_ref)
    if spec.feet:
        Ts = [data.oMf[frame("feet", f)].homogeneous for f in spec.feet.values()]
        p = np.mean([T[:3, 3] for T in Ts], axis=0)
        z = np.mean([T[:3, 2] for T in Ts], axis=0)
        z /= np.linalg.norm(z)
        x = np.mean([T[:3, 0] for T in Ts], axis=0)
        x -= (x @ z) * z
        x /= np.linalg.norm(x)
        T_root_fp = np.eye(4)
        T_root_fp[:3, :3] = np.column_stack([x, np.cross(z, x), z])
        T_root_fp[:3, 3] = p
    else:
        T_root_fp = np.eye(4)
    lock = [j for j in range(1, model.njoints) if j not in free]
    reduced, (coll_r,) = pin.buildReducedModel(model, [coll], lock, q_ref)
    # only pairs with a moving side can change state; same-joint pairs never do
    geoms = coll_r.geometryObjects
    keep = [
        p
        for p in coll_r.collisionPairs
        if geoms[p.first].parentJoint != geoms[p.second].parentJoint
        and (geoms[p.first].parentJoint > 0 or geoms[p.second].parentJoint > 0)
    ]
    coll_r.removeAllCollisionPairs()
    for p in keep:
        coll_r.addCollisionPair(p)
    for g in geoms:  # convex hulls: GJK is ~2.5x faster than mesh BVHs, same answer 99.97 %
        if hasattr(g.geometry, "buildConvexRepresentation"):
            g.geometry.buildConvexRepresentation(False)
            g.geometry = g.geometry.convex
    T_hand_tcp = np.eye(4)
    T_hand_tcp[:3, :3] = _axis_rotation(spec.hand_approach)
    T_hand_tcp[:3, 3] = spec.hand_depth_m * T_hand_tcp[:3, 2]
    return Robot(
        spec=spec,
        hand=hand,
        hand_frame=spec.hands[hand],
        urdf_path=os.fspath(urdf),
        chain=tuple(model.names[j] for j in free),
        model=reduced,
        collision_model=coll_r,
        hand_frame_id=int(reduced.getFrameId(spec.hands[hand])),
        T_footprint_root=np.linalg.inv(T_root_fp),
        T_hand_tcp=T_hand_tcp,
    )
