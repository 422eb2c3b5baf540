"""Debugging sessions as the server keeps them: limits, one worker thread each, and
the event streams that WebSocket clients watch.

A session's commands run one at a time on its own thread, so a long ``continue``
never blocks other requests; a command that takes longer than ``wait`` seconds
answers "running" and finishes in the background (clients follow it on the
event stream). Dry sessions run in the server's process; sim sessions in a
process of their own (:class:`~roboflow.debug.RemoteSession`).
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import itertools
import secrets
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from roboflow.debug import RemoteSession, Session, SessionCrashed, SessionError

from .errors import ApiError

MAX_BUFFERED = 2000  # events kept for a slow WebSocket client before dropping


@dataclass
class Watcher:
    """One WebSocket client's buffer of events."""

    loop: asyncio.AbstractEventLoop
    wake: asyncio.Event
    events: deque[dict[str, Any]] = field(default_factory=lambda: deque(maxlen=MAX_BUFFERED))
    dropped: int = 0

    def push(self, event: dict[str, Any]) -> None:
        if len(self.events) == self.events.maxlen:
            self.dropped += 1
        self.events.append(event)
        self.loop.call_soon_threadsafe(self.wake.set)


@dataclass
class Entry:
    id: str
    session: Session | RemoteSession
    world: str
    program: str
    created: float = field(default_factory=time.time)
    last_used: float = field(default_factory=time.monotonic)
    executor: concurrent.futures.ThreadPoolExecutor = field(
        default_factory=lambda: concurrent.futures.ThreadPoolExecutor(max_workers=1))
    busy: concurrent.futures.Future[Any] | None = None
    watchers: list[Watcher] = field(default_factory=list)
    error: str | None = None
    lock: threading.Lock = field(default_factory=threading.Lock)

    def emit(self, kind: str, data: dict[str, Any]) -> None:
        event = {"type": kind, **({"data": data} if kind != "step" else {"record": data})}
        for w in list(self.watchers):
            w.push(event)


class SessionManager:
    """All live sessions, with the limits of the server's settings."""

    def __init__(self, *, max_sessions: int, idle_timeout: float, wait: float) -> None:
        self.max_sessions = max_sessions
        self.idle_timeout = idle_timeout
        self.wait = wait
        self._entries: dict[str, Entry] = {}
        self._lock = threading.Lock()
        self._counter = itertools.count(1)

    # -- life cycle -----------------------------------------------------------------

    def create(self, make: Callable[[], Session | RemoteSession], world: str,
               program: str) -> Entry:
        self.expire()
        with self._lock:
            if len(self._entries) >= self.max_sessions:
                raise ApiError(429, f"{self.max_sessions} sessions are open, the most this "
                                    f"server allows: delete one first")
            sid = f"s{next(self._counter)}-{secrets.token_hex(4)}"
        try:
            session = make()
        except SessionCrashed as exc:
            raise ApiError(503, f"the simulator could not start: {exc}") from None
        except SessionError as exc:
            raise ApiError(422, str(exc)) from None
        entry = Entry(sid, session, world, program)
        session.listeners.append(entry.emit)
        with self._lock:
            self._entries[sid] = entry
        return entry

    def get(self, sid: str) -> Entry:
        entry = self._entries.get(sid)
        if entry is None:
            raise ApiError(404, f"there is no session '{sid[:80]}': it was deleted, expired "
                                f"after {self.idle_timeout:.0f} s idle, or never existed")
        entry.last_used = time.monotonic()
        return entry

    def list(self) -> list[Entry]:
        return list(self._entries.values())

    def delete(self, sid: str) -> None:
        entry = self.get(sid)
        with self._lock:
            self._entries.pop(sid, None)
        self._close(entry)

    def _close(self, entry: Entry) -> None:
        entry.session.pause()
        entry.emit("closed", {})
        entry.executor.submit(entry.session.close)
        entry.executor.shutdown(wait=False)

    def expire(self) -> None:
        """Close sessions idle for longer than the timeout (and not running)."""
        now = time.monotonic()
        for entry in list(self._entries.values()):
            running = entry.busy is not None and not entry.busy.done()
            if not running and not entry.watchers and now - entry.last_used > self.idle_timeout:
                with self._lock:
                    self._entries.pop(entry.id, None)
                self._close(entry)

    def close_all(self) -> None:
        for entry in list(self._entries.values()):
            with self._lock:
                self._entries.pop(entry.id, None)
            self._close(entry)

    # -- commands -------------------------------------------------------------------

    def _check(self, entry: Entry) -> None:
        if entry.error:
            raise ApiError(409, f"the session stopped with an error: {entry.error}; "
                                f"delete it and start another")

    async def run(self, entry: Entry, fn: Callable[[], Any], *, background: bool = False) -> Any:
        """Run a session command on the session's thread.

        A command still running after ``wait`` seconds (at once with ``background``)
        answers None, and goes on."""
        self._check(entry)
        with entry.lock:
            if entry.busy is not None and not entry.busy.done():
                raise ApiError(409, "the session is running: pause it first, or wait "
                                    "for the state event that says it stopped")
            future = entry.executor.submit(self._guard, entry, fn)
            entry.busy = future
        if background:
            return None
        try:
            return await asyncio.wait_for(asyncio.wrap_future(future), self.wait)
        except TimeoutError:
            return None

    def _guard(self, entry: Entry, fn: Callable[[], Any]) -> Any:
        try:
            return fn()
        except SessionCrashed as exc:
            entry.error = str(exc)
            entry.emit("error", {"error": entry.error})
            raise ApiError(409, f"the session stopped with an error: {exc}") from None
        except SessionError as exc:
            raise ApiError(409, str(exc)) from None

    async def query(self, entry: Entry, fn: Callable[[], Any]) -> Any:
        """A read that may run while a command is under way (state, trace)."""
        self._check(entry)
        try:
            return await asyncio.to_thread(self._guard, entry, fn)
        except ApiError:
            raise
