"""Step 3, contacts: pairs of primitives whose samples are closer than the contact tolerance,
and whether each side rests on the other (its bottom on an upward-facing plane)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..neighbours import nearest_distance, tree_pays
from ..voxel import column_max, column_min
from .samples import _World


@dataclass(eq=False)
class _Contact:
    i: int
    j: int
    si: np.ndarray  # samples of i within tolerance of j
    sj: np.ndarray  # samples of j within tolerance of i
    rest_ij: bool  # i stands on j (by position)
    rest_ji: bool

    def sides(self):
        """``(member, other, member's contact samples, other's, member rests on other)``, both
        ways round."""
        return (
            (self.i, self.j, self.si, self.sj, self.rest_ij),
            (self.j, self.i, self.sj, self.si, self.rest_ji),
        )


def _contacts(w: _World) -> list[_Contact]:
    """Touching pairs: samples of each side within their tolerance of the other's samples.

    Only the samples of each side inside the other's box (grown by the largest tolerance) can
    touch it, so each pair is decided on those alone (nearest distances, `afford.geometry.
    neighbours`: KD-trees when the scene has many samples, else a hashed grid). The
    samples of a large primitive are sorted along x once; a box then takes a run of them."""
    s, own, tol = w.samples, w.own, w.tol
    present = [k for k in range(len(own)) if len(own[k])]
    if len(present) < 2:
        return []
    reach = float(tol.max())
    big = tree_pays(len(s))  # KD-trees for every pair (scipy imported once), else the grid
    part = [s[own[k][0] : own[k][-1] + 1] for k in present]  # own[k]: a run of samples
    lo = np.array([column_min(q) for q in part]) - reach
    hi = np.array([column_max(q) for q in part]) + reach
    near = np.all((lo[:, None] <= hi[None]) & (lo[None] <= hi[:, None]), axis=2)
    by_x = {}

    def inside(k: int, b: int) -> np.ndarray:
        """Samples of primitive ``k`` (increasing) inside the box of ``present[b]``."""
        idx = own[k]
        if len(idx) > 4096:  # a run sorted along x picks the box's slab without a full pass
            if k not in by_x:
                order = np.argsort(s[idx, 0], kind="stable")
                by_x[k] = (idx[order], s[idx[order], 0])
            idx, x = by_x[k]
            idx = idx[np.searchsorted(x, lo[b, 0]) : np.searchsorted(x, hi[b, 0], side="right")]
        q = s[idx]
        box = (q[:, 0] >= lo[b, 0]) & (q[:, 0] <= hi[b, 0])
        for c in (1, 2):
            box &= (q[:, c] >= lo[b, c]) & (q[:, c] <= hi[b, c])
        return np.sort(idx[box])

    out = []
    for a, b in zip(*np.nonzero(np.triu(near, 1)), strict=True):
        i, j = present[a], present[b]
        si, sj = inside(i, b), inside(j, a)
        if len(si) == 0 or len(sj) == 0:
            continue
        # a sample of j within `reach` of one of `si` lies in i's grown box: among `sj`
        pi, pj = s[si], s[sj]
        ci = si[nearest_distance(pi, pj, reach, tree=big) <= tol[si]]
        cj = sj[nearest_distance(pj, pi, reach, tree=big) <= tol[sj]]
        if len(ci) and len(cj) and len(ci) + len(cj) >= w.params.min_contact_points:
            out.append(
                _Contact(
                    i, j, ci, cj, _rests(w, ci, cj, w.bottom[i]), _rests(w, cj, ci, w.bottom[j])
                )
            )
    return out


def _rests(w: _World, si, sj, bottom_i) -> bool:
    """Whether a contact is at the bottom of the first primitive and over the second."""
    hi, hj = np.median(w.height[si]), np.median(w.height[sj])
    return bool(hi <= bottom_i + float(np.median(w.tol[si])) and hj <= hi)
