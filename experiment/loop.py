"""The loop of Sec. III-A: perceive, pick the most disturbing obstacle, validate by touch, act.

One scenario runs as follows, with nothing but the robot's perception and its wrist sensors
guiding it (the simulation state is read only for the report):

1. perceive: head-camera depth from several views (:func:`camera.perceive`), the full pipeline
   (:func:`afford.extract.run_extract` with ``rules/robots/talos.aff``);
2. pick the most disturbing primitive on the path ahead that carries a Push or Lift hypothesis
   (:func:`scene_objects.find_candidates`), skipping an obstacle whose hypothesis was refuted
   (it resisted the robot's push or lift: it stays) and a place twice left undecided; none
   left: stop (corridor clear, or nothing movable remains);
3. validate: move a hand to the push point (push) or the grasp point (lift,
   :func:`afford.geometry.grasp.grasp_points`), run the rule's strategy while recording the wrist
   force, decide with :func:`afford.validation.validate` and update the hypothesis' belief
   (:func:`afford.validation.update_confidence`); repeat the trial (at most ``max_trials``)
   until the belief is validated or refuted;
4. if validated: instantiate the OAC and execute it (push the object out of the corridor, or
   lift it and set it aside), and record the outcome to the OAC's reliability; go to 1.

The hand pushes force-limited at the robot's ``max_push`` and lifts at ``max_lift`` (the rule
file's robot block): a fixed or too heavy object stops the hand at that limit, which is what
refutes its hypothesis.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from .camera import HeadCamera, perceive
from .hands import ForceTrace, Hands
from .scene_objects import Candidate, centre_of, find_candidates, find_obstacles
from .world import Scenario, World, make_world

__all__ = ["ExperimentParams", "ScenarioRun", "Step", "Trial", "run_scenario"]

UP = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class ExperimentParams:
    """Tuning of the experiment (SI units)."""

    camera: HeadCamera = field(default_factory=lambda: HeadCamera(400, 300, 3))
    rules: str | None = None
    """Rule file; default the shipped ``robots/talos.aff``."""
    seed: int = 0
    max_actions: int = 4
    max_trials: int = 3
    standoff_m: float = 0.06
    validate_push_m: float = 0.06
    validate_speed_mps: float = 0.05
    execute_speed_mps: float = 0.1
    lift_validate_m: float = 0.08
    lift_clearance_m: float = 0.15
    corridor_margin_m: float = 0.1
    max_push_m: float = 1.2
    contact_N: float = 2.0
    reach_samples: int = 50_000
    """Samples of the acting hand's reachability map (base placements); 0: none."""


@dataclass(frozen=True, eq=False)
class Trial:
    """One validation trial: the recorded force and afford's evidence."""

    trace: ForceTrace
    direction: tuple[float, float, float]
    evidence: Any  # afford.validation.Evidence
    t0_s: float


@dataclass(frozen=True, eq=False)
class Step:
    """One pick-validate-act round of the loop."""

    index: int
    perception: int
    candidate: Candidate
    touched: str | None
    trials: tuple[Trial, ...]
    belief_before: Any
    belief_after: Any
    contact_m: tuple[float, float, float] | None = None
    """Where the hand touched: the push point or the grasp point, world frame."""
    placement: dict[str, Any] | None = None
    """Best floor pose for the robot to make that contact (its reachability map), or None."""
    oac: Any = None  # afford.engine.oac.OAC
    outcome: str | None = None
    reliability: float | None = None
    note: str = ""


@dataclass(frozen=True, eq=False)
class ScenarioRun:
    """Everything one scenario produced."""

    scenario: Scenario
    world: World
    steps: tuple[Step, ...]
    perceptions: tuple[Any, ...]  # afford.extract.ExtractResult
    obstacles: tuple[Any, ...]
    positions_before: dict[str, np.ndarray]
    positions_after: dict[str, np.ndarray]
    stop_reason: str
    timings_s: dict[str, float]
    robot: dict[str, float]


