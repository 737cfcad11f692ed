"""Force frames: a wrist sensor's readings into the world frame, and the sign convention.

Validation wants the force the hand applies to the object, in the scene's world frame. A wrist
F/T sensor reports in its own frame (``frame="sensor"`` with the sensor's orientation in the
world, quaternion x, y, z, w as scipy and pinocchio store it), and many report the *reaction*
(the force on the sensor, ``sign="reaction"``; MuJoCo's force sensor does, see
``shared/notes/robot-and-sim.md`` §3). One orientation holds for the whole series (a wrist that
turns during the push needs per-sample rotation, which we do not take yet).
"""

from __future__ import annotations

from dataclasses import replace
from typing import Literal

import numpy as np
import numpy.typing as npt

from ._errors import ValidationInputError
from .series import ForceSeries

__all__ = ["R_from_quat_xyzw", "parse_vector", "to_world"]


def R_from_quat_xyzw(q_xyzw: npt.ArrayLike, *, name: str = "orientation") -> np.ndarray:
    """Rotation matrix of a quaternion (x, y, z, w); normalised, zero or non-finite rejected."""
    q = np.asarray(q_xyzw, dtype=np.float64).reshape(-1)
    if q.shape != (4,) or not np.isfinite(q).all():
        raise ValidationInputError(f"{name}: expected 4 finite numbers QX,QY,QZ,QW, got {q}")
    n = float(np.linalg.norm(q))
    if n < 1e-9:
        raise ValidationInputError(f"{name}: zero quaternion")
    x, y, z, w = q / n
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def parse_vector(text: str, n: int, *, name: str) -> tuple[float, ...]:
    """``"1,0,0"`` -> ``(1.0, 0.0, 0.0)``; ``n`` finite numbers, else ValidationInputError."""
    parts = [p.strip() for p in str(text).split(",")]
    try:
        vals = tuple(float(p) for p in parts)
    except ValueError:
        raise ValidationInputError(
            f"{name}: expected {n} comma-separated numbers, got {text!r}"
        ) from None
    if len(vals) != n or not all(np.isfinite(vals)):
        raise ValidationInputError(f"{name}: expected {n} finite numbers, got {text!r}")
    return vals


def to_world(
    series: ForceSeries,
    *,
    frame: Literal["world", "sensor"] = "world",
    q_world_sensor_xyzw: npt.ArrayLike | None = None,
    sign: Literal["action", "reaction"] = "action",
) -> ForceSeries:
    """The series as forces the hand applies to the object, in the world frame.

    Parameters
    ----------
    frame : "world" or "sensor"
        Frame of the readings. ``"sensor"`` needs ``q_world_sensor_xyzw``
        (``f_world = R_world_sensor @ f_sensor``).
    sign : "action" or "reaction"
        ``"reaction"``: the sensor reports the force on itself; readings are negated.
    """
    if frame not in ("world", "sensor"):
        raise ValidationInputError(f"frame: expected 'world' or 'sensor', got {frame!r}")
    if sign not in ("action", "reaction"):
        raise ValidationInputError(f"sign: expected 'action' or 'reaction', got {sign!r}")
    if frame == "sensor" and q_world_sensor_xyzw is None:
        raise ValidationInputError("frame 'sensor' needs the sensor's orientation QX,QY,QZ,QW")
    if frame == "world" and q_world_sensor_xyzw is not None:
        raise ValidationInputError("an orientation is given but the frame is 'world'")
    f, tq = series.force_n, series.torque_nm
    if q_world_sensor_xyzw is not None:  # the frame is "sensor" (checked above)
        R_world_sensor = R_from_quat_xyzw(q_world_sensor_xyzw)
        f = f @ R_world_sensor.T
        tq = tq @ R_world_sensor.T if tq is not None else None
    if sign == "reaction":
        f = -f
        tq = -tq if tq is not None else None
    if f is series.force_n:
        return series
    return replace(series, force_n=np.ascontiguousarray(f), torque_nm=tq)
