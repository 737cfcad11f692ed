"""Group commit on SQLite (`afford.api.storage.group_commit`): updates queued behind a commit
share the next transaction, each in its own savepoint; none is answered before that commit.

The batches are made deterministic by holding the leader in its transaction until the others
have queued (in process), or by slowing the first commit of a live server (subprocess).
"""

from __future__ import annotations

import textwrap
import threading
import time
from collections.abc import Callable, Iterator
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import httpx2
import pytest
from afford.api import Settings
from afford.api.app import open_service
from afford.api.problems import Problem
from afford.api.routers import validations as VR
from afford.api.storage.group_commit import GroupCommit
from afford.api.storage.models import IdempotencyRecord, utcnow
from api_helpers import AUTH, TOKEN, LiveServer, seed_database
from sqlalchemy import func, select


def evidence(decision: str = "validated", reason: str = "trial") -> VR.ValidationIn:
    body = {"evidence": {"strategy": "1a", "decision": decision, "reason": reason}}
    return VR.ValidationIn.model_validate(body)


@pytest.fixture
def service(tmp_path: Path) -> Iterator[Any]:
    url = f"sqlite:///{tmp_path / 'afford.db'}"
    seed_database(url, 20)
    svc = open_service(Settings(db_url=url, data_dir=tmp_path / "data", token=TOKEN,
                                run_jobs=False))  # fmt: skip
    yield svc
    svc.db.dispose()


def support_ids(svc: Any) -> list[int]:
    from afford.api.storage.models import Hypothesis

    with svc.db.read() as s:
        rows = s.scalars(
            select(Hypothesis.id).where(Hypothesis.affordance == "Support").order_by(Hypothesis.id)
        )
        return list(rows)


class Batch:
    """Calls queued behind a leader held in its transaction, then released together."""

    def __init__(self, svc: Any) -> None:
        self.group: GroupCommit = svc.db._group
        self.release = threading.Event()
        self.pool = ThreadPoolExecutor(16)
        started = threading.Event()

        def hold(s: Any) -> str:
            started.set()
            assert self.release.wait(30)
            return "leader"

        self.leader = self.pool.submit(self.group.run, hold)
        assert started.wait(30)
        self.futures: list[Any] = []

    def add(self, call: Callable[[], Any]) -> None:
        """Queue ``call`` (in a thread) and wait until it is in the queue: arrival order."""
        n = self.group.waiting()
        self.futures.append(self.pool.submit(call))
        deadline = time.monotonic() + 30
        while self.group.waiting() == n:
            assert time.monotonic() < deadline
            time.sleep(0.005)

    def run(self) -> list[Any]:
        """Release the leader; each call's result, or the exception it raised."""
        before = self.group.transactions
        self.release.set()
        assert self.leader.result(30) == "leader"
        out = []
        for f in self.futures:
            try:
                out.append(f.result(30))
            except Exception as exc:
                out.append(exc)
        self.pool.shutdown()
        # the queued calls ran in one transaction after the leader's
        assert self.group.transactions - before == 1
        return out


def n_evidence(svc: Any, hid: int) -> int:
    with svc.db.read_rows() as c:
        return c.execute(
            select(func.count())
            .select_from(VR._EVIDENCE)
            .where(VR._EVIDENCE.c.hypothesis_id == hid)
        ).scalar_one()


def test_one_failing_update_in_a_batch_does_not_fail_the_others(service) -> None:
    hid, other = support_ids(service)[:2]
    batch = Batch(service)

    def partial_then_fail(s: Any) -> None:  # writes, then fails: its writes must go
        s.add(IdempotencyRecord(key="partial", route="x", request_sha256="0", status=201,
                                response={}, created_at=utcnow()))  # fmt: skip
        s.flush()
        raise RuntimeError("failed after writing")

    post = VR._post
    batch.add(lambda: post(service, hid, evidence("validated", "first"), None))
    batch.add(lambda: post(service, 999_999, evidence(), None))  # 404 in the transaction
    batch.add(lambda: service.db.write_shared(partial_then_fail))
    batch.add(lambda: post(service, hid, evidence("refuted", "second"), "key-1"))
    batch.add(
        lambda: post(service, hid, evidence("validated", "other body"), "key-1")
    )  # key reused: 422
    batch.add(lambda: post(service, hid, evidence("refuted", "second"), "key-1"))  # replay
    batch.add(lambda: post(service, other, evidence(), None))
    first, unknown, partial, second, reused, replay, elsewhere = batch.run()

    assert isinstance(unknown, Problem) and unknown.status == 404
    assert isinstance(partial, RuntimeError)
    assert isinstance(reused, Problem) and reused.status == 422, reused
    assert first.status == second.status == elsewhere.status == 201
    assert replay.replayed and replay.body == second.body
    # in order, each seeing the one before it: no lost update
    assert second.body["confidence_before"] == first.body["confidence_after"]
    assert n_evidence(service, hid) == 2 and n_evidence(service, other) == 1
    with service.db.read() as s:
        assert s.get(IdempotencyRecord, "partial") is None  # rolled back to its savepoint
        assert s.get(IdempotencyRecord, "key-1") is not None


