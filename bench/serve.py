"""The HTTP service on loopback: throughput and latency of reads and of confidence updates.

A 500-primitive scene (synthetic primitives and the real rules, 800 hypotheses, inserted through
the storage layer) is served by ``afford serve`` in a subprocess on 127.0.0.1; then

- ``serve.health``: ``GET /v1/health`` (no database, no token: the framework's own cost);
- ``serve.read``: ``GET /v1/scenes/{id}/hypotheses`` (the first page, 100 hypotheses);
- ``serve.read_all``: the same with ``limit=1000`` (all 800 in one answer);
- ``serve.update``: ``POST /v1/hypotheses/{id}/validations`` with a robot's evidence, spread
  over the scene's hypotheses (each one committed before its answer);

each from ``--clients`` keep-alive clients in threads, bounded by ``--requests`` and
``--seconds``. One JSON line per measurement: requests, errors, req/s, p50 / p99 ms, and the
targets (reads >= 500 req/s with p99 <= 20 ms; updates >= 100/s with p99 <= 50 ms; 0 errors).

The client runs on the same cores as the server, so its own cost is part of the figures: it is
kept lean (`http.client` keep-alive connections, requests pre-built, the body read but not
parsed) and its CPU is reported too. ``server_cpu_ms_per_request`` (the server process's CPU time
over the requests) is the figure that does not depend on how busy the machine is;
``client_cpu_ms_per_request`` is this process's.

Run: ``.venv/bin/python bench/serve.py [--db URL] [--clients 4] [--requests 3000]
[--serve-args "--sqlite-synchronous normal"] [--workers 2]``.
"""

from __future__ import annotations

import argparse
import http.client
import json
import os
import shlex
import statistics
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "api"))
from afford.api.storage.seed import seed_database
from api_helpers import AUTH, LiveServer

TARGETS: dict[str, dict] = {
    "serve.health": {},
    "serve.read": {"rps": 500, "p99_ms": 20},
    "serve.read_all": {},
    "serve.update": {"rps": 100, "p99_ms": 50},
}

