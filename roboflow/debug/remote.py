"""Sessions in a process of their own, for the simulator.

A simulated world runs C code (PyBullet, Pinocchio) that can crash or hang; a
:class:`RemoteSession` runs its :class:`~roboflow.debug.session.Session` in a
child process and talks to it over a pipe, so a crash or a hang becomes that
session's error and never takes down the server or another session. It has
the same methods as a local session.
"""

from __future__ import annotations

import contextlib
import multiprocessing as mp
import queue
import threading
import time
from dataclasses import dataclass
from multiprocessing.connection import Connection
from typing import Any

from .session import Listener, SessionError

_CTX = mp.get_context("spawn")
FRAME_EVERY = 0.5  # s of wall time between camera frames pushed while a command runs


class SessionCrashed(RuntimeError):
    """The session's process died or stopped answering; the session is over."""


@dataclass(frozen=True)
class SimSpec:
    """What a worker needs to build its session: plain data, sent to the child."""

    program_rf: str | None  # None: a session for teaching only, with no program
    scene: str
    seed: int
    library_dir: str | None
    max_steps: int
    max_depth: int
    grasp_slip: float | None = None


def _worker(conn: Connection, spec: SimSpec) -> None:  # pragma: no cover - child process
    from roboflow.lang import parse
    from roboflow.procedures import REGISTRY
    from roboflow.procedures.library import Library
    from roboflow.worlds.sim.world import SimWorld

    from .session import Session

    library = Library.load(__import__("pathlib").Path(spec.library_dir)) \
        if spec.library_dir else Library()

    def make_world() -> SimWorld:
        return SimWorld(spec.scene, spec.seed, library, grasp_slip=spec.grasp_slip)

    last_frame = [0.0]

    def forward(kind: str, data: dict[str, Any]) -> None:
        conn.send(("event", kind, data))
        if kind == "progress" and time.monotonic() - last_frame[0] > FRAME_EVERY:
            # during a long operation, fresh camera frames for viewers (2 a second)
            last_frame[0] = time.monotonic()
            for view in ("head", "overview"):
                conn.send(("frame", view, session.world.camera_png(view)))  # type: ignore[union-attr]
        while conn.poll():  # a pause may arrive while a run is going on
            msg = conn.recv()
            if msg[0] == "pause":
                session.pause()
            else:
                pending.append(msg)

    pending: list[Any] = []
    from roboflow.worlds.sim.teach import Teacher, TeachError

    library_dir = __import__("pathlib").Path(spec.library_dir) if spec.library_dir else None
    try:
        if spec.program_rf is None:
            session = None
            own_world = make_world()
        else:
            session = Session(parse(spec.program_rf), REGISTRY, make_world,
                              max_steps=spec.max_steps, max_depth=spec.max_depth)
    except Exception as exc:  # noqa: BLE001 - reported to the parent as the session's error
        conn.send(("reply", False, f"{type(exc).__name__}: {exc}"))
        return
    teachers: dict[int, Teacher] = {}

    def teacher() -> Teacher:
        """The teacher of the world the session has now (a restart makes a new one)."""
        world = own_world if session is None else session.world
        t = teachers.get(id(world))
        if t is None:
            teachers.clear()
            t = teachers[id(world)] = Teacher(world, library_dir)  # type: ignore[arg-type]
        return t

    def state() -> dict[str, Any]:
        return teacher().state() if session is None else {
            **session.state(), "teach": {k: v for k, v in teacher().state().items()
                                         if k in ("recording", "run", "demonstrating")}}

    if session is not None:
        session.listeners.append(forward)
    conn.send(("reply", True, state()))
    while True:
        msg = pending.pop(0) if pending else conn.recv()
        cmd, args = msg[0], msg[1:]
        if cmd == "close":
            (own_world if session is None else session).close()
            conn.send(("reply", True, None))
            return
        if cmd == "pause":
            continue
        try:
            if cmd == "camera":
                value: Any = teacher().world.camera_png(*args)
            elif cmd == "state":
                value = state()
            elif cmd == "teach":
                value = _teach(teacher(), args[0], args[1])
            elif session is None:
                raise SessionError("this session is for teaching and has no program to run: "
                                   "start one with a program to debug it")
            elif cmd == "trace":
                value = session.trace
            else:
                value = getattr(session, cmd)(*args)
            conn.send(("reply", True, value))
        except (SessionError, TeachError, ValueError) as exc:
            conn.send(("reply", False, str(exc)))


TEACHING = frozenset({
    "look_at_pixel", "save_head_pose", "drive", "go_to", "save_location", "start_action",
    "jog_arm", "move_gripper_to", "gripper", "save_pose", "save_action", "replay",
    "set_recording", "default_program", "state",
})
"""The teacher's methods a client may call (roboflow.worlds.sim.teach.Teacher)."""


def _teach(teacher: Any, method: str, kwargs: dict[str, Any]) -> Any:  # pragma: no cover
    from roboflow.lang import print_program

    if method not in TEACHING:
        raise SessionError(f"no teaching command '{method}'")
    if method == "set_recording":
        teacher.recording = bool(kwargs.get("on", True))
        if kwargs.get("clear"):
            teacher.run.clear()
        return teacher.state()
    if method == "default_program":
        return print_program(teacher.default_program())
    try:
        value = getattr(teacher, method)(**kwargs)
    except TypeError as exc:
        raise SessionError(f"{method}: {exc}") from None
    if hasattr(value, "model_dump"):
        value = value.model_dump(mode="json")
    return {"result": value, "state": teacher.state()}


