"""Helpers of the service tests: a throwaway PostgreSQL, scene files, a live server."""

from __future__ import annotations

import glob
import io
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path

import numpy as np
from afford.api.storage.seed import seed_database

TOKEN = "test-token-0123456789"
AUTH = {"Authorization": f"Bearer {TOKEN}"}

__all__ = ["AUTH", "TOKEN", "LiveServer", "LocalPostgres", "seed_database"]


def _pg_bin() -> str | None:
    for d in sorted(glob.glob("/usr/lib/postgresql/*/bin"), reverse=True):
        if os.access(os.path.join(d, "initdb"), os.X_OK):
            return d
    found = shutil.which("initdb")
    return os.path.dirname(found) if found else None


class LocalPostgres:
    """A cluster in a temp folder on a Unix socket there (as scripts/services.sh starts one)."""

    def __init__(self) -> None:
        self.bin = _pg_bin()
        self.dir: str | None = None
        self.why = ""

    def _run(self, *cmd: str) -> subprocess.CompletedProcess[str]:
        prefix = ["runuser", "-u", "postgres", "--"] if os.geteuid() == 0 else []
        return subprocess.run([*prefix, *cmd], capture_output=True, text=True, timeout=120)

    def start(self) -> str | None:
        if self.bin is None:
            self.why = "no initdb found (apt-get install postgresql)"
            return None
        self.dir = tempfile.mkdtemp(prefix="afford-pg.")
        if os.geteuid() == 0:
            shutil.chown(self.dir, "postgres", "postgres")
        data = os.path.join(self.dir, "data")
        r = self._run(f"{self.bin}/initdb", "-D", data, "-U", "afford", "--auth=trust", "--no-sync")
        if r.returncode != 0:
            self.why = f"initdb failed: {r.stderr.strip()[-300:]}"
            return None
        r = self._run(
            f"{self.bin}/pg_ctl", "-D", data, "-l", os.path.join(self.dir, "server.log"), "-w",
            "-o", f"-k {self.dir} -c listen_addresses=''", "start",
        )  # fmt: skip
        if r.returncode != 0:
            self.why = f"pg_ctl start failed: {r.stderr.strip()[-300:]}"
            return None
        return f"postgresql+psycopg://afford@/postgres?host={self.dir}"

    def stop(self) -> None:
        if self.dir and self.bin:
            self._run(f"{self.bin}/pg_ctl", "-D", os.path.join(self.dir, "data"), "-m", "fast",
                      "-w", "stop")  # fmt: skip
            shutil.rmtree(self.dir, ignore_errors=True)


def npy_bytes(points: np.ndarray) -> bytes:
    buf = io.BytesIO()
    np.save(buf, np.asarray(points, dtype=np.float32))
    return buf.getvalue()


def zip_folder(folder: Path, *, prefix: str = "") -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as zf:
        for path in sorted(folder.rglob("*")):
            if path.is_file():
                zf.write(path, prefix + path.relative_to(folder).as_posix())
    return buf.getvalue()


def zip_members(members: dict[str, bytes]) -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        for name, data in members.items():
            zf.writestr(name, data)
    return buf.getvalue()


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class LiveServer:
    """``afford serve`` in a subprocess on a free loopback port."""

    def __init__(
        self,
        db_url: str,
        data: Path,
        *,
        extra: tuple[str, ...] = (),
        launcher: Path | None = None,
        env: dict[str, str] | None = None,
    ) -> None:
        """``launcher``: a script run instead of ``python -m afford`` (with the same arguments,
        ``serve ...``); ``env``: the environment (default: this one with ``AFFORD_TOKEN``)."""
        self.db_url, self.data, self.extra = db_url, data, extra
        self.launcher, self.env = launcher, env
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        self.proc: subprocess.Popen[bytes] | None = None
        self.log = data.parent / f"server-{self.port}.log"

    def start(self, timeout: float = 60.0) -> LiveServer:
        import httpx2

        env = self.env if self.env is not None else dict(os.environ, AFFORD_TOKEN=TOKEN)
        entry = ["-m", "afford"] if self.launcher is None else [str(self.launcher)]
        cmd = [
            sys.executable, *entry, "serve", "--host", "127.0.0.1",
            "--port", str(self.port), "--db", self.db_url, "--data", str(self.data),
            *self.extra,
        ]  # fmt: skip
        with open(self.log, "ab") as log:
            self.proc = subprocess.Popen(cmd, stdout=log, stderr=log, env=env)
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise RuntimeError(f"server exited: {self.log.read_text()[-2000:]}")
            try:
                if httpx2.get(f"{self.url}/v1/health", timeout=1.0).status_code == 200:
                    return self
            except httpx2.HTTPError:
                pass
            time.sleep(0.1)
        self.kill()
        raise RuntimeError(f"server did not start: {self.log.read_text()[-2000:]}")

    def kill(self) -> None:
        """SIGKILL: no shutdown handler runs."""
        if self.proc is not None and self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(10)

    def stop(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(15)
            except subprocess.TimeoutExpired:
                self.kill()
