"""Storage: schema upgrade or a clear refusal, SQLite pragmas, start-up cleaning, the CLI."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from afford.api import ServiceConfigError, Settings
from afford.api.app import open_service
from afford.api.storage import Database, repo
from sqlalchemy import inspect as sa_inspect
from sqlalchemy import text
from sqlalchemy.orm import configure_mappers


def test_mappers_configure() -> None:
    configure_mappers()


def test_upgrade_is_idempotent_and_refuses_unknown_revisions(db_url: str) -> None:
    db = Database(db_url)
    try:
        assert db.upgrade() == "0002"
        assert db.upgrade() == "0002"
        with db.engine.begin() as c:
            c.execute(text("UPDATE alembic_version SET version_num = '9999'"))
        with pytest.raises(ServiceConfigError, match="'9999' is newer than this afford"):
            db.upgrade()
    finally:
        db.dispose()


def test_refuses_a_foreign_database(db_url: str) -> None:
    db = Database(db_url)
    try:
        with db.engine.begin() as c:
            c.execute(text("CREATE TABLE customers (id INTEGER PRIMARY KEY)"))
        with pytest.raises(ServiceConfigError, match="no afford schema version"):
            db.upgrade()
    finally:
        db.dispose()


@pytest.mark.parametrize(
    ("url", "words"),
    [
        ("mysql://x/y", "unsupported database 'mysql'"),
        ("not a url", "cannot parse"),
        ("sqlite://", "SQLite needs a file"),
    ],
)
def test_bad_db_urls(url: str, words: str) -> None:
    with pytest.raises(ServiceConfigError, match=words):
        Database(url)


def test_sqlite_is_wal_and_durable(tmp_path: Path) -> None:
    db = Database(f"sqlite:///{tmp_path / 'a.db'}")
    try:
        with db.read() as s:
            assert s.execute(text("PRAGMA journal_mode")).scalar() == "wal"
            assert s.execute(text("PRAGMA synchronous")).scalar() == 2  # FULL
            assert s.execute(text("PRAGMA foreign_keys")).scalar() == 1
    finally:
        db.dispose()


def test_sqlite_synchronous_normal_is_a_choice(tmp_path: Path) -> None:
    db = Database(f"sqlite:///{tmp_path / 'a.db'}", sqlite_synchronous="normal")
    try:
        with db.read() as s:
            assert s.execute(text("PRAGMA synchronous")).scalar() == 1  # NORMAL
            assert s.execute(text("PRAGMA journal_mode")).scalar() == "wal"
    finally:
        db.dispose()
    with pytest.raises(ServiceConfigError, match="--sqlite-synchronous: expected full or normal"):
        Database(f"sqlite:///{tmp_path / 'b.db'}", sqlite_synchronous="off")


def test_upgrade_from_0001_fills_the_list_items(db_url: str, tmp_path: Path) -> None:
    """A database of revision 0001 (no ``hypotheses.item``): the upgrade serialises every row's
    item, and the list answers what the detail computes from the columns."""
    from afford.api import create_app
    from afford.api.storage.db import MIGRATIONS
    from alembic import command
    from alembic.config import Config
    from api_helpers import seed_database
    from fastapi.testclient import TestClient

    scene = seed_database(db_url, 12)  # at head; then back to 0001, which drops the column
    db = Database(db_url)
    try:
        cfg = Config()
        cfg.set_main_option("script_location", str(MIGRATIONS))
        with db.engine.begin() as conn:
            cfg.attributes["connection"] = conn
            command.downgrade(cfg, "0001")
        with db.engine.connect() as conn:
            columns = {c["name"] for c in sa_inspect(conn).get_columns("hypotheses")}
        assert "item" not in columns
    finally:
        db.dispose()
    settings = Settings(db_url=db_url, data_dir=tmp_path / "data", token="t", run_jobs=False)
    with TestClient(create_app(settings)) as client:
        auth = {"Authorization": "Bearer t"}
        page = client.get(f"/v1/scenes/{scene}/hypotheses?limit=1000", headers=auth).json()
        assert page["items"]
        for item in page["items"]:
            detail = client.get(f"/v1/hypotheses/{item['id']}", headers=auth).json()
            assert {k: detail[k] for k in item} == item


def test_start_cleans_temp_files_orphans_and_requeues(tmp_path: Path) -> None:
    settings = Settings(db_url=f"sqlite:///{tmp_path / 'a.db'}", data_dir=tmp_path / "data",
                        token="t", run_jobs=False)  # fmt: skip
    service = open_service(settings)
    with service.db.write() as s:
        _, job_id = repo.create_scene(
            s, key="a" * 32, name="x.npy", kind="cloud", input_path="input.npy", options={},
            ruleset="table1",
        )  # fmt: skip
        repo.claim_next_job(s)  # running when the "server stops"
    (service.scenes_dir / ("a" * 32)).mkdir()
    (service.scenes_dir / ("b" * 32)).mkdir()  # moved into place, never registered
    (service.tmp_dir / "half.part").write_bytes(b"\0" * 10)
    service.db.dispose()

    again = open_service(settings)
    try:
        assert [p.name for p in again.tmp_dir.iterdir()] == []
        assert [p.name for p in again.scenes_dir.iterdir()] == ["a" * 32]
        with again.db.write() as s:
            assert repo.requeue_interrupted(s) == 1
            assert repo.get_job(s, job_id)["state"] == "queued"
    finally:
        again.db.dispose()


def test_bad_rules_refuse_to_start(tmp_path: Path) -> None:
    bad = tmp_path / "bad.aff"
    bad.write_text("affordance X is {\n")
    settings = Settings(db_url=f"sqlite:///{tmp_path / 'a.db'}", data_dir=tmp_path / "d",
                        rules=bad, run_jobs=False)  # fmt: skip
    with pytest.raises(ServiceConfigError, match=r"bad\.aff: the rule file has errors"):
        open_service(settings)
    with pytest.raises(ServiceConfigError, match="no such file"):
        open_service(Settings(db_url=settings.db_url, rules=tmp_path / "none.aff",
                              data_dir=tmp_path / "d"))  # fmt: skip


def test_cli_serve_reports_bad_options_in_one_line(tmp_path: Path) -> None:
    def serve(*args: str) -> subprocess.CompletedProcess[str]:
        return subprocess.run(
            [sys.executable, "-m", "afford", "serve", "--data", str(tmp_path / "d"), *args],
            capture_output=True, text=True, timeout=120,
        )  # fmt: skip

    r = serve("--db", "mysql://x/y")
    assert r.returncode == 2
    assert r.stderr.strip().splitlines()[-1] == (
        "afford: error: --db: unsupported database 'mysql' (sqlite, postgresql)"
    )
    assert "Traceback" not in r.stderr
    assert (tmp_path / "d" / "token").stat().st_mode & 0o777 == 0o600
    r = serve("--token-file", str(tmp_path / "missing"))
    assert r.returncode == 2 and "cannot read the token file" in r.stderr
    r = serve("--port", "0")
    assert r.returncode == 2 and "--port" in r.stderr
