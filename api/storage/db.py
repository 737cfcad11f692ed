"""Engine, sessions and schema upgrade for SQLite (WAL, the embedded default) and PostgreSQL.

Write transactions serialise: on SQLite they start with ``BEGIN IMMEDIATE`` (pysqlite would
otherwise begin lazily, and a read-then-write upgrade fails with "database is locked" whatever
the busy timeout), and the writers of one process queue on a lock before that (SQLite's busy
handler would otherwise poll the file lock with sleeps of up to 100 ms: the tail of the update
latency); on PostgreSQL the repository functions lock the rows they update (``SELECT ... FOR
UPDATE``). Confidence and OAC updates go through `Database.write_shared`: on SQLite, those
queued behind a commit share the next transaction (`group_commit`). Every write commits before
the caller returns. With SQLite ``synchronous=FULL`` (the
default) an answered request survives a power loss; with ``normal`` it survives a kill of the
process but the last commits before an OS crash or power loss may be lost (docs/service.md).
"""

from __future__ import annotations

import contextlib
import os
import threading
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import TypeVar

from sqlalchemy import create_engine, event, inspect
from sqlalchemy.engine import Connection, Engine, make_url
from sqlalchemy.exc import ArgumentError, NoSuchModuleError
from sqlalchemy.orm import Session, sessionmaker

from ..errors import ServiceConfigError
from .group_commit import GroupCommit

try:
    import fcntl as _fcntl
except ImportError:  # Windows
    _fcntl = None  # type: ignore[assignment]

T = TypeVar("T")

MIGRATIONS = Path(__file__).resolve().parent.parent / "migrations"


SQLITE_SYNCHRONOUS = ("full", "normal")


class Database:
    """One engine per service; ``read()`` and ``write()`` hand out sessions in a transaction.

    ``sqlite_synchronous`` is SQLite's ``PRAGMA synchronous`` in WAL mode: ``full`` (fsync of
    the log at every commit) or ``normal`` (fsync at checkpoints only).
    """

    def __init__(self, url: str, *, sqlite_synchronous: str = "full") -> None:
        if sqlite_synchronous not in SQLITE_SYNCHRONOUS:
            raise ServiceConfigError(
                f"--sqlite-synchronous: expected full or normal, got {sqlite_synchronous!r}"
            )
        try:
            parsed = make_url(url)
        except ArgumentError:
            raise ServiceConfigError(
                f"--db: cannot parse {url!r}; expected sqlite:///FILE or "
                "postgresql+psycopg://USER@HOST/DB"
            ) from None
        backend = parsed.get_backend_name()
        if backend not in ("sqlite", "postgresql"):
            raise ServiceConfigError(f"--db: unsupported database {backend!r} (sqlite, postgresql)")
        self.dialect = backend
        try:
            if backend == "sqlite":
                if parsed.database in (None, "", ":memory:"):
                    raise ServiceConfigError("--db: SQLite needs a file (sqlite:///afford.db)")
                self.engine = create_engine(
                    parsed, connect_args={"check_same_thread": False, "timeout": 30}
                )
                _sqlite_events(self.engine, sqlite_synchronous.upper())
            else:
                self.engine = create_engine(
                    parsed, pool_size=10, max_overflow=20, pool_pre_ping=True
                )
        except NoSuchModuleError as exc:
            raise ServiceConfigError(f"--db: {exc}") from None
        self._read = sessionmaker(self.engine, expire_on_commit=False, autoflush=False)
        writer = self.engine.execution_options(afford_write=True)
        self._write = sessionmaker(writer, expire_on_commit=False, autoflush=False)
        # SQLite has one writer at a time: the writers of every process on this file wait here
        # (a thread lock, then a file lock), instead of in SQLite's sleeping busy handler
        self._writer: contextlib.AbstractContextManager[object] = (
            WriterLock(Path(str(parsed.database) + ".lock"))
            if backend == "sqlite"
            else contextlib.nullcontext()
        )
        # SQLite: updates queued behind a commit share the next one (one fsync for all);
        # PostgreSQL: one transaction each (row locks let them run at once, and the server
        # already shares one WAL flush among concurrent commits)
        self._group = GroupCommit(self.write) if backend == "sqlite" else None

    @contextlib.contextmanager
    def read(self) -> Iterator[Session]:
        """A session for reads (objects stay readable after the block: no expiry on commit)."""
        with self._read() as session, session.begin():
            yield session

    @contextlib.contextmanager
    def read_rows(self) -> Iterator[Connection]:
        """A bare connection in a read transaction: Core queries without an ORM session."""
        with self.engine.connect() as conn, conn.begin():
            yield conn

    @contextlib.contextmanager
    def write(self) -> Iterator[Session]:
        """A write transaction, committed when the block exits without an exception."""
        with self._writer, self._write() as session, session.begin():
            yield session

    def write_shared(self, work: Callable[[Session], T]) -> T:
        """``work(session)`` in a write transaction, its result returned once committed.

        On SQLite the transaction may be shared with concurrent callers (`GroupCommit`: each
        work in its own savepoint, one commit for all); on PostgreSQL it is the caller's own.
        """
        if self._group is None:
            with self.write() as s:
                return work(s)
        return self._group.run(work)

    def lock(self, stmt):
        """``stmt`` with ``FOR UPDATE`` where the database has row locks (PostgreSQL)."""
        return stmt.with_for_update() if self.dialect == "postgresql" else stmt

    def upgrade(self) -> str:
        """Bring the schema to the newest revision; refuse a database this afford cannot read.

        Returns the revision now in force.
        """
        from alembic import command
        from alembic.config import Config
        from alembic.runtime.migration import MigrationContext
        from alembic.script import ScriptDirectory

        cfg = Config()
        cfg.set_main_option("script_location", str(MIGRATIONS))
        script = ScriptDirectory.from_config(cfg)
        known = {rev.revision for rev in script.walk_revisions()}
        head = script.get_current_head()
        with self.engine.connect() as conn:
            current = MigrationContext.configure(conn).get_current_revision()
            tables = set(inspect(conn).get_table_names())
        where = self.engine.url.render_as_string(hide_password=True)
        if current is not None and current not in known:
            raise ServiceConfigError(
                f"{where}: schema revision {current!r} is newer than this afford knows "
                f"(newest: {head!r}); upgrade afford or point --db at another database"
            )
        if current is None and tables - {"alembic_version"}:
            raise ServiceConfigError(
                f"{where}: has tables ({', '.join(sorted(tables)[:5])}) but no afford schema "
                "version; point --db at an empty or afford database"
            )
        if current != head:
            with self.engine.begin() as conn:
                cfg.attributes["connection"] = conn
                command.upgrade(cfg, "head")
        return str(head)

    def revision(self) -> str:
        """The schema revision in force (a worker's check that its parent upgraded the schema)."""
        from alembic.runtime.migration import MigrationContext

        with self.engine.connect() as conn:
            current = MigrationContext.configure(conn).get_current_revision()
        if current is None:
            raise ServiceConfigError("the database has no afford schema (start afford serve)")
        return str(current)

    def dispose(self) -> None:
        self.engine.dispose()
        if isinstance(self._writer, WriterLock):
            self._writer.close()


