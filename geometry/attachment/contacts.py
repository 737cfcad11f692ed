"""Step 3, contacts: pairs of primitives whose samples are closer than the contact tolerance,
and whether each side rests on the other (its bottom on an upward-facing plane)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..neighbours import touching_others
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

    Every sample and each other primitive with a sample within the first's tolerance, in one
    pass over a grid of the largest tolerance (:func:`afford.geometry.neighbours.
    touching_others`, compiled); a pair touches where samples of both sides lie within their
    own tolerance of the other. The same contacts as the nearest distances of each pair's
    samples inside the other's grown box, queried pair by pair (KD-trees or a numpy grid)
    before session 7, which cost 0.15-0.4 s on a cluttered frame."""
    s, own, tol = w.samples, w.own, w.tol
    n = len(own)
    if sum(1 for k in range(n) if len(own[k])) < 2:
        return []
    reach = float(tol.max())
    owner = np.repeat(np.arange(n), [len(o) for o in own])  # samples are sorted by owner
    i, other = touching_others(s, owner, tol, reach)
    if len(i) == 0:  # no sample within its tolerance of another primitive's
        return []
    key = owner[i] * n + other  # (member, other) pair of each sample within tolerance
    order = np.lexsort((i, key))
    i, key = i[order], key[order]
    pair, starts = np.unique(key, return_index=True)
    ends = [*starts[1:].tolist(), len(key)]
    bounds = dict(zip(pair.tolist(), zip(starts.tolist(), ends, strict=True), strict=True))
    out = []
    for p in pair.tolist():  # increasing: (member, other) pairs in order, member < other here
        a, b = divmod(p, n)
        back = bounds.get(b * n + a)
        if a > b or back is None:
            continue
        ci, cj = i[slice(*bounds[p])], i[slice(*back)]
        if len(ci) + len(cj) >= w.params.min_contact_points:
            out.append(
                _Contact(
                    a, b, ci, cj, _rests(w, ci, cj, w.bottom[a]), _rests(w, cj, ci, w.bottom[b])
                )
            )
    return out


def _rests(w: _World, si, sj, bottom_i) -> bool:
    """Whether a contact is at the bottom of the first primitive and over the second."""
    hi, hj = np.median(w.height[si]), np.median(w.height[sj])
    return bool(hi <= bottom_i + float(np.median(w.tol[si])) and hj <= hi)
