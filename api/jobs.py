"""Background extraction: one worker thread runs queued jobs through `afford.extract.run_extract`.

A job moves ``queued`` → ``running`` → ``done`` | ``failed``; while it runs, ``stage`` and
``percent`` (of that stage) come from run_extract's ``progress`` callback, written to the
database at most every 0.2 s. Jobs are rows, so a restart finds the queue: jobs a stopped server
left ``running`` are queued again at start. Results (primitives, hypotheses, the scene summary)
are committed in one transaction after the arrays (``points.npy`` float32 (N, 3), ``labels.npy``
int32 (N,)) are written to the scene folder and renamed into place.
"""

from __future__ import annotations

import json
import logging
import os
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

from .rules import RuleRegistry
from .storage import Database, repo

log = logging.getLogger("afford.api.jobs")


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


class JobRunner:
    """The worker thread of one service."""

    def __init__(self, db: Database, rules: RuleRegistry, scenes_dir: Path) -> None:
        self._db, self._rules, self._scenes = db, rules, scenes_dir
        self._wake = threading.Event()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def start(self) -> None:
        with self._db.write() as s:
            n = repo.requeue_interrupted(s)
        if n:
            log.warning("%d extraction job(s) interrupted by a stop were queued again", n)
        self._thread = threading.Thread(target=self._loop, name="afford-jobs", daemon=True)
        self._thread.start()

    def notify(self) -> None:
        self._wake.set()

    def stop(self, timeout: float = 10.0) -> None:
        self._stop.set()
        self._wake.set()
        if self._thread is not None:
            self._thread.join(timeout)

    def _loop(self) -> None:
        while not self._stop.is_set():
            try:
                with self._db.write() as s:
                    job = repo.claim_next_job(s)
            except Exception:  # the database went away: try again later
                log.exception("cannot claim a job")
                job = None
            if job is None:
                self._wake.wait(1.0)
                self._wake.clear()
                continue
            self.run(job)

    def run(self, job: repo.ClaimedJob) -> None:
        """Run one claimed job to ``done`` or ``failed``."""
        from afford.extract import run_extract

        last = [0.0, ""]

        def progress(stage: str, done: float) -> None:
            now = time.monotonic()
            if stage == last[1] and now - last[0] < 0.2:
                return
            last[0], last[1] = now, stage
            pct = max(0.0, min(100.0, 100.0 * float(done)))
            try:
                with self._db.write() as s:
                    repo.set_progress(s, job.job_id, str(stage)[:32], pct)
            except Exception:  # progress is best effort
                log.exception("cannot record progress of job %d", job.job_id)

        folder = self._scenes / job.key
        try:
            compiled = self._rules.get(self._db, job.ruleset)
            if compiled is None:
                raise ValueError(f"ruleset: no rule set {job.ruleset!r}")
            opts: dict[str, Any] = job.options
            result = run_extract(
                folder / job.input_path,
                up=opts.get("up"),
                scale=opts.get("scale"),
                seed=int(opts.get("seed", 0)),
                rules=compiled.ruleset,
                progress=progress,
            )
            doc = _strip_paths(result.to_json(), [folder, self._rules.base_dir])
            doc["input"]["path"] = job.input_path
            doc["input"]["rules"] = f"{compiled.name} v{compiled.version}"
            save_array(folder / "labels.npy", result.labels)
            save_array(folder / "points.npy", np.asarray(result.scene.points, dtype=np.float32))
            with self._db.write() as s:
                repo.store_result(
                    s,
                    job.job_id,
                    job.scene_id,
                    doc,
                    ruleset=compiled.name,
                    ruleset_version=compiled.version,
                )
        except Exception as exc:
            if isinstance(exc, ValueError):  # bad input: the loaders name file and field
                error = str(exc).replace(str(folder) + os.sep, "")
            else:
                log.exception("extraction job %d failed", job.job_id)
                error = f"internal error during extraction ({type(exc).__name__}); see the log"
            with self._db.write() as s:
                repo.fail_job(s, job.job_id, job.scene_id, error[:2000])
