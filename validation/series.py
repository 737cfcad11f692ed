"""Reading measured force series: CSV ``t,fx,fy,fz[,tx,ty,tz]`` or JSON columns.

Forces in newtons, torques in newton-metres, time in seconds. Rows with a NaN anywhere are
dropped (and counted); a series that is mostly NaN, has non-increasing time or cannot be parsed
raises :class:`SeriesError` naming the file and the line and column (CSV) or field and index
(JSON).
"""

from __future__ import annotations

import io
import json
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from ._errors import SeriesError

__all__ = ["FORCE_COLUMNS", "TORQUE_COLUMNS", "ForceSeries", "read_series"]

FORCE_COLUMNS = ("t", "fx", "fy", "fz")
TORQUE_COLUMNS = ("tx", "ty", "tz")
_EXPECTED = "t,fx,fy,fz[,tx,ty,tz]"
MAX_NAN_FRACTION = 0.5
"""A series with more than this fraction of rows holding a NaN is rejected as mostly NaN."""


@dataclass(frozen=True, slots=True, eq=False)
class ForceSeries:
    """A force (and optionally torque) series, finite rows only, strictly increasing time.

    Attributes
    ----------
    t_s : (N,) float64
        Sample times, seconds, strictly increasing.
    force_n : (N, 3) float64
        Force the hand applies to the object, newtons (world frame after
        :func:`afford.validation.to_world`).
    torque_nm : (N, 3) float64 or None
        Torque, newton-metres, when the source had ``tx,ty,tz``.
    source : str
        File name or ``"<columns>"``: used in messages and evidence records.
    n_nan : int
        Rows dropped because they held a NaN.
    """

    t_s: npt.NDArray[np.float64]
    force_n: npt.NDArray[np.float64]
    torque_nm: npt.NDArray[np.float64] | None
    source: str
    n_nan: int = 0

    def __len__(self) -> int:
        return int(self.t_s.shape[0])

    @property
    def duration_s(self) -> float:
        return float(self.t_s[-1] - self.t_s[0]) if len(self) else 0.0

    @classmethod
    def from_arrays(
        cls,
        t_s: npt.ArrayLike,
        force_n: npt.ArrayLike,
        torque_nm: npt.ArrayLike | None = None,
        *,
        source: str = "<arrays>",
        where: Callable[[int], str] | None = None,
    ) -> ForceSeries:
        """Check and build a series: drop NaN rows, reject mostly-NaN and non-increasing time.

        ``where(i)`` names row i in messages (``"line 12"``); default ``"row i"``.
        """
        t = np.asarray(t_s, dtype=np.float64).reshape(-1)
        f = np.asarray(force_n, dtype=np.float64)
        if f.ndim != 2 or f.shape != (t.shape[0], 3):
            raise SeriesError(f"{source}: force must be ({t.shape[0]}, 3), got {f.shape}")
        tq = None
        if torque_nm is not None:
            tq = np.asarray(torque_nm, dtype=np.float64)
            if tq.shape != f.shape:
                raise SeriesError(f"{source}: torque must be {f.shape}, got {tq.shape}")
        n = t.shape[0]
        if n == 0:
            raise SeriesError(f"{source}: no samples")
        cols = [t[:, None], f] + ([tq] if tq is not None else [])
        ok = np.isfinite(np.concatenate(cols, axis=1)).all(axis=1)
        n_bad = int(n - ok.sum())
        if np.isinf(np.concatenate(cols, axis=1)).any():
            i = int(np.flatnonzero(np.isinf(np.concatenate(cols, axis=1)).any(axis=1))[0])
            raise SeriesError(f"{source}: {_where(where, i)}: infinite value")
        if n_bad > MAX_NAN_FRACTION * n:
            raise SeriesError(f"{source}: mostly NaN: {n_bad} of {n} rows hold a NaN")
        idx = np.flatnonzero(ok)
        t, f = t[idx], f[idx]
        tq = tq[idx] if tq is not None else None
        dt = np.diff(t)
        bad = np.flatnonzero(dt <= 0)
        if bad.size:
            k = int(bad[0]) + 1
            raise SeriesError(
                f"{source}: {_where(where, int(idx[k]))}: time does not increase "
                f"(t = {t[k]:.9g} s after {t[k - 1]:.9g} s)"
            )
        return cls(np.ascontiguousarray(t), np.ascontiguousarray(f), tq, source, n_bad)

    @classmethod
    def from_columns(cls, columns: Mapping[str, Any], *, source: str = "<columns>") -> ForceSeries:
        """Build from ``{"t": [...], "fx": [...], "fy": [...], "fz": [...]}`` (optionally
        ``tx, ty, tz``); ``null`` entries are NaN. Errors name the field and index."""
        if not isinstance(columns, Mapping):
            raise SeriesError(f"{source}: expected an object of columns {_EXPECTED}")
        names = list(columns)
        _check_names(names, source, "field")
        n = None
        arrays = {}
        for name in names:
            col = columns[name]
            if not isinstance(col, (list, tuple, np.ndarray)):
                raise SeriesError(f"{source}: field {name!r}: expected a list of numbers")
            arrays[name] = _numbers(col, source, name)
            if n is None:
                n = len(arrays[name])
            elif len(arrays[name]) != n:
                raise SeriesError(
                    f"{source}: field {name!r} has {len(arrays[name])} values, 't' has {n}"
                )
        f = np.stack([arrays["fx"], arrays["fy"], arrays["fz"]], axis=1)
        tq = None
        if "tx" in arrays:
            tq = np.stack([arrays["tx"], arrays["ty"], arrays["tz"]], axis=1)
        return cls.from_arrays(arrays["t"], f, tq, source=source, where=lambda i: f"index {i}")


