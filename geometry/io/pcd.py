"""PCL's PCD format: ascii, binary and binary_compressed (LZF), organized or not.

The header is parsed line by line (errors name the line), the data with `numpy.frombuffer` on a
structured dtype (binary), one array per field (binary_compressed: the fields are stored one after
the other, each LZF-compressed as a whole), or one `float` parse of all tokens (ascii).
"""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np

from ._cloud import CloudData, points_from_columns, typed_column, unpack_rgb
from ._errors import SceneReadError
from .lzf import MAX_RATIO, LZFError, lzf_decompress

__all__ = ["read_pcd"]

_MAX_HEADER_BYTES = 1 << 16
_TYPES = {
    ("F", 4): "<f4",
    ("F", 8): "<f8",
    ("U", 1): "u1",
    ("U", 2): "<u2",
    ("U", 4): "<u4",
    ("U", 8): "<u8",
    ("I", 1): "i1",
    ("I", 2): "<i2",
    ("I", 4): "<i4",
    ("I", 8): "<i8",
}
_ENCODINGS = ("ascii", "binary", "binary_compressed")


def _parse_header(path: Path, blob: bytes) -> tuple[dict[str, list[str]], dict[str, int], int]:
    """Header keywords -> tokens, keyword -> 1-based line, and the byte offset of the data."""
    values: dict[str, list[str]] = {}
    lines: dict[str, int] = {}
    pos = 0
    lineno = 0
    while True:
        nl = blob.find(b"\n", pos)
        if nl < 0 or pos > _MAX_HEADER_BYTES:
            raise SceneReadError(
                path,
                "PCD header has no DATA line (not a PCD file, or a truncated header)",
                line=lineno + 1 if nl < 0 else None,
                field="DATA",
            )
        raw = blob[pos:nl]
        pos = nl + 1
        lineno += 1
        try:
            text = raw.decode("ascii").split("#", 1)[0].strip()
        except UnicodeDecodeError:
            raise SceneReadError(
                path, "PCD header line is not ASCII text (not a PCD file?)", line=lineno
            ) from None
        if not text:
            continue
        key, *tokens = text.split()
        key = key.upper()
        values[key] = tokens
        lines[key] = lineno
        if key == "DATA":
            return values, lines, pos


def _header_ints(path: Path, values, lines, key: str, n: int | None = None) -> list[int]:
    tokens = values.get(key)
    if tokens is None:
        raise SceneReadError(path, f"PCD header has no {key} line", field=key)
    try:
        ints = [int(t) for t in tokens]
    except ValueError:
        raise SceneReadError(
            path,
            f"PCD {key} must be integers, got {' '.join(tokens)!r}",
            line=lines[key],
            field=key,
        ) from None
    if n is not None and len(ints) != n:
        raise SceneReadError(
            path,
            f"PCD {key} has {len(ints)} entries, "
            + (f"FIELDS has {n}" if key in ("SIZE", "COUNT") else f"expected {n}"),
            line=lines[key],
            field=key,
        )
    return ints


def _header_int(path: Path, values, lines, key: str) -> int:
    """The single non-negative integer of a WIDTH / HEIGHT / POINTS line."""
    (value,) = _header_ints(path, values, lines, key, 1)
    if value < 0:
        raise SceneReadError(
            path, f"PCD {key} must be >= 0, got {value}", line=lines[key], field=key
        )
    return value


def _viewpoint(path: Path, values, lines) -> list[float] | None:
    """VIEWPOINT tx ty tz qw qx qy qz: seven finite numbers, or None when absent."""
    tokens = values.get("VIEWPOINT")
    if tokens is None:
        return None
    try:
        vp = [float(t) for t in tokens]
    except ValueError:
        vp = []
    if len(vp) != 7 or not np.isfinite(vp).all():
        raise SceneReadError(
            path,
            f"PCD VIEWPOINT must be 7 finite numbers 'tx ty tz qw qx qy qz', got "
            f"{' '.join(tokens)!r}",
            line=lines["VIEWPOINT"],
            field="VIEWPOINT",
        )
    return vp


