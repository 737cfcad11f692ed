"""The built-in scene layouts: parts made of primitives, and camera rigs around them.

World frame: z up, metres, floor at z = 0. Every layout is fixed (it does not depend on the seed);
the seed only drives the sensor noise.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from ._sensor import look_at
from ._shapes import Piece, Rect, make_ball, make_rect, make_tube

X = np.array([1.0, 0.0, 0.0])
Y = np.array([0.0, 1.0, 0.0])
Z = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class PartSpec:
    """One ground-truth part: a name, its primitive type and the pieces that make it up.

    A plane part may hold several coplanar rectangles (a floor around a staircase, the stepped
    side of a stair); a cylinder or sphere part holds exactly one piece. ``thin`` marks parts
    too small to reach 200 points at 1 cm voxels (chair legs, handles, rails and their posts).
    """

    name: str
    kind: str  # "plane" | "cylinder" | "sphere"
    pieces: tuple[Piece, ...]
    thin: bool = False


@dataclass(frozen=True)
class SceneSpec:
    """A layout: parts and a camera rig ``cameras(n_views) -> list of 4x4 T_world_camera``."""

    name: str
    description: str
    parts: tuple[PartSpec, ...]
    cameras: Callable[[int], list[npt.NDArray[np.float64]]]
    floor_z_m: float = 0.0


def _plane(name: str, *rects: Rect) -> PartSpec:
    return PartSpec(name, "plane", tuple(rects))


def _xy_rect(x0: float, x1: float, y0: float, y1: float, z: float) -> Rect:
    """Horizontal rectangle facing up."""
    return make_rect([(x0 + x1) / 2, (y0 + y1) / 2, z], Z, X, x1 - x0, y1 - y0)


def _rig(
    target: npt.ArrayLike,
    n: int,
    *,
    azimuth_deg: tuple[float, float],
    distance_m: tuple[float, float],
    height_m: tuple[float, float],
) -> list[npt.NDArray[np.float64]]:
    """``n`` cameras on an arc around ``target``, looking at it, slightly downward.

    Azimuths (of the camera seen from the target, degrees from +x) are spread evenly over the
    range; distances and heights are spread with golden-ratio steps so neighbours differ.
    """
    tgt = np.asarray(target, dtype=np.float64)
    poses = []
    for i in range(n):
        f = 0.5 if n == 1 else i / (n - 1)
        az = np.radians(azimuth_deg[0] + f * (azimuth_deg[1] - azimuth_deg[0]))
        fd = (0.5 + i * 0.381966) % 1.0
        fh = (0.25 + i * 0.618034) % 1.0
        d = distance_m[0] + fd * (distance_m[1] - distance_m[0])
        h = height_m[0] + fh * (height_m[1] - height_m[0])
        eye = np.array([tgt[0] + d * np.cos(az), tgt[1] + d * np.sin(az), h])
        poses.append(look_at(eye, tgt))
    return poses


# --------------------------------------------------------------------------------------------
# obstacle: the paper's Sec. III arrangement


def _obstacle() -> SceneSpec:
    parts: list[PartSpec] = [
        _plane("floor", _xy_rect(-2.0, 2.0, -2.0, 2.0, 0.0)),
        _plane("wall", make_rect([0.0, 2.0, 1.25], -Y, X, 4.0, 2.5)),
    ]
    # chair: seat 44 x 44 cm at 45 cm, backrest 42 x 40 cm, legs r = 1.5 cm; yawed 20°
    yaw = np.radians(20.0)
    ex = np.array([np.cos(yaw), np.sin(yaw), 0.0])
    ey = np.array([-np.sin(yaw), np.cos(yaw), 0.0])
    c = np.array([-0.9, 0.7, 0.0])
    seat_z = 0.45
    parts.append(_plane("chair_seat", make_rect(c + seat_z * Z, Z, ex, 0.44, 0.44)))
    parts.append(_plane("chair_back", make_rect(c + 0.21 * ey + 0.70 * Z, -ey, ex, 0.42, 0.40)))
    for k, (sx, sy) in enumerate([(-1, -1), (1, -1), (1, 1), (-1, 1)]):
        foot = c + 0.19 * sx * ex + 0.19 * sy * ey
        parts.append(
            PartSpec(
                f"chair_leg_{k}", "cylinder", (make_tube(foot, foot + seat_z * Z, 0.015),), True
            )
        )
    # box 0.5 (x) x 0.4 (y) x 0.4 (z) m; its bottom and back (towards the wall) are never seen
    bx, by, sx, sy, sz = 0.7, 0.8, 0.5, 0.4, 0.4
    parts += [
        _plane("box_top", _xy_rect(bx - sx / 2, bx + sx / 2, by - sy / 2, by + sy / 2, sz)),
        _plane("box_front", make_rect([bx, by - sy / 2, sz / 2], -Y, X, sx, sz)),
        _plane("box_left", make_rect([bx - sx / 2, by, sz / 2], -X, Y, sy, sz)),
        _plane("box_right", make_rect([bx + sx / 2, by, sz / 2], X, Y, sy, sz)),
    ]
    # horizontal pipe r = 4.5 cm, 1.5 m long, axis at 1 m, on two posts r = 2 cm
    pipe_r, pipe_y, pipe_z = 0.045, 1.5, 1.0
    parts.append(
        PartSpec(
            "pipe",
            "cylinder",
            (make_tube([-0.75, pipe_y, pipe_z], [0.75, pipe_y, pipe_z], pipe_r),),
        )
    )
    for k, x in enumerate((-0.6, 0.6)):
        post = make_tube([x, pipe_y, 0.0], [x, pipe_y, pipe_z - pipe_r], 0.02)
        parts.append(PartSpec(f"pipe_support_{k}", "cylinder", (post,), True))
    # ball r = 11 cm on the floor
    parts.append(PartSpec("ball", "sphere", (make_ball([0.1, 0.25, 0.11], 0.11),)))

    def cameras(n: int) -> list[npt.NDArray[np.float64]]:
        return _rig(
            [0.0, 0.8, 0.4], n, azimuth_deg=(-145.0, -35.0), distance_m=(2.0, 3.0),
            height_m=(1.0, 1.6),
        )  # fmt: skip

    return SceneSpec(
        "obstacle",
        "floor, wall, chair (seat, back, 4 legs), box, pipe on two posts, ball (paper Sec. III)",
        tuple(parts),
        cameras,
    )


# --------------------------------------------------------------------------------------------
# tunnel: concave half-cylinder seen from inside, pipes along the wall, handrail on posts


def _tunnel() -> SceneSpec:
    r, y0, y1 = 1.8, -1.0, 6.0
    above_floor = ((Z, 0.0),)
    parts: list[PartSpec] = [
        _plane("floor", _xy_rect(-r, r, y0, y1, 0.0)),
        PartSpec("tunnel_wall", "cylinder", (make_tube([0, y0, 0], [0, y1, 0], r, above_floor),)),
    ]
    for k, (pr, elev_deg) in enumerate(((0.08, 35.0), (0.05, 55.0))):
        rho = r - pr - 0.04  # 4 cm clearance from the wall
        e = np.radians(elev_deg)
        p = np.array([-rho * np.cos(e), 0.0, rho * np.sin(e)])
        tube = make_tube(p + y0 * Y, p + y1 * Y, pr)
        parts.append(PartSpec(f"pipe_{k}", "cylinder", (tube,)))
    rail_x, rail_z = 1.25, 1.0
    rail = make_tube([rail_x, -0.5, rail_z], [rail_x, 5.5, rail_z], 0.02)
    parts.append(PartSpec("handrail", "cylinder", (rail,), True))
    for k, y in enumerate((0.3, 1.5, 2.7)):
        post = make_tube([rail_x, y, 0.0], [rail_x, y, rail_z - 0.02], 0.02)
        parts.append(PartSpec(f"handrail_post_{k}", "cylinder", (post,), True))

    def cameras(n: int) -> list[npt.NDArray[np.float64]]:
        poses = []
        for i in range(n):
            f = 0.5 if n == 1 else i / (n - 1)
            eye = [-0.6 + 1.2 * f, -0.6 + 0.6 * ((i * 0.618034) % 1.0),
                   1.0 + 0.6 * ((0.25 + i * 0.618034) % 1.0)]  # fmt: skip
            target = [1.1 - 2.2 * f, eye[1] + 2.5, 0.7]
            poses.append(look_at(eye, target))
        return poses

    return SceneSpec(
        "tunnel",
        "half-cylinder tunnel (r = 1.8 m) seen from inside, flat floor, two wall pipes, "
        "handrail on posts",
        tuple(parts),
        cameras,
    )


# --------------------------------------------------------------------------------------------
# staircase: 5 steps (treads, risers), open stepped side, side wall, wall-mounted handrail


def _staircase() -> SceneSpec:
    n_steps, rise, going, width, landing = 5, 0.17, 0.28, 1.0, 0.8
    x0, x1 = -width / 2, width / 2
    depth = (n_steps - 1) * going + landing  # y of the back of the top landing
    parts: list[PartSpec] = [
        _plane("floor", _xy_rect(-2.0, x1, -2.5, 0.0, 0.0), _xy_rect(-2.0, x0, 0.0, 2.5, 0.0)),
        _plane("wall", make_rect([x1, 0.25, 1.1], -X, Y, 4.5, 2.2)),
    ]
    for i in range(n_steps):
        ya, za = i * going, (i + 1) * rise
        yb = ya + (landing if i == n_steps - 1 else going)
        parts.append(_plane(f"riser_{i}", make_rect([0.0, ya, za - rise / 2], -Y, X, width, rise)))
        parts.append(_plane(f"tread_{i}", _xy_rect(x0, x1, ya, yb, za)))
    side = [
        make_rect([x0, (i * going + depth) / 2, (i + 0.5) * rise], -X, Y, depth - i * going, rise)
        for i in range(n_steps)
    ]
    parts.append(_plane("stair_side", *side))
    # handrail 6 cm off the wall, 85 cm above the nosing line z = rise + (rise/going)·y
    slope = rise / going
    ya, yb = -0.1, (n_steps - 1) * going + 0.1
    rail = make_tube(
        [x1 - 0.06, ya, rise + slope * ya + 0.85], [x1 - 0.06, yb, rise + slope * yb + 0.85], 0.02
    )
    parts.append(PartSpec("handrail", "cylinder", (rail,), True))

    def cameras(n: int) -> list[npt.NDArray[np.float64]]:
        return _rig(
            [0.0, 0.8, 0.5], n, azimuth_deg=(-145.0, -85.0), distance_m=(2.0, 3.0),
            height_m=(1.0, 1.6),
        )  # fmt: skip

    return SceneSpec(
        "staircase",
        "5 steps (treads, risers), open stepped side, side wall, handrail, floor",
        tuple(parts),
        cameras,
    )


# --------------------------------------------------------------------------------------------
# kitchen: sideboard against a wall, two doors with handles, a mug and a ball on the counter


def _kitchen() -> SceneSpec:
    wall_y, front_y, half_w, top_z = 0.6, 0.12, 0.8, 0.9
    door_y = front_y - 0.02  # doors stand 2 cm proud of the carcass front
    side_y, side_d = (front_y + wall_y) / 2, wall_y - front_y
    parts: list[PartSpec] = [
        _plane("floor", _xy_rect(-2.0, 2.0, -2.5, wall_y, 0.0)),
        _plane("wall", make_rect([0.0, wall_y, 1.2], -Y, X, 4.0, 2.4)),
        _plane("counter_top", _xy_rect(-half_w - .02, half_w + .02, door_y - .02, wall_y, top_z)),
        _plane("sideboard_front", make_rect([0.0, front_y, top_z / 2], -Y, X, 2 * half_w, top_z)),
        _plane("sideboard_left", make_rect([-half_w, side_y, top_z / 2], -X, Y, side_d, top_z)),
        _plane("sideboard_right", make_rect([half_w, side_y, top_z / 2], X, Y, side_d, top_z)),
    ]  # fmt: skip
    door_w, door_z0, door_z1 = 0.74, 0.12, 0.86
    for k, xc in enumerate((-0.4, 0.4)):
        zc = (door_z0 + door_z1) / 2
        door = make_rect([xc, door_y, zc], -Y, X, door_w, door_z1 - door_z0)
        parts.append(_plane(f"door_{k}", door))
    for k, xc in enumerate((-0.4, 0.4)):
        hy, hz = door_y - 0.03, 0.78
        tube = make_tube([xc - 0.08, hy, hz], [xc + 0.08, hy, hz], 0.01)
        parts.append(PartSpec(f"handle_{k}", "cylinder", (tube,), True))
    parts.append(
        PartSpec(
            "mug", "cylinder", (make_tube([0.35, 0.35, top_z], [0.35, 0.35, top_z + 0.1], 0.04),)
        )
    )
    parts.append(PartSpec("ball", "sphere", (make_ball([-0.3, 0.35, top_z + 0.07], 0.07),)))

    def cameras(n: int) -> list[npt.NDArray[np.float64]]:
        return _rig(
            [0.0, 0.3, 0.75], n, azimuth_deg=(-140.0, -40.0), distance_m=(1.4, 2.0),
            height_m=(1.2, 1.6),
        )  # fmt: skip

    return SceneSpec(
        "kitchen",
        "sideboard (counter top, carcass, two doors, handles) against a wall, mug and ball on top",
        tuple(parts),
        cameras,
    )


BUILDERS: dict[str, Callable[[], SceneSpec]] = {
    "obstacle": _obstacle,
    "tunnel": _tunnel,
    "staircase": _staircase,
    "kitchen": _kitchen,
}
