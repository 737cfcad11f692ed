"""Tiny writers for synthetic test files (PCD, PLY, LZF) - never copies of real data."""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np


def lzf_compress(data: bytes) -> bytes:
    """Greedy LZF compressor (hash of 3 bytes), enough to make valid test streams."""
    out = bytearray()
    lit = bytearray()
    table: dict[bytes, int] = {}
    i, n = 0, len(data)

    def flush() -> None:
        for s in range(0, len(lit), 32):
            chunk = lit[s : s + 32]
            out.append(len(chunk) - 1)
            out.extend(chunk)
        lit.clear()

    while i < n:
        ref = table.get(data[i : i + 3]) if i + 3 <= n else None
        if i + 3 <= n:
            table[data[i : i + 3]] = i
        if ref is not None and 0 < i - ref <= 8192:
            length = 3
            while i + length < n and length < 264 and data[ref + length] == data[i + length]:
                length += 1
            flush()
            dist = i - ref - 1
            enc = length - 2
            if enc < 7:
                out.append((enc << 5) | (dist >> 8))
            else:
                out.append((7 << 5) | (dist >> 8))
                out.append(enc - 7)
            out.append(dist & 0xFF)
            i += length
        else:
            lit.append(data[i])
            i += 1
    flush()
    return bytes(out)


_PCD_TYPES = {"f4": ("F", 4), "f8": ("F", 8), "u4": ("U", 4), "u1": ("U", 1), "i4": ("I", 4),
              "u2": ("U", 2)}  # fmt: skip


def write_pcd(
    path: Path,
    columns: dict[str, np.ndarray],
    *,
    encoding: str = "binary",
    width: int | None = None,
    height: int = 1,
    header_override: dict[str, str] | None = None,
    drop: tuple[str, ...] = (),
    truncate: int = 0,
) -> Path:
    """Write a PCD with the given (N,) columns; ``header_override`` replaces header lines."""
    names = list(columns)
    n = len(next(iter(columns.values())))
    width = n if width is None else width
    types = [_PCD_TYPES[np.asarray(columns[k]).dtype.str.lstrip("<>|=")] for k in names]
    header = {
        "VERSION": "0.7",
        "FIELDS": " ".join(names),
        "SIZE": " ".join(str(s) for _, s in types),
        "TYPE": " ".join(t for t, _ in types),
        "COUNT": " ".join("1" for _ in names),
        "WIDTH": str(width),
        "HEIGHT": str(height),
        "VIEWPOINT": "0 0 0 1 0 0 0",
        "POINTS": str(n),
        "DATA": encoding,
    }
    header.update(header_override or {})
    text = "# .PCD v0.7 - Point Cloud Data file format\n" + "".join(
        f"{k} {v}\n" for k, v in header.items() if k not in drop
    )
    dtype = np.dtype([(k, np.asarray(columns[k]).dtype.newbyteorder("<")) for k in names])
    if encoding == "ascii":
        rows = []
        for i in range(n):
            vals = []
            for k in names:
                v = columns[k][i]
                vals.append(repr(float(v)) if np.asarray(v).dtype.kind == "f" else str(int(v)))
            rows.append(" ".join(vals))
        body = ("\n".join(rows) + "\n").encode()
    elif encoding == "binary":
        rec = np.zeros(n, dtype=dtype)
        for k in names:
            rec[k] = columns[k]
        body = rec.tobytes()
    else:
        raw = b"".join(np.asarray(columns[k]).astype(dtype[k]).tobytes() for k in names)
        comp = lzf_compress(raw)
        body = struct.pack("<II", len(comp), len(raw)) + comp
    if truncate:
        body = body[:-truncate]
    path.write_bytes(text.encode() + body)
    return path


def write_ply(
    path: Path,
    xyz: np.ndarray,
    *,
    encoding: str = "binary_little_endian",
    float_type: str = "double",
    colors: np.ndarray | None = None,
    with_faces: bool = False,
    end_header: bool = True,
) -> Path:
    """Write vertices (and optionally uchar colours and a face element) as PLY."""
    n = len(xyz)
    ft = {"double": "f8", "float": "f4"}[float_type]
    props = [("x", ft, float_type), ("y", ft, float_type), ("z", ft, float_type)]
    if colors is not None:
        props += [(c, "u1", "uchar") for c in ("red", "green", "blue")]
    lines = ["ply", f"format {encoding} 1.0", "comment synthetic", f"element vertex {n}"]
    lines += [f"property {t} {name}" for name, _, t in props]
    if with_faces:
        lines += ["element face 1", "property list uchar int vertex_indices"]
    if end_header:
        lines.append("end_header")
    head = ("\n".join(lines) + "\n").encode()
    if encoding == "ascii":
        rows = []
        for i in range(n):
            vals = [repr(float(v)) for v in xyz[i]]
            if colors is not None:
                vals += [str(int(c)) for c in colors[i]]
            rows.append(" ".join(vals))
        body = ("\n".join(rows) + "\n" + ("3 0 1 2\n" if with_faces else "")).encode()
    else:
        order = "<" if encoding == "binary_little_endian" else ">"
        dtype = np.dtype([(name, order + code) for name, code, _ in props])
        rec = np.zeros(n, dtype=dtype)
        rec["x"], rec["y"], rec["z"] = xyz[:, 0], xyz[:, 1], xyz[:, 2]
        if colors is not None:
            rec["red"], rec["green"], rec["blue"] = colors[:, 0], colors[:, 1], colors[:, 2]
        body = rec.tobytes()
        if with_faces:
            body += struct.pack(order + "Biii", 3, 0, 1, 2)
    path.write_bytes(head + body)
    return path


def pack_rgb_float(rgb: np.ndarray) -> np.ndarray:
    """PCL's float-packed ``rgb``: the bits 0x00RRGGBB as float32."""
    u = (rgb[:, 0].astype(np.uint32) << 16) | (rgb[:, 1].astype(np.uint32) << 8) | rgb[:, 2]
    return u.view(np.float32)


def pack_rgba(rgb: np.ndarray, alpha: int = 255) -> np.ndarray:
    """``rgba`` as uint32 0xAARRGGBB."""
    return (np.uint32(alpha) << 24) | pack_rgb_float(rgb).view(np.uint32)
