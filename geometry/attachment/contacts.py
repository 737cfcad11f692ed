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
    pair, starts, counts = np.unique(key, return_index=True, return_counts=True)
    a, b = np.divmod(pair, n)
    back = np.minimum(np.searchsorted(pair, b * n + a), len(pair) - 1)  # the (other, member)
    both = (a < b) & (pair[back] == b * n + a)  # increasing pairs, member < other
    both &= counts + counts[back] >= w.params.min_contact_points
    # each side's median height and tolerance of its contact samples, all pairs at once
    height = _segment_medians(w.height[i], starts, counts)
    tol_med = _segment_medians(w.tol[i], starts, counts)
    rests = height <= w.bottom[a] + tol_med  # at the bottom of the member...
    rest_ab = rests & (height[back] <= height)  # ...and over the other
    out = []
    for p in np.flatnonzero(both).tolist():
        q = int(back[p])
        si, sj = i[starts[p] : starts[p] + counts[p]], i[starts[q] : starts[q] + counts[q]]
        rest_ba = bool(rests[q] and height[p] <= height[q])
        out.append(_Contact(int(a[p]), int(b[p]), si, sj, bool(rest_ab[p]), rest_ba))
    return out


def _segment_medians(values, starts, counts):
    """``np.median`` of each run ``values[starts[k] : starts[k] + counts[k]]`` (finite
    values, ``starts`` increasing, runs covering ``values``), all runs in one sort: the middle
    value of an odd run, the mean of the middle two of an even one, as numpy takes them."""
    run = np.repeat(np.arange(len(starts)), counts)
    v = values[np.lexsort((values, run))]
    upper = v[starts + counts // 2]
    lower = v[starts + (counts - 1) // 2]
    return np.where(counts % 2 == 1, upper, (lower + upper) / 2)