def _rules_path(params: ExperimentParams) -> str:
    if params.rules is not None:
        return params.rules
    from afford.resources import builtin_rules

    return str(builtin_rules("robots/talos.aff"))


def _robot_limits(ruleset) -> dict[str, float]:
    q = ruleset.robot.quantities
    return {"max_push_N": float(q["max_push"][0]), "max_lift_N": float(q["max_lift"][0])}


def _push_point(cand: Candidate, points: np.ndarray) -> np.ndarray:
    """A point on the pushed face: the inliers' median across, low on the face (less tipping)."""
    from afford.geometry.primitives import Plane

    p = cand.primitive
    assert isinstance(p, Plane)  # find_candidates pushes planes only
    n = np.asarray(p.normal, dtype=float)
    pt = np.median(points, axis=0)
    pt[2] = float(np.percentile(points[:, 2], 35.0))
    return pt - (n @ pt + p.offset) * n  # onto the fitted plane


def _grasp_pose(cand: Candidate, points: np.ndarray, spacing_m: float):
    """Where one hand takes hold of a cylinder: (position, approach) or None.

    Among the primitive's grasp points (:func:`afford.geometry.grasp.grasp_points`), one that
    a hand reaches from above (approach within 45° of straight down: the object lies on the
    floor, a palm cannot get under it) near the middle of the axis (within a quarter of the
    length, so the object hangs level). When there is none: the top of the fitted surface
    above the most central grasp point, approached straight down.
    """
    from afford.geometry.grasp import grasp_points
    from afford.geometry.primitives import Cylinder

    gp = grasp_points(cand.primitive, points, spacing_m=spacing_m)
    if len(gp) == 0:
        return None
    p = cand.primitive
    assert isinstance(p, Cylinder)  # find_candidates lifts cylinders only
    c, axis = np.asarray(p.center, dtype=float), np.asarray(p.axis, dtype=float)
    off_middle = np.abs((gp.positions - c) @ axis)
    down = -(gp.approaches @ UP)
    from_above = (down >= np.cos(np.radians(45.0))) & (off_middle <= p.length / 4.0)
    if from_above.any():
        i = int(np.flatnonzero(from_above)[np.argmin(off_middle[from_above])])
        return gp.positions[i], gp.approaches[i]
    i = int(np.argmin(off_middle))
    on_axis = c + ((gp.positions[i] - c) @ axis) * axis
    return on_axis + p.radius * UP, -UP


def _exit_distance(cluster_pts: np.ndarray, d: np.ndarray, corridor, margin_m: float) -> float:
    """How far to move the perceived cluster along ``d`` (horizontal) to clear the corridor."""
    s = d[0]
    if abs(s) < 1e-6:
        return np.inf
    edge = corridor.half_width_m + margin_m
    need = (edge - cluster_pts[:, 0]) / s if s > 0 else (-edge - cluster_pts[:, 0]) / s
    return float(max(need.max(), 0.0))


# ---- validation (afford.validation) -------------------------------------------------------


def _belief(h):
    from afford.validation import Belief, select_plan

    plan = select_plan(h.validation, measure="resistance")
    return Belief.from_plan(h.id, plan, affordance=h.affordance, primitive=int(h.primitive))


def _decide(trace: ForceTrace, h, direction, limit_N: float):
    from afford.validation import ForceSeries, validate

    series = ForceSeries.from_arrays(
        trace.t_s - trace.t_s[0], trace.force_N, source=f"mujoco:{h.id}"
    )
    return validate(
        series, h.validation, direction=direction, force_limit_n=limit_N, hypothesis=h.id
    )


def _update(belief, evidence):
    from afford.validation import update_confidence

    return update_confidence(belief, evidence)


# ---- actions -------------------------------------------------------------------------------


