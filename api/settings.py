"""The service's configuration: one frozen object, built by ``afford serve`` or by a test."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

from .errors import ServiceConfigError

MB = 1024 * 1024


@dataclass(frozen=True)
class Settings:
    """Everything `afford.api.create_app` needs.

    Attributes
    ----------
    db_url : str
        SQLAlchemy URL: ``sqlite:///afford.db`` (WAL mode; the default) or
        ``postgresql+psycopg://USER@HOST/DB``.
    data_dir : Path
        Folder of uploads, point and label arrays (``scenes/``) and upload temp files (``tmp/``).
    rules : Path or None
        A rule file, or a folder whose ``*.aff`` files become the named rule sets; None takes
        the built-in ``whole_body.aff``. Rule sets are seeded from these files;
        ``PUT /v1/rulesets/NAME`` replaces them in the database (then the database's version wins
        over the file).
    token : str or None
        Bearer token that writes (and, without ``public_read``, reads) need; None refuses
        every write.
    public_read : bool
        Reads need no token.
    max_upload_bytes : int
        Largest accepted request body of ``POST /v1/scenes`` (413 beyond).
    max_unzipped_bytes : int
        Largest total size of an uploaded zip's members once extracted (422 beyond).
    run_jobs : bool
        Start the extraction worker (tests of the queue alone turn it off).
    sqlite_synchronous : str
        SQLite's ``PRAGMA synchronous``: ``full`` (the default: an answered write survives a
        power loss) or ``normal`` (it survives a kill of the server, not an OS crash); see
        docs/service.md. Ignored with PostgreSQL.
    """

    db_url: str = "sqlite:///afford.db"
    data_dir: Path = Path("afford-data")
    rules: Path | None = None
    token: str | None = field(default=None, repr=False)
    public_read: bool = False
    max_upload_bytes: int = 512 * MB
    max_unzipped_bytes: int = 2048 * MB
    run_jobs: bool = True
    sqlite_synchronous: str = "full"

    def __post_init__(self) -> None:
        object.__setattr__(self, "data_dir", Path(self.data_dir))
        if self.rules is not None:
            object.__setattr__(self, "rules", Path(self.rules))
        if self.max_upload_bytes <= 0:
            raise ServiceConfigError("--max-upload-mb: must be positive")
        if self.token is not None and not self.token.strip():
            raise ServiceConfigError("token: empty")


def read_token(token_file: str | os.PathLike[str] | None) -> str | None:
    """The token from ``token_file`` (first line, stripped), else ``$AFFORD_TOKEN``, else None."""
    if token_file is not None:
        path = Path(token_file)
        try:
            text = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise ServiceConfigError(f"{path}: cannot read the token file: {exc}") from None
        token = text.strip().splitlines()[0].strip() if text.strip() else ""
        if not token:
            raise ServiceConfigError(f"{path}: the token file is empty")
        return token
    env = os.environ.get("AFFORD_TOKEN", "").strip()
    return env or None
