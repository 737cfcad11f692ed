"""Step 4, bodies: primitives joined by rigid contacts decided together, bottom-up (structure
contact, size, stable standing on supports, legs hidden under a seat)."""

from __future__ import annotations

import numpy as np

from ..components import connected_components
from ..hull2d import hull_equations
from ..primitives import Cylinder
from .contacts import _Contact
from .params import _ATTACHED, _FREE, _UNDECIDED, Attachment
from .samples import _World
from .structure import _structure


class _Decision:
    """The bottom-up decision over bodies (step 4 of the package docstring); ``run()`` once."""

    def __init__(self, w: _World, floor_h: float, contacts: list[_Contact]) -> None:
        n = len(w.prims)
        self.w = w
        self.state = np.zeros(n, dtype=np.int8)
        self.reason = [""] * n
        self.body = np.full(n, -1, dtype=np.intp)
        self.n_body = 0
        self.all_contacts = contacts
        # primitives fitted to flying pixels join nothing (a "plane" bridging a pipe and the
        # wall behind it); they follow what they touch most, at the end
        self.sparse = (w.single >= w.params.sparse_fraction) & (
            w.length < w.params.structure_extent_m
        )
        self.contacts = [c for c in self.all_contacts if not (self.sparse[c.i] or self.sparse[c.j])]
        self.structure = self._structure(floor_h)

    def _structure(self, floor_h: float) -> np.ndarray:
        structure, reasons = _structure(self.w, self.contacts, floor_h)
        for k, why in reasons.items():
            self.reason[k] = why
        self.state[structure] = _ATTACHED
        return structure

    def run(self) -> Attachment:
        w = self.w
        # rigid links join bodies; standing on an upward plane does not
        rigid = [
            c
            for c in self.contacts
            if not ((c.rest_ij and w.support[c.j]) or (c.rest_ji and w.support[c.i]))
        ]
        n = len(w.prims)
        for _ in range(2 * n + 2):
            alive = (self.state == _UNDECIDED) & ~self.sparse
            if not alive.any():
                break
            rows = [c.i for c in rigid if alive[c.i] and alive[c.j]]
            cols = [c.j for c in rigid if alive[c.i] and alive[c.j]]
            comp = connected_components(n, rows, cols)
            groups = [np.flatnonzero(alive & (comp == g)) for g in np.unique(comp[alive])]
            groups = sorted(_join_legs(w, groups), key=lambda g: float(w.bottom[g].min()))
            if not self._pass(groups, force=False):
                self._pass(groups, force=True)  # a body waiting on a body that waits on it
        self._follow_sparse()
        lone = self.body < 0
        self.body[lone] = self.n_body + np.arange(int(lone.sum()))
        pairs = np.array([(c.i, c.j) for c in self.all_contacts], dtype=np.intp).reshape(-1, 2)
        return Attachment(self.state == _FREE, self.body, tuple(self.reason), pairs)

    def _pass(self, groups, *, force: bool) -> bool:
        """Decide the bodies that can be decided; with ``force``, the first one. Whether any."""
        changed = False
        for g in groups:
            if (self.state[g] != _UNDECIDED).any():
                continue  # split by an earlier decision of this pass: regroup first
            verdict = self._decide(g, force=force)
            if verdict is None:
                continue
            members, state, why = verdict
            self.state[members] = state
            self.body[members] = self.n_body
            for m in members:
                self.reason[m] = why
            self.n_body += 1
            changed = True
            if force:
                break
        return changed

    def _decide(self, g, *, force: bool):
        """Verdict ``(members, state, reason)`` for body ``g``, or None to wait for a body it
        stands on."""
        w, state, structure = self.w, self.state, self.structure
        inside = np.zeros(len(state), bool)
        inside[g] = True
        rests, mounts, waits = [], [], False
        for c in self.contacts:
            for m, o, si, so, rest in c.sides():
                if not inside[m] or inside[o]:
                    continue
                if state[o] == _UNDECIDED:
                    waits |= rest  # it stands on a body not decided yet
                elif rest and (w.support[o] or not structure[o]):
                    rests.append((m, o, si, so))
                else:
                    mounts.append((m, o))
        to_structure = [o for _, o in mounts if structure[o]]
        if to_structure:
            return g, _ATTACHED, f"rigidly touches structure {w.ids(to_structure)}"
        to_fixed = [(m, o) for m, o in mounts if state[o] == _ATTACHED]
        if to_fixed:  # joined to something fixed: those members are fixed; the rest waits
            members = np.array(sorted({m for m, _ in to_fixed}))
            return members, _ATTACHED, f"rigidly touches fixed {w.ids(o for _, o in to_fixed)}"
        size = _body_size(w, w.of(g))
        if size >= w.params.structure_extent_m:
            return g, _ATTACHED, f"body of {len(g)} primitive(s) spans {size:.2f} m"
        if waits and not force:
            return None
        if rests:
            under = [o for _, o, _, _ in rests]
            spans = _spans_between(w, rests)
            if spans:
                return g, _ATTACHED, spans
            tip = _tip_angle_deg(w, g, np.concatenate([si for _, _, si, _ in rests]))
            if tip >= w.params.min_tip_deg:
                return g, _FREE, f"stands on {w.ids(under)} (tips at {tip:.0f} deg)"
            fixed_under = [(m, o) for m, o, _, _ in rests if state[o] == _ATTACHED]
            if not fixed_under:
                return g, _FREE, f"part of the free body under it ({w.ids(under)})"
            members = np.array(sorted({m for m, _ in fixed_under}))
            why = (
                f"fixed to {w.ids(o for _, o in fixed_under)}: its body cannot stand on its "
                f"own (tips at {tip:.0f} deg)"
            )
            return members, _ATTACHED, why
        if mounts:
            return g, _FREE, f"rigidly joined to free {w.ids(o for _, o in mounts)}"
        if w.params.floating_attached:
            return g, _ATTACHED, "touches nothing: held by something unseen"
        return g, _FREE, "touches nothing"

    def _follow_sparse(self) -> None:
        w = self.w
        for k in np.flatnonzero(self.sparse & (self.state == _UNDECIDED)):
            touch = np.zeros(len(w.prims))
            for c in self.all_contacts:
                for m, o, _, _, _ in c.sides():
                    if m == k and not self.sparse[o]:
                        touch[o] += len(c.si) + len(c.sj)
            if touch.any():
                o = int(np.argmax(touch))
                self.state[k], self.body[k] = self.state[o], self.body[o]
                self.reason[k] = f"sparse (flying pixels?): follows #{w.prims[o].id}"
            else:
                self.state[k] = _ATTACHED if w.params.floating_attached else _FREE
                self.reason[k] = "sparse (flying pixels?), touches nothing"


