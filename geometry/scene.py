"""The one scene type every loader returns, whatever the input format."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from ._types import Mask, Points, Vec3


@dataclass(frozen=True, eq=False)
class Scene:
    """A world-frame point cloud with its up direction.

    Attributes
    ----------
    points : (N, 3) float64
        Every input point in file order, metres, world frame. Invalid points (NaN in the file, or
        zero depth) are kept so that per-point outputs line up with the input file; they are NaN.
    valid : (N,) bool
        True where the point is finite and usable.
    up : (3,) float64
        Unit up vector (opposite to gravity) in the same frame.
    up_source : str
        How ``up`` was obtained: ``"given"`` (``--up``), ``"manifest"``, ``"camera_poses"``,
        ``"estimated"`` (dominant horizontal support plane) or ``"default"``.
    colors : (N, 3) uint8 or None
        RGB per point where the input has colour.
    fields : dict of (N,) arrays
        Extra per-point fields of the input (for example a PCD ``label`` field). ``"view"``, if
        present, is the index into ``camera_origins`` of the frame each point was measured in
        (fused RGB-D frames and the generated scenes carry it); see :meth:`point_origins`.
    camera_origins : (F, 3) float64
        Sensor positions in the world frame (one per fused frame; the origin for a single cloud in
        a sensor frame). ``source["camera_origins_known"]`` is False when they are a placeholder
        (a world-frame cloud without sensor information); see :meth:`viewpoints`.
    source : dict
        What was read: ``path``, ``format``, ``n_points``, and loader details (encoding, frames).
    """

    points: Points
    valid: Mask
    up: Vec3
    up_source: str
    colors: npt.NDArray[np.uint8] | None = None
    fields: dict[str, np.ndarray] = field(default_factory=dict)
    camera_origins: Points = field(default_factory=lambda: np.zeros((1, 3)))
    source: dict[str, object] = field(default_factory=dict)

    @property
    def n_points(self) -> int:
        """Number of input points, invalid ones included."""
        return int(self.points.shape[0])

    @property
    def n_valid(self) -> int:
        """Number of usable points."""
        return int(self.valid.sum())

    @property
    def camera_origins_known(self) -> bool:
        """Whether ``camera_origins`` are real sensor positions (False: a placeholder)."""
        return bool(self.source.get("camera_origins_known", True))

    def viewpoints(self) -> Points:
        """Positions to orient normals towards: the sensors when known, else one virtual
        observer 1.5 m above the median valid point (inside a room, on the free side of its
        floor, walls and table tops)."""
        if self.camera_origins_known:
            return np.asarray(self.camera_origins, dtype=np.float64).reshape(-1, 3)
        centre = np.median(self.points[self.valid], axis=0)
        return (centre + 1.5 * np.asarray(self.up, dtype=np.float64)).reshape(1, 3)

    def point_origins(self) -> Points | None:
        """The sensor position each point was measured from, (N, 3), or None when unknown.

        Known when the sensor positions are and ``fields["view"]`` names each point's frame;
        NaN rows for points whose view index is out of range (negative: none recorded).
        """
        view = self.fields.get("view")
        if not self.camera_origins_known or view is None or len(view) != self.n_points:
            return None
        cams = np.asarray(self.camera_origins, dtype=np.float64).reshape(-1, 3)
        view = np.asarray(view)
        if not np.issubdtype(view.dtype, np.integer):
            return None
        ok = (view >= 0) & (view < len(cams))
        # one gather from the sensors and a NaN row (a masked assignment is ~10x slower)
        table = np.vstack([cams, np.full((1, 3), np.nan)])
        return table[np.where(ok, view, len(cams))]

    def valid_points(self) -> tuple[Points, npt.NDArray[np.intp]]:
        """The usable points and their indices into ``points``."""
        idx = np.flatnonzero(self.valid)
        return self.points[idx], idx