def _where(where: Callable[[int], str] | None, i: int) -> str:
    return where(i) if where is not None else f"row {i}"


def _check_names(names: list[str], source: str, what: str) -> None:
    unknown = [c for c in names if c not in FORCE_COLUMNS + TORQUE_COLUMNS]
    if unknown:
        raise SeriesError(f"{source}: unknown {what} {unknown[0]!r}; expected {_EXPECTED}")
    missing = [c for c in FORCE_COLUMNS if c not in names]
    if missing:
        raise SeriesError(f"{source}: missing {what} {missing[0]!r}; expected {_EXPECTED}")
    torque = [c for c in TORQUE_COLUMNS if c in names]
    if torque and len(torque) != 3:
        absent = next(c for c in TORQUE_COLUMNS if c not in names)
        raise SeriesError(f"{source}: {what} {absent!r} missing: torques need tx,ty,tz")
    if len(set(names)) != len(names):
        dup = next(c for c in names if names.count(c) > 1)
        raise SeriesError(f"{source}: {what} {dup!r} appears twice")


def _numbers(col: Any, source: str, name: str) -> npt.NDArray[np.float64]:
    if isinstance(col, np.ndarray):
        try:
            return np.asarray(col, dtype=np.float64).reshape(-1)
        except (TypeError, ValueError):
            raise SeriesError(f"{source}: field {name!r}: not numbers") from None
    out = np.zeros(len(col), dtype=np.float64)
    for i, v in enumerate(col):
        if v is None:
            out[i] = math.nan
        elif isinstance(v, (int, float)) and not isinstance(v, bool):
            out[i] = v
        else:
            raise SeriesError(f"{source}: field {name!r}[{i}]: {v!r} is not a number")
    return out


def _parse_csv(text: str, source: str) -> ForceSeries:
    lines = text.splitlines()
    k = 0
    while k < len(lines) and (not lines[k].strip() or lines[k].lstrip().startswith("#")):
        k += 1
    if k == len(lines):
        raise SeriesError(f"{source}: empty: expected a header {_EXPECTED}")
    names = [c.strip().lower() for c in lines[k].split(",")]
    try:
        _check_names(names, source, "column")
    except SeriesError as exc:
        raise SeriesError(f"{source}:{k + 1}: {str(exc).split(': ', 1)[1]}") from None
    width = len(names)
    data = [j for j in range(k + 1, len(lines)) if lines[j].strip() and lines[j].lstrip()[0] != "#"]
    if not data:
        raise SeriesError(f"{source}: no samples after the header")
    try:  # fast path: numpy's C parser; any problem is located by the slow path below
        a = np.loadtxt(
            io.StringIO("\n".join(lines[j] for j in data)), delimiter=",", ndmin=2, dtype=float
        )
        if a.shape != (len(data), width):
            raise ValueError("shape")
    except ValueError:
        a = _parse_rows(lines, data, names, source)
    col = {name: a[:, i] for i, name in enumerate(names)}
    f = np.stack([col["fx"], col["fy"], col["fz"]], axis=1)
    tq = np.stack([col["tx"], col["ty"], col["tz"]], axis=1) if "tx" in col else None
    return ForceSeries.from_arrays(
        col["t"], f, tq, source=source, where=lambda i: f"line {data[i] + 1}"
    )


def _parse_rows(lines: list[str], data: list[int], names: list[str], source: str) -> np.ndarray:
    """Row by row, naming the line and column of the first field that is not a number."""
    width = len(names)
    rows: list[list[float]] = []
    for j in data:
        fields = lines[j].split(",")
        if len(fields) != width:
            raise SeriesError(
                f"{source}:{j + 1}: {len(fields)} fields, "
                f"the header has {width} ({','.join(names)})"
            )
        row = []
        col = 1
        for name, field in zip(names, fields, strict=True):
            s = field.strip()
            try:
                row.append(float(s) if s else math.nan)
            except ValueError:
                raise SeriesError(
                    f"{source}:{j + 1}:{col + len(field) - len(field.lstrip())}: "
                    f"column {name!r}: {s!r} is not a number"
                ) from None
            col += len(field) + 1
        rows.append(row)
    return np.asarray(rows, dtype=np.float64)


def _parse_json(text: str, source: str) -> ForceSeries:
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise SeriesError(f"{source}:{exc.lineno}:{exc.colno}: invalid JSON: {exc.msg}") from None
    if isinstance(doc, Mapping) and isinstance(doc.get("forces"), Mapping):
        doc = doc["forces"]
    return ForceSeries.from_columns(doc, source=source)


def read_series(path: str | Path) -> ForceSeries:
    """Read a force series from a ``.csv`` file (header ``t,fx,fy,fz[,tx,ty,tz]``) or a
    ``.json`` file (an object of those columns, or such an object under ``"forces"``).

    Raises
    ------
    SeriesError
        Unreadable, unknown or missing columns, a non-number (file:line:column), non-increasing
        time, mostly NaN.
    """
    p = Path(path)
    try:
        raw = p.read_bytes()
    except OSError as exc:
        raise SeriesError(f"{p}: cannot read: {exc.strerror or exc}") from None
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise SeriesError(f"{p}: not UTF-8 text (byte {exc.start})") from None
    if p.suffix.lower() == ".json" or text.lstrip().startswith(("{", "[")):
        return _parse_json(text, str(p))
    return _parse_csv(text, str(p))