def _spans_between(w: _World, rests) -> str:
    """Why a cylinder resting on two or more supports is mounted between them (it ends on
    them, within ``end_overhang_m`` of each end, as a rail between posts), or ``""``. A pipe
    lying loose on posts overhangs them."""
    for m in {m for m, _, _, _ in rests}:
        p = w.prims[m]
        if not isinstance(p, Cylinder):
            continue
        under = [(o, so) for mm, o, _, so in rests if mm == m]
        if len({o for o, _ in under}) < 2:
            continue
        axis = np.asarray(p.axis)
        t0, t1 = np.quantile(w.samples[w.own[m]] @ axis, [0.02, 0.98])
        at = np.array([float(np.mean(w.samples[so] @ axis)) for _, so in under])
        over = max(at.min() - t0, t1 - at.max())
        if over <= w.params.end_overhang_m:
            return (
                f"ends on its supports {w.ids(o for o, _ in under)} (overhang {over:.2f} m): "
                "mounted between them"
            )
    return ""


def _join_legs(w: _World, groups):
    """Join a thin body (a post no wider than ``leg_width_m``) to a body that stands on the
    same level, rises above it and covers it with its shadow: a chair leg whose joint with the
    seat is hidden."""
    if len(groups) < 2:
        return groups
    samp = [w.of(g) for g in groups]
    width = np.array([_body_size(w, s, horizontal=True) for s in samp])
    lo = np.array([np.quantile(w.height[s], 0.02) if len(s) else np.inf for s in samp])
    hi = np.array([np.quantile(w.height[s], 0.98) if len(s) else -np.inf for s in samp])
    hulls: dict[int, np.ndarray | None] = {}
    parent = list(range(len(groups)))
    for a in np.flatnonzero((width <= w.params.leg_width_m) & np.isfinite(lo)):
        v = float(np.median(w.tol[samp[a]]))
        for b in np.flatnonzero((width > w.params.leg_width_m) & (hi >= hi[a] + v)):
            if abs(lo[b] - lo[a]) > v or len(samp[b]) < 3:
                continue
            if b not in hulls:
                hulls[b] = hull_equations(w.flat[samp[b]])
            eq = hulls[b]
            if (
                eq is not None
                and ((w.flat[samp[a]] @ eq[:, :2].T + eq[:, 2]).max(1) <= 0).mean() >= 0.9
            ):
                parent[a] = int(b)
                break
    joined: dict[int, list[np.ndarray]] = {}
    for a, g in enumerate(groups):
        joined.setdefault(parent[a], []).append(g)  # legs join bodies that are no legs
    return [np.sort(np.concatenate(v)) for v in joined.values()]


