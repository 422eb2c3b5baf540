"""The server's settings: where programs live, who may connect, and the limits."""

from __future__ import annotations

import ipaddress
from dataclasses import dataclass, field
from pathlib import Path

LOOPBACK_NAMES = ("127.0.0.1", "localhost", "::1")
MIN_TOKEN = 16  # characters a token needs when other machines can connect


def is_loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def hosts_for(bind: str, extra: tuple[str, ...] = ()) -> tuple[str, ...] | None:
    """The Host names a server bound to ``bind`` answers to: on loopback, the
    loopback names (a web page that rebinds its own name to 127.0.0.1 is refused);
    on a wildcard address, any (the token, required there, guards it); on one
    address, that address; plus ``extra`` names."""
    try:
        wildcard = ipaddress.ip_address(bind).is_unspecified
    except ValueError:
        wildcard = False
    if wildcard:
        return None
    names = LOOPBACK_NAMES if is_loopback(bind) else (bind,)
    return tuple(dict.fromkeys((*names, *extra)))


@dataclass(frozen=True)
class Settings:
    programs: Path
    library: Path | None = None  # default: programs/library
    token: str | None = None  # required on every request when set
    cors_origins: tuple[str, ...] = ()
    allowed_hosts: tuple[str, ...] | None = LOOPBACK_NAMES  # None: any Host header
    max_body: int = 2 * 1024 * 1024  # bytes
    max_sessions: int = 32
    idle_timeout: float = 1800.0  # s without a request before a session is closed
    wait: float = 10.0  # s a run command waits before answering "running"
    max_steps: int = 1_000_000  # the most steps a session may ask for
    sim_call_timeout: float = 600.0  # s one simulator command may take in all
    sim_stall_timeout: float = 15.0  # s a simulator process may say nothing before it
    # counts as hung and is killed (it says it is alive every second while it works)
    query_timeout: float = 10.0  # s a read that needs a session's process may wait
    editor: Path | None = field(default=None)  # the built editor (web/dist)
    scene: str = "blocks"  # the scene of sim sessions that name none
    perception_noise: str = "default"  # the camera's sensor model of sessions that name none

    @property
    def library_dir(self) -> Path:
        return self.library or self.programs / "library"
