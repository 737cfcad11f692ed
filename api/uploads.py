"""Uploads: a multipart body streamed to a temp file under ``DATA/tmp`` with a size limit, then
its type and content checked before anything is registered.

The file part is never held in memory and never named by the client: the upload is written to
``DATA/tmp/<random>.part``; the client's file name only gives the extension and a display name.
A zip is checked member by member (no absolute paths, no ``..``, no links, a bounded total size,
a ``scene.yaml`` manifest) and extracted by this code, not by `zipfile.extractall`.
"""

from __future__ import annotations

import contextlib
import os
import re
import shutil
import stat
import uuid
import zipfile
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath

from fastapi import Request
from python_multipart.multipart import MultipartParser, parse_options_header

from .problems import Problem

CLOUD_EXTS = (".ply", ".pcd", ".xyz", ".txt", ".npy")
FIELDS = ("up", "scale", "seed", "path", "clutter", "ruleset")
MAX_FIELD_BYTES = 1024


@dataclass
class Upload:
    """What a ``POST /v1/scenes`` body held: the file (on disk) and the small form fields."""

    path: Path | None = None
    filename: str = ""
    size: int = 0
    fields: dict[str, str] = field(default_factory=dict)


def safe_name(filename: str) -> str:
    """Display name of an uploaded file: its last path component, odd characters replaced."""
    base = re.split(r"[\\/]", filename)[-1]
    return re.sub(r"[^A-Za-z0-9._ -]", "_", base)[:200] or "upload"


async def receive(request: Request, tmp_dir: Path, max_bytes: int) -> Upload:
    """Stream a ``multipart/form-data`` body into ``tmp_dir``; 413 past ``max_bytes``."""
    ctype, params = parse_options_header(request.headers.get("content-type", ""))
    if ctype != b"multipart/form-data" or b"boundary" not in params:
        raise Problem(
            415,
            "Unsupported Media Type",
            "send the scene as multipart/form-data with a 'file' part",
        )
    declared = request.headers.get("content-length")
    if declared is not None and declared.isdigit() and int(declared) > max_bytes:
        raise _too_large(max_bytes)

    up = Upload()
    state: dict[str, object] = {"header": b"", "value": b"", "headers": {}, "name": None}
    out: list[object] = [None]  # the open temp file of the current file part
    errors: list[Problem] = []

    def on_part_begin() -> None:
        state["headers"], state["name"] = {}, None

    def on_header_field(data: bytes, start: int, end: int) -> None:
        state["header"] = bytes(state["header"]) + data[start:end]  # type: ignore[arg-type]

    def on_header_value(data: bytes, start: int, end: int) -> None:
        state["value"] = bytes(state["value"]) + data[start:end]  # type: ignore[arg-type]

    def on_header_end() -> None:
        headers = state["headers"]
        assert isinstance(headers, dict)
        headers[bytes(state["header"]).lower()] = bytes(state["value"])  # type: ignore[arg-type]
        state["header"], state["value"] = b"", b""

    def on_headers_finished() -> None:
        headers = state["headers"]
        assert isinstance(headers, dict)
        _, opts = parse_options_header(headers.get(b"content-disposition", b""))
        name = opts.get(b"name", b"").decode("utf-8", "replace")
        state["name"] = name
        if name == "file":
            if up.path is not None:
                errors.append(Problem(422, "Invalid upload", "form: more than one 'file' part"))
                return
            up.filename = safe_name(opts.get(b"filename", b"").decode("utf-8", "replace"))
            up.path = tmp_dir / f"{uuid.uuid4().hex}.part"
            out[0] = open(up.path, "wb")
        elif name in FIELDS:
            up.fields[name] = ""

    def on_part_data(data: bytes, start: int, end: int) -> None:
        name = state["name"]
        if name == "file" and out[0] is not None:
            out[0].write(data[start:end])  # type: ignore[attr-defined]
            up.size += end - start
        elif name in FIELDS:
            value = up.fields[name] + data[start:end].decode("utf-8", "replace")
            if len(value) > MAX_FIELD_BYTES:
                errors.append(Problem(422, "Invalid upload", f"form field {name}: too long"))
            up.fields[name] = value[:MAX_FIELD_BYTES]

    def on_part_end() -> None:
        if state["name"] == "file" and out[0] is not None:
            f = out[0]
            f.flush()  # type: ignore[attr-defined]
            os.fsync(f.fileno())  # type: ignore[attr-defined]
            f.close()  # type: ignore[attr-defined]
            out[0] = None

    parser = MultipartParser(
        params[b"boundary"],
        {
            "on_part_begin": on_part_begin,
            "on_header_field": on_header_field,
            "on_header_value": on_header_value,
            "on_header_end": on_header_end,
            "on_headers_finished": on_headers_finished,
            "on_part_data": on_part_data,
            "on_part_end": on_part_end,
        },
    )
    total = 0
    try:
        async for chunk in request.stream():
            total += len(chunk)
            if total > max_bytes:
                raise _too_large(max_bytes)
            parser.write(chunk)
            if errors:
                raise errors[0]
        parser.finalize()
        if errors:
            raise errors[0]
    except Problem:
        discard(up)
        raise
    except Exception as exc:  # a malformed body: python-multipart's errors, decoding
        discard(up)
        raise Problem(400, "Malformed multipart body", str(exc) or type(exc).__name__) from None
    finally:
        if out[0] is not None:
            out[0].close()  # type: ignore[attr-defined]
    if up.path is None:
        raise Problem(
            422,
            "Invalid upload",
            "form: the 'file' part is missing",
            errors=[{"field": "body.file", "message": "required", "type": "missing"}],
        )
    return up


