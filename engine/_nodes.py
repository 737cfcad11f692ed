"""Typed expression nodes: the type of every checked expression and, at once, its compiled form.

The checker (`afford.engine._typecheck`) gives each expression of a rule file one `Typed` node.
A node that depends on the primitives is evaluated over whole columns (one numpy array per
property, built once per shape by `build_columns`): ``node.run(columns, trace)`` calls the node's
``eval_fn``, one of the ``ev_*`` functions below, shared by every node of its kind. A node whose
value is known when the file is checked (constants, robot fields) carries it in ``const``.

Checking a file imports no numpy (``afford rules check`` starts in half the time): the ``ev_*``
functions import it when they run, and a node names its numpy function (``param`` =
``"greater_equal"``, ...) rather than holding it.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Any, NamedTuple

from ._model import Columns, Trace
from ._units import DIMENSIONLESS, Dim, dim_name

if TYPE_CHECKING:
    import numpy as np

#: ``eval_fn(node, columns, trace)`` of a `Typed` node
EvalFn = Callable[[Any, Columns, Trace | None], Any]


class Typed(NamedTuple):
    """The type (and compiled form) of one expression.

    The compiled form is data, not a closure: ``eval_fn(node, columns, trace)`` is one of the
    module's ``ev_*`` functions and reads its operands from the node: ``first``, ``second``,
    ``third`` (child nodes: the two sides of a comparison; value, low and high end of a range;
    vector, direction and tolerance of ``aligned``), ``param`` (what the kind needs besides:
    the name of an operator's numpy function, the column name of a property, the sign of
    ``up``/``down``) and
    ``leaf_index`` (the `Leaf` whose measurement this node records in a trace). The checker builds
    one per node (~11 000 for a 500-affordance file): a named tuple built by ``tuple.__new__``
    costs a third of a slotted class's ``__init__``; a closure per node (a function and its
    defaults) cost as much again, and twice the objects for the garbage collector to scan.
    """

    kind: str  # qty | bool | vec | err
    dim: Dim = DIMENSIONLESS
    const: Any = None  # python float/bool when known at compile time
    eval_fn: EvalFn | None = None
    directed: bool = True
    uses_props: bool = False
    first: Any = None
    second: Any = None
    third: Any = None
    param: Any = None
    leaf_index: int | None = None

    def __repr__(self) -> str:
        return f"Typed({self.kind!r}, {self.dim!r}, const={self.const!r})"

    @property
    def is_const(self) -> bool:
        return self.const is not None

    def run(self, columns: Columns, trace: Trace | None) -> Any:
        if self.const is not None:
            return self.const
        assert self.eval_fn is not None
        return self.eval_fn(self, columns, trace)


#: ``new_typed(Typed, (all eleven fields))``: a `Typed` node in the checker's hot paths
new_typed = tuple.__new__


def ev_column(node: Typed, columns: Columns, trace: Trace | None) -> Any:
    return columns[node.param]


def ev_up(node: Typed, columns: Columns, trace: Trace | None) -> Any:
    return node.param * columns["up"]


def ev_flag(node: Typed, columns: Columns, trace: Trace | None) -> Any:
    import numpy as np

    ok = np.asarray(columns[node.param], bool)
    if trace is not None and node.leaf_index is not None:
        trace[node.leaf_index] = (ok, None, ok)
    return ok


def ev_neg(node: Typed, columns: Columns, trace: Trace | None) -> Any:
    return -node.first.run(columns, trace)


def ev_abs(node: Typed, columns: Columns, trace: Trace | None) -> Any:
    import numpy as np

    return np.abs(node.first.run(columns, trace))


def ev_angle(node: Typed, columns: Columns, trace: Trace | None) -> Any:
    return angle_between(
        node.first.run(columns, trace), node.second.run(columns, trace), node.param
    )


def ev_reduce(node: Typed, columns: Columns, trace: Trace | None) -> Any:
    """``min`` / ``max`` (``param`` = ``"minimum"`` / ``"maximum"``) of two or more operands."""
    import numpy as np

    fn = getattr(np, node.param)
    args = node.first
    out = args[0].run(columns, trace)
    for arg in args[1:]:
        out = fn(out, arg.run(columns, trace))
    return out


def ev_binary(node: Typed, columns: Columns, trace: Trace | None) -> Any:
    """Arithmetic (``param`` = ``"add"``, ...) and ``and`` / ``or`` (``"logical_and"``, ...; both
    sides always run, so every leaf is traced for explanations)."""
    import numpy as np

    return getattr(np, node.param)(node.first.run(columns, trace), node.second.run(columns, trace))


def ev_not(node: Typed, columns: Columns, trace: Trace | None) -> Any:
    import numpy as np

    return ~np.asarray(node.first.run(columns, trace), dtype=bool)


def ev_compare(node: Typed, columns: Columns, trace: Trace | None) -> Any:
    """A comparison (``param`` = ``"greater_equal"``, ...)."""
    import numpy as np

    left, right = node.first.run(columns, trace), node.second.run(columns, trace)
    ok = getattr(np, node.param)(left, right)
    if trace is not None and node.leaf_index is not None:
        trace[node.leaf_index] = (left, right, ok)
    return ok


def ev_in_range(node: Typed, columns: Columns, trace: Trace | None) -> Any:
    value = node.first.run(columns, trace)
    lo, hi = node.second.run(columns, trace), node.third.run(columns, trace)
    ok = (value >= lo) & (value <= hi)
    if trace is not None and node.leaf_index is not None:
        trace[node.leaf_index] = (value, (lo, hi), ok)
    return ok


def ev_direction(node: Typed, columns: Columns, trace: Trace | None) -> Any:
    import numpy as np

    undirected, perpendicular, memo_key = node.param
    angle = memo(
        columns,
        memo_key,
        lambda: angle_between(
            node.first.run(columns, trace), node.second.run(columns, trace), undirected
        ),
    )
    deviation = np.abs(angle - math.pi / 2) if perpendicular else angle
    tol = node.third.run(columns, trace)
    ok = deviation <= tol
    if trace is not None and node.leaf_index is not None:
        trace[node.leaf_index] = (deviation, tol, ok, angle)
    return ok


#: the node of an expression that failed to check (its error is already reported)
ERR = Typed("err")
#: the numpy function (its name) of each operator
ARITH = {"+": "add", "-": "subtract", "*": "multiply", "/": "divide"}
COMPARISONS = {">=": "greater_equal", ">": "greater", "<=": "less_equal", "<": "less"}
LOGIC = {"and": "logical_and", "or": "logical_or"}
REDUCTIONS = {"min": "minimum", "max": "maximum"}


def kind_name(node: Typed) -> str:
    """What a node is, in words, for diagnostics (``a length``, ``a condition``)."""
    if node.kind == "qty":
        return dim_name(node.dim)
    return {"bool": "a condition", "vec": "a direction", "err": "invalid"}[node.kind]


def angle_between(a: np.ndarray, b: np.ndarray, undirected: bool) -> np.ndarray:
    """Angle between unit vectors (columns are normalised when built; ``up`` too)."""
    import numpy as np

    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    if b.ndim == 1:
        cos = a @ b
    elif a.ndim == 1:
        cos = b @ a
    else:
        cos = np.einsum("ij,ij->i", a, b)
    if undirected:
        cos = np.abs(cos)
    return np.arccos(np.clip(cos, -1.0, 1.0))


def memo(columns: Columns, key: tuple, compute: Callable[[], Any]) -> Any:
    """Per-evaluation cache: a sub-expression's value depends only on its text and the columns
    (constants are fixed for a rule set), so 50 rules testing `normal aligned up` share one."""
    cache = columns.setdefault("_memo", {})
    if key not in cache:
        cache[key] = compute()
    return cache[key]
