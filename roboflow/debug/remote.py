"""Sessions in a process of their own, for the simulator.

A simulated world runs C code (PyBullet, Pinocchio) that can crash or hang; a
:class:`RemoteSession` runs its :class:`~roboflow.debug.session.Session` in a
child process and talks to it over a pipe, so a crash or a hang becomes that
session's error and never takes down the server or another session. It has
the same methods as a local session.

The child says it is alive at least once a second (a heartbeat from a thread of
its own, so a long operation does not hide it). A child that says nothing for
``stall_timeout`` seconds — stopped, or stuck in C code that holds the
interpreter — is reported as stopped answering and killed, whether a command
was under way or not. The parent keeps a mirror of the child's state and trace,
updated after every command and step, so reading the state never waits for
the child.
"""

from __future__ import annotations

import contextlib
import multiprocessing as mp
import queue
import threading
import time
from dataclasses import dataclass, field
from multiprocessing.connection import Connection
from pathlib import Path
from typing import Any

from .session import Listener, SessionError
from .tracelog import TraceLog

_CTX = mp.get_context("spawn")
FRAME_EVERY = 0.5  # s of wall time between camera frames pushed while a command runs
HEARTBEAT = 1.0  # s between the child's "alive" messages
DEFAULT_STALL_TIMEOUT = 15.0  # s of silence after which a child counts as hung
DEFAULT_CALL_TIMEOUT = 600.0  # s one command may take in all (unpaced; see RemoteSession)
UNPACED_SPEED = 5.0
"""Simulated seconds a wall second the physics runs at here when nothing holds it
back, at the least (measured: about 5 with the 20 blocks of clutter, 31 in
blocks_into_box on blocks): a paced session's commands may take as much longer as
its speed is below this."""


class SessionCrashed(RuntimeError):
    """The session's process died or stopped answering; the session is over."""


class SessionBusy(SessionError):
    """Another command of the same session holds its process."""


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
    perception_noise: str = "default"
    follow: dict[str, list[str]] = field(default_factory=dict)  # outcomes to follow
    speed: float | None = None  # simulated seconds a wall second at most; None: all it can


class _Pipe:
    """The child's end: sends from several threads, one message at a time."""

    def __init__(self, conn: Connection) -> None:
        self.conn = conn
        self.lock = threading.Lock()

    def send(self, msg: tuple[Any, ...]) -> None:
        with self.lock:
            self.conn.send(msg)


def _heartbeat(pipe: _Pipe) -> None:  # pragma: no cover - child process
    while True:
        time.sleep(HEARTBEAT)
        try:
            pipe.send(("alive",))
        except OSError:
            return


class _PosePump:  # pragma: no cover - child process
    """Keeps the 3D view's frames coming at FRAME_RATE while a command runs: the
    simulation sends one as it steps (:class:`roboflow.worlds.sim.live.Throttle`),
    but while the robot plans or looks it does not step, and then this thread
    sends the last frame again, marked ``repeat`` (the robot is where it was).
    It never calls the simulator: that belongs to the command's thread."""

    def __init__(self, pipe: _Pipe) -> None:
        from roboflow.worlds.sim.live import FRAME_RATE

        self.pipe = pipe
        self.period = 1.0 / FRAME_RATE
        self.busy = False
        self.last: dict[str, Any] | None = None
        self.at = 0.0
        threading.Thread(target=self._run, daemon=True).start()

    def sent(self, frame: dict[str, Any]) -> None:
        self.last, self.at = frame, time.monotonic()

    def _run(self) -> None:
        while True:
            time.sleep(self.period / 2)
            frame = self.last
            if self.busy and frame is not None and time.monotonic() - self.at >= self.period:
                self.at = time.monotonic()
                try:
                    self.pipe.send(("event", "pose", {**frame, "repeat": True}))
                except OSError:
                    return


