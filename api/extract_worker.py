"""The extraction process: `afford.extract.run_extract` away from the server's GIL.

One child process (``multiprocessing`` spawn context: no fork of a threaded server) is started
on the first job and kept for the next ones (imports and rule compilation are paid once). The
server's job thread sends it a job over a pipe and receives, in order, ``("progress", stage,
fraction)`` messages (at most every 0.2 s per stage), then ``("done", document)`` or ``("error",
message, bad_input)``. The child writes the scene's arrays itself (renamed into place); the
database stays with the server, which commits the result. A child that dies (killed, out of
memory, a crash in native code) is reported as `WorkerDied` and started again for the next
job; a child whose server died (even by SIGKILL) exits within a second.
"""

from __future__ import annotations

import json
import multiprocessing as mp
import os
import threading
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["ExtractSpec", "ExtractWorker", "ExtractionFailed", "Stopped", "WorkerDied"]


class WorkerDied(Exception):
    """The extraction process ended before answering (its exit code in the message)."""


class ExtractionFailed(Exception):
    """run_extract raised; ``bad_input`` when it was the input's fault (a ValueError)."""

    def __init__(self, message: str, bad_input: bool) -> None:
        super().__init__(message)
        self.bad_input = bad_input


class Stopped(Exception):
    """The server is stopping: the job was abandoned (it is queued again at the next start)."""


@dataclass(frozen=True)
class ExtractSpec:
    """What the child needs of a claimed job: picklable, no database."""

    folder: Path  # the scene's folder
    input_path: str  # relative to ``folder``
    options: dict[str, Any]  # up, scale, seed, path, clutter (absent: ExtractParams' defaults)
    rules_name: str
    rules_version: int
    rules_text: str
    rules_dir: Path  # the registry's base folder: rule diagnostics name files relative to it


def save_array(path: Path, array: np.ndarray) -> None:
    """Write ``array`` as .npy beside ``path`` and rename it into place (never half a file)."""
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as f:
        np.save(f, array)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def _strip_paths(doc: dict[str, Any], prefixes: list[Path]) -> dict[str, Any]:
    """``doc`` with the server's own folders removed from every path (rule lines, inputs)."""
    text = json.dumps(doc)
    for prefix in prefixes:
        text = text.replace(json.dumps(str(prefix) + os.sep)[1:-1], "")
    return json.loads(text)


_compiled: dict[tuple[str, int, str], Any] = {}


def extract(spec: ExtractSpec, progress: Callable[[str, float], None]) -> dict[str, Any]:
    """Run one job (in the child): arrays saved into the folder, the document returned."""
    from afford import engine
    from afford.extract import run_extract

    key = (spec.rules_name, spec.rules_version, spec.rules_text)
    if key not in _compiled:
        virtual = spec.rules_dir / f"{spec.rules_name}.aff"
        _compiled.clear()
        _compiled[key] = engine.load_rules_text(spec.rules_text, str(virtual))
    opts = spec.options
    params = {"path": opts["path"]} if "path" in opts else {}
    if "clutter" in opts:
        params["grid_clutter"] = bool(opts["clutter"])
    result = run_extract(
        spec.folder / spec.input_path,
        up=opts.get("up"),
        scale=opts.get("scale"),
        seed=int(opts.get("seed", 0)),
        rules=_compiled[key],
        params=params or None,  # None: the library's defaults, as afford extract without flags
        progress=progress,
    )
    doc = _strip_paths(result.to_json(), [spec.folder, spec.rules_dir])
    doc["input"]["path"] = spec.input_path
    doc["input"]["rules"] = f"{spec.rules_name} v{spec.rules_version}"
    save_array(spec.folder / "labels.npy", result.labels)
    save_array(spec.folder / "points.npy", np.asarray(result.scene.points, dtype=np.float32))
    return doc


def _watch_parent(parent: int) -> None:
    while True:
        if os.getppid() != parent:
            os._exit(3)  # the server is gone (even SIGKILLed): no orphan keeps computing
        time.sleep(0.5)


def _reporter(conn: Any, lock: threading.Lock) -> Callable[[str, float], None]:
    """run_extract's ``progress`` for one job: sent to the server at most every 0.2 s a stage."""
    last: list[Any] = [0.0, ""]  # when and which stage was last sent

    def progress(stage: str, done: float) -> None:
        now = time.monotonic()
        if stage == last[1] and now - last[0] < 0.2:
            return
        last[0], last[1] = now, stage
        with lock:
            conn.send(("progress", str(stage), float(done)))

    return progress


def _child(conn: Any, parent: int) -> None:
    threading.Thread(target=_watch_parent, args=(parent,), daemon=True).start()
    lock = threading.Lock()
    while True:
        try:
            spec = conn.recv()
        except (EOFError, OSError):
            return
        progress = _reporter(conn, lock)
        try:
            doc = extract(spec, progress)
            with lock:
                conn.send(("done", doc))
        except ValueError as exc:  # bad input: the loaders name file and field
            with lock:
                conn.send(("error", str(exc), True))
        except Exception:
            with lock:
                conn.send(("error", traceback.format_exc(), False))


class ExtractWorker:
    """The server side of the extraction process (used by one job thread)."""

    def __init__(self) -> None:
        self._proc: Any = None
        self._conn: Any = None

    @property
    def pid(self) -> int | None:
        return None if self._proc is None else self._proc.pid

    def _start(self) -> None:
        ctx = mp.get_context("spawn")
        ours, theirs = ctx.Pipe()
        self._proc = ctx.Process(
            target=_child, args=(theirs, os.getpid()), name="afford-extract", daemon=True
        )
        self._proc.start()
        theirs.close()
        self._conn = ours

    def run(
        self,
        spec: ExtractSpec,
        on_progress: Callable[[str, float], None],
        stopping: threading.Event,
    ) -> dict[str, Any]:
        """The job's document; raises ExtractionFailed, WorkerDied or Stopped."""
        if self._proc is None or not self._proc.is_alive():
            self._start()
        try:
            self._conn.send(spec)
        except OSError:
            raise self._died() from None
        while True:
            if stopping.is_set():
                self.close()
                raise Stopped()
            try:
                ready = self._conn.poll(0.2)
                msg = self._conn.recv() if ready else None
            except (EOFError, OSError):
                raise self._died() from None
            if msg is None:
                if not self._proc.is_alive():
                    raise self._died()
                continue
            if msg[0] == "progress":
                on_progress(msg[1], msg[2])
            elif msg[0] == "done":
                return msg[1]
            else:
                raise ExtractionFailed(msg[1], bad_input=msg[2])

    def _died(self) -> WorkerDied:
        self._proc.join(5)
        code = self._proc.exitcode
        self._proc, self._conn = None, None
        how = f"signal {-code}" if code is not None and code < 0 else f"exit code {code}"
        return WorkerDied(f"the extraction process ended ({how})")

    def close(self) -> None:
        """End the process (the server stops)."""
        if self._proc is not None:
            self._conn.close()
            self._proc.terminate()
            self._proc.join(5)
            if self._proc.is_alive():
                self._proc.kill()
                self._proc.join(5)
            self._proc, self._conn = None, None
