"""The server's settings: where programs live, who may connect, and the limits."""

from __future__ import annotations

import ipaddress
from dataclasses import dataclass, field
from pathlib import Path


def is_loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


@dataclass(frozen=True)
class Settings:
    programs: Path
    library: Path | None = None  # default: programs/library
    token: str | None = None  # required on every request when set
    cors_origins: tuple[str, ...] = ()
    max_body: int = 2 * 1024 * 1024  # bytes
    max_sessions: int = 32
    idle_timeout: float = 1800.0  # s without a request before a session is closed
    wait: float = 10.0  # s a run command waits before answering "running"
    max_steps: int = 1_000_000  # the most steps a session may ask for
    sim_call_timeout: float = 600.0  # s a simulator process may take to answer
    editor: Path | None = field(default=None)  # the built editor (web/dist)
    scene: str = "blocks"  # the scene of sim sessions that name none

    @property
    def library_dir(self) -> Path:
        return self.library or self.programs / "library"
