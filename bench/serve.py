"""The HTTP service on loopback: throughput and latency of reads and of confidence updates.

A 500-primitive scene (synthetic primitives and the real rules, 800 hypotheses, inserted through
the storage layer) is served by ``afford serve`` in a subprocess on 127.0.0.1; then

- ``serve.read``: ``GET /v1/scenes/{id}/hypotheses`` (the first page, 100 hypotheses);
- ``serve.read_all``: the same with ``limit=1000`` (all 800 in one answer);
- ``serve.update``: ``POST /v1/hypotheses/{id}/validations`` with a robot's evidence, spread
  over the scene's hypotheses (each one committed before its answer);

each from ``--clients`` keep-alive clients in threads, bounded by ``--requests`` and
``--seconds``. One JSON line per measurement: requests, errors, req/s, p50 / p99 ms, and the
targets (reads >= 500 req/s with p99 <= 20 ms; updates >= 100/s with p99 <= 50 ms; 0 errors).
The client runs on the same cores as the server, so its own cost is part of the figures;
``server_cpu_ms_per_request`` (the server process's CPU time over the requests) is the figure
that does not depend on how busy the machine is.

Run: ``.venv/bin/python bench/serve.py [--db URL] [--clients 4] [--requests 3000]``.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
import threading
import time
from pathlib import Path

import httpx2

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "api"))
from afford.api.storage.seed import seed_database
from api_helpers import AUTH, LiveServer

TARGETS = {
    "serve.read": {"rps": 500, "p99_ms": 20},
    "serve.read_all": {},
    "serve.update": {"rps": 100, "p99_ms": 50},
}


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of process ``pid`` (Linux /proc), seconds."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def run(
    name: str, url: str, make_request, *, clients: int, requests: int, seconds: float, pid: int
):
    latencies: list[float] = []
    errors = [0]
    lock = threading.Lock()
    counter = iter(range(requests))
    deadline = time.monotonic() + seconds

    def worker() -> None:
        with httpx2.Client(base_url=url, headers=AUTH, timeout=10) as c:
            while time.monotonic() < deadline:
                with lock:
                    i = next(counter, None)
                if i is None:
                    return
                t0 = time.perf_counter()
                try:
                    ok = make_request(c, i)
                except httpx2.HTTPError:
                    ok = False
                dt = time.perf_counter() - t0
                with lock:
                    latencies.append(dt)
                    errors[0] += 0 if ok else 1

    threads = [threading.Thread(target=worker) for _ in range(clients)]
    cpu0 = cpu_seconds(pid)
    t0 = time.perf_counter()
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    wall = time.perf_counter() - t0
    cpu = cpu_seconds(pid) - cpu0
    lat = sorted(latencies)
    p = lambda q: 1000 * lat[min(len(lat) - 1, int(q * len(lat)))]  # noqa: E731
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
        "server_cpu_ms_per_request": round(1000 * cpu / max(1, len(lat)), 3),
        "load_average_1m": round(os.getloadavg()[0], 2),
        "target": TARGETS[name],
    }
    tgt = TARGETS[name]
    if tgt:
        out["meets_target"] = (
            out["rps"] >= tgt["rps"] and out["p99_ms"] <= tgt["p99_ms"] and errors[0] == 0
        )
    print(json.dumps(out), flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--db", help="database URL (default: a temp SQLite file)")
    ap.add_argument("--clients", type=int, default=4)
    ap.add_argument("--requests", type=int, default=3000, help="per measurement (at most)")
    ap.add_argument("--seconds", type=float, default=20.0, help="per measurement (at most)")
    ap.add_argument("--primitives", type=int, default=500)
    args = ap.parse_args()

    with tempfile.TemporaryDirectory(prefix="afford-bench-") as tmp:
        db_url = args.db or f"sqlite:///{tmp}/bench.db"
        scene = seed_database(db_url, args.primitives)
        server = LiveServer(db_url, Path(tmp) / "data").start()
        try:
            with httpx2.Client(base_url=server.url, headers=AUTH) as c:
                ids = [
                    h["id"]
                    for h in c.get(f"/v1/scenes/{scene}/hypotheses?limit=1000").json()["items"]
                ]
            print(json.dumps({"bench": "serve.setup", "primitives": args.primitives,
                              "hypotheses": len(ids), "db": db_url.split(":")[0]}))  # fmt: skip
            path = f"/v1/scenes/{scene}/hypotheses"
            common = {
                "clients": args.clients,
                "requests": args.requests,
                "seconds": args.seconds,
                "pid": server.proc.pid,  # type: ignore[union-attr]
            }
            run("serve.read", server.url, lambda c, i: c.get(path).status_code == 200, **common)
            run(
                "serve.read_all",
                server.url,
                lambda c, i: c.get(path, params={"limit": 1000}).status_code == 200,
                **{**common, "requests": max(1, args.requests // 5)},
            )
            body = {"evidence": {"strategy": "1a", "decision": "validated", "reason": "bench"}}
            run(
                "serve.update",
                server.url,
                lambda c, i: (
                    c.post(
                        f"/v1/hypotheses/{ids[(i * 7919) % len(ids)]}/validations", json=body
                    ).status_code
                    == 201
                ),
                **{**common, "requests": max(1, args.requests // 3)},
            )
        finally:
            server.stop()


if __name__ == "__main__":
    main()