# (method, path, body or None) of request i
Request = Callable[[int], tuple[str, str, bytes | None]]


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of process ``pid`` and its live descendants (Linux /proc), seconds:
    with ``--workers N`` the server is a parent and N worker processes."""
    total = 0.0
    todo = [pid]
    while todo:
        p = todo.pop()
        try:
            fields = Path(f"/proc/{p}/stat").read_text().rsplit(")", 1)[1].split()
            kids = Path(f"/proc/{p}/task/{p}/children").read_text().split()
        except OSError:  # it exited between the two reads
            continue
        total += (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
        todo += [int(k) for k in kids]
    return total


def run(
    name: str,
    port: int,
    make_request: Request,
    expect: int,
    *,
    clients: int,
    requests: int,
    seconds: float,
    pid: int,
) -> dict:
    latencies: list[float] = []
    errors = [0]
    lock = threading.Lock()
    counter = iter(range(requests))
    deadline = time.monotonic() + seconds
    headers = {**AUTH, "Content-Type": "application/json"}

    def worker() -> None:
        conn = http.client.HTTPConnection("127.0.0.1", port, timeout=10)
        mine: list[float] = []
        bad = 0
        while time.monotonic() < deadline:
            with lock:
                i = next(counter, None)
            if i is None:
                break
            method, path, body = make_request(i)
            t0 = time.perf_counter()
            try:
                conn.request(method, path, body=body, headers=headers)
                resp = conn.getresponse()
                resp.read()
                ok = resp.status == expect
            except (OSError, http.client.HTTPException):
                conn.close()
                conn = http.client.HTTPConnection("127.0.0.1", port, timeout=10)
                ok = False
            mine.append(time.perf_counter() - t0)
            bad += 0 if ok else 1
        conn.close()
        with lock:
            latencies.extend(mine)
            errors[0] += bad

    threads = [threading.Thread(target=worker) for _ in range(clients)]
    cpu0, own0 = cpu_seconds(pid), time.process_time()
    t0 = time.perf_counter()
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    wall = time.perf_counter() - t0
    cpu, own = cpu_seconds(pid) - cpu0, time.process_time() - own0
    lat = sorted(latencies)
    p = lambda q: 1000 * lat[min(len(lat) - 1, int(q * len(lat)))]  # noqa: E731
    n = max(1, len(lat))
    out = {
        "bench": name,
        "requests": len(lat),
        "errors": errors[0],
        "clients": clients,
        "seconds": round(wall, 3),
        "rps": round(len(lat) / wall, 1),
        "p50_ms": round(p(0.50), 2),
        "p99_ms": round(p(0.99), 2),
        "mean_ms": round(1000 * statistics.fmean(lat), 2),
        # the server's own CPU per request: 1000 / this is what one free core would serve
        "server_cpu_ms_per_request": round(1000 * cpu / n, 3),
        "client_cpu_ms_per_request": round(1000 * own / n, 3),
        "load_average_1m": round(os.getloadavg()[0], 2),
        "target": TARGETS[name],
    }
    tgt = TARGETS[name]
    if tgt:
        out["meets_target"] = (
            out["rps"] >= tgt["rps"] and out["p99_ms"] <= tgt["p99_ms"] and errors[0] == 0
        )
    print(json.dumps(out), flush=True)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--db", help="database URL (default: a temp SQLite file)")
    ap.add_argument("--clients", type=int, default=4)
    ap.add_argument("--requests", type=int, default=3000, help="per measurement (at most)")
    ap.add_argument("--seconds", type=float, default=20.0, help="per measurement (at most)")
    ap.add_argument("--primitives", type=int, default=500)
    ap.add_argument("--serve-args", default="", help="extra options of afford serve")
    ap.add_argument("--workers", type=int, default=1, help="afford serve --workers N")
    ap.add_argument("--label", default="", help="copied into every line (e.g. before/after)")
    ap.add_argument(
        "--only",
        default="health,read,read_all,update",
        help="comma-separated: health (the framework's floor), read, read_all, update",
    )
    args = ap.parse_args()
    only = set(args.only.split(","))

    with tempfile.TemporaryDirectory(prefix="afford-bench-") as tmp:
        db_url = args.db or f"sqlite:///{tmp}/bench.db"
        scene = seed_database(db_url, args.primitives)
        extra = tuple(shlex.split(args.serve_args))
        if args.workers != 1:
            extra += ("--workers", str(args.workers))
        server = LiveServer(db_url, Path(tmp) / "data", extra=extra).start(timeout=180)
        try:
            conn = http.client.HTTPConnection("127.0.0.1", server.port, timeout=30)
            conn.request("GET", f"/v1/scenes/{scene}/hypotheses?limit=1000", headers=AUTH)
            ids = [h["id"] for h in json.loads(conn.getresponse().read())["items"]]
            conn.close()
            print(json.dumps({"bench": "serve.setup", "primitives": args.primitives,
                              "hypotheses": len(ids), "db": db_url.split(":")[0],
                              "serve_args": args.serve_args, "workers": args.workers,
                              "label": args.label}))  # fmt: skip
            path = f"/v1/scenes/{scene}/hypotheses"
            common = {
                "clients": args.clients,
                "seconds": args.seconds,
                "pid": server.proc.pid,  # type: ignore[union-attr]
            }
            body = json.dumps(
                {"evidence": {"strategy": "1a", "decision": "validated", "reason": "bench"}}
            ).encode()
            plan: list[tuple[str, Request, int, int]] = [
                ("health", lambda i: ("GET", "/v1/health", None), 200, args.requests),
                ("read", lambda i: ("GET", path, None), 200, args.requests),
                (
                    "read_all",
                    lambda i: ("GET", f"{path}?limit=1000", None),
                    200,
                    max(1, args.requests // 5),
                ),
                (
                    "update",
                    lambda i: (
                        "POST",
                        f"/v1/hypotheses/{ids[(i * 7919) % len(ids)]}/validations",
                        body,
                    ),
                    201,
                    max(1, args.requests // 3),
                ),
            ]
            for name, req, expect, n in plan:
                if name in only:
                    run(f"serve.{name}", server.port, req, expect, requests=n, **common)
        finally:
            server.stop()


if __name__ == "__main__":
    main()