class WriterLock:
    """The SQLite writers of all processes on one database file, one at a time.

    The threads of a process queue on a `threading.Lock`; the holder then takes an exclusive
    ``flock`` on ``FILE.lock`` next to the database, which the ``afford serve --workers N``
    processes share (where ``fcntl`` is missing, Windows, only the thread lock). Callers hold it
    off the event loop (in the thread pool or the job thread): it may wait for another process.
    """

    def __init__(self, path: Path) -> None:
        self.path = path
        self._thread = threading.Lock()
        self._fd: int | None = None

    def __enter__(self) -> WriterLock:
        self._thread.acquire()
        try:
            if _fcntl is not None:
                if self._fd is None:
                    self._fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o600)
                _fcntl.flock(self._fd, _fcntl.LOCK_EX)
        except BaseException:
            self._thread.release()
            raise
        return self

    def __exit__(self, *exc: object) -> None:
        try:
            if _fcntl is not None and self._fd is not None:
                _fcntl.flock(self._fd, _fcntl.LOCK_UN)
        finally:
            self._thread.release()

    def close(self) -> None:
        with self._thread:
            if self._fd is not None:
                os.close(self._fd)
                self._fd = None


def _sqlite_events(engine: Engine, synchronous: str) -> None:
    @event.listens_for(engine, "connect")
    def _connect(dbapi_conn, _record) -> None:
        dbapi_conn.isolation_level = None  # we emit BEGIN ourselves (below)
        cur = dbapi_conn.cursor()
        cur.execute("PRAGMA journal_mode=WAL")
        cur.execute(f"PRAGMA synchronous={synchronous}")
        cur.execute("PRAGMA foreign_keys=ON")
        cur.execute("PRAGMA busy_timeout=30000")
        cur.close()

    @event.listens_for(engine, "begin")
    def _begin(conn) -> None:
        write = conn.get_execution_options().get("afford_write", False)
        conn.exec_driver_sql("BEGIN IMMEDIATE" if write else "BEGIN")
