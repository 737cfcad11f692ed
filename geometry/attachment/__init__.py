"""Free-standing or attached: can a primitive be pushed or lifted as a whole?

Table I's Push and Lift apply only to objects that can move as a whole (``free_standing``). A
single primitive does not say so; its contacts do. This module decides it from the labelled
points of the primitives (the output of :func:`afford.geometry.decompose.extract_primitives`):

1. **Samples.** The points of each primitive are thinned to one per ``sample_spacing_m`` cell.
   Flying pixels (one per cell), stray clusters far from the primitive's body and strips of
   another plane that lie within a plane's fit threshold are left out; cylinders and spheres
   add samples of their model surface, so the unseen bottom of a ball touches the floor.
2. **Structure.** A primitive whose largest dimension reaches ``structure_extent_m`` (floor,
   walls, a tunnel, a long pipe or rail, coaxial fragments of one cylinder counted together),
   a horizontal plane at floor height and a plane coplanar with a structural plane it touches
   are building structure: attached.
3. **Contacts.** Two primitives touch where their samples are closer than
   ``contact_gap_m + contact_sigmas * sigma(range)`` (the depth noise at each sample's range;
   the gap covers brackets, hinges and frames the sensor does not resolve). A contact where the
   upper primitive touches with its bottom an upward-facing plane is a *rest* (standing on a
   support); any other contact is rigid.
4. **Bodies.** Primitives joined by rigid contacts form one body (the faces of a box; a chair's
   seat, legs and back; a pipe with its posts); a thin post standing under a body, inside its
   shadow, is one of its legs even when the joint is hidden. Bodies are decided bottom-up:

   - a rigid contact with structure (touching a wall, hanging from a ceiling, a door flush in
     a carcass, via any member) makes the body attached;
   - a body larger than ``structure_extent_m`` is attached (too large to move as a whole);
   - a body resting on supports is free when it stands stably: its centre of mass (mean of
     its surface samples) must tilt by at least ``min_tip_deg`` before it passes the edge of
     the support polygon (hull of the contact samples). A body that cannot stand on its own (a
     post; a pipe on two posts as one body) is fixed where it touches attached supports: those
     members are attached and the rest is decided again (the pipe then lies stably on the
     fixed posts: free). An unstable body resting on a free body belongs to it: free;
   - members rigidly touching a fixed (attached, non-structure) primitive are fixed too;
   - a body touching nothing is held by something unseen: attached (``floating_attached``).

   A primitive made mostly of one-point cells (fitted to flying pixels) joins no body and takes
   the verdict of the primitive it touches most.

One module per step: `samples` (1), `structure` (2), `contacts` (3), `bodies` (4); `api` holds
:func:`attachment` and :func:`free_standing`, which check the input and run them in order,
`params` the tolerances (:class:`AttachmentParams`) and the result (:class:`Attachment`).

Notes
-----
Kaiser et al. (Humanoids 2015) validate Push and Lift on objects the robot can move; the paper
does not say how ``free_standing`` is perceived. These rules are ours and use geometry only:
a box pushed against a wall counts as attached, a chair whose legs were all missed floats and
counts as attached, a pipe of which only one support post was seen cannot lie on it and counts
as attached.
"""

from .api import attachment, free_standing
from .params import (
    UNKNOWN_RANGE_M,
    Attachment,
    AttachmentInputError,
    AttachmentParams,
    Primitive,
)

__all__ = [
    "UNKNOWN_RANGE_M",
    "Attachment",
    "AttachmentInputError",
    "AttachmentParams",
    "Primitive",
    "attachment",
    "free_standing",
]
