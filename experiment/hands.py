"""The robot's two floating hands: mocap-driven, a force sensor at each wrist, force-limited moves.

Each hand is a mocap target, a free body welded to it (a stiff servo) and a jointless palm with
the contact geom and the wrist site ``<side>_ft`` whose force sensor measures what the hand
transmits to the palm. Quasi-statically that sensor reads ``f = -(F_ext + m_palm·g)`` in the
site frame (``shared/notes/robot-and-sim.md`` §3), so the force the hand *applies to the world*
is ``R_world_site·f - tare``, the tare taken in free air at the same orientation.

A move advances the mocap target at a constant speed and stops advancing as soon as the applied
force along the watched direction reaches the robot's limit (the weld is not force-limited by
itself: a target 1 cm inside a box would press with ~100 N). Travel between actions is a
kinematic re-placement of both target and hand (the floating hands have no arm to collide).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .world import World

__all__ = ["ForceTrace", "Hands", "frame_facing", "quat_wxyz_facing"]

SIDES = ("left", "right")


def frame_facing(direction: np.ndarray) -> np.ndarray:
    """A rotation (3, 3) whose z column is ``direction`` (unit); x is horizontal when it can be."""
    z = np.asarray(direction, dtype=float)
    z = z / np.linalg.norm(z)
    helper = np.array([0.0, 0.0, 1.0]) if abs(z[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


def quat_wxyz_facing(direction: np.ndarray) -> np.ndarray:
    """MuJoCo quaternion (w, x, y, z) that turns the palm's +z (contact face) onto ``direction``."""
    from scipy.spatial.transform import Rotation

    return np.roll(Rotation.from_matrix(frame_facing(direction)).as_quat(), 1)


@dataclass(frozen=True, eq=False)
class ForceTrace:
    """One recorded move of one hand.

    Attributes
    ----------
    t_s : (N,) float64
        Simulation time, s.
    force_N : (N, 3) float64
        Force the hand applies to the world (object), world frame, N (tare removed).
    palm_m : (N, 3) float64
        Palm position, world frame, m.
    touching : (N,) int32
        Body id the palm touches (-1: nothing).
    saturated : bool
        The move stopped because the force along its direction reached the limit.
    travel_m : float
        How far the target advanced, m.
    """

    t_s: np.ndarray
    force_N: np.ndarray
    palm_m: np.ndarray
    touching: np.ndarray
    saturated: bool
    travel_m: float

    def along(self, direction: np.ndarray) -> np.ndarray:
        """(N,) force component along ``direction`` (unit), N."""
        d = np.asarray(direction, dtype=float)
        return self.force_N @ (d / np.linalg.norm(d))


