"""Tolerances (:class:`AttachmentParams`), result (:class:`Attachment`) and errors of the
attachment decision."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from afford.errors import AffordError

from ..noise import NOISE_MODELS
from ..primitives import Cylinder, Plane, Sphere

Primitive = Plane | Cylinder | Sphere


#: Range (m) assumed for the noise of a primitive whose camera distance is unknown (NaN).
UNKNOWN_RANGE_M = 1.5


_UNDECIDED, _ATTACHED, _FREE = 0, 1, 2


class AttachmentInputError(AffordError):
    """Bad input to :func:`attachment` (names the argument and what is wrong with it)."""


@dataclass(frozen=True)
class AttachmentParams:
    """Tolerances of the attachment decision (metres; degrees where named ``_deg``).

    Attributes
    ----------
    contact_gap_m : float, >= 0
        Gap bridged by a contact besides the sensor noise, m: mounting brackets, hinges and
        frames are not seen (a handle 2 cm before its door, a rail 4 cm from its wall, a chair
        back 5 cm above its seat).
    contact_sigmas : float, >= 0
        Contact tolerance in standard deviations of the depth noise at each sample's range.
    sensor : str
        Noise model, a key of ``afford.geometry.noise.NOISE_MODELS``.
    sample_spacing_m : float, > 0
        The points of each primitive are thinned to one per cell of this size, m.
    structure_extent_m : float, > 0
        A primitive or body whose largest dimension reaches this is structure, m (longer than
        the robot is tall: it cannot move it as a whole).
    support_tilt_deg : float
        A plane whose normal is within this angle of up can carry what rests on it.
    coplanar_deg : float
        A plane touching a structural plane, parallel to it within this angle and lying in it
        (within twice the contact tolerance) is part of that structure.
    chain_angle_deg, chain_gap_m, strip_width_m : float
        Cylinders with axes parallel within ``chain_angle_deg``, on one line, of similar radius
        and with gaps below ``chain_gap_m`` (m) along it are fragments of one cylinder: their
        joint length is compared with ``structure_extent_m``. Plane strips (no wider than
        ``strip_width_m``, three times as long) on a cylinder's line count too.
    min_tip_deg : float
        Smallest tipping angle of a body that stands stably, degrees.
    leg_width_m : float
        A body no wider than this (m), standing on the level of another body, inside its shadow
        and below its top, is one of its legs.
    end_overhang_m : float
        A cylinder resting on two or more supports that overhangs neither outer one by more
        than this (m) ends on them: mounted between them (a rail on posts), attached.
    min_contact_points : int, >= 1
        Samples (both sides together) needed for a contact.
    min_cell_points : int, >= 1
        Cells holding fewer points of a primitive give no sample (flying pixels between a depth
        edge and the background lie about one per cell); ignored for a primitive that would
        keep fewer than ``2 * min_part_samples`` samples.
    sparse_fraction : float, > 0
        A primitive with at least this fraction of one-point cells is fitted to flying pixels
        (above 1: none is).
    normal_neighbours : int, >= 3
        Neighbours of the local-surface test (see ``surface_angle_deg``).
    surface_angle_deg : float
        A plane sample is left out where most of its ``normal_neighbours`` nearest samples
        belong to another plane that it lies on, and the local surface (their PCA) is within
        this angle of that plane and not of its own (a strip of a wall within the fit
        threshold of a horizontal plane).
    part_link_m, min_part_samples, min_part_fraction :
        The samples of a primitive are split into Euclidean clusters (links up to
        ``part_link_m``, m); clusters smaller than ``min_part_samples`` or than
        ``min_part_fraction`` of the largest are stray points and are left out.
    floating_attached : bool
        Whether a body touching nothing counts as attached (held by something unseen).
    """

    contact_gap_m: float = 0.06
    contact_sigmas: float = 3.0
    sensor: str = "kinect"
    sample_spacing_m: float = 0.02
    structure_extent_m: float = 1.8
    support_tilt_deg: float = 30.0
    coplanar_deg: float = 10.0
    chain_angle_deg: float = 10.0
    chain_gap_m: float = 1.0
    strip_width_m: float = 0.2
    min_tip_deg: float = 5.0
    leg_width_m: float = 0.1
    end_overhang_m: float = 0.08
    min_contact_points: int = 3
    min_cell_points: int = 2
    sparse_fraction: float = 0.7
    normal_neighbours: int = 12
    surface_angle_deg: float = 30.0
    part_link_m: float = 0.06
    min_part_samples: int = 10
    min_part_fraction: float = 0.2
    floating_attached: bool = True

    def __post_init__(self) -> None:
        checks = {
            "contact_gap_m": self.contact_gap_m >= 0,
            "contact_sigmas": self.contact_sigmas >= 0,
            "chain_gap_m": self.chain_gap_m >= 0,
            "sample_spacing_m": self.sample_spacing_m > 0,
            "structure_extent_m": self.structure_extent_m > 0,
            "part_link_m": self.part_link_m > 0,
            "sparse_fraction": self.sparse_fraction > 0,
            "min_contact_points": self.min_contact_points >= 1,
            "min_cell_points": self.min_cell_points >= 1,
            "normal_neighbours": self.normal_neighbours >= 3,
        }
        for name, ok in checks.items():
            if not ok:
                raise AttachmentInputError(f"params.{name}: out of range ({getattr(self, name)})")
        if self.sensor not in NOISE_MODELS:
            raise AttachmentInputError(
                f"params.sensor: unknown sensor {self.sensor!r}; known: {', '.join(NOISE_MODELS)}"
            )


@dataclass(frozen=True, eq=False)
class Attachment:
    """Result of :func:`attachment`, one entry per primitive in input order.

    Attributes
    ----------
    free : (P,) bool
        True where the primitive can be moved as a whole (``free_standing``).
    body : (P,) int
        Body (primitives decided together) of each primitive.
    reason : tuple of str
        Why, in words, naming primitives by id (``"structure: largest dimension 3.81 m"``,
        ``"stands on #0 (tips at 36 deg)"``).
    contacts : (K, 2) int
        Touching pairs of primitive positions (i < j).
    """

    free: npt.NDArray[np.bool_]
    body: npt.NDArray[np.intp]
    reason: tuple[str, ...]
    contacts: npt.NDArray[np.intp]
