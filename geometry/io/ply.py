"""PLY point clouds: ascii, binary little / big endian, float or double vertices.

Only the ``vertex`` element is read (x, y, z, optional red/green/blue and any other scalar
properties into ``fields``); elements before it must have fixed-size rows so they can be skipped,
elements after it (faces) are ignored.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ._cloud import CloudData, colors_from_columns, points_from_columns, typed_column
from ._errors import SceneReadError

__all__ = ["read_ply"]

_TYPES = {
    "char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1",
    "short": "i2", "int16": "i2", "ushort": "u2", "uint16": "u2",
    "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
    "float": "f4", "float32": "f4", "double": "f8", "float64": "f8",
}  # fmt: skip
_FORMATS = {"ascii": "", "binary_little_endian": "<", "binary_big_endian": ">"}
_MAX_HEADER_BYTES = 1 << 16


def read_ply(path: str | Path) -> CloudData:
    """Read the vertices of a PLY file.

    Parameters
    ----------
    path : str or Path
        A ``.ply`` file (``format ascii``, ``binary_little_endian`` or ``binary_big_endian``).

    Returns
    -------
    CloudData
        ``points`` (N, 3) float64 (non-finite rows set to NaN), ``colors`` from ``red green blue``
        (``uchar`` as is, float 0..1 scaled to 0..255), other vertex properties in ``fields``.

    Raises
    ------
    SceneReadError
        Not a PLY file, no ``end_header``, an unknown format or property type, no ``vertex``
        element or no ``x y z``, data shorter than the vertex count says.
    """
    path = Path(path)
    try:
        blob = path.read_bytes()
    except OSError as exc:
        raise SceneReadError(path, f"cannot read: {exc.strerror or exc}") from None
    if not blob.startswith(b"ply"):
        raise SceneReadError(path, "not a PLY file (it does not start with 'ply')", line=1)
    end = blob.find(b"end_header", 0, _MAX_HEADER_BYTES)
    if end < 0:
        raise SceneReadError(
            path,
            "PLY header has no end_header line (truncated or corrupt header)",
            field="end_header",
        )
    nl = blob.find(b"\n", end)
    data_start = len(blob) if nl < 0 else nl + 1
    try:
        header = blob[:end].decode("ascii")
    except UnicodeDecodeError:
        raise SceneReadError(path, "PLY header is not ASCII text") from None

    fmt = None
    elements: list[tuple[str, int, list[tuple[str, str]], bool, int]] = []  # name, n, props, list
    for lineno, raw in enumerate(header.splitlines(), start=1):
        tokens = raw.split()
        if not tokens or tokens[0] in ("ply", "comment", "obj_info"):
            continue
        key = tokens[0]
        if key == "format":
            if len(tokens) < 2 or tokens[1] not in _FORMATS:
                raise SceneReadError(
                    path,
                    f"PLY format {' '.join(tokens[1:])!r} is not one of {', '.join(_FORMATS)}",
                    line=lineno,
                    field="format",
                )
            fmt = tokens[1]
        elif key == "element":
            try:
                count = int(tokens[2])
            except (IndexError, ValueError):
                count = -1
            if count < 0 or len(tokens) != 3:
                raise SceneReadError(
                    path,
                    f"PLY element line {raw.strip()!r} needs a name and a count >= 0",
                    line=lineno,
                    field="element",
                )
            elements.append((tokens[1], count, [], False, lineno))
        elif key == "property":
            if not elements:
                raise SceneReadError(path, "PLY property before any element", line=lineno)
            name, n, props, has_list, eline = elements[-1]
            if len(tokens) >= 2 and tokens[1] == "list":
                elements[-1] = (name, n, props, True, eline)
                continue
            if len(tokens) != 3 or tokens[1] not in _TYPES:
                raise SceneReadError(
                    path,
                    f"PLY property {raw.strip()!r} has an unknown type",
                    line=lineno,
                    field="property",
                )
            props.append((tokens[2], _TYPES[tokens[1]]))
        else:
            raise SceneReadError(
                path, f"PLY header line {raw.strip()!r} is not understood", line=lineno
            )
    if fmt is None:
        raise SceneReadError(path, "PLY header has no format line", field="format")

    order = _FORMATS[fmt]
    offset = data_start
    skip_lines = 0
    vertex = None
    for name, n, props, has_list, eline in elements:
        if name == "vertex":
            vertex = (n, props, has_list, eline)
            break
        if has_list and fmt != "ascii":
            raise SceneReadError(
                path,
                f"PLY element {name!r} before 'vertex' has list properties; cannot skip it",
                line=eline,
                field=name,
            )
        offset += n * sum(np.dtype(t).itemsize for _, t in props)
        skip_lines += n
    if vertex is None:
        raise SceneReadError(path, "PLY file has no 'vertex' element", field="vertex")
    n, props, has_list, eline = vertex
    names = [p for p, _ in props]
    if has_list:
        raise SceneReadError(
            path,
            "PLY vertex element has list properties (not a point cloud)",
            line=eline,
            field="vertex",
        )
    for axis in ("x", "y", "z"):
        if axis not in names:
            raise SceneReadError(
                path, f"PLY vertex element has no {axis!r} property", line=eline, field="vertex"
            )
    if len(set(names)) != len(names):
        raise SceneReadError(path, "PLY vertex properties repeat a name", line=eline)

    if fmt == "ascii":
        columns = _ascii_vertices(path, blob[data_start:], skip_lines, n, props, eline)
    else:
        dtype = np.dtype([(p, order + t) for p, t in props])
        need = n * dtype.itemsize
        if len(blob) - offset < need:
            raise SceneReadError(
                path,
                f"PLY data is truncated: {n} vertices x {dtype.itemsize} bytes needs {need} "
                f"bytes, {max(len(blob) - offset, 0)} follow the header",
                line=eline,
                field="vertex",
            )
        rec = np.frombuffer(blob, dtype=dtype, count=n, offset=offset)
        columns = {p: rec[p] for p in names}

    xyz = points_from_columns(columns["x"], columns["y"], columns["z"])
    colors = None
    if all(c in columns for c in ("red", "green", "blue")):
        colors = colors_from_columns(
            np.stack([columns["red"], columns["green"], columns["blue"]], axis=1)
        )
    skip = {"x", "y", "z"} | ({"red", "green", "blue"} if colors is not None else set())
    extra = {k: np.ascontiguousarray(v.astype(v.dtype.newbyteorder("="))) for k, v in
             columns.items() if k not in skip}  # fmt: skip
    meta = {"format": "ply", "encoding": fmt, "properties": names, "organized": False}
    return CloudData(points=xyz, colors=colors, fields=extra, meta=meta)


def _ascii_vertices(path, data: bytes, skip_lines: int, n: int, props, eline) -> dict:
    lines = data.decode("ascii", errors="replace").splitlines()
    lines = [ln for ln in lines if ln.strip()]
    rows = lines[skip_lines : skip_lines + n]
    if len(rows) < n:
        raise SceneReadError(
            path,
            f"PLY says {n} vertices, the ascii data has {len(rows)} rows",
            line=eline,
            field="vertex",
        )
    k = len(props)
    tokens = " ".join(rows).split()
    if len(tokens) != n * k:
        widths = np.fromiter((len(r.split()) for r in rows), dtype=np.int64, count=n)
        first = int(np.flatnonzero(widths != k)[0])
        raise SceneReadError(
            path,
            f"PLY ascii vertex {first} has {widths[first]} values, expected {k}",
            field="vertex",
        )
    try:
        values = np.array(tokens, dtype=np.float64).reshape(n, k)
    except ValueError:
        raise SceneReadError(
            path, "PLY ascii vertex data holds a non-number", field="vertex"
        ) from None
    return {
        p: typed_column(path, values[:, i], np.dtype(t), name=p, what="PLY ascii vertex data,")
        for i, (p, t) in enumerate(props)
    }
