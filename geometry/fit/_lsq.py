"""Small dense nonlinear least squares with a robust loss: Levenberg-Marquardt in numpy.

The refits of `cylinder` and `sphere` solve problems of 4-5 parameters over at most a few
thousand residuals, tens to hundreds of times per cloud. ``scipy.optimize.least_squares``
spends most of such a call in its own bookkeeping (and importing ``scipy.optimize`` costs
0.2-0.5 s of start-up), so this module solves the same problem directly: the cost

    F(x) = ½ Σᵢ C² rho((fᵢ(x) / C)²)

with rho linear, soft L1 (rho(z) = 2(√(1+z) − 1)) or Cauchy (rho(z) = ln(1+z)) and C the loss scale,
as ``least_squares`` defines it. Each iteration rescales residuals and Jacobian rows by the
loss's first and second derivatives (Triggs et al., "Bundle adjustment — a modern synthesis",
2000, Sec. 4.3, the correction ``least_squares`` also applies) and takes a damped Gauss-Newton
step (Levenberg 1944; Marquardt 1963, with the diagonal of JᵀJ as the damping metric). It
stops, like ``least_squares``, when the cost falls by less than ``ftol`` relative, the step is
shorter than ``xtol`` relative to x, or the gradient is below ``gtol``; or after ``max_nfev``
residual evaluations. Same cost and tolerances, a different path to the minimum: the solution
agrees with ``least_squares`` within those tolerances, not to the bit.

What these solves cost is numpy's per-call overhead (5 unknowns, at most ~1500 residuals), so
the loop spends no call it can spare: the linear loss multiplies by no row factors of ones
(``x * 1.0`` is ``x``), the soft L1 loss's element-wise chain is one compiled loop
(`_lsq_kernels.soft_l1_rows`), and the damped system goes to the LAPACK gufunc
``np.linalg.solve`` itself calls, under the same error state (`_solve`). Same operations on the
same values: the same bits as the plain numpy spelling.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .._compiled import kernel

_kernels = kernel("fit._lsq_kernels")

__all__ = ["Solution", "solve"]

_EPS = np.finfo(float).eps

try:  # the gufunc behind np.linalg.solve(a, b) for a 1-D b (numpy 1.x and 2.x)
    from numpy.linalg import _umath_linalg

    _SOLVE1 = _umath_linalg.solve1
except (ImportError, AttributeError):  # pragma: no cover - another numpy layout
    _SOLVE1 = None


def _singular(err: str, flag: int) -> None:
    raise np.linalg.LinAlgError("Singular matrix")


def _solve(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``np.linalg.solve(a, b)`` of a float64 (n, n) ``a`` and (n,) ``b``: its gufunc under its
    error state (a singular ``a`` raises ``LinAlgError``), without its argument handling."""
    if _SOLVE1 is None:  # pragma: no cover
        return np.linalg.solve(a, b)
    with np.errstate(call=_singular, invalid="call", over="ignore", divide="ignore",
                     under="ignore"):  # fmt: skip
        return _SOLVE1(a, b, signature="dd->d")


@dataclass(frozen=True, slots=True)
class Solution:
    """The minimiser ``x``, the residuals ``fun`` there and the residual evaluations made."""

    x: np.ndarray
    fun: np.ndarray
    nfev: int


def _norm(v: np.ndarray) -> float:
    """``float(np.linalg.norm(v))`` of a 1-D float64 vector, as numpy computes it (the square
    root of ``v.dot(v)``) without its argument handling: these solves are mostly call overhead."""
    return math.sqrt(float(v.dot(v)))


def _loss(
    f: np.ndarray, loss: str, scale: float
) -> tuple[float, np.ndarray | None, np.ndarray | None]:
    """Cost ½ Σ C² rho(z), and the row factors of the residuals and the Jacobian (z = (f/C)²);
    None for factors of ones (the linear loss)."""
    if loss == "linear":
        return 0.5 * float(f @ f), None, None
    if loss == "soft_l1":  # rho0 = 2 (√t − 1), rho1 = 1/√t, rho2 = −t^-1.5 / 2, t = 1 + z
        f = np.ascontiguousarray(f, dtype=np.float64)
        t = (f / scale) ** 2
        t += 1.0
        rho0, f_row, j_row = np.empty_like(f), np.empty_like(f), np.empty_like(f)
        _kernels.soft_l1_rows(f, scale, t, t**-1.5, _EPS, rho0, f_row, j_row)
        return 0.5 * scale * scale * float(rho0.sum()), f_row, j_row
    z = (f / scale) ** 2
    if loss == "cauchy":
        rho0 = np.log1p(z)
        rho1 = 1.0 / (1.0 + z)
        rho2 = -(rho1**2)
    else:
        raise ValueError(f"loss {loss!r}: expected 'linear', 'soft_l1' or 'cauchy'")
    j_scale = rho1 + 2.0 * rho2 * z
    j_scale = np.sqrt(np.maximum(j_scale, _EPS))
    return 0.5 * scale * scale * float(rho0.sum()), rho1 / j_scale, j_scale


def solve(
    fun: Callable[[np.ndarray], np.ndarray],
    jac: Callable[[np.ndarray], np.ndarray],
    x0: np.ndarray,
    *,
    loss: str = "linear",
    f_scale: float = 1.0,
    max_nfev: int = 100,
    ftol: float = 1e-8,
    xtol: float = 1e-8,
    gtol: float = 1e-8,
) -> Solution:
    """Minimise ½ Σ C² rho((fun(x)/C)²) from ``x0`` (``jac``: the (m, n) Jacobian of ``fun``)."""
    x = np.asarray(x0, dtype=np.float64).copy()
    f = fun(x)
    nfev = 1
    cost, f_row, j_row = _loss(f, loss, f_scale)
    lam = 1e-6  # damping, relative to the diagonal of JᵀJ
    radius = _norm(x) or 1.0  # trust radius of a step, as least_squares starts
    while nfev < max_nfev:
        jw = jac(x) if j_row is None else jac(x) * j_row[:, None]
        g = jw.T @ (f if f_row is None else f * f_row)
        if np.abs(g).max() < gtol:
            break
        h = jw.T @ jw
        damp = np.diag(np.maximum(h.diagonal(), 1e-12))
        done = False
        while nfev < max_nfev and radius > 1e-14:
            try:
                step = _solve(h + lam * damp, -g)
            except np.linalg.LinAlgError:
                lam = max(lam * 10.0, 1e-6)
                continue
            length = _norm(step)
            if length > radius:  # a Gauss-Newton step far outside where the model holds
                step *= radius / length
                length = radius
            predicted = -float(g @ step + 0.5 * step @ h @ step)
            x_new = x + step
            f_new = fun(x_new)
            nfev += 1
            if not np.isfinite(f_new).all():
                radius = 0.25 * length
                continue
            cost_new, f_row_new, j_row_new = _loss(f_new, loss, f_scale)
            ratio = (cost - cost_new) / predicted if predicted > 0 else -1.0
            if ratio < 0.25:
                radius = 0.25 * length
                lam = max(lam * 10.0, 1e-6)
            elif ratio > 0.75:
                radius = max(radius, 2.0 * length)
                lam = lam / 10.0
            if cost_new < cost:
                small_step = length < xtol * (xtol + _norm(x))
                small_fall = cost - cost_new < ftol * cost
                x, f, cost, f_row, j_row = x_new, f_new, cost_new, f_row_new, j_row_new
                done = small_step or small_fall
                break
        else:
            done = True
        if done:
            break
    return Solution(x, f, nfev)
