"""Confidence updates through the service's storage layer, without HTTP: rate, latency and
updates per commit from ``--threads`` threads (what group commit changes, apart from the
framework's cost; ``bench/serve.py`` measures the whole route).

Each thread calls the route's own function (``afford.api.routers.validations._post``, as the
thread pool of the server does) with a robot's evidence, spread over the hypotheses of a
500-primitive synthetic scene in a temporary SQLite database (``synchronous=full`` unless
``--sqlite-synchronous normal``). One JSON line: updates, updates/s, p50 / p99 ms, process CPU
per update, updates per commit (``null`` where the service has no group commit), load average.

Run: ``.venv/bin/python bench/update_commits.py [--threads 4] [--updates 1000]``.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import threading
import time
from pathlib import Path

from afford.api import Settings
from afford.api.app import open_service
from afford.api.routers import validations as VR
from afford.api.storage.seed import seed_database
from sqlalchemy import text


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--threads", type=int, default=4)
    ap.add_argument("--updates", type=int, default=1000)
    ap.add_argument("--sqlite-synchronous", default="full", choices=("full", "normal"))
    ap.add_argument("--label", default="")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="afford-bench-") as tmp:
        url = f"sqlite:///{tmp}/bench.db"
        seed_database(url, 500)
        service = open_service(
            Settings(db_url=url, data_dir=Path(tmp) / "data", token="bench-token-0123456789",
                     run_jobs=False, sqlite_synchronous=args.sqlite_synchronous)
        )  # fmt: skip
        with service.db.read_rows() as c:
            ids = [row[0] for row in c.execute(text("SELECT id FROM hypotheses ORDER BY id"))]
        body = VR.ValidationIn.model_validate(
            {"evidence": {"strategy": "1a", "decision": "validated", "reason": "bench"}}
        )
        latencies: list[float] = []
        lock = threading.Lock()
        counter = iter(range(args.updates))

        def worker() -> None:
            mine = []
            while True:
                with lock:
                    i = next(counter, None)
                if i is None:
                    break
                t0 = time.perf_counter()
                VR._post(service, ids[(i * 7919) % len(ids)], body, None)
                mine.append(time.perf_counter() - t0)
            with lock:
                latencies.extend(mine)

        threads = [threading.Thread(target=worker) for _ in range(args.threads)]
        cpu0, wall0 = time.process_time(), time.perf_counter()
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0
        group = getattr(service.db, "_group", None)
        lat = sorted(latencies)
        n = len(lat)
        print(
            json.dumps(
                {
                    "bench": "update_commits",
                    "label": args.label,
                    "threads": args.threads,
                    "sqlite_synchronous": args.sqlite_synchronous,
                    "updates": n,
                    "rps": round(n / wall, 1),
                    "p50_ms": round(1000 * lat[n // 2], 2),
                    "p99_ms": round(1000 * lat[min(n - 1, int(0.99 * n))], 2),
                    "cpu_ms_per_update": round(1000 * cpu / n, 3),
                    "updates_per_commit": (
                        round(group.members / group.transactions, 2) if group else None
                    ),
                    "load_average_1m": round(os.getloadavg()[0], 2),
                }
            ),
            flush=True,
        )
        service.db.dispose()


if __name__ == "__main__":
    main()