def read_pcd(path: str | Path) -> CloudData:
    """Read a PCD file (PCL point cloud data, versions 0.6/0.7).

    Parameters
    ----------
    path : str or Path
        A ``.pcd`` file, DATA ``ascii``, ``binary`` or ``binary_compressed``.

    Returns
    -------
    CloudData
        ``points`` (N, 3) float64 in file order with NaN rows for invalid points (organized clouds
        keep every pixel); ``colors`` from an ``rgb`` (float32 bits ``0x00RRGGBB``) or ``rgba``
        (uint32 ``0xAARRGGBB``) field; every other field (``label``, ``intensity``, normals) in
        ``fields``; ``meta`` with encoding, width, height, organized, viewpoint.

    Raises
    ------
    SceneReadError
        Naming the header line / field: missing FIELDS/SIZE/TYPE/WIDTH/POINTS/DATA, an unknown
        type, a POINTS count that the data does not hold, a truncated or corrupt LZF block.
    """
    path = Path(path)
    try:
        blob = path.read_bytes()
    except OSError as exc:
        raise SceneReadError(path, f"cannot read: {exc.strerror or exc}") from None
    values, lines, data_start = _parse_header(path, blob)

    names = values.get("FIELDS")
    if not names:
        raise SceneReadError(path, "PCD header has no FIELDS line", field="FIELDS")
    n_fields = len(names)
    sizes = _header_ints(path, values, lines, "SIZE", n_fields)
    types = values.get("TYPE")
    if types is None:
        raise SceneReadError(path, "PCD header has no TYPE line", field="TYPE")
    if len(types) != n_fields:
        raise SceneReadError(
            path,
            f"PCD TYPE has {len(types)} entries, FIELDS has {n_fields}",
            line=lines["TYPE"],
            field="TYPE",
        )
    counts = (
        _header_ints(path, values, lines, "COUNT", n_fields)
        if "COUNT" in values
        else [1] * n_fields
    )
    if "WIDTH" not in values:
        raise SceneReadError(path, "PCD header has no WIDTH line", field="WIDTH")
    width = _header_int(path, values, lines, "WIDTH")
    height = _header_int(path, values, lines, "HEIGHT") if "HEIGHT" in values else 1
    if "POINTS" in values:
        n_points = _header_int(path, values, lines, "POINTS")
        if n_points != width * height:
            raise SceneReadError(
                path,
                f"PCD POINTS {n_points} differs from WIDTH x HEIGHT = {width} x {height}",
                line=lines["POINTS"],
                field="POINTS",
            )
    else:
        n_points = width * height
    encoding = (values["DATA"] or [""])[0].lower()
    if encoding not in _ENCODINGS:
        raise SceneReadError(
            path,
            f"PCD DATA {encoding!r} is not one of {', '.join(_ENCODINGS)}",
            line=lines["DATA"],
            field="DATA",
        )

    # Structured dtype; repeated padding names ("_") are made unique.
    dtype_fields = []
    seen: dict[str, int] = {}
    for name, size, typ, count in zip(names, sizes, types, counts, strict=True):
        code = _TYPES.get((typ.upper(), size))
        if code is None:
            raise SceneReadError(
                path,
                f"PCD field {name!r} has an unsupported TYPE {typ} SIZE {size}",
                line=lines["TYPE"],
                field=name,
            )
        if not 1 <= count <= len(blob):  # an element takes at least a byte of the file
            raise SceneReadError(
                path,
                f"PCD field {name!r} has COUNT {count}, expected 1 to {len(blob)} (the file size)",
                line=lines.get("COUNT"),
                field="COUNT",
            )
        key = name
        if key in seen:
            seen[key] += 1
            key = f"{name}_{seen[name]}"
        else:
            seen[key] = 0
        dtype_fields.append((key, code) if count == 1 else (key, code, (count,)))
    dtype = np.dtype(dtype_fields)
    for axis in ("x", "y", "z"):
        if axis not in dtype.names:
            raise SceneReadError(
                path,
                f"PCD FIELDS has no {axis!r} (fields: {' '.join(names)})",
                line=lines["FIELDS"],
                field="FIELDS",
            )

    _check_size(path, blob, data_start, dtype, n_points, encoding, lines)
    viewpoint = _viewpoint(path, values, lines)
    columns: dict[str, np.ndarray]
    if encoding == "binary":
        need = n_points * dtype.itemsize
        have = len(blob) - data_start
        if have < need:
            raise SceneReadError(
                path,
                f"PCD data is truncated: POINTS {n_points} x {dtype.itemsize} bytes needs "
                f"{need} bytes, the file has {have} after the header",
                line=lines["POINTS"] if "POINTS" in lines else None,
                field="POINTS",
            )
        rec = np.frombuffer(blob, dtype=dtype, count=n_points, offset=data_start)
        columns = {k: rec[k] for k in dtype.names}
    elif encoding == "binary_compressed":
        columns = _read_compressed(path, blob, data_start, dtype, n_points, lines)
    else:
        columns = _read_ascii(path, blob, data_start, dtype, n_points, lines)

    xyz = points_from_columns(columns["x"], columns["y"], columns["z"])
    colors = None
    extra: dict[str, np.ndarray] = {}
    for key in dtype.names:
        if key in ("x", "y", "z") or key.startswith("_"):
            continue
        col = columns[key]
        if key.lower() in ("rgb", "rgba") and col.ndim == 1 and colors is None:
            colors = unpack_rgb(col)
            continue
        extra[key] = np.ascontiguousarray(col)
    meta = {
        "format": "pcd",
        "encoding": encoding,
        "version": " ".join(values.get("VERSION", [])) or None,
        "fields": list(names),
        "width": width,
        "height": height,
        "organized": height > 1,
        "viewpoint": viewpoint,
    }
    return CloudData(points=xyz, colors=colors, fields=extra, meta=meta)