def _worker(conn: Connection, spec: SimSpec) -> None:  # pragma: no cover - child process
    pipe = _Pipe(conn)
    threading.Thread(target=_heartbeat, args=(pipe,), daemon=True).start()

    from roboflow.lang import parse
    from roboflow.procedures import REGISTRY
    from roboflow.procedures.library import Library
    from roboflow.worlds.sim import live
    from roboflow.worlds.sim.teach import COMMANDS, Teacher, TeachError, perform
    from roboflow.worlds.sim.world import SimWorld

    from .session import Session

    library_dir = Path(spec.library_dir) if spec.library_dir else None
    library = Library.load(library_dir) if library_dir else Library()

    def make_world() -> SimWorld:
        return SimWorld(spec.scene, spec.seed, library, grasp_slip=spec.grasp_slip,
                        perception_noise=spec.perception_noise, speed=spec.speed)

    last_frame = [0.0]
    pushed = [0]
    pending: list[Any] = []
    session: Session | None = None
    pose = _PosePump(pipe)

    def forward(kind: str, data: dict[str, Any]) -> None:
        if kind == "pose":
            pose.sent(data)
        pipe.send(("event", kind, data))
        if kind == "progress" and time.monotonic() - last_frame[0] > FRAME_EVERY:
            # during a long operation, fresh camera frames for viewers: the head's 2 a
            # second, the third person's (which the 3D view stands for) one in four
            last_frame[0] = time.monotonic()
            pushed[0] += 1
            for view in ("head", "overview") if pushed[0] % 4 == 1 else ("head",):
                pipe.send(("frame", view, world().camera_png(view)))
        while conn.poll():  # a pause may arrive while a run is going on
            msg = conn.recv()
            if msg[0] == "pause" and session is not None:
                session.pause()
            elif msg[0] != "pause":
                pending.append(msg)

    try:
        if spec.program_rf is None:
            own_world = make_world()
        else:
            session = Session(parse(spec.program_rf), REGISTRY, make_world,
                              max_steps=spec.max_steps, max_depth=spec.max_depth,
                              follow=spec.follow)
    except Exception as exc:  # noqa: BLE001 - reported to the parent as the session's error
        pipe.send(("reply", False, f"{type(exc).__name__}: {exc}"))
        return
    teachers: dict[int, Teacher] = {}

    def world() -> SimWorld:
        w = own_world if session is None else session.world
        assert isinstance(w, SimWorld)
        return w

    def teacher() -> Teacher:
        """The teacher of the world the session has now (a restart makes a new one)."""
        t = teachers.get(id(world()))
        if t is None:
            teachers.clear()
            t = teachers[id(world())] = Teacher(world(), library_dir)
        return t

    def state() -> dict[str, Any]:
        return teacher().state() if session is None else {
            **session.state(), "teach": {k: v for k, v in teacher().state().items()
                                         if k in ("recording", "run", "demonstrating")}}

    if session is not None:
        session.listeners.append(forward)
    pipe.send(("reply", True, state()))
    while True:
        msg = pending.pop(0) if pending else conn.recv()
        cmd, args = msg[0], msg[1:]
        if cmd == "close":
            (own_world if session is None else session).close()
            pipe.send(("reply", True, None))
            return
        if cmd == "pause":
            continue
        pose.busy = True
        try:
            if cmd == "camera":
                value: Any = world().camera_png(*args)
            elif cmd == "scene3d":
                value = live.scene_model(world().sim)
            elif cmd == "put":  # remembered by a run's session, for its rewinds
                value = world().sim.put(*args) if session is None else session.put(*args)
            elif cmd == "state":
                value = state()
            elif cmd == "teach":
                command = COMMANDS[args[0]].model_validate(args[1])
                value = {"result": perform(teacher(), command), "state": teacher().state()}
            elif cmd == "default_program":
                from roboflow.lang import print_program

                value = print_program(teacher().default_program())
            elif session is None:
                raise SessionError("this session is for teaching and has no program to run: "
                                   "start one with a program to debug it")
            elif cmd == "trace":
                value = list(session.trace)
            else:
                value = getattr(session, cmd)(*args)
            pipe.send(("mirror", state()))
            pipe.send(("event", "pose", live.frame(world().sim)))  # where it all stands now
            pipe.send(("reply", True, value))
        except (SessionError, TeachError, ValueError, KeyError) as exc:
            pipe.send(("reply", False, str(exc)))
        finally:
            pose.busy = False


