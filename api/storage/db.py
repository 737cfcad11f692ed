"""Engine, sessions and schema upgrade for SQLite (WAL, the embedded default) and PostgreSQL.

Write transactions serialise: on SQLite they start with ``BEGIN IMMEDIATE`` (pysqlite would
otherwise begin lazily, and a read-then-write upgrade fails with "database is locked" whatever
the busy timeout); on PostgreSQL the repository functions lock the rows they update
(``SELECT ... FOR UPDATE``). Every write commits before the caller returns, so an answered
request is on disk (SQLite ``synchronous=FULL``).
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from pathlib import Path

from sqlalchemy import create_engine, event, inspect
from sqlalchemy.engine import Engine, make_url
from sqlalchemy.exc import ArgumentError, NoSuchModuleError
from sqlalchemy.orm import Session, sessionmaker

from ..errors import ServiceConfigError

MIGRATIONS = Path(__file__).resolve().parent.parent / "migrations"


class Database:
    """One engine per service; ``read()`` and ``write()`` hand out sessions in a transaction."""

    def __init__(self, url: str) -> None:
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
                _sqlite_events(self.engine)
            else:
                self.engine = create_engine(
                    parsed, pool_size=10, max_overflow=20, pool_pre_ping=True
                )
        except NoSuchModuleError as exc:
            raise ServiceConfigError(f"--db: {exc}") from None
        self._read = sessionmaker(self.engine, expire_on_commit=False, autoflush=False)
        writer = self.engine.execution_options(afford_write=True)
        self._write = sessionmaker(writer, expire_on_commit=False, autoflush=False)

    @contextlib.contextmanager
    def read(self) -> Iterator[Session]:
        """A session for reads (objects stay readable after the block: no expiry on commit)."""
        with self._read() as session, session.begin():
            yield session

    @contextlib.contextmanager
    def write(self) -> Iterator[Session]:
        """A write transaction, committed when the block exits without an exception."""
        with self._write() as session, session.begin():
            yield session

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

    def dispose(self) -> None:
        self.engine.dispose()


def _sqlite_events(engine: Engine) -> None:
    @event.listens_for(engine, "connect")
    def _connect(dbapi_conn, _record) -> None:
        dbapi_conn.isolation_level = None  # we emit BEGIN ourselves (below)
        cur = dbapi_conn.cursor()
        cur.execute("PRAGMA journal_mode=WAL")
        cur.execute("PRAGMA synchronous=FULL")
        cur.execute("PRAGMA foreign_keys=ON")
        cur.execute("PRAGMA busy_timeout=30000")
        cur.close()

    @event.listens_for(engine, "begin")
    def _begin(conn) -> None:
        write = conn.get_execution_options().get("afford_write", False)
        conn.exec_driver_sql("BEGIN IMMEDIATE" if write else "BEGIN")
