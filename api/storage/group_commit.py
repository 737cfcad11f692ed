"""Group commit: updates that arrive while a commit is in flight share the next transaction.

On SQLite with ``synchronous=FULL`` every commit waits for an ``fsync`` of the write-ahead log
(4-8 ms on this machine's disk, far more on a busy one), and writers take turns: with one
transaction per update, an update queued behind k others waits for k fsyncs. Group commit
(DeWitt et al., "Implementation techniques for main memory database systems", SIGMOD 1984;
the writer queue of LevelDB's ``DBImpl::Write``) lets the updates waiting behind a commit run
together in the next transaction, one fsync for all of them.

The queue: a caller appends its ``work`` and waits until either it is done or it is at the front.
The front one (the leader) takes up to ``max_members`` queued works, runs each in its own
``SAVEPOINT`` of one write transaction (a work that raises is rolled back to its savepoint and
gets its exception; the others go on), commits, and only then marks every member done and
wakes them and the next leader. So no caller returns before the transaction holding its work
is committed (and, with ``synchronous=FULL``, synced): nothing acknowledged is lost. The members
run one after another in arrival order inside the transaction, each seeing the ones before it,
so updates of one row still serialise. If the commit fails, every member that had succeeded
gets the commit's exception instead of its result.

Where we depart from LevelDB: a member is arbitrary Python (the update's read, decision and
writes), not a prepared batch of puts, hence the savepoints; and the leader runs in the thread of
one of the requests (no writer thread, no hand-over while the queue is empty).
"""

from __future__ import annotations

import contextlib
import itertools
import threading
from collections import deque
from collections.abc import Callable
from typing import Any, Generic, TypeVar

from sqlalchemy.orm import Session

T = TypeVar("T")


class _Member(Generic[T]):
    __slots__ = ("done", "error", "result", "turn", "work")

    def __init__(self, work: Callable[[Session], T], mutex: threading.Lock) -> None:
        self.work = work
        self.turn = threading.Condition(mutex)  # notified when done or at the front
        self.done = False
        self.result: T | None = None
        self.error: BaseException | None = None


class GroupCommit:
    """Run works in shared write transactions: ``run(work)`` returns ``work(session)`` once the
    transaction that ran it is committed.

    ``begin()`` opens one write transaction (a context manager yielding a session, committed
    when the block exits without an exception: `Database.write`). ``transactions`` and
    ``members`` count the transactions committed or attempted and the works they ran.
    """

    def __init__(
        self,
        begin: Callable[[], contextlib.AbstractContextManager[Session]],
        *,
        max_members: int = 64,
    ) -> None:
        if max_members < 1:
            raise ValueError("max_members: expected at least 1")
        self._begin = begin
        self.max_members = max_members
        self._mutex = threading.Lock()
        self._queue: deque[_Member[Any]] = deque()
        self.transactions = 0
        self.members = 0

    def waiting(self) -> int:
        """Works queued or running (the leader's included)."""
        with self._mutex:
            return len(self._queue)

    def run(self, work: Callable[[Session], T]) -> T:
        """``work(session)`` in a shared write transaction; its result once committed.

        Raises what ``work`` raised (its writes rolled back, the other members' kept), or what
        the commit raised (nothing of the transaction kept).
        """
        me: _Member[T] = _Member(work, self._mutex)
        with self._mutex:
            self._queue.append(me)
            while not me.done and self._queue[0] is not me:
                me.turn.wait()
            batch = None if me.done else list(itertools.islice(self._queue, self.max_members))
        if batch is not None:
            try:
                self._commit(batch)
            finally:
                with self._mutex:
                    for member in batch:
                        self._queue.popleft()
                        member.done = True
                        member.turn.notify()
                    if self._queue:
                        self._queue[0].turn.notify()  # the next leader
        if me.error is not None:
            raise me.error
        return me.result  # type: ignore[return-value]

    def _commit(self, batch: list[_Member[Any]]) -> None:
        self.transactions += 1
        self.members += len(batch)
        try:
            with self._begin() as session:
                self._apply(session, batch)
        except BaseException as exc:  # the commit (or the transaction) failed: nobody's kept
            for member in batch:
                if member.error is None:
                    member.result, member.error = None, exc
            if not isinstance(exc, Exception):
                raise

    @staticmethod
    def _apply(session: Session, batch: list[_Member[Any]]) -> None:
        """Each member's work in its own savepoint, in order (before the commit)."""
        if len(batch) == 1:  # alone: a failure rolls the transaction back, no savepoint needed
            batch[0].result = batch[0].work(session)
            return
        for member in batch:
            savepoint = session.begin_nested()
            try:
                member.result = member.work(session)
            except Exception as exc:
                savepoint.rollback()
                member.error = exc
            else:
                savepoint.commit()