def _trial_push(hands: Hands, side: str, point, d, params: ExperimentParams, limit_N: float):
    d = np.asarray(d, dtype=float)
    hands.place(side, point - d * (params.standoff_m + 0.02), d)
    return hands.move(
        side, d, params.standoff_m + params.validate_push_m,
        speed_mps=params.validate_speed_mps, force_limit_N=limit_N,
    )  # fmt: skip


def _approach_and_grasp(hands: Hands, side: str, pos, approach, params: ExperimentParams):
    """Descend along ``approach`` until touch, relax the press, close the hand. -> body or None."""
    a = np.asarray(approach, dtype=float)
    hands.place(side, pos - a * (params.standoff_m + 0.02), a)
    hands.move(side, a, params.standoff_m + 0.03, speed_mps=0.03, force_limit_N=3.0)
    body = hands.touching(side)
    if body < 0:
        return None
    hands.move(side, -a, 0.01, speed_mps=0.005, force_limit_N=1e9,
               stop=lambda: hands.applied_force(side) @ a < 0.3, hold_s=0.05)  # fmt: skip
    name = _body_name(hands.world, body)
    if name not in hands.world.object_names():
        return None
    hands.grasp(side, name)
    return name


def _body_name(world: World, body: int) -> str | None:
    import mujoco

    return mujoco.mj_id2name(world.model, mujoco.mjtObj.mjOBJ_BODY, body)


def _trial_lift(hands: Hands, side: str, params: ExperimentParams, limit_N: float):
    return hands.move(side, UP, params.lift_validate_m, speed_mps=params.validate_speed_mps,
                      force_limit_N=limit_N, hold_s=0.3, pre_s=0.4)  # fmt: skip


def _touched(trace: ForceTrace, world: World) -> str | None:
    ids = trace.touching[trace.touching >= 0]
    if ids.size == 0:
        return None
    return _body_name(world, int(np.bincount(ids).argmax()))


# ---- the loop ------------------------------------------------------------------------------


