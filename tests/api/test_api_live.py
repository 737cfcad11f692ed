"""A live server (``afford serve`` in a subprocess on a loopback port): SIGKILL mid-upload and
after acknowledged updates, restart, check; many clients updating one hypothesis at once."""

from __future__ import annotations

import itertools
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import httpx2
import pytest
from api_helpers import AUTH, LiveServer, seed_database

pytestmark = pytest.mark.slow


def evidence(i: int) -> dict:
    decision = "validated" if i % 3 else "refuted"
    return {"evidence": {"strategy": "1a", "decision": decision, "reason": f"trial {i}"}}


@pytest.fixture
def server(db_url: str, tmp_path: Path, request: pytest.FixtureRequest):
    scene = seed_database(db_url)
    extra = tuple(getattr(request, "param", ()))
    live = LiveServer(db_url, tmp_path / "data", extra=extra).start()
    yield live, scene
    live.stop()


def support_ids(url: str, scene: int) -> list[int]:
    r = httpx2.get(
        f"{url}/v1/scenes/{scene}/hypotheses", headers=AUTH, params={"affordance": "Support"}
    )
    return [h["id"] for h in r.json()["items"]]


def test_sigkill_mid_upload_and_restart(server, tmp_path: Path) -> None:
    live, scene = server
    hids = support_ids(live.url, scene)[:3]
    acknowledged: dict[int, list[dict]] = {h: [] for h in hids}
    with httpx2.Client(base_url=live.url, headers=AUTH, timeout=30) as c:
        for i in range(30):
            hid = hids[i % len(hids)]
            r = c.post(f"/v1/hypotheses/{hid}/validations", json=evidence(i),
                       headers={"Idempotency-Key": f"ack-{i}"})  # fmt: skip
            assert r.status_code == 201, r.text
            acknowledged[hid].append(r.json())

    # an upload that stalls half-way; SIGKILL the server while it streams
    halfway = threading.Event()
    boundary = "b0undary"

    def body():
        yield (f'--{boundary}\r\nContent-Disposition: form-data; name="file"; '
               'filename="big.npy"\r\n\r\n').encode()  # fmt: skip
        for k in range(400):
            yield b"\0" * 65536
            if k == 100:
                halfway.set()
                time.sleep(0.3)
        yield f"\r\n--{boundary}--\r\n".encode()

    def upload() -> None:
        try:
            httpx2.post(
                f"{live.url}/v1/scenes",
                headers={**AUTH, "Content-Type": f"multipart/form-data; boundary={boundary}"},
                content=body(),
                timeout=30,
            )
        except httpx2.HTTPError:
            pass  # the server died under it: expected

    thread = threading.Thread(target=upload)
    thread.start()
    assert halfway.wait(30)
    time.sleep(0.1)
    tmp_dir = live.data / "tmp"
    assert any(tmp_dir.iterdir()), "the upload should be on its way to disk"
    live.kill()
    thread.join(30)
    assert any(tmp_dir.iterdir())  # the half-written temp file is left behind by SIGKILL

    live.start()  # same port, database and data folder
    assert list(tmp_dir.iterdir()) == []  # stale temp files cleaned at start
    with httpx2.Client(base_url=live.url, headers=AUTH, timeout=30) as c:
        scenes = c.get("/v1/scenes").json()["items"]
        assert [s["id"] for s in scenes] == [scene]  # no half-registered scene
        assert [p.name for p in (live.data / "scenes").iterdir()] == []
        for hid, acks in acknowledged.items():
            detail = c.get(f"/v1/hypotheses/{hid}").json()
            assert detail["n_evidence"] == len(acks)
            assert [e["id"] for e in detail["evidence"]] == [a["evidence_id"] for a in acks]
            assert detail["confidence"] == acks[-1]["confidence_after"]
        # a retry after the restart is still recognised
        again = c.post(f"/v1/hypotheses/{hids[0]}/validations", json=evidence(0),
                       headers={"Idempotency-Key": "ack-0"})  # fmt: skip
        assert again.headers.get("idempotent-replayed") == "true"
        assert again.json() == acknowledged[hids[0]][0]