class RemoteSession:
    """A session running in a child process (see the module docstring)."""

    def __init__(self, spec: SimSpec, *, start_timeout: float = 60.0,
                 call_timeout: float = DEFAULT_CALL_TIMEOUT,
                 stall_timeout: float = DEFAULT_STALL_TIMEOUT) -> None:
        self.listeners: list[Listener] = []
        self.crashed: str | None = None
        self._failing = False  # _fail under way (from the reader thread or a caller)
        self.call_timeout = call_timeout * max(1.0, UNPACED_SPEED / (spec.speed or UNPACED_SPEED))
        self.stall_timeout = stall_timeout
        self.running = False
        self._replies: queue.Queue[tuple[bool, Any]] = queue.Queue()
        self._trace = TraceLog()  # mirrored from step events
        self.frames: dict[str, bytes] = {}  # the latest camera frames pushed while running
        self._state: dict[str, Any] = {}
        self._lock = threading.Lock()  # one command at a time
        self._send_lock = threading.Lock()  # a pause may be sent while a command runs
        self._heard = time.monotonic()
        self._conn, child = _CTX.Pipe()
        self._process = _CTX.Process(target=_worker, args=(child, spec), daemon=True)
        self._process.start()
        child.close()
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()
        with self._lock:
            ok, value = self._wait(start_timeout)
        if not ok:
            self.close()
            raise SessionError(f"the simulator could not start: {value}")
        self._state = value

    # -- plumbing -------------------------------------------------------------------

    def _read(self) -> None:
        try:
            while True:
                if not self._conn.poll(0.25):
                    silent = time.monotonic() - self._heard
                    if silent > self.stall_timeout:
                        self._fail(f"the simulator stopped answering (nothing for "
                                   f"{silent:.0f} s) and was stopped")
                        return
                    continue
                msg = self._conn.recv()
                self._heard = time.monotonic()
                kind = msg[0]
                if kind == "alive":
                    continue
                if kind == "frame":
                    self.frames[msg[1]] = msg[2]
                elif kind == "mirror":
                    self._state = msg[1]
                elif kind == "event":
                    event, data = msg[1], msg[2]
                    if event == "step":
                        self._trace.append(data)
                    elif event == "state" and "graph" in data:
                        self._state = data
                    for listener in list(self.listeners):
                        listener(event, data)
                else:
                    self._replies.put((msg[1], msg[2]))
        except (EOFError, OSError):
            if not self.crashed:
                self._fail(self._ended())

    def _ended(self) -> str:
        """Why the session is over when its process died under it (killed, crashed)."""
        # so that its exit code is known (the reader and a sender may both wait here:
        # one of them reaps the process, the other sees the code once it is set)
        deadline = time.monotonic() + 2.0
        while self._process.exitcode is None and time.monotonic() < deadline:
            self._process.join(timeout=0.05)
        return f"the simulator process ended unexpectedly (exit code {self._process.exitcode})"

    def _fail(self, why: str) -> None:
        """The session is over: kill the child, then say so to whoever waits and
        listens (a state that says it stopped answering finds it dead, not about to
        be killed)."""
        if self.crashed or self._failing:
            return
        self._failing = True
        self._kill()
        self.crashed = why
        self._replies.put((False, SessionCrashed(why)))
        for listener in list(self.listeners):
            listener("error", {"error": why})

    def _wait(self, timeout: float) -> tuple[bool, Any]:
        try:
            ok, value = self._replies.get(timeout=timeout)
        except queue.Empty:
            self._fail(f"the simulator did not finish a command within {timeout:.0f} s "
                       f"and was stopped")
            raise SessionCrashed(self.crashed) from None
        if isinstance(value, SessionCrashed):
            raise value
        return ok, value

    def _call(self, cmd: str, *args: Any, timeout: float | None = None,
              queue_timeout: float = 5.0) -> Any:
        if self.crashed:
            raise SessionCrashed(self.crashed)
        if not self._lock.acquire(timeout=queue_timeout):
            raise SessionBusy("the simulator is busy with another command of this session: "
                              "try again when it is done")
        try:
            try:
                with self._send_lock:
                    self._conn.send((cmd, *args))
            except (OSError, BrokenPipeError):
                # the pipe broke before the reader saw the end: the same news, either way
                self._fail(self._ended())
                raise SessionCrashed(self.crashed) from None
            ok, value = self._wait(timeout or self.call_timeout)
        finally:
            self._lock.release()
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
        """The state, from the mirror (never waits for the child); while a command
        runs, the last state reported, with the step count of the last step event."""
        if self.crashed:
            return {"error": self.crashed}
        state = dict(self._state)
        if self.running:
            state["running"] = True
            if self._trace:
                state["steps"] = self._trace[-1]["step"]
        return state

    def _run(self, cmd: str, *args: Any) -> dict[str, Any]:
        self.running = True
        try:
            state = dict(self._call(cmd, *args))
        finally:
            self.running = False
        self._state = state
        if cmd in ("restart", "rewind"):
            trace = TraceLog()
            for record in self._call("trace"):
                trace.append(record)
            self._trace = trace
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

    def set_breakpoint(self, graph: str, node: str, on: bool = True,
                       condition: str | None = None) -> None:
        self._call("set_breakpoint", graph, node, on, condition)

    def force(self, graph: str, node: str, outcome: str | None) -> None:
        self._call("force", graph, node, outcome)

    @property
    def trace(self) -> TraceLog:
        return self._trace

    def teach(self, command: str, body: dict[str, Any]) -> dict[str, Any]:
        """A teaching command (:data:`roboflow.worlds.sim.teach.COMMANDS`): what it
        returned and the teaching state after it."""
        self.running = True
        try:
            return dict(self._call("teach", command, body))
        finally:
            self.running = False

    def preview(self, scope: str = "op") -> dict[str, Any]:
        """What the next operation or Call would do (:meth:`Session.preview`)."""
        self.running = True
        try:
            return dict(self._call("preview", scope))
        finally:
            self.running = False

    def scene3d(self) -> dict[str, Any]:
        """The place's bodies for the 3D view (:func:`roboflow.worlds.sim.live.scene_model`)."""
        return dict(self._call("scene3d"))

    def put(self, name: str, position: list[float]) -> list[float]:
        """Put an object elsewhere by hand (:meth:`Simulation.put`); where it rests."""
        self.running = True
        try:
            return list(self._call("put", name, position))
        finally:
            self.running = False

    def default_program(self) -> str:
        """The default program of the demonstrated run, as .rf text."""
        return str(self._call("default_program"))

    def camera_png(self, view: str = "head", width: int = 320, height: int = 240) -> bytes:
        """A camera frame; while a command runs, the latest one it pushed."""
        if self.running and view in self.frames:
            return self.frames[view]
        return bytes(self._call("camera", view, width, height))

    def close(self) -> None:
        """End the child: politely when it is free, at once when a command still holds
        it (a long drive, a stuck simulator)."""
        if self._process.is_alive() and not self.crashed and self._lock.acquire(timeout=1.0):
            try:
                with self._send_lock:
                    self._conn.send(("close",))
                with contextlib.suppress(queue.Empty):
                    self._replies.get(timeout=10)
            except OSError:
                pass
            finally:
                self._lock.release()
        self.crashed = self.crashed or "the session was closed"
        self._kill()