def run_scenario(
    scn: Scenario,
    params: ExperimentParams = ExperimentParams(),
    *,
    progress: Callable[[str, float], None] | None = None,
) -> ScenarioRun:
    """Run the loop of Sec. III-A on one scenario (see the module text)."""
    from afford import engine
    from afford.extract import run_extract

    report = progress or (lambda stage, done: None)
    ruleset = engine.load_rules(_rules_path(params))
    robot = _robot_limits(ruleset)
    side = "right"
    world = make_world(scn)
    hands = Hands(world)
    before = {n: world.position(n) for n in world.object_names()}
    timings = {"perception": 0.0, "validation": 0.0, "execution": 0.0, "perception_raycast": 0.0}
    t0 = time.perf_counter()
    rmap = _reach_map(ruleset, side, params)
    timings["reach_map"] = time.perf_counter() - t0
    steps: list[Step] = []
    perceptions, obstacles = [], []
    tried: list[tuple[str, np.ndarray, str]] = []  # (affordance, place, standing)
    refuted_boxes: list[np.ndarray] = []  # (2, 3) bounds of obstacles that resisted
    spacing = float(ruleset.robot.quantities.get("grasp_spacing", (0.05,))[0])
    stop_reason = f"gave up after {params.max_actions} actions"

    def skip(h, p) -> bool:
        """On an obstacle that resisted, or twice undecided here: not tried again."""
        c = centre_of(p)
        if any(((c >= b[0] - 0.05) & (c <= b[1] + 0.05)).all() for b in refuted_boxes):
            return True
        here = [s for a, x, s in tried if a == h.affordance and np.linalg.norm(c - x) < 0.15]
        return "refuted" in here or len(here) >= 2

    for it in range(params.max_actions + 1):
        report(f"{scn.name}: perceive {it + 1}", 0.0)
        t0 = time.perf_counter()
        scene = perceive(world, params.camera, seed=params.seed, shot=it)
        timings["perception_raycast"] += time.perf_counter() - t0
        result = run_extract(scene, rules=ruleset, seed=params.seed)
        obs = find_obstacles(scene.points, scene.valid, result.labels, result.primitives,
                             scn.corridor)  # fmt: skip
        timings["perception"] += time.perf_counter() - t0
        perceptions.append(result)
        obstacles.append(obs)
        if not obs.corridor_blocked:
            stop_reason = "corridor clear"
            break
        cands = find_candidates(result, obs, skip=(skip,))
        if not cands:
            stop_reason = "nothing movable remains in the corridor"
            break
        if it == params.max_actions:
            break
        cand = cands[0]
        h = cand.hypothesis
        inl = scene.points[np.asarray(result.labels) == cand.primitive.id]
        belief0 = belief = _belief(h)
        trials: list[Trial] = []
        touched = None
        report(f"{scn.name}: validate {h.id}", 0.0)
        t0 = time.perf_counter()
        grasped = None
        if cand.action == "push":
            d = np.asarray(cand.direction)
            point = _push_point(cand, inl)
            limit = robot["max_push_N"]
            for _ in range(params.max_trials):
                tr = _trial_push(hands, side, point, d, params, limit)
                touched = touched or _touched(tr, world)
                ev = _decide(tr, h, d, limit)
                belief = _update(belief, ev)
                trials.append(Trial(tr, tuple(d), ev, float(tr.t_s[0])))
                if belief.status != "hypothesis":
                    break
        else:
            d = UP
            limit = robot["max_lift_N"]
            pose = _grasp_pose(cand, inl, spacing)
            for _ in range(params.max_trials if pose is not None else 0):
                grasped = _approach_and_grasp(hands, side, pose[0], pose[1], params)
                if grasped is None:
                    break
                touched = grasped
                tr = _trial_lift(hands, side, params, limit)
                ev = _decide(tr, h, d, limit)
                belief = _update(belief, ev)
                trials.append(Trial(tr, tuple(d), ev, float(tr.t_s[0])))
                if belief.status != "hypothesis":
                    break
                _set_down(hands, side, params)
        timings["validation"] += time.perf_counter() - t0
        contact = point if cand.action == "push" else (None if pose is None else pose[0])
        contact = None if contact is None else tuple(float(v) for v in contact)
        placement = None
        if rmap is not None and contact is not None:
            from .placement import base_placement

            approach = cand.direction if cand.action == "push" else pose[1]
            placement = base_placement(rmap, np.asarray(contact), np.asarray(approach))
        step = Step(len(steps), it, cand, touched, tuple(trials), belief0, belief, contact,
                    placement)  # fmt: skip
        if belief.status == "validated":
            t0 = time.perf_counter()
            report(f"{scn.name}: execute {h.id}", 0.0)
            step = _execute(world, hands, side, step, scene, obs, params, robot)
            timings["execution"] += time.perf_counter() - t0
        else:
            if grasped is not None:
                _set_down(hands, side, params)
            tried.append((h.affordance, centre_of(cand.primitive), belief.status))
            if belief.status == "refuted":  # the whole obstacle resisted: it stays (Sec. III-A)
                pts = scene.points[obs.cluster == cand.cluster]
                refuted_boxes.append(np.stack([pts.min(axis=0), pts.max(axis=0)]))
        hands.park(side)
        steps.append(step)
    after = {n: world.position(n) for n in world.object_names()}
    return ScenarioRun(scn, world, tuple(steps), tuple(perceptions), tuple(obstacles), before,
                       after, stop_reason, timings, robot)  # fmt: skip


def _reach_map(ruleset, side: str, params: ExperimentParams):
    """The acting hand's reachability map, or None (disabled, or the robot cannot be loaded)."""
    if params.reach_samples <= 0:
        return None
    from .placement import reach_map

    try:
        return reach_map(ruleset, side, n_samples=params.reach_samples)
    except (ImportError, ValueError):  # no pinocchio, or a robot block without kinematics
        return None


