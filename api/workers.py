"""``afford serve --workers N``: N server processes on one socket, as production FastAPI runs.

uvicorn's supervisor (the parent) binds the socket and starts N worker processes, each of which
imports `create_worker_app` and serves requests. Before that the parent opens the primary
service (`afford.api.app.open_service`): it upgrades the schema, cleans the data folder, seeds
the rule sets and queues again the jobs a stopped server left running, once, before any worker
exists; it then runs the extraction jobs itself (one job thread, as with one process), which
find a new upload within a second (the thread polls the jobs table). The workers get the same
settings through the environment variable `ENV`, the token by the path of a file (never in an
environment: `worker_environment`), and open a secondary service: same database, folders and
rule sets, no job runner.

Across processes: SQLite writers queue on a file lock next to the database
(`afford.api.storage.db.WriterLock`), PostgreSQL writers on row locks; a rule set replaced by
``PUT /v1/rulesets/NAME`` in one worker is a new version in the database, which every worker's
`RuleRegistry.get` compares with the one it compiled. A worker whose parent dies (SIGKILL) stops
within a second instead of serving on with nobody running the jobs.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import os
import signal
import tempfile
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from .settings import Settings, read_token

ENV = "AFFORD_SERVE_WORKER_SETTINGS"
TOKEN_ENV = "AFFORD_TOKEN"


def settings_env(settings: Settings, token_file: Path | None) -> str:
    """``settings`` as the JSON text of `ENV`, without the token: the workers read it from
    ``token_file``. With the pid of the process that will start the workers (a worker that
    starts after its parent died must not take init for it)."""
    out: dict[str, Any] = dataclasses.asdict(settings)
    out["data_dir"] = str(settings.data_dir)
    out["rules"] = None if settings.rules is None else str(settings.rules)
    out["token"] = None
    token = None if token_file is None else str(Path(token_file).absolute())
    return json.dumps({"parent": os.getpid(), "settings": out, "token_file": token})


def settings_from_env() -> tuple[int, Settings]:
    """(the parent's pid, the settings) from `ENV`, the token read from its file."""
    doc = json.loads(os.environ[ENV])
    token = None if doc["token_file"] is None else read_token(doc["token_file"])
    return int(doc["parent"]), Settings(**{**doc["settings"], "token": token})


@contextlib.contextmanager
def worker_environment(settings: Settings, token_file: Path | None = None) -> Iterator[None]:
    """The environment the workers start with, for the duration of the block: `ENV` set, and
    `TOKEN_ENV` removed, so that the token is in no worker's environment (``/proc/PID/environ``
    is readable by every process of the user). The workers read the token from ``token_file``
    (the user's ``--token-file``) or, without one, from a file of mode 600 written here under
    ``DATA/tmp`` and removed at the end (a parent killed with SIGKILL leaves it; the next start
    empties ``DATA/tmp``)."""
    written = None
    if token_file is None and settings.token is not None:
        tmp = settings.data_dir / "tmp"
        tmp.mkdir(parents=True, exist_ok=True)
        fd, name = tempfile.mkstemp(prefix="worker-token-", dir=tmp)  # mode 600
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(settings.token + "\n")
        token_file = written = Path(name)
    saved = {k: os.environ.get(k) for k in (ENV, TOKEN_ENV)}
    os.environ[ENV] = settings_env(settings, token_file)
    os.environ.pop(TOKEN_ENV, None)
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
        if written is not None:
            written.unlink(missing_ok=True)


def _watch_parent(parent: int, grace: float = 10.0) -> None:
    """SIGTERM this process (uvicorn's graceful stop) once its parent is gone; exit outright
    if the graceful stop has not ended after ``grace`` seconds."""
    while os.getppid() == parent:
        time.sleep(0.5)
    os.kill(os.getpid(), signal.SIGTERM)
    time.sleep(grace)
    os._exit(1)


def create_worker_app() -> Any:
    """uvicorn's factory in each worker process: the app on the secondary service."""
    from .app import create_app, open_service

    parent, settings = settings_from_env()
    threading.Thread(
        target=_watch_parent, args=(parent,), name="afford-parent", daemon=True
    ).start()
    app = create_app(settings)
    app.state.preopened = open_service(settings, primary=False)
    return app