def _unique_rows(cells):
    """Index of the first of each distinct row of ``cells`` (N, 3) int, the rows in increasing
    lexicographic order: ``numpy.unique(cells, axis=0, return_index=True)[1]``, from one code
    per row."""
    if len(cells) == 0:
        return np.zeros(0, np.intp)
    c = cells - cells.min(axis=0)
    dims = c.max(axis=0) + 1
    if float(dims[0]) * dims[1] * dims[2] >= 2.0**62:
        return np.unique(cells, axis=0, return_index=True)[1]
    return np.unique((c[:, 0] * dims[1] + c[:, 1]) * dims[2] + c[:, 2], return_index=True)[1]


def _body_size(w: _World, s, *, horizontal: bool = False) -> float:
    """Largest horizontal (and, unless ``horizontal``, vertical) extent of samples ``s``, m,
    between their 2 % and 98 % quantiles."""
    if len(s) < 2:
        return 0.0
    xy = w.flat[s] - w.flat[s].mean(axis=0)
    major = np.linalg.svd(xy[:: max(1, len(xy) // 5000)], full_matrices=False)[2][0]
    lo, hi = np.quantile(xy @ major, [0.02, 0.98])
    if horizontal:
        return float(hi - lo)
    hlo, hhi = np.quantile(w.height[s], [0.02, 0.98])
    return float(max(hi - lo, hhi - hlo))


def _tip_angle_deg(w: _World, g, touch) -> float:
    """Angle body ``g`` must tilt before its centre of mass passes the edge of its support
    polygon (hull of the contact samples ``touch``), degrees; negative when the centre is
    outside the polygon (the body would fall)."""
    body = w.of(g)
    # one sample per cell: a surface fitted twice (two overlapping planes) counts once
    cell = np.floor(np.column_stack([w.flat[body], w.height[body]]) / w.params.sample_spacing_m)
    body = body[_unique_rows(cell.astype(np.int64))]
    com_xy, com_h = w.flat[body].mean(axis=0), float(w.height[body].mean())
    touch = np.unique(touch)
    xy = w.flat[touch]
    inside = -float(np.linalg.norm(xy - com_xy, axis=1).min())
    if len(xy) >= 3:
        eq = hull_equations(xy)
        if eq is not None:
            inside = float(-(eq[:, :2] @ com_xy + eq[:, 2]).max())
    lever = max(com_h - float(np.median(w.height[touch])), 1e-3)
    return float(np.degrees(np.arctan2(inside, lever)))