def _too_large(max_bytes: int) -> Problem:
    return Problem(
        413,
        "Content Too Large",
        f"the upload is larger than this server's limit of {max_bytes / 2**20:g} MB "
        "(afford serve --max-upload-mb)",
    )


def discard(up: Upload) -> None:
    if up.path is not None:
        with contextlib.suppress(FileNotFoundError):
            up.path.unlink()


# -- content checks ----------------------------------------------------------------------------


def check_cloud(path: Path, ext: str, name: str) -> None:
    """422 unless the file's first bytes look like the format its extension names."""
    with open(path, "rb") as f:
        head = f.read(4096)
    if not head:
        raise Problem(422, "Invalid scene file", f"{name}: the file is empty")
    if ext == ".ply":
        if not (head.startswith(b"ply\n") or head.startswith(b"ply\r\n")):
            raise Problem(422, "Invalid scene file", f"{name}: does not start with a PLY header")
    elif ext == ".npy":
        _check_npy(path, name)
    elif ext == ".pcd":
        text = head.decode("latin-1")
        keys = {ln.split()[0].upper() for ln in text.splitlines() if ln.strip()}
        if not {"FIELDS", "DATA"} & keys and "VERSION" not in keys:
            raise Problem(422, "Invalid scene file", f"{name}: no PCD header (VERSION/FIELDS)")
    else:  # .xyz / .txt: the first data line is numbers
        try:
            text = head.decode("utf-8")
        except UnicodeDecodeError:
            raise Problem(422, "Invalid scene file", f"{name}: not a text file") from None
        lines = [ln for ln in text.splitlines()[:-1] or text.splitlines() if ln.strip()]
        first = next((ln for ln in lines if not ln.lstrip().startswith(("#", "//"))), None)
        try:
            values = [float(v) for v in (first or "").replace(",", " ").split()]
        except ValueError:
            values = []
        if len(values) < 3:
            raise Problem(422, "Invalid scene file", f"{name}: the first line is not x y z numbers")


def _check_npy(path: Path, name: str) -> None:
    import numpy as np
    from numpy.lib import format as npformat

    try:
        with open(path, "rb") as f:
            version = npformat.read_magic(f)
            reader = (
                npformat.read_array_header_1_0
                if version == (1, 0)
                else npformat.read_array_header_2_0
            )
            shape, _, dtype = reader(f)
    except Exception as exc:  # numpy raises ValueError for most, others for odd headers
        raise Problem(422, "Invalid scene file", f"{name}: not an .npy array ({exc})") from None
    if len(shape) != 2 or shape[1] not in (3, 6) or not np.issubdtype(dtype, np.number):
        raise Problem(
            422,
            "Invalid scene file",
            f"{name}: expected an N x 3 or N x 6 numeric array, got shape {shape} {dtype}",
        )


