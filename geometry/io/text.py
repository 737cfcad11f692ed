"""Plain arrays: ``.xyz`` / ``.txt`` text (N x 3 or N x 6, whitespace or comma), ``.npy`` and raw
little-endian float32 ``.bin`` (KITTI, mmdetection3d demo data) with a given column layout."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

from ._cloud import CloudData, colors_from_columns, points_from_columns
from ._errors import SceneReadError

__all__ = ["parse_columns", "read_bin", "read_npy", "read_xyz"]

_COLOR_NAMES = (("r", "g", "b"), ("red", "green", "blue"))


def _first_bad_line(path: Path, delimiter: str | None) -> tuple[int | None, str]:
    """Locate the first malformed row (error path only, so a plain loop is fine)."""
    width = None
    with path.open("r", encoding="utf-8", errors="replace") as fh:
        for lineno, raw in enumerate(fh, start=1):
            text = raw.split("#", 1)[0].strip()
            if not text:
                continue
            tokens = [t.strip() for t in text.split(delimiter)]
            for t in tokens:
                try:
                    float(t)
                except ValueError:
                    return lineno, f"{t!r} is not a number"
            if width is None:
                width = len(tokens)
            elif len(tokens) != width:
                return lineno, f"{len(tokens)} values on this row, {width} on the first"
    return None, "unreadable values"


def _from_table(path: Path, arr: np.ndarray, fmt: str) -> CloudData:
    if arr.ndim != 2 or arr.shape[1] not in (3, 6):
        raise SceneReadError(
            path,
            f"expected an N x 3 (xyz) or N x 6 (xyz rgb) table, got shape {arr.shape}",
        )
    xyz = points_from_columns(arr[:, 0], arr[:, 1], arr[:, 2])
    colors = colors_from_columns(arr[:, 3:6]) if arr.shape[1] == 6 else None
    return CloudData(points=xyz, colors=colors, meta={"format": fmt, "columns": int(arr.shape[1])})


def read_xyz(path: str | Path) -> CloudData:
    """Read a text cloud: one point per line, ``x y z`` or ``x y z r g b``.

    Parameters
    ----------
    path : str or Path
        ``.xyz`` / ``.txt``; values separated by whitespace or commas; ``#`` starts a comment.
        Colours are 0..255, or 0..1 when every colour value is at most 1.

    Returns
    -------
    CloudData

    Raises
    ------
    SceneReadError
        Naming the line of a non-number or of a row with a different number of columns.
    """
    path = Path(path)
    try:
        with path.open("r", encoding="utf-8", errors="replace") as fh:
            head = fh.read(4096)
    except OSError as exc:
        raise SceneReadError(path, f"cannot read: {exc.strerror or exc}") from None
    delimiter = "," if "," in head else None
    if not head.strip():
        raise SceneReadError(path, "empty cloud: 0 points")
    try:
        with warnings.catch_warnings():  # numpy warns on data-less files: we raise instead
            warnings.simplefilter("ignore", UserWarning)
            arr = np.loadtxt(path, delimiter=delimiter, comments="#", ndmin=2, dtype=np.float64)
    except ValueError:
        line, why = _first_bad_line(path, delimiter)
        raise SceneReadError(path, f"not a numeric table: {why}", line=line) from None
    if arr.size == 0:
        arr = arr.reshape(0, 3)
    return _from_table(path, arr, "xyz")


def _check_npy_header(path: Path) -> None:
    """Refuse an ``.npy`` header whose shape needs more bytes than the file has (before numpy
    allocates them) or that is not an ``.npy`` header at all."""
    try:
        with path.open("rb") as fh, warnings.catch_warnings():
            # numpy parses the header as a Python literal: an escape such as "\\d" in it is a
            # DeprecationWarning (SyntaxWarning from Python 3.12) on the terminal; refuse instead
            warnings.simplefilter("error", DeprecationWarning)
            warnings.simplefilter("error", SyntaxWarning)
            version = np.lib.format.read_magic(fh)
            if version == (1, 0):
                shape, _, dtype = np.lib.format.read_array_header_1_0(fh)
            else:
                shape, _, dtype = np.lib.format.read_array_header_2_0(fh)
            data_start = fh.tell()
        size = path.stat().st_size
    except Exception as exc:  # ValueError, SyntaxError, TokenError, OSError... on bad headers
        raise SceneReadError(path, f"not a readable .npy array: {exc}") from None
    if dtype.hasobject:
        return  # pickled: np.load refuses it (allow_pickle=False)
    need = int(np.prod(shape, dtype=object)) * dtype.itemsize
    if need != size - data_start:
        raise SceneReadError(
            path,
            f".npy header says shape {shape} of {dtype} ({need} bytes), the file holds "
            f"{size - data_start} bytes of data",
            field="shape",
        )


def read_npy(path: str | Path) -> CloudData:
    """Read an ``.npy`` array: (N, 3) xyz or (N, 6) xyz + rgb (0..255 or 0..1).

    A structured array with fields ``x``, ``y``, ``z`` (and optionally ``red``/``green``/``blue``
    or ``r``/``g``/``b``) is accepted too; its other fields go to ``fields``.

    Raises
    ------
    SceneReadError
        A pickled object array, a file numpy cannot read, or any other shape.
    """
    path = Path(path)
    _check_npy_header(path)
    try:
        arr = np.load(path, allow_pickle=False)
    except Exception as exc:  # numpy raises many types (ValueError, TokenError...) on bad headers
        raise SceneReadError(path, f"not a readable .npy array: {exc}") from None
    if isinstance(arr, np.lib.npyio.NpzFile):  # pragma: no cover - .npz is not dispatched here
        raise SceneReadError(path, "an .npz archive, expected a single .npy array")
    if arr.dtype.names:
        names = arr.dtype.names
        if not {"x", "y", "z"} <= set(names):
            raise SceneReadError(path, f"structured array has no x, y, z fields: {names}")
        if arr.ndim != 1:
            raise SceneReadError(path, f"structured array must be 1-D, got shape {arr.shape}")
        for key in names:
            sub = arr.dtype[key]
            if sub.kind not in "fiub" or (key in "xyz" and sub.shape):
                raise SceneReadError(
                    path, f"structured field {key!r} has dtype {sub}, expected a number", field=key
                )
        xyz = points_from_columns(arr["x"], arr["y"], arr["z"])
        colors = None
        for trio in _COLOR_NAMES[::-1]:  # red green blue first
            if set(trio) <= set(names):
                colors = colors_from_columns(
                    np.stack([arr[c] for c in trio], axis=-1).reshape(-1, 3)
                )
                break
        used = {"x", "y", "z", *_COLOR_NAMES[0], *_COLOR_NAMES[1]}
        fields = {
            k: np.ascontiguousarray(arr[k]).reshape(len(xyz), *arr.dtype[k].shape)
            for k in names
            if k not in used
        }
        return CloudData(points=xyz, colors=colors, fields=fields, meta={"format": "npy"})
    if arr.dtype.kind not in "fiu":
        raise SceneReadError(path, f"expected a numeric array, got dtype {arr.dtype}")
    return _from_table(path, arr, "npy")


def parse_columns(spec, *, path: str | Path, field: str = "columns") -> tuple[str, ...]:
    """A column layout ``"x,y,z,intensity"`` (or a list of names) -> validated names.

    Names are letters, digits and ``_``; ``_`` alone is padding (skipped, may repeat); ``x``,
    ``y``, ``z`` are required; other names may not repeat. Raises `SceneReadError` naming
    ``path`` and ``field``.
    """
    if isinstance(spec, str):
        names = tuple(t.strip() for t in spec.split(","))
    elif isinstance(spec, (list, tuple)) and all(isinstance(t, str) for t in spec):
        names = tuple(t.strip() for t in spec)
    else:
        raise SceneReadError(
            path, f"columns must be names like x,y,z,intensity, got {spec!r}"[:200], field=field
        )
    bad = [
        n for n in names if not (n.replace("_", "a").isascii() and n.replace("_", "a").isalnum())
    ]
    named = [n for n in names if n != "_"]
    missing = [a for a in "xyz" if a not in names]
    if bad or missing or len(set(named)) != len(named):
        why = (
            f"bad name {bad[0]!r}" if bad else f"no {missing[0]!r}" if missing
            else "a name repeats"
        )  # fmt: skip
        raise SceneReadError(
            path,
            f"columns {','.join(names)!r}: {why} (expected names like x,y,z,r,g,b or "
            "x,y,z,intensity)",
            field=field,
        )
    return names


def read_bin(path: str | Path, *, columns=None) -> CloudData:
    """Read a raw point file: little-endian float32 rows, one column per name in ``columns``.

    Parameters
    ----------
    path : str or Path
        A ``.bin`` file (KITTI velodyne scans are ``x,y,z,intensity``); no header, so the layout
        must be given.
    columns : str or sequence of str
        The column names in file order (see `parse_columns`): ``x``, ``y``, ``z`` required;
        ``r,g,b`` or ``red,green,blue`` become colours (0..255, or 0..1); ``_`` is padding;
        every other column goes to ``fields``.

    Raises
    ------
    SceneReadError
        No column layout given, or a file size that is not a whole number of rows.
    """
    path = Path(path)
    if columns is None:
        raise SceneReadError(
            path,
            "a raw .bin point file does not say its columns: pass --columns x,y,z,... "
            "(columns=...), or give columns: in the manifest's file entry",
            field="columns",
        )
    names = parse_columns(columns, path=path)
    try:
        blob = path.read_bytes()
    except OSError as exc:
        raise SceneReadError(path, f"cannot read: {exc.strerror or exc}") from None
    row = 4 * len(names)
    if len(blob) % row:
        raise SceneReadError(
            path,
            f"file size {len(blob)} bytes is not a multiple of the row size {row} bytes "
            f"({len(names)} float32 columns {','.join(names)}): wrong --columns, or a "
            "truncated file",
            field="columns",
        )
    table = np.frombuffer(blob, dtype="<f4").reshape(-1, len(names))
    col = {n: table[:, i] for i, n in enumerate(names) if n != "_"}
    xyz = points_from_columns(col["x"], col["y"], col["z"])
    colors = None
    used = {"x", "y", "z"}
    for trio in _COLOR_NAMES:
        if set(trio) <= set(col):
            colors = colors_from_columns(np.stack([col[c] for c in trio], axis=1))
            used |= set(trio)
            break
    fields = {n: np.ascontiguousarray(c) for n, c in col.items() if n not in used}
    meta = {"format": "bin", "columns": list(names)}
    return CloudData(points=xyz, colors=colors, fields=fields, meta=meta)
