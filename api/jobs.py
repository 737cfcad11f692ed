"""Background extraction: one job thread takes queued jobs; `afford.api.extract_worker`'s process
runs each through `afford.extract.run_extract`, so extraction does not hold the server's GIL.

A job moves ``queued`` → ``running`` → ``done`` | ``failed``; while it runs, ``stage`` and
``percent`` (of that stage) come from run_extract's ``progress`` callback in the process, written
to the database by the job thread (at most every 0.2 s per stage). A process that dies mid-job
(killed, out of memory, a native crash) fails that job with a message saying so, and a new one
serves the next job. Jobs are rows, so a restart finds the queue: jobs a stopped or killed server
left ``running`` are queued again at start. Results (primitives, hypotheses, the scene summary)
are committed in one transaction after the process wrote the arrays (``points.npy`` float32
(N, 3), ``labels.npy`` int32 (N,)) to the scene folder and renamed them into place.
"""

from __future__ import annotations

import logging
import os
import threading
from pathlib import Path

from .extract_worker import ExtractionFailed, ExtractSpec, ExtractWorker, Stopped, WorkerDied
from .rules import RuleRegistry
from .storage import Database, repo

log = logging.getLogger("afford.api.jobs")


class JobRunner:
    """The worker thread of one service."""

    def __init__(self, db: Database, rules: RuleRegistry, scenes_dir: Path) -> None:
        self._db, self._rules, self._scenes = db, rules, scenes_dir
        self._wake = threading.Event()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.worker = ExtractWorker()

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
        self.worker.close()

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
        """Run one claimed job to ``done`` or ``failed`` (left ``running`` if the server stops)."""

        def progress(stage: str, done: float) -> None:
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
                raise ExtractionFailed(f"ruleset: no rule set {job.ruleset!r}", bad_input=True)
            spec = ExtractSpec(
                folder=folder,
                input_path=job.input_path,
                options=job.options,
                rules_name=compiled.name,
                rules_version=compiled.version,
                rules_text=compiled.text,
                rules_dir=self._rules.base_dir,
            )
            doc = self.worker.run(spec, progress, self._stop)
            with self._db.write() as s:
                repo.store_result(
                    s,
                    job.job_id,
                    job.scene_id,
                    doc,
                    ruleset=compiled.name,
                    ruleset_version=compiled.version,
                )
            return
        except Stopped:
            return  # still running in the database: queued again at the next start
        except ExtractionFailed as exc:
            if exc.bad_input:
                error = str(exc).replace(str(folder) + os.sep, "")
            else:
                log.error("extraction job %d failed:\n%s", job.job_id, exc)
                error = "internal error during extraction; see the log"
        except WorkerDied as exc:
            log.error("extraction job %d: %s", job.job_id, exc)
            error = f"{exc}: see the server log"
        except Exception as exc:
            log.exception("extraction job %d failed", job.job_id)
            error = f"internal error during extraction ({type(exc).__name__}); see the log"
        with self._db.write() as s:
            repo.fail_job(s, job.job_id, job.scene_id, error[:2000])
