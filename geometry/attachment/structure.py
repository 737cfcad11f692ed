"""Step 2, structure: primitives of the building (floor, walls, a tunnel, a long rail), which
are attached whatever they touch."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..components import connected_components
from ..primitives import Plane, Sphere
from .params import AttachmentParams

if TYPE_CHECKING:
    from .contacts import _Contact
    from .samples import _World


def _largest_dimension(prims, params: AttachmentParams):
    """Largest dimension of each primitive, m. Cylinders count with their coaxial fragments
    (cylinders, and narrow plane strips on a cylinder's line, with gaps below ``chain_gap_m``):
    a rail seen in pieces between occluders is as long as all of them."""
    out = np.zeros(len(prims))
    lines = []  # (position, axis, centre, half-width, length, is_cylinder)
    for k, p in enumerate(prims):
        if isinstance(p, Plane):
            out[k] = max(p.extent)
            major, minor = p.extent
            if minor <= params.strip_width_m and major >= 3 * minor:
                lines.append(
                    (k, np.asarray(p.axes[0]), np.asarray(p.centroid), minor / 2, major, 0)
                )
        elif isinstance(p, Sphere):
            out[k] = 2 * p.radius
        else:
            out[k] = max(2 * p.radius, p.length)
            lines.append((k, np.asarray(p.axis), np.asarray(p.center), p.radius, p.length, 1))
    cos_a = np.cos(np.deg2rad(params.chain_angle_deg))
    rows, cols = [], []
    for n, (a, ax, ca, ra, la, cyl_a) in enumerate(lines):
        for b, bx, cb, rb, lb, cyl_b in lines[n + 1 :]:
            if not (cyl_a or cyl_b) or abs(float(ax @ bx)) < cos_a:
                continue
            if cyl_a and cyl_b and abs(ra - rb) > max(0.5 * min(ra, rb), 0.01):
                continue
            d = cb - ca
            off = float(np.linalg.norm(d - (d @ ax) * ax))
            gap = abs(float(d @ ax)) - 0.5 * (la + lb)
            if off <= max(ra, rb) + params.contact_gap_m and gap <= params.chain_gap_m:
                rows.append(a)
                cols.append(b)
    if not rows:
        return out
    comp = connected_components(len(prims), rows, cols)
    by_pos = {line[0]: line for line in lines}
    for c in np.unique(comp[rows]):
        members = [k for k in by_pos if comp[k] == c]
        ax = next(by_pos[k][1] for k in members if by_pos[k][5])
        ends = [float(by_pos[k][2] @ ax) + s * by_pos[k][4] / 2 for k in members for s in (-1, 1)]
        out[members] = np.maximum(out[members], max(ends) - min(ends))
    return out


def _coplanar(w: _World, a: int, b: int, c: _Contact) -> bool:
    """Whether plane ``a`` lies in plane ``b`` (parallel, within twice the contact tolerance)."""
    pa, pb = w.prims[a], w.prims[b]
    if not (isinstance(pa, Plane) and isinstance(pb, Plane)):
        return False
    if abs(float(np.dot(pa.normal, pb.normal))) < np.cos(np.deg2rad(w.params.coplanar_deg)):
        return False
    tol = float(np.median(w.tol[np.concatenate([c.si, c.sj])]))
    return abs(float(np.dot(pb.normal, pa.centroid)) + pb.offset) <= 2 * tol


def _structure(w: _World, contacts: list[_Contact], floor_h: float):
    """Which primitives are structure, and why: ``(mask (P,), {position: reason})``.

    Structure is a primitive whose largest dimension reaches ``structure_extent_m``, an
    upward-facing plane at floor height, and a plane lying in a structural plane it touches.
    """
    params = w.params
    structure = np.zeros(len(w.prims), bool)
    reason: dict[int, str] = {}
    for k in range(len(w.prims)):
        if w.length[k] >= params.structure_extent_m:
            structure[k] = True
            reason[k] = f"structure: largest dimension {w.length[k]:.2f} m"
        elif w.support[k] and len(w.own[k]):
            h = float(np.median(w.height[w.own[k]]))
            if abs(h - floor_h) <= float(np.median(w.tol[w.own[k]])):
                structure[k] = True
                reason[k] = f"structure: plane at floor height ({floor_h:.2f} m)"
    for c in contacts:  # a plane lying in a structural plane it touches is part of it
        for a, b, _, _, _ in c.sides():
            if not structure[a] and structure[b] and _coplanar(w, a, b, c):
                structure[a] = True
                reason[a] = f"structure: coplanar with #{w.prims[b].id}"
    return structure, reason
