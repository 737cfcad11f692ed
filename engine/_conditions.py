"""Type checking of conditions: ``and``/``or``/``not``, comparisons, ranges, directions.

Each elementary condition (a comparison, a range, ``aligned``/``perpendicular``, a boolean
property) inside a clause is recorded as a `Leaf`, so that an evaluation can trace what it
measured and explain why a rule fired or not. ``not`` flips `ExprChecker.negated` while its
operand is typed, so each leaf knows its sense.
"""

from __future__ import annotations

from . import _ast as syntax
from ._format import expr_text
from ._model import new_leaf
from ._nodes import (
    COMPARISONS,
    ERR,
    LOGIC,
    Typed,
    ev_binary,
    ev_compare,
    ev_direction,
    ev_in_range,
    ev_not,
    kind_name,
    new_typed,
)
from ._typecheck import DISPATCH, ExprChecker
from ._units import ANGLE, DIMENSIONLESS, dim_name


class ConditionChecker(ExprChecker):
    """`ExprChecker` with the conditions: what clauses are made of."""

    def _logic(self, e: syntax.Logic | syntax.Not, shape: str | None, ctx: str) -> Typed:
        if isinstance(e, syntax.Not):
            self.negated = not self.negated
            t = DISPATCH[type(e.operand)](self, e.operand, shape, ctx)
            self.negated = not self.negated
            if t.kind == "err":
                return ERR
            if t.kind != "bool":
                self.err(
                    e.operand.span,
                    "type-mismatch",
                    f"`not` needs a condition; `{expr_text(e.operand)}` is {kind_name(t)}",
                )
                return ERR
            if t.const is not None:
                return Typed("bool", DIMENSIONLESS, not t.const, None, True, False)
            return new_typed(
                Typed, ("bool", DIMENSIONLESS, None, ev_not, True, True, t, None, None, None, None)
            )
        a = DISPATCH[type(e.left)](self, e.left, shape, ctx)
        b = DISPATCH[type(e.right)](self, e.right, shape, ctx)
        if a.kind != "bool" or b.kind != "bool":
            for t, side in ((a, e.left), (b, e.right)):
                if t.kind not in ("bool", "err"):
                    self.err(
                        side.span,
                        "type-mismatch",
                        f"`{e.op}` needs conditions on both sides; `{expr_text(side)}` is "
                        f"{kind_name(t)}",
                    )
                    return ERR
            return ERR  # one side is invalid
        f = LOGIC[e.op]
        return new_typed(
            Typed, ("bool", DIMENSIONLESS, None, ev_binary, True, True, a, b, None, f, None)
        )

    def _leaf(self, e, shape: str | None, ctx: str) -> Typed:
        kind = type(e)
        if kind is syntax.Compare:
            a = DISPATCH[type(e.left)](self, e.left, shape, ctx)
            b = DISPATCH[type(e.right)](self, e.right, shape, ctx)
            if a.kind != "qty" or b.kind != "qty":
                if a.kind == "err" or b.kind == "err":
                    return ERR
                for t, side in ((a, e.left), (b, e.right)):
                    if t.kind != "qty":
                        self.err(
                            side.span,
                            "type-mismatch",
                            f"`{e.op}` compares quantities; `{expr_text(side)}` is {kind_name(t)}",
                        )
                        return ERR
            if a.dim != b.dim:
                self.err(
                    e.right.span,
                    "unit-mismatch",
                    f"`{expr_text(e.left)}` is {dim_name(a.dim)} but `{expr_text(e.right)}` "
                    f"is {dim_name(b.dim)}",
                )
                return ERR
            leaves = self.leaves  # `_record`, inline
            idx = None
            if leaves is not None:
                idx = len(leaves)
                leaves.append(
                    new_leaf(idx, e, "compare", a.dim, self.negated, e.span.line, e.op, None)
                )
            return new_typed(
                Typed,
                (
                    "bool",
                    DIMENSIONLESS,
                    None,
                    ev_compare,
                    True,
                    True,
                    a,
                    b,
                    None,
                    COMPARISONS[e.op],
                    idx,
                ),
            )
        if kind is syntax.InRange:
            v = DISPATCH[type(e.value)](self, e.value, shape, ctx)
            lo = DISPATCH[type(e.lo)](self, e.lo, shape, ctx)
            hi = DISPATCH[type(e.hi)](self, e.hi, shape, ctx)
            if v.kind != "qty" or lo.kind != "qty" or hi.kind != "qty":
                if v.kind == "err" or lo.kind == "err" or hi.kind == "err":
                    return ERR
                for t, side in ((v, e.value), (lo, e.lo), (hi, e.hi)):
                    if t.kind != "qty":
                        self.err(
                            side.span,
                            "type-mismatch",
                            f"`in [..]` needs quantities; `{expr_text(side)}` is {kind_name(t)}",
                        )
                        return ERR
            if lo.dim != v.dim or hi.dim != v.dim:
                for t, side in ((lo, e.lo), (hi, e.hi)):
                    if t.dim != v.dim:
                        self.err(
                            side.span,
                            "unit-mismatch",
                            f"`{expr_text(e.value)}` is {dim_name(v.dim)} but "
                            f"`{expr_text(side)}` is {dim_name(t.dim)}",
                        )
                        return ERR
            if lo.const is not None and hi.const is not None and lo.const > hi.const:
                self.err(
                    e.span,
                    "empty-range",
                    f"empty range: `{expr_text(e.lo)}` is more than `{expr_text(e.hi)}`",
                )
                return ERR
            idx = self._record(e, "range", v.dim)
            return new_typed(
                Typed, ("bool", DIMENSIONLESS, None, ev_in_range, True, True, v, lo, hi, None, idx)
            )
        # Direction
        vec = DISPATCH[type(e.vector)](self, e.vector, shape, ctx)
        d = DISPATCH[type(e.direction)](self, e.direction, shape, ctx)
        tol = DISPATCH[type(e.tol)](self, e.tol, shape, ctx)
        if vec.kind == "err" or d.kind == "err" or tol.kind == "err":
            return ERR
        if vec.kind != "vec" or d.kind != "vec":
            for t, side in ((vec, e.vector), (d, e.direction)):
                if t.kind != "vec":
                    self.err(
                        side.span,
                        "type-mismatch",
                        f"`{e.rel}` relates two directions; `{expr_text(side)}` is {kind_name(t)}",
                    )
                    return ERR
        if tol.kind != "qty" or tol.dim != ANGLE:
            self.err(
                e.tol.span,
                "unit-mismatch",
                f"the tolerance after `within` must be an angle (deg or rad); "
                f"`{expr_text(e.tol)}` is {kind_name(tol)}",
            )
            return ERR
        und = not (vec.directed and d.directed)
        perp = e.rel == "perpendicular"
        idx = self._record(e, "direction", ANGLE, e.rel)

        key = ("angle", e.vector, e.direction, und)
        return new_typed(
            Typed,
            (
                "bool",
                DIMENSIONLESS,
                None,
                ev_direction,
                True,
                True,
                vec,
                d,
                tol,
                (und, perp, key),
                idx,
            ),
        )


DISPATCH.update(
    {
        syntax.Logic: ConditionChecker._logic,
        syntax.Not: ConditionChecker._logic,
        syntax.Compare: ConditionChecker._leaf,
        syntax.InRange: ConditionChecker._leaf,
        syntax.Direction: ConditionChecker._leaf,
    }
)