@pytest.mark.parametrize(
    "server", [(), ("--sqlite-synchronous", "normal")], indirect=True, ids=["full", "normal"]
)
def test_sigkill_after_acknowledged_updates(server) -> None:
    """Updates from many clients, SIGKILL while they run: each answered one is there after
    (with SQLite's synchronous=normal too: it gives up durability against an OS crash, not
    against the kill of the server)."""
    live, scene = server
    hid = support_ids(live.url, scene)[0]
    acked: list[dict] = []
    lock = threading.Lock()
    stop = threading.Event()

    def client(k: int) -> None:
        with httpx2.Client(base_url=live.url, headers=AUTH, timeout=10) as c:
            for i in range(200):
                if stop.is_set():
                    return
                try:
                    r = c.post(f"/v1/hypotheses/{hid}/validations", json=evidence(i))
                except httpx2.HTTPError:
                    return
                if r.status_code == 201:
                    with lock:
                        acked.append(r.json())

    with ThreadPoolExecutor(4) as pool:
        futures = [pool.submit(client, k) for k in range(4)]
        deadline = time.monotonic() + 30
        while len(acked) < 20 and time.monotonic() < deadline:
            time.sleep(0.02)
        live.kill()
        stop.set()
        for f in futures:
            f.result()
    assert len(acked) >= 20
    live.start()
    detail = httpx2.get(f"{live.url}/v1/hypotheses/{hid}", headers=AUTH).json()
    stored = {e["id"] for e in detail["evidence"]}
    assert {a["evidence_id"] for a in acked} <= stored
    # committed but killed before its answer went out: at most one per client
    assert len(acked) <= len(stored) <= len(acked) + 4


def test_many_clients_update_one_hypothesis(server) -> None:
    live, scene = server
    hid = support_ids(live.url, scene)[0]
    n_clients, per_client = 8, 10

    def client(k: int) -> list[dict]:
        out = []
        with httpx2.Client(base_url=live.url, headers=AUTH, timeout=30) as c:
            for i in range(per_client):
                key = f"c{k}-{i}"
                for _ in range(2):  # every request sent twice: the retry must not count
                    r = c.post(f"/v1/hypotheses/{hid}/validations", json=evidence(k + i),
                               headers={"Idempotency-Key": key})  # fmt: skip
                    assert r.status_code == 201, r.text
                out.append(r.json())
        return out

    with ThreadPoolExecutor(n_clients) as pool:
        results = [r for rs in pool.map(client, range(n_clients)) for r in rs]
    detail = httpx2.get(f"{live.url}/v1/hypotheses/{hid}", headers=AUTH).json()
    n = n_clients * per_client
    assert detail["n_evidence"] == n
    assert detail["version"] == 1 + n
    chain = detail["evidence"]
    assert len({e["id"] for e in chain}) == n
    # serialised: each update started from the confidence the previous one left
    assert chain[0]["confidence_before"] == pytest.approx(0.5)
    for prev, cur in itertools.pairwise(chain):
        assert cur["confidence_before"] == pytest.approx(prev["confidence_after"])
    assert detail["confidence"] == pytest.approx(chain[-1]["confidence_after"])
    assert sorted(r["evidence_id"] for r in results) == sorted(e["id"] for e in chain)


def children_of(pid: int) -> list[int]:
    """Live processes whose parent is ``pid`` (Linux /proc)."""
    out = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid and fields[0] != "Z":
            out.append(int(stat.parent.name))
    return out


@pytest.mark.parametrize("workers", [1, 2])
def test_sigkill_mid_extraction_leaves_no_worker_and_the_job_runs_after_restart(
    db_url: str, tmp_path: Path, workers: int
) -> None:
    """With ``--workers 2`` the server processes go with their killed parent too, and the job
    the parent was running is queued again (once) and runs after the restart."""
    from afford.geometry.synthetic import make_scene, save_scene
    from api_helpers import zip_folder

    folder = tmp_path / "scene"
    save_scene(make_scene("obstacle", n_views=1, width=320, height=240), folder)
    live = LiveServer(db_url, tmp_path / "data", extra=("--workers", str(workers))).start()
    try:
        servers = set(children_of(live.proc.pid))  # --workers 2: uvicorn's processes
        assert len(servers) >= (2 if workers == 2 else 0)
        with httpx2.Client(base_url=live.url, headers=AUTH, timeout=30) as c:
            files = {"file": ("obstacle.zip", zip_folder(folder, prefix="o/"), "application/zip")}
            created = c.post("/v1/scenes", files=files).json()
            deadline = time.monotonic() + 60
            while not set(children_of(live.proc.pid)) - servers and time.monotonic() < deadline:
                time.sleep(0.02)
            assert set(children_of(live.proc.pid)) - servers, "no extraction process started"
            children = children_of(live.proc.pid)
        live.kill()
        # each notices within 0.5 s once its start-up (imports) is over: slow on a loaded machine
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and any(_alive(w) for w in children):
            time.sleep(0.1)
        left = [w for w in children if _alive(w)]
        assert not left, f"processes {left} outlived their killed server"

        live.start()  # same database and data: the interrupted job is queued again
        with httpx2.Client(base_url=live.url, headers=AUTH, timeout=30) as c:
            deadline = time.monotonic() + 180
            while time.monotonic() < deadline:
                job = c.get(f"/v1/jobs/{created['job']}").json()
                if job["state"] in ("done", "failed"):
                    break
                time.sleep(0.2)
            assert job["state"] == "done", job
            assert c.get(f"/v1/scenes/{created['id']}").json()["n_hypotheses"] > 0
    finally:
        live.stop()


def _alive(pid: int) -> bool:
    """``pid`` runs (not a zombie)."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return False
    return fields[0] != "Z"
