"""``afford serve --workers N``: N server processes on one socket, as production FastAPI runs.

uvicorn's supervisor (the parent) binds the socket and starts N worker processes, each of which
imports `create_worker_app` and serves requests. Before that the parent opens the primary
service (`afford.api.app.open_service`): it upgrades the schema, cleans the data folder, seeds
the rule sets and queues again the jobs a stopped server left running, once, before any worker
exists; it then runs the extraction jobs itself (one job thread, as with one process), which
find a new upload within a second (the thread polls the jobs table). The workers get the same
settings (with the token) through the environment variable `ENV` and open a secondary service:
same database, folders and rule sets, no job runner.

Across processes: SQLite writers queue on a file lock next to the database
(`afford.api.storage.db.WriterLock`), PostgreSQL writers on row locks; a rule set replaced by
``PUT /v1/rulesets/NAME`` in one worker is a new version in the database, which every worker's
`RuleRegistry.get` compares with the one it compiled. A worker whose parent dies (SIGKILL) stops
within a second instead of serving on with nobody running the jobs.
"""

from __future__ import annotations

import dataclasses
import json
import os
import signal
import threading
import time
from typing import Any

from .settings import Settings

ENV = "AFFORD_SERVE_WORKER_SETTINGS"


def settings_env(settings: Settings) -> str:
    """``settings`` as the JSON text of `ENV`, with the pid of the process that will start
    the workers (a worker that starts after its parent died must not take init for it)."""
    out: dict[str, Any] = dataclasses.asdict(settings)
    out["data_dir"] = str(settings.data_dir)
    out["rules"] = None if settings.rules is None else str(settings.rules)
    return json.dumps({"parent": os.getpid(), "settings": out})


def settings_from_env() -> tuple[int, Settings]:
    """(the parent's pid, the settings) from `ENV`."""
    doc = json.loads(os.environ[ENV])
    return int(doc["parent"]), Settings(**doc["settings"])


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
