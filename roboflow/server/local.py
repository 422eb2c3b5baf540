"""A `roboflow serve` of its own on a free loopback port, for scripts, benchmarks and
tests that need a server that really listens."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from types import TracebackType
from typing import IO

import httpx


def free_port() -> int:
    """A TCP port on 127.0.0.1 that nothing listens on now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class LocalServer:
    """``with LocalServer(programs) as url:`` runs the server until the block ends."""

    def __init__(self, programs: Path, *args: str, token: str | None = None,
                 timeout: float = 30.0) -> None:
        self.programs = Path(programs)
        self.args = args
        self.token = token
        self.timeout = timeout
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        self._proc: subprocess.Popen[bytes] | None = None
        self.log: IO[bytes] | None = None

    @property
    def pid(self) -> int | None:
        """The server process's id while it runs."""
        return self._proc.pid if self._proc is not None else None

    def __enter__(self) -> str:
        env = {k: v for k, v in os.environ.items() if k != "ROBOFLOW_TOKEN"}
        if self.token:
            env["ROBOFLOW_TOKEN"] = self.token
        # the server's log goes to a file, never to a pipe nobody reads (a full pipe
        # would stop the server at its next log line)
        self.log = tempfile.NamedTemporaryFile(  # noqa: SIM115 - closed in __exit__
            prefix="roboflow-serve-", suffix=".log", delete=False)
        self._proc = subprocess.Popen(
            [sys.executable, "-m", "roboflow.cli", "serve", "--port", str(self.port),
             "--programs", str(self.programs), *self.args],
            env=env, stderr=self.log)
        headers = {"Authorization": f"Bearer {self.token}"} if self.token else {}
        deadline = time.monotonic() + self.timeout
        while time.monotonic() < deadline:
            if self._proc.poll() is not None:
                err = Path(self.log.name).read_text(errors="replace")
                raise RuntimeError(f"roboflow serve ended at once: {err.strip()}")
            try:
                if httpx.get(f"{self.url}/api/health", headers=headers,
                             timeout=1).status_code == 200:
                    return self.url
            except httpx.HTTPError:
                time.sleep(0.1)
        self.__exit__(None, None, None)
        raise RuntimeError(f"roboflow serve did not answer within {self.timeout:.0f} s")

    def __exit__(self, kind: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        if self._proc is not None:
            self._proc.terminate()
            try:
                self._proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                self._proc.kill()
            self._proc = None
        if self.log is not None:
            self.log.close()
            if not os.environ.get("ROBOFLOW_KEEP_SERVER_LOG"):
                Path(self.log.name).unlink(missing_ok=True)
            self.log = None
