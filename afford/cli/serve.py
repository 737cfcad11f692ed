"""``afford serve``: the HTTP service (afford.api) under uvicorn."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import Any

from afford.cli._args import positive_int
from afford.cli._common import PROG, HelpFormatter
from afford.errors import AffordError

__all__ = ["register", "run"]


def register(subparsers: Any) -> None:
    """Add ``afford serve``."""
    p = subparsers.add_parser(
        "serve",
        help="serve scenes, hypotheses, validations and OACs over HTTP",
        description=(
            "Run the affordance service: upload scenes, query hypotheses, post validations, "
            "instantiate OACs (routes under /v1; OpenAPI at /openapi.json, docs at /docs). "
            "Writes need the bearer token from --token-file or AFFORD_TOKEN; without either, "
            "a token is generated into DATA/token."
        ),
        formatter_class=HelpFormatter,
    )
    p.add_argument("--host", default="127.0.0.1", help="address to listen on")
    p.add_argument("--port", type=int, default=8000, help="TCP port")
    p.add_argument(
        "--db",
        metavar="URL",
        default="sqlite:///afford.db",
        help="database: sqlite:///FILE (WAL) or postgresql+psycopg://USER@HOST/DB",
    )
    p.add_argument(
        "--data", metavar="DIR", type=Path, default=Path("afford-data"), help="uploads and arrays"
    )
    p.add_argument(
        "--rules",
        metavar="FILE|DIR",
        type=Path,
        default=None,
        help="rule file, or a folder of them (each a named rule set); default: built-in "
        "whole_body.aff",
    )
    p.add_argument("--token-file", metavar="F", type=Path, default=None, help="bearer token file")
    p.add_argument("--public-read", action="store_true", help="reads need no token")
    p.add_argument(
        "--max-upload-mb", metavar="N", type=positive_int, default=512, help="upload size limit"
    )
    p.add_argument("--access-log", action="store_true", help="log every request on stderr")
    p.add_argument(
        "--http",
        choices=("auto", "h11", "httptools"),
        default="auto",
        help="uvicorn's HTTP parser (auto: httptools when installed)",
    )
    p.add_argument(
        "--loop",
        choices=("auto", "asyncio", "uvloop"),
        default="auto",
        help="uvicorn's event loop (auto: uvloop when installed)",
    )
    p.add_argument(
        "--sqlite-synchronous",
        choices=("full", "normal"),
        default="full",
        help="SQLite commits: full survives a power loss, normal only a kill of the server "
        "(faster updates; docs/service.md)",
    )
    p.add_argument(
        "--workers",
        metavar="N",
        type=positive_int,
        default=1,
        help="server processes on the one port (the parent runs the extraction jobs); more "
        "than one uses more cores for reads and updates, and more memory (docs/service.md)",
    )
    p.set_defaults(func=run)


def _token(args: argparse.Namespace) -> str:
    from afford.api.settings import read_token

    token = read_token(args.token_file)
    if token is not None:
        return token
    path = args.data / "token"
    if path.is_file():
        existing = path.read_text(encoding="utf-8").strip()
        if existing:
            print(f"{PROG} serve: writes need the token in {path}", file=sys.stderr)
            return existing
    args.data.mkdir(parents=True, exist_ok=True)
    import secrets

    token = secrets.token_urlsafe(32)
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(fd, "w", encoding="utf-8") as f:
        f.write(token + "\n")
    print(f"{PROG} serve: generated a token for writes into {path}", file=sys.stderr)
    return token


def run(args: argparse.Namespace) -> int:
    """``afford serve``."""
    try:
        import uvicorn
        from afford.api import Settings, create_app
        from afford.api.app import open_service
    except ImportError as exc:
        raise AffordError(
            f"afford serve needs the service packages ({exc.name} is missing): "
            "pip install 'afford[serve]'"
        ) from None
    if not 0 < args.port < 65536:
        raise AffordError(f"--port: expected 1-65535, got {args.port}")
    settings = Settings(
        db_url=args.db,
        data_dir=args.data,
        rules=args.rules,
        token=_token(args),
        public_read=args.public_read,
        max_upload_bytes=args.max_upload_mb * 1024 * 1024,
        sqlite_synchronous=args.sqlite_synchronous,
    )
    service = open_service(settings)  # a bad --db, --rules or --data: one line, exit 2
    common: dict[str, Any] = {
        "host": args.host,
        "port": args.port,
        "access_log": args.access_log,
        "http": args.http,
        "loop": args.loop,
    }
    if args.workers == 1:
        app = create_app(settings)
        app.state.preopened = service
        uvicorn.run(app, **common)
        return 0
    from afford.api.workers import worker_environment

    if service.runner is not None:
        service.runner.start()  # jobs left running are queued again before any worker starts
    try:
        with worker_environment(settings, args.token_file):  # the token by file, not in env
            uvicorn.run(
                "afford.api.workers:create_worker_app", factory=True, workers=args.workers, **common
            )
    finally:
        if service.runner is not None:
            service.runner.stop()
        service.db.dispose()
    return 0
