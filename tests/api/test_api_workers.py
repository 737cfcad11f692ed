"""``afford serve --workers 2``: jobs claimed once across processes, a rule set replaced in one
worker used by the other, no lost update when both workers post to one hypothesis.

Which worker serves a connection is read from Linux's /proc (the server-side socket of the
connection, then the worker holding it), so each test talks to both workers on purpose.
(Kill and restart with 2 workers: tests/api/test_api_live.py.)
"""

from __future__ import annotations

import http.client
import itertools
import json
import os
import subprocess
import sys
import textwrap
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest
from api_helpers import AUTH, TOKEN, LiveServer, seed_database

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc"),
]


def children_of(pid: int) -> list[int]:
    return [int(k) for k in Path(f"/proc/{pid}/task/{pid}/children").read_text().split()]


def serving_pid(conn: http.client.HTTPConnection, server_port: int, pids: list[int]) -> int:
    """The process holding the server side of ``conn`` (after one request on it)."""
    client_port = conn.sock.getsockname()[1]
    inode = None
    for line in Path("/proc/net/tcp").read_text().splitlines()[1:]:
        f = line.split()
        local, remote = int(f[1].split(":")[1], 16), int(f[2].split(":")[1], 16)
        if local == server_port and remote == client_port:
            inode = f[9]
    assert inode is not None, "no server-side socket for the connection"
    for pid in pids:
        for fd in Path(f"/proc/{pid}/fd").iterdir():
            try:
                if os.readlink(fd) == f"socket:[{inode}]":
                    return pid
            except OSError:
                continue
    raise AssertionError(f"no process of {pids} holds the connection")


def pinned(live: LiveServer, per_worker: int) -> dict[int, list[http.client.HTTPConnection]]:
    """``per_worker`` keep-alive connections to each of the server's 2 worker processes."""
    pids = children_of(live.proc.pid)  # type: ignore[union-attr]
    got: dict[int, list[http.client.HTTPConnection]] = {}
    extra = []
    for _ in range(300):
        conn = http.client.HTTPConnection("127.0.0.1", live.port, timeout=30)
        conn.request("GET", "/v1/health")
        assert conn.getresponse().read()
        mine = got.setdefault(serving_pid(conn, live.port, pids), [])
        (mine if len(mine) < per_worker else extra).append(conn)
        if len(got) == 2 and all(len(v) == per_worker for v in got.values()):
            break
    for conn in extra:
        conn.close()
    assert len(got) == 2 and all(len(v) == per_worker for v in got.values()), {
        pid: len(v) for pid, v in got.items()
    }
    return got


def call(conn, method: str, path: str, body: bytes | None = None) -> tuple[int, dict | str]:
    conn.request(method, path, body=body, headers={**AUTH, "Content-Type": "application/json"})
    r = conn.getresponse()
    data = r.read().decode()
    try:
        return r.status, json.loads(data)
    except ValueError:
        return r.status, data


@pytest.fixture
def two_workers(db_url: str, tmp_path: Path):
    scene = seed_database(db_url)
    live = LiveServer(db_url, tmp_path / "data", extra=("--workers", "2")).start()
    yield live, scene
    live.stop()


def test_a_rule_set_put_in_one_worker_is_used_by_the_other(two_workers) -> None:
    from afford.resources import builtin_rules

    live, scene = two_workers
    (a, *_), (b, *_) = pinned(live, 1).values()
    listing = f"/v1/scenes/{scene}/hypotheses?class=Gripper"
    for conn in (a, b):  # both compile the rule set as it is: no class Gripper
        status, body = call(conn, "GET", listing)
        assert status == 422 and body["errors"][0]["field"] == "query.class", body
    text = builtin_rules("whole_body.aff").read_text()
    text += '\nclass Gripper is Manipulation {\n  enables = "picking it up"\n}\n'
    status, body = call(a, "PUT", "/v1/rulesets/whole_body", text.encode())
    assert status == 200 and body["version"] == 2, body
    status, body = call(b, "GET", listing)  # the other process sees version 2
    assert status == 200 and body == {"items": [], "next": None}, body
    status, body = call(b, "GET", "/v1/rulesets")
    assert [r["version"] for r in body["items"] if r["name"] == "whole_body"] == [2]


