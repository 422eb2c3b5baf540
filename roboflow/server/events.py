"""A session's event stream, fanned out to its WebSocket watchers.

The session's thread appends each event once; every watcher reads from its own
cursor, so the session's cost does not grow with the number of watchers and a
slow watcher never holds the run back. The log is bounded: a watcher that falls
more than :data:`WINDOW` events behind skips the oldest step and progress
events and is told how many it missed (``dropped``), then fetches the trace if
it wants them all. State, error and closed events are never skipped. Each event
is encoded as JSON once, whoever reads it first, and the watchers share the
text.
"""

from __future__ import annotations

import asyncio
import itertools
import json
import threading
from collections import deque
from dataclasses import dataclass, field
from typing import Any

WINDOW = 256
"""The most step and progress events a watcher gets in one message; also how far
behind it may fall before the oldest are skipped."""
KEPT = 256
"""State, error and closed events kept for watchers that fell behind."""
_SKIPPABLE = frozenset({"step", "progress", "pose"})


@dataclass(eq=False)
class Watcher:
    """One WebSocket client: where it has read to, and how to wake it."""

    loop: asyncio.AbstractEventLoop
    cursor: int
    wake: asyncio.Event = field(default_factory=asyncio.Event)


class _Entry:
    __slots__ = ("seq", "event", "text")

    def __init__(self, seq: int, event: dict[str, Any]) -> None:
        self.seq = seq
        self.event = event
        self.text: str | None = None

    def json(self) -> str:
        if self.text is None:
            self.text = json.dumps(self.event["record"] if self.event["type"] == "step"
                                   else self.event, allow_nan=False)
        return self.text


class EventLog:
    """The events of one session (see the module docstring)."""

    def __init__(self) -> None:
        self._recent: deque[_Entry] = deque(maxlen=WINDOW)
        self._kept: deque[_Entry] = deque(maxlen=KEPT)
        self._next = 0
        self._lock = threading.Lock()
        self._waiting: list[Watcher] = []

    def append(self, event: dict[str, Any]) -> None:
        """Add an event (any thread); wakes the watchers that wait for one."""
        with self._lock:
            entry = _Entry(self._next, event)
            self._next += 1
            self._recent.append(entry)
            if event["type"] not in _SKIPPABLE:
                self._kept.append(entry)
            waiting, self._waiting = self._waiting, []
        for w in waiting:
            w.loop.call_soon_threadsafe(w.wake.set)

    def watch(self, loop: asyncio.AbstractEventLoop) -> Watcher:
        """A watcher that will see the events appended from now on."""
        with self._lock:
            return Watcher(loop, self._next)

    def read(self, watcher: Watcher) -> tuple[list[_Entry], int]:
        """The events the watcher has not seen (in order) and how many step and
        progress events it skipped; moves its cursor to the end."""
        with self._lock:
            end = self._next
            start = max(watcher.cursor, end - len(self._recent))
            if end - watcher.cursor > WINDOW:
                start = end - WINDOW
            missed = [e for e in self._kept if watcher.cursor <= e.seq < start]
            first = end - len(self._recent)
            recent = list(itertools.islice(self._recent, start - first, None))
            dropped = start - watcher.cursor - len(missed)
            watcher.cursor = end
        return missed + recent, dropped

    def wait(self, watcher: Watcher) -> bool:
        """Ask to be woken by the next event; False if there are unread events now
        (then read them instead of waiting)."""
        with self._lock:
            if self._next > watcher.cursor:
                return False
            watcher.wake.clear()
            self._waiting.append(watcher)
            return True

    def forget(self, watcher: Watcher) -> None:
        with self._lock:
            if watcher in self._waiting:
                self._waiting.remove(watcher)


def messages(entries: list[_Entry], dropped: int) -> list[str]:
    """The WebSocket messages for a batch of events: runs of steps go as one
    ``steps`` message (with ``dropped`` on the first, if any were skipped), every
    other event as itself, all in order."""
    out: list[str] = []
    steps: list[str] = []

    def flush() -> None:
        nonlocal dropped
        if steps:
            extra = f',"dropped":{dropped}' if dropped else ""
            dropped = 0
            out.append('{"type":"steps","records":[' + ",".join(steps) + "]" + extra + "}")
            steps.clear()

    for e in entries:
        if e.event["type"] == "step":
            steps.append(e.json())
        else:
            flush()
            out.append(e.json())
    flush()
    if dropped:
        out.insert(0, json.dumps({"type": "steps", "records": [], "dropped": dropped}))
    return out