def unpack_zip(path: Path, dest: Path, *, max_bytes: int, name: str) -> str:
    """Extract a checked zip into ``dest``; returns the folder (relative) holding scene.yaml."""
    try:
        zf = zipfile.ZipFile(path)
    except (zipfile.BadZipFile, OSError) as exc:
        raise Problem(422, "Invalid scene file", f"{name}: not a readable zip ({exc})") from None
    with zf:
        infos = zf.infolist()
        total = 0
        manifests = []
        for info in infos:
            member = info.filename
            parts = PurePosixPath(member).parts
            if (
                member.startswith(("/", "\\"))
                or "\\" in member
                or re.match(r"^[A-Za-z]:", member)
                or ".." in parts
            ):
                raise Problem(
                    422, "Invalid scene file", f"{name}: member {member!r} has an unsafe path"
                )
            if stat.S_ISLNK(info.external_attr >> 16):
                raise Problem(422, "Invalid scene file", f"{name}: member {member!r} is a link")
            total += info.file_size
            if total > max_bytes:
                raise Problem(
                    422,
                    "Invalid scene file",
                    f"{name}: more than {max_bytes / 2**20:g} MB once extracted",
                )
            if parts and parts[-1] == "scene.yaml" and not info.is_dir():
                manifests.append(PurePosixPath(*parts[:-1]))
        if not manifests:
            raise Problem(422, "Invalid scene file", f"{name}: the zip has no scene.yaml manifest")
        root = min(manifests, key=lambda p: len(p.parts))
        if sum(1 for m in manifests if len(m.parts) == len(root.parts)) > 1:
            raise Problem(
                422, "Invalid scene file", f"{name}: several scene.yaml at the same depth"
            )
        dest.mkdir(parents=True, exist_ok=False)
        written = 0
        for info in infos:
            target = dest.joinpath(*PurePosixPath(info.filename).parts)
            if not target.resolve().is_relative_to(dest.resolve()):
                raise Problem(422, "Invalid scene file", f"{name}: unsafe member {info.filename!r}")
            if info.is_dir():
                target.mkdir(parents=True, exist_ok=True)
                continue
            target.parent.mkdir(parents=True, exist_ok=True)
            with zf.open(info) as src, open(target, "wb") as dst:
                while chunk := src.read(1 << 20):
                    written += len(chunk)
                    if written > max_bytes:  # the header lied about the sizes
                        raise Problem(
                            422,
                            "Invalid scene file",
                            f"{name}: more than {max_bytes / 2**20:g} MB once extracted",
                        )
                    dst.write(chunk)
    return root.as_posix() if root.parts else "."


def check_and_place(up: Upload, scene_dir: Path, *, max_unzipped: int) -> tuple[str, str]:
    """Check the upload and move it into ``scene_dir``; returns (kind, input path relative).

    415 for a type this service does not read, 422 for content that is not what it claims.
    ``scene_dir`` exists only if this returns.
    """
    assert up.path is not None
    ext = PurePosixPath(up.filename.lower()).suffix
    work = scene_dir.with_name(scene_dir.name + ".incoming")
    try:
        if ext in CLOUD_EXTS:
            check_cloud(up.path, ext, up.filename)
            work.mkdir(parents=True)
            os.replace(up.path, work / f"input{ext}")
            kind, rel = "cloud", f"input{ext}"
        elif ext == ".zip":
            inner = unpack_zip(up.path, work / "input", max_bytes=max_unzipped, name=up.filename)
            kind, rel = "folder", ("input" if inner == "." else f"input/{inner}")
        else:
            shown = ext or "no extension"
            raise Problem(
                415,
                "Unsupported Media Type",
                f"{up.filename}: {shown} is not a scene file; send a cloud "
                f"({', '.join(CLOUD_EXTS)}) or a .zip of a folder with scene.yaml",
            )
        os.replace(work, scene_dir)
    except BaseException:
        shutil.rmtree(work, ignore_errors=True)
        raise
    finally:
        discard(up)
    return kind, rel
