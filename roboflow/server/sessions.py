"""Debugging sessions as the server keeps them: limits, one worker thread each, and
the event streams that WebSocket clients watch.

Sessions are kept apart so that one can never stall another:

- each session has its own thread, from its creation on (the simulator's start
  too): a session's commands, however slow or stuck, wait only for that
  thread, never for a pool the server shares;
- a command that takes longer than ``wait`` seconds answers "running" and
  finishes in the background (clients follow it on the event stream);
- a session's state is answered without waiting for its thread: a dry
  session's from memory, a sim session's from the mirror its process keeps
  up to date (:class:`~roboflow.debug.RemoteSession`);
- the session limit counts a session from the moment its slot is reserved,
  before the simulator starts.

Dry sessions run in the server's process; sim sessions in a process of their own.
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import itertools
import secrets
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, TypeVar

from roboflow.debug import RemoteSession, Session, SessionCrashed, SessionError

from .errors import ApiError
from .events import EventLog
from .session_state import state_json

T = TypeVar("T")


def _thread() -> concurrent.futures.ThreadPoolExecutor:
    return concurrent.futures.ThreadPoolExecutor(max_workers=1,
                                                 thread_name_prefix="roboflow-session")


@dataclass(eq=False)
class Entry:
    id: str
    session: Session | RemoteSession
    world: str
    program: str
    executor: concurrent.futures.ThreadPoolExecutor
    created: float = field(default_factory=time.time)
    last_used: float = field(default_factory=time.monotonic)
    busy: concurrent.futures.Future[Any] | None = None
    events: EventLog = field(default_factory=EventLog)
    watchers: int = 0
    error: str | None = None
    lock: threading.Lock = field(default_factory=threading.Lock)
    reader: concurrent.futures.ThreadPoolExecutor = field(default_factory=_thread)
    """A second thread for reads that need a sim session's process (camera frames)
    while a command may hold the first."""

    def emit(self, kind: str, data: dict[str, Any]) -> None:
        if kind == "error":
            self.error = self.error or str(data.get("error"))
        if kind == "state" and "graph" in data:
            data = state_json(data)  # a whole state, as the routes give it (a change
            # of one field, such as {"running": true}, goes as it is)
        self.events.append({"type": kind, **({"data": data} if kind != "step"
                                              else {"record": data})})

    @property
    def running(self) -> bool:
        return self.busy is not None and not self.busy.done()

    def state(self) -> dict[str, Any]:
        """The session's state now, never waiting for its thread or process. Running
        while a command is still on its thread: a Continue answered 202 whose
        thread has not begun yet is running too (a client polling at once would
        otherwise see it stopped, with no result)."""
        if self.error:
            return {"error": self.error}
        state = self.session.state()
        if self.running and not state.get("running"):
            state = {**state, "running": True}
        return state


class SessionManager:
    """All live sessions, with the limits of the server's settings."""

    def __init__(self, *, max_sessions: int, idle_timeout: float, wait: float,
                 query_timeout: float = 10.0) -> None:
        self.max_sessions = max_sessions
        self.idle_timeout = idle_timeout
        self.wait = wait
        self.query_timeout = query_timeout
        self._entries: dict[str, Entry] = {}
        self._reserved = 0
        self._lock = threading.Lock()
        self._counter = itertools.count(1)

    # -- life cycle -----------------------------------------------------------------

    async def create(self, make: Callable[[], Session | RemoteSession], world: str,
                     program: str) -> Entry:
        """Reserve a slot, then build the session on a thread of its own."""
        self.expire()
        with self._lock:
            if len(self._entries) + self._reserved >= self.max_sessions:
                raise ApiError(429, f"{self.max_sessions} sessions are open, the most this "
                                    f"server allows: delete one first",
                               headers={"Retry-After": "5"})
            self._reserved += 1
            sid = f"s{next(self._counter)}-{secrets.token_hex(4)}"
        executor = _thread()
        try:
            session = await asyncio.wrap_future(executor.submit(make))
        except SessionCrashed as exc:
            executor.shutdown(wait=False)
            raise ApiError(503, f"the simulator could not start: {exc}") from None
        except SessionError as exc:
            executor.shutdown(wait=False)
            raise ApiError(422, str(exc)) from None
        finally:
            with self._lock:
                self._reserved -= 1
        entry = Entry(sid, session, world, program, executor)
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
        """Stop the session and let its resources go, without waiting for it: a sim
        process still busy (or stuck) is killed."""
        entry.session.pause()
        entry.emit("closed", {})
        session = entry.session
        if isinstance(session, RemoteSession):
            threading.Thread(target=session.close, daemon=True,
                             name=f"roboflow-close-{entry.id}").start()
        else:
            entry.executor.submit(session.close)
        entry.executor.shutdown(wait=False)
        entry.reader.shutdown(wait=False)

    def expire(self) -> None:
        """Close sessions idle for longer than the timeout (and not running)."""
        now = time.monotonic()
        for entry in list(self._entries.values()):
            if not entry.running and not entry.watchers \
                    and now - entry.last_used > self.idle_timeout:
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

    async def run(self, entry: Entry, fn: Callable[[], T], *, background: bool = False,
                  wait: float | None = None) -> T | None:
        """Run a session command on the session's thread.

        A command still running after ``wait`` seconds (the manager's unless given;
        at once with ``background``) answers None, and goes on."""
        self._check(entry)
        with entry.lock:
            if entry.running:
                raise ApiError(409, "the session is running: pause it first, or wait "
                                    "for the state event that says it stopped")
            future = entry.executor.submit(self._guard, entry, fn)
            entry.busy = future
        if background:
            return None
        try:
            return await asyncio.wait_for(asyncio.shield(asyncio.wrap_future(future)),
                                          self.wait if wait is None else wait)
        except TimeoutError:
            return None

    def _guard(self, entry: Entry, fn: Callable[[], T]) -> T:
        try:
            return fn()
        except SessionCrashed as exc:
            entry.emit("error", {"error": str(exc)})
            raise ApiError(409, f"the session stopped with an error: {exc}") from None
        except SessionError as exc:
            raise ApiError(409, str(exc)) from None

    async def read(self, entry: Entry, fn: Callable[[], T]) -> T:
        """A read that needs the session's process (a camera frame): on the session's
        second thread, so it waits for nothing of another session; 503 if the
        session does not answer within ``query_timeout``."""
        self._check(entry)
        future = entry.reader.submit(self._guard, entry, fn)
        try:
            return await asyncio.wait_for(asyncio.wrap_future(future), self.query_timeout)
        except TimeoutError:
            raise ApiError(503, f"the session did not answer within "
                                f"{self.query_timeout:.0f} s: it is busy; try again",
                           headers={"Retry-After": "1"}) from None