class Hands:
    """The pair of hands of one `World`; every method advances its simulation."""

    def __init__(self, world: World) -> None:
        import mujoco

        self._mj = mujoco
        self.world = world
        m = world.model
        self._ids = {}

        def named(kind, name: str) -> int:
            return int(mujoco.mj_name2id(m, kind, name))

        obj = mujoco.mjtObj
        for side in SIDES:
            target = world.body_id(f"{side}_target")
            self._ids[side] = {
                "mocap": int(m.body_mocapid[target]),
                "hand": world.body_id(f"{side}_hand"),
                "palm": world.body_id(f"{side}_palm"),
                "geom": named(obj.mjOBJ_GEOM, f"{side}_palm"),
                "site": named(obj.mjOBJ_SITE, f"{side}_ft"),
                "sensor": int(m.sensor_adr[named(obj.mjOBJ_SENSOR, f"{side}_ft")]),
                "qpos": int(m.jnt_qposadr[m.body_jntadr[world.body_id(f"{side}_hand")]]),
                "qvel": int(m.jnt_dofadr[m.body_jntadr[world.body_id(f"{side}_hand")]]),
            }  # fmt: skip
        self._tare = {side: np.zeros(3) for side in SIDES}
        self.dt_s = float(m.opt.timestep)

    # -- state -------------------------------------------------------------------------------
    def palm_position(self, side: str) -> np.ndarray:
        return np.array(self.world.data.xpos[self._ids[side]["palm"]], dtype=float)

    def _raw_force_world(self, side: str) -> np.ndarray:
        d, ids = self.world.data, self._ids[side]
        f_site = np.array(d.sensordata[ids["sensor"] : ids["sensor"] + 3])
        return d.site_xmat[ids["site"]].reshape(3, 3) @ f_site

    def applied_force(self, side: str) -> np.ndarray:
        """Force the hand applies to the world now, world frame, N (tare removed)."""
        return self._raw_force_world(side) - self._tare[side]

    def touching(self, side: str) -> int:
        """Body id the palm is in contact with, -1 if none."""
        d, m, g = self.world.data, self.world.model, self._ids[side]["geom"]
        for c in d.contact[: d.ncon]:
            if c.geom1 == g:
                return int(m.geom_bodyid[c.geom2])
            if c.geom2 == g:
                return int(m.geom_bodyid[c.geom1])
        return -1

    def step(self, n: int = 1) -> None:
        for _ in range(n):
            self._mj.mj_step(self.world.model, self.world.data)
        self._mj.mj_forward(self.world.model, self.world.data)

    # -- motion ------------------------------------------------------------------------------
    def place(self, side: str, position_m: np.ndarray, facing: np.ndarray) -> None:
        """Put the hand (kinematically) at ``position_m``, palm facing ``facing``; then tare.

        The wrist (the palm's origin) goes to ``position_m``; the palm's contact face is 2 cm
        ahead along ``facing``.
        """
        d, ids = self.world.data, self._ids[side]
        q = quat_wxyz_facing(facing)
        d.mocap_pos[ids["mocap"]] = position_m
        d.mocap_quat[ids["mocap"]] = q
        d.qpos[ids["qpos"] : ids["qpos"] + 3] = position_m
        d.qpos[ids["qpos"] + 3 : ids["qpos"] + 7] = q
        d.qvel[ids["qvel"] : ids["qvel"] + 6] = 0.0
        self._mj.mj_forward(self.world.model, d)
        self.step(40)
        forces = []
        for _ in range(10):
            self.step()
            forces.append(self._raw_force_world(side))
        self._tare[side] = np.mean(forces, axis=0)

    def park(self, side: str) -> None:
        """Move the hand out of the way (beside and behind the robot's head camera)."""
        x = -0.3 if side == "left" else 0.3
        self.place(side, np.array([x, 0.0, 1.0]), np.array([0.0, 1.0, 0.0]))

    def move(
        self,
        side: str,
        direction: np.ndarray,
        distance_m: float,
        *,
        speed_mps: float,
        force_limit_N: float,
        watch: np.ndarray | None = None,
        stop: Callable[[], bool] | None = None,
        hold_s: float = 0.1,
        pre_s: float = 0.0,
        ramp_s: float = 0.2,
    ) -> ForceTrace:
        """Advance the hand ``distance_m`` along ``direction`` at ``speed_mps``, force-limited.

        The target stops advancing when the applied force along ``watch`` (default:
        ``direction``) reaches ``force_limit_N`` or ``stop()`` turns true; the hand is then held
        for ``hold_s`` while still recording. ``pre_s`` records the hand held still first (the
        pre-contact window a force analysis takes its bias from). The speed ramps up linearly
        over ``ramp_s`` (a step in velocity would jolt whatever the hand already touches).
        """
        d, ids = self.world.data, self._ids[side]
        u = np.asarray(direction, dtype=float)
        u = u / np.linalg.norm(u)
        w = u if watch is None else np.asarray(watch, dtype=float) / np.linalg.norm(watch)
        step_m = speed_mps * self.dt_s
        n_hold = round(hold_s / self.dt_s)
        n_pre = round(pre_s / self.dt_s)
        t, f, p, touch = [], [], [], []
        saturated, travel, held = False, 0.0, -1
        i = 0
        while True:
            if i < n_pre:
                pass
            elif held < 0:
                force_now = self.applied_force(side) @ w
                if force_now >= force_limit_N:
                    saturated = True
                    held = i
                elif travel >= distance_m - 1e-12 or (stop is not None and stop()):
                    held = i
                else:
                    ramp = min(1.0, (i - n_pre + 1) * self.dt_s / ramp_s) if ramp_s > 0 else 1.0
                    dx = min(step_m * ramp, distance_m - travel)
                    d.mocap_pos[ids["mocap"]] = d.mocap_pos[ids["mocap"]] + dx * u
                    travel += dx
            elif i - held >= n_hold:
                break
            self._mj.mj_step(self.world.model, d)
            t.append(float(d.time))
            f.append(self.applied_force(side))
            p.append(self.palm_position(side))
            touch.append(self.touching(side))
            i += 1
        self._mj.mj_forward(self.world.model, d)
        return ForceTrace(
            t_s=np.array(t),
            force_N=np.array(f),
            palm_m=np.array(p),
            touching=np.array(touch, dtype=np.int32),
            saturated=saturated,
            travel_m=travel,
        )

    # -- grasping ----------------------------------------------------------------------------
    def grasp(self, side: str, body: str) -> None:
        """Close the hand on ``body``: its predeclared weld, active at the current relative pose."""
        m, d, mj = self.world.model, self.world.data, self._mj
        eq = mj.mj_name2id(m, mj.mjtObj.mjOBJ_EQUALITY, f"grasp_{side}_{body}")
        if eq < 0:
            raise KeyError(f"no grasp weld for {side} hand and {body!r}")
        b1, b2 = self._ids[side]["palm"], self.world.body_id(body)
        r1 = d.xmat[b1].reshape(3, 3)
        rel_pos = r1.T @ (d.xpos[b2] - d.xpos[b1])
        q1_inv = np.zeros(4)
        mj.mju_negQuat(q1_inv, d.xquat[b1])
        rel_q = np.zeros(4)
        mj.mju_mulQuat(rel_q, q1_inv, d.xquat[b2])
        m.eq_data[eq, 3:6] = rel_pos
        m.eq_data[eq, 6:10] = rel_q
        d.eq_active[eq] = 1

    def release(self, side: str) -> None:
        """Open the hand: deactivate every grasp weld of this hand."""
        m, d, mj = self.world.model, self.world.data, self._mj
        for o in self.world.object_names():
            eq = mj.mj_name2id(m, mj.mjtObj.mjOBJ_EQUALITY, f"grasp_{side}_{o}")
            if eq >= 0:
                d.eq_active[eq] = 0