def _set_down(hands: Hands, side: str, params: ExperimentParams) -> None:
    """Lower the held object until the floor takes its weight, open the hand, back off."""
    load0 = hands.applied_force(side) @ UP
    hands.move(side, -UP, 0.5, speed_mps=0.05, force_limit_N=1e9,
               stop=lambda: hands.applied_force(side) @ UP < 0.3 * max(load0, 1.0))  # fmt: skip
    hands.release(side)
    hands.move(side, UP, 0.1, speed_mps=0.2, force_limit_N=1e9, hold_s=0.05)


def _execute(world, hands, side, step: Step, scene, obs, params, robot) -> Step:
    """Instantiate the OAC of the validated hypothesis, execute its E, check its T, update M.

    E's force limit is the rule's ϑ (validated ``resistance <= ϑ``: ϑ is enough). The outcome
    is judged from the wrist sensor and the hand's own motion against the prediction T: push,
    the palm advanced at least T's distance in contact (force above ``contact_N`` for 80 % of
    the move) without reaching the limit; lift, the hand rose at least T's height and still
    carried the load. The push goes on until the perceived cluster is out of the corridor.
    """
    from afford.engine.oac import instantiate

    cand = step.candidate
    assert step.contact_m is not None  # validated, so its trials touched the object there
    cluster_pts = scene.points[obs.cluster == cand.cluster]
    oac = instantiate(cand.hypothesis.to_json(), step.belief_after, direction=cand.direction,
                      end_effectors=(f"{side}_hand",))  # fmt: skip
    if cand.action == "push":
        oac = oac.with_grasp(contact_points=[step.contact_m], base_placement=step.placement)
    else:
        grasp = {"position": list(step.contact_m)}
        oac = oac.with_grasp(grasp_points=[grasp], base_placement=step.placement)
    e, t = oac.execution, oac.prediction
    limit = float(e.force_limit_n or robot["max_push_N" if e.action == "push" else "max_lift_N"])
    need = float(t.min_displacement_m or 0.0)
    if e.action == "push":
        d = np.asarray(e.force_direction, dtype=float)
        d[2] = 0.0  # along the floor
        d /= np.linalg.norm(d)
        dist = min(_exit_distance(cluster_pts, d, world.scenario.corridor,
                                  params.corridor_margin_m), params.max_push_m)  # fmt: skip
        tr = hands.move(side, d, dist + 0.02, speed_mps=params.execute_speed_mps,
                        force_limit_N=limit)  # fmt: skip
        along = tr.along(d)
        kept = float(np.mean(along > params.contact_N)) if len(along) else 0.0
        advanced = float((tr.palm_m[-1] - tr.palm_m[0]) @ d) if len(along) else 0.0
        ok = (not tr.saturated) and advanced >= need and kept >= 0.8
        note = f"pushed {advanced:.2f} m (planned {dist:.2f} m), in contact {kept:.0%} of the move"
    else:
        lat = np.array([1.0 if np.median(cluster_pts[:, 0]) >= 0 else -1.0, 0.0, 0.0])
        dist = min(_exit_distance(cluster_pts, lat, world.scenario.corridor,
                                  params.corridor_margin_m), params.max_push_m)  # fmt: skip
        rise = max(params.lift_clearance_m - params.lift_validate_m, 0.0)
        t1 = hands.move(side, UP, rise, speed_mps=0.1, force_limit_N=limit)
        risen = params.lift_validate_m + t1.travel_m
        load = hands.applied_force(side) @ UP
        t2 = hands.move(side, lat, dist, speed_mps=params.execute_speed_mps, force_limit_N=1e9)
        _set_down(hands, side, params)
        ok = (not t1.saturated) and risen >= need and load > params.contact_N
        note = f"lifted {risen:.2f} m carrying {load:.1f} N, set aside {t2.travel_m:.2f} m"
    oac = oac.with_outcome(ok)
    return replace(step, oac=oac, outcome="success" if ok else "failure",
                   reliability=float(oac.reliability.mean), note=note)  # fmt: skip