def test_no_lost_update_when_both_workers_post_to_one_hypothesis(two_workers) -> None:
    live, scene = two_workers
    conns = [c for cs in pinned(live, 3).values() for c in cs]
    status, page = call(conns[0], "GET", f"/v1/scenes/{scene}/hypotheses?affordance=Support")
    assert status == 200
    hid = page["items"][0]["id"]
    per_client = 8

    def client(conn) -> list[int]:
        out = []
        for i in range(per_client):
            decision = "validated" if i % 3 else "refuted"
            ev = {"strategy": "1a", "decision": decision, "reason": f"trial {i}"}
            body = json.dumps({"evidence": ev}).encode()
            status, answer = call(conn, "POST", f"/v1/hypotheses/{hid}/validations", body)
            assert status == 201, answer
            out.append(answer["evidence_id"])
        return out

    with ThreadPoolExecutor(len(conns)) as pool:
        acked = [e for es in pool.map(client, conns) for e in es]
    status, detail = call(conns[0], "GET", f"/v1/hypotheses/{hid}")
    assert status == 200
    n = len(conns) * per_client
    assert detail["n_evidence"] == n and detail["version"] == 1 + n
    chain = detail["evidence"]
    assert sorted(e["id"] for e in chain) == sorted(acked)
    for prev, cur in itertools.pairwise(chain):  # each update began where the last one ended
        assert cur["confidence_before"] == pytest.approx(prev["confidence_after"])
    assert detail["confidence"] == pytest.approx(chain[-1]["confidence_after"])


CLAIMER = textwrap.dedent(
    """
    import json, sys, time
    from afford.api.storage import Database, repo
    db = Database(sys.argv[1])
    while time.time() < float(sys.argv[2]):  # start together
        time.sleep(0.001)
    claimed = []
    while True:
        with db.write() as s:
            job = repo.claim_next_job(s)
        if job is None:
            break
        claimed.append(job.job_id)
    print(json.dumps(claimed))
    """
)


def test_each_queued_job_is_claimed_by_one_process(db_url: str, tmp_path: Path) -> None:
    import time

    from afford.api.storage import Database, repo

    db = Database(db_url)
    db.upgrade()
    jobs = []
    with db.write() as s:
        for k in range(60):
            _, job = repo.create_scene(
                s, key=f"k{k}", name=f"s{k}.npy", kind="cloud", input_path="s.npy",
                options={}, ruleset=None,
            )  # fmt: skip
            jobs.append(job)
    db.dispose()
    start = str(time.time() + 3.0)
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", CLAIMER, db_url, start], stdout=subprocess.PIPE, text=True
        )
        for _ in range(3)
    ]
    claims = [json.loads(p.communicate(timeout=120)[0]) for p in procs]
    assert all(p.returncode == 0 for p in procs)
    every = [j for c in claims for j in c]
    assert sorted(every) == sorted(jobs)  # each job once, none twice, none left


@pytest.mark.parametrize("source", ["AFFORD_TOKEN", "--token-file"])
def test_the_token_is_in_no_worker_environment(source: str, tmp_path: Path) -> None:
    """The workers get the token by the path of a file (the user's --token-file, or one of mode
    600 the parent writes and removes), not in their environment; writes work on both."""
    from afford.api.workers import ENV

    url = f"sqlite:///{tmp_path / 'afford.db'}"
    scene = seed_database(url, 20)
    env = {k: v for k, v in os.environ.items() if k != "AFFORD_TOKEN"}
    extra: tuple[str, ...] = ("--workers", "2")
    if source == "--token-file":
        given = tmp_path / "token"
        given.write_text(TOKEN + "\n")
        extra += ("--token-file", str(given))
    else:
        env["AFFORD_TOKEN"] = TOKEN
    live = LiveServer(url, tmp_path / "data", extra=extra, env=env).start()
    try:
        conns = pinned(live, 1)
        files = set()
        for pid, (conn,) in conns.items():
            environ = Path(f"/proc/{pid}/environ").read_bytes()
            assert TOKEN.encode() not in environ
            settings = dict(v.split(b"=", 1) for v in environ.split(b"\0") if b"=" in v)
            doc = json.loads(settings[ENV.encode()])
            assert doc["settings"]["token"] is None
            files.add(doc["token_file"])
            status, page = call(conn, "GET", f"/v1/scenes/{scene}/hypotheses?affordance=Support")
            assert status == 200
            ev = {"evidence": {"strategy": "1a", "decision": "validated", "reason": str(pid)}}
            status, answer = call(
                conn, "POST", f"/v1/hypotheses/{page['items'][0]['id']}/validations",
                json.dumps(ev).encode(),
            )  # fmt: skip
            assert status == 201, answer
        (path,) = files
        if source == "--token-file":
            assert path == str(given)
        else:
            assert Path(path).parent == tmp_path / "data" / "tmp"
            assert Path(path).stat().st_mode & 0o777 == 0o600
    finally:
        live.stop()
    if source == "AFFORD_TOKEN":
        assert not Path(path).exists()  # removed by the parent at its stop