def test_a_failed_commit_answers_no_member(service, monkeypatch) -> None:
    hid = support_ids(service)[0]
    batch = Batch(service)
    apply = GroupCommit._apply
    calls: list[int] = []

    def apply_then_fail(session: Any, members: list[Any]) -> None:
        apply(session, members)  # every member's work ran (and succeeded) ...
        calls.append(len(members))
        if len(members) > 1:
            raise OSError("disk I/O error")  # ... but the commit does not happen

    monkeypatch.setattr(GroupCommit, "_apply", staticmethod(apply_then_fail))
    for k in range(3):
        batch.add(lambda k=k: VR._post(service, hid, evidence(reason=f"r{k}"), f"k{k}"))
    results = batch.run()
    assert calls == [3]  # the leader was in its transaction before the patch
    assert all(isinstance(r, OSError) for r in results), results
    assert n_evidence(service, hid) == 0
    with service.db.read() as s:
        assert s.scalar(select(func.count()).select_from(IdempotencyRecord)) == 0
    # the queue goes on: the next update is its own transaction and commits
    monkeypatch.setattr(GroupCommit, "_apply", staticmethod(apply))
    assert VR._post(service, hid, evidence(), "k0").status == 201
    assert n_evidence(service, hid) == 1


# The server of the next test: its first commit is slow (1 s), so the updates sent meanwhile
# queue up and run as one batch, which the server then kills itself before committing.
LAUNCHER = """
import os, signal, sys, time
from afford.api.storage.group_commit import GroupCommit
from afford.cli import main

apply = GroupCommit._apply
calls = []

def apply_then_die(session, members):
    apply(session, members)
    calls.append(len(members))
    if len(calls) == 1:
        time.sleep(1.0)
    elif len(members) > 1:
        with open({marker!r}, "w") as f:
            f.write(str(len(members)))
        time.sleep(0.3)  # the first batch's answer goes out
        os.kill(os.getpid(), signal.SIGKILL)

GroupCommit._apply = staticmethod(apply_then_die)
sys.exit(main(sys.argv[1:]))
"""


@pytest.mark.slow
def test_sigkill_between_a_batch_and_its_commit_leaves_none_acknowledged(tmp_path: Path) -> None:
    url = f"sqlite:///{tmp_path / 'afford.db'}"
    scene = seed_database(url, 20)
    marker = tmp_path / "killed-batch"
    launcher = tmp_path / "launcher.py"
    launcher.write_text(textwrap.dedent(LAUNCHER.format(marker=str(marker))))
    live = LiveServer(url, tmp_path / "data", launcher=launcher).start()
    try:
        hid = httpx2.get(f"{live.url}/v1/scenes/{scene}/hypotheses", headers=AUTH,
                         params={"affordance": "Support"}).json()["items"][0]["id"]  # fmt: skip

        def post(k: int) -> dict | None:
            body = {"evidence": {"strategy": "1a", "decision": "validated", "reason": f"{k}"}}
            try:
                r = httpx2.post(
                    f"{live.url}/v1/hypotheses/{hid}/validations",
                    json=body,
                    headers={**AUTH, "Idempotency-Key": f"k{k}"},
                    timeout=30,
                )
            except httpx2.HTTPError:
                return None  # the server died under it
            assert r.status_code == 201, r.text
            return r.json()

        with ThreadPoolExecutor(4) as pool:
            first = pool.submit(post, 0)
            time.sleep(0.4)  # inside the first, slow commit
            queued = [pool.submit(post, k) for k in (1, 2, 3)]
            answers = [first.result(60)] + [f.result(60) for f in queued]
        live.proc.wait(30)  # type: ignore[union-attr]
        assert marker.read_text() == "3"  # the three queued updates ran as one batch
        assert answers[0] is not None and answers[1:] == [None, None, None]

        live.start()
        detail = httpx2.get(f"{live.url}/v1/hypotheses/{hid}", headers=AUTH).json()
        assert [e["id"] for e in detail["evidence"]] == [answers[0]["evidence_id"]]
        assert detail["n_evidence"] == 1
    finally:
        live.stop()