def _check_size(path, blob, start, dtype, n_points, encoding, lines) -> None:
    """Refuse a header that claims more points than the file can hold, before any allocation.

    Binary data needs ``itemsize`` bytes a point, ascii at least 2 a value (a digit and a
    separator), LZF data at least 1 byte per `MAX_RATIO` uncompressed bytes.
    """
    have = len(blob) - start
    if encoding == "binary":
        return  # its exact check below says how many bytes are missing
    if encoding == "ascii":
        per_point = sum(int(np.prod(dtype.fields[k][0].shape or (1,))) for k in dtype.names)
        need, what = 2 * per_point * n_points - 1, f"{per_point} values"
    else:
        need, what = -(-n_points * dtype.itemsize // MAX_RATIO) + 8, f"{dtype.itemsize} bytes"
    if need > have:
        raise SceneReadError(
            path,
            f"PCD POINTS {n_points} x {what} cannot fit in the {have} bytes after the header "
            f"({encoding} data needs at least {need})",
            line=lines.get("POINTS", lines.get("WIDTH")),
            field="POINTS",
        )


def _read_compressed(path, blob, start, dtype, n_points, lines) -> dict[str, np.ndarray]:
    if len(blob) - start < 8:
        raise SceneReadError(
            path,
            "PCD binary_compressed data is truncated: no size header after DATA",
            line=lines["DATA"],
            field="DATA",
        )
    comp_size, raw_size = struct.unpack_from("<II", blob, start)
    need = n_points * dtype.itemsize
    if raw_size != need:
        raise SceneReadError(
            path,
            f"PCD binary_compressed header says {raw_size} uncompressed bytes, but POINTS "
            f"{n_points} x {dtype.itemsize} bytes = {need}",
            line=lines.get("POINTS", lines["DATA"]),
            field="POINTS",
        )
    have = len(blob) - start - 8
    if comp_size > have:
        raise SceneReadError(
            path,
            f"PCD binary_compressed data is truncated: {comp_size} compressed bytes "
            f"announced, {have} present",
            line=lines["DATA"],
            field="DATA",
        )
    if n_points == 0:
        raw = b""
    else:
        try:
            raw = lzf_decompress(memoryview(blob)[start + 8 : start + 8 + comp_size], raw_size)
        except LZFError as exc:
            raise SceneReadError(
                path, f"PCD binary_compressed data is corrupt: {exc}", field="DATA"
            ) from None
    columns = {}
    offset = 0
    for key in dtype.names:
        sub = dtype.fields[key][0]
        base, shape = (sub.base, sub.shape) if sub.shape else (sub, ())
        count = int(np.prod(shape)) if shape else 1
        arr = np.frombuffer(raw, dtype=base, count=n_points * count, offset=offset)
        columns[key] = arr.reshape((n_points, *shape)) if shape else arr
        offset += n_points * sub.itemsize
    return columns


def _read_ascii(path, blob, start, dtype, n_points, lines) -> dict[str, np.ndarray]:
    text = blob[start:].decode("ascii", errors="replace")
    tokens = text.split()
    per_point = sum(int(np.prod(dtype.fields[k][0].shape or (1,))) for k in dtype.names)
    expected = n_points * per_point
    if len(tokens) < expected:
        raise SceneReadError(
            path,
            f"PCD POINTS says {n_points} points of {per_point} values, the ascii data has "
            f"{len(tokens)} values ({len(tokens) // max(per_point, 1)} whole points)",
            line=lines.get("POINTS"),
            field="POINTS",
        )
    try:
        values = np.array(tokens[:expected], dtype=np.float64).reshape(n_points, per_point)
    except ValueError:
        bad = next(t for t in tokens[:expected] if not _is_float(t))
        line = lines["DATA"] + text[: text.find(bad)].count("\n") + 1
        raise SceneReadError(
            path, f"PCD ascii data holds a non-number {bad!r}", line=line
        ) from None
    columns = {}
    col = 0
    for key in dtype.names:
        sub = dtype.fields[key][0]
        shape = sub.shape
        k = int(np.prod(shape)) if shape else 1
        block = values[:, col : col + k]
        col += k
        base = sub.base if shape else sub
        if key.lower() in ("rgb", "rgba") and base.kind == "f":  # bits reinterpreted later
            block = typed_column(path, block, np.float32, name=key, what="PCD ascii data,")
        elif base.kind in "ui":
            block = typed_column(
                path, block, base.newbyteorder("="), name=key, what="PCD ascii data,"
            )
        columns[key] = block.reshape(n_points, *shape) if shape else block[:, 0]
    return columns


def _is_float(token: str) -> bool:
    try:
        float(token)
    except ValueError:
        return False
    return True