class RemoteSession:
    """A session running in a child process (see the module docstring)."""

    def __init__(self, spec: SimSpec, *, start_timeout: float = 60.0,
                 call_timeout: float = 600.0) -> None:
        self.listeners: list[Listener] = []
        self.crashed: str | None = None
        self.call_timeout = call_timeout
        self.running = False
        self._replies: queue.Queue[tuple[bool, Any]] = queue.Queue()
        self._trace: list[dict[str, Any]] = []  # mirrored from step events
        self.frames: dict[str, bytes] = {}  # the latest camera frames pushed while running
        self._state: dict[str, Any] = {}
        self._lock = threading.Lock()  # one command at a time
        self._send_lock = threading.Lock()  # a pause may be sent while a command runs
        self._conn, child = _CTX.Pipe()
        self._process = _CTX.Process(target=_worker, args=(child, spec), daemon=True)
        self._process.start()
        child.close()
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()
        ok, value = self._wait(start_timeout)
        if not ok:
            self.close()
            raise SessionError(f"the simulator could not start: {value}")
        self._state = value

    # -- plumbing -------------------------------------------------------------------

    def _read(self) -> None:
        try:
            while True:
                msg = self._conn.recv()
                if msg[0] == "frame":
                    self.frames[msg[1]] = msg[2]
                elif msg[0] == "event":
                    kind, data = msg[1], msg[2]
                    if kind == "step":
                        self._trace.append(data)
                    elif kind == "state" and "graph" in data:
                        self._state = data
                    for listener in list(self.listeners):
                        listener(kind, data)
                else:
                    self._replies.put((msg[1], msg[2]))
        except (EOFError, OSError):
            code = self._process.exitcode
            self.crashed = self.crashed or (
                f"the simulator process ended unexpectedly (exit code {code})")
            self._replies.put((False, SessionCrashed(self.crashed)))

    def _wait(self, timeout: float) -> tuple[bool, Any]:
        try:
            ok, value = self._replies.get(timeout=timeout)
        except queue.Empty:
            self.crashed = f"the simulator did not answer within {timeout:.0f} s and was stopped"
            self._kill()
            raise SessionCrashed(self.crashed) from None
        if isinstance(value, SessionCrashed):
            raise value
        return ok, value

    def _call(self, cmd: str, *args: Any, timeout: float | None = None) -> Any:
        if self.crashed:
            raise SessionCrashed(self.crashed)
        with self._lock:
            try:
                with self._send_lock:
                    self._conn.send((cmd, *args))
            except (OSError, BrokenPipeError):
                raise SessionCrashed(self.crashed or "the simulator process is gone") from None
            ok, value = self._wait(timeout or self.call_timeout)
        if not ok:
            raise SessionError(value)
        return value

    def _kill(self) -> None:
        if self._process.is_alive():
            self._process.kill()
        self._process.join(timeout=5)

    @property
    def pid(self) -> int | None:
        return self._process.pid

    # -- the session's methods ----------------------------------------------------------

    def state(self) -> dict[str, Any]:
        """The state; while a command runs, the last one reported, with the step count
        of the last step event."""
        if self.running:
            state = {**self._state, "running": True}
            if self._trace:
                state["steps"] = self._trace[-1]["step"]
            return state
        self._state = dict(self._call("state"))
        return self._state

    def _run(self, cmd: str, *args: Any) -> dict[str, Any]:
        self.running = True
        try:
            state = dict(self._call(cmd, *args))
        finally:
            self.running = False
        self._state = state
        if cmd in ("restart", "rewind"):
            self._trace = list(self._call("trace"))
        return state

    def step(self) -> dict[str, Any]:
        return self._run("step")

    def step_over(self) -> dict[str, Any]:
        return self._run("step_over")

    def step_out(self) -> dict[str, Any]:
        return self._run("step_out")

    def continue_(self) -> dict[str, Any]:
        return self._run("continue_")

    def restart(self) -> dict[str, Any]:
        return self._run("restart")

    def rewind(self, step: int) -> dict[str, Any]:
        return self._run("rewind", step)

    def pause(self) -> None:
        if not self.crashed:
            try:
                with self._send_lock:
                    self._conn.send(("pause",))
            except OSError:
                pass

    def set_breakpoint(self, graph: str, node: str, on: bool = True) -> None:
        self._call("set_breakpoint", graph, node, on)

    def force(self, graph: str, node: str, outcome: str | None) -> None:
        self._call("force", graph, node, outcome)

    @property
    def trace(self) -> list[dict[str, Any]]:
        return self._trace

    def teach(self, method: str, **kwargs: Any) -> Any:
        """Call a teaching method of the robot (see :data:`TEACHING`)."""
        self.running = True
        try:
            return self._call("teach", method, kwargs)
        finally:
            self.running = False

    def camera_png(self, view: str = "head", width: int = 320, height: int = 240) -> bytes:
        """A camera frame; while a command runs, the latest one it pushed."""
        if self.running and view in self.frames:
            return self.frames[view]
        return bytes(self._call("camera", view, width, height))

    def close(self) -> None:
        if self._process.is_alive() and not self.crashed:
            with contextlib.suppress(SessionCrashed, SessionError):
                self._call("close", timeout=10)
        self._kill()
