"""Routes for debugging sessions: create, step, continue, pause, rewind, breakpoints,
forced outcomes, the trace, camera frames, and a WebSocket of events."""

from __future__ import annotations

import asyncio
import contextlib
import functools
import json
import random
from collections.abc import Callable
from typing import Annotated, Any, Literal

from fastapi import APIRouter, Path, Query, Response, WebSocket, WebSocketDisconnect
from pydantic import BaseModel, ConfigDict, Field

from roboflow.debug import RemoteSession, Session
from roboflow.debug.remote import SimSpec
from roboflow.lang import (
    DEFAULT_MAX_DEPTH,
    DEFAULT_MAX_STEPS,
    Checked,
    ConditionError,
    Program,
    ProgramError,
    check_document,
    load_document,
    parse_condition,
    print_program,
)
from roboflow.names import NAME_PATTERN
from roboflow.procedures import REGISTRY
from roboflow.procedures.library import check_library
from roboflow.worlds.dry import DryWorld, OutcomeScriptError, check_outcome_script

from .deps import LibraryDep, SessionsDep, SettingsDep, StoreDep
from .errors import ApiError, problem_responses
from .events import EventLog, messages
from .session_state import SessionState, session_state, state_json
from .sessions import Entry, SessionManager
from .store import ProgramStore, StoreError

router = APIRouter(prefix="/api/sessions", tags=["sessions"])

BATCH_EVERY = 0.05  # s: a watcher gets about one message batch this often, and
# with many watchers less often (5 ms times their number), so that the whole
# stream costs the event loop the same however many watch
Ident = Annotated[str, Field(pattern=r"^[A-Za-z_][A-Za-z0-9_]*$", max_length=200)]
SessionId = Annotated[str, Path(max_length=100, description="A session's id")]


class _In(BaseModel):
    model_config = ConfigDict(extra="forbid")


class DryWorldIn(_In):
    kind: Literal["dry"]
    outcomes: dict[str, list[str]] = Field(default_factory=dict,
                                           description='"graph.node" -> outcome names')


class SimWorldIn(_In):
    kind: Literal["sim"]
    scene: str | None = Field(None, max_length=200,
                              description="A shipped scene; the server's default if left out")
    seed: int = Field(0, ge=0, le=2**31 - 1)
    grasp_slip: float | None = Field(None, ge=0, le=1)
    speed: float | None = Field(
        None, gt=0, le=100, description="At most this many simulated seconds a wall second, "
        "to watch the robot: 1 is the real PR2's pace; left out, the physics runs as fast as "
        "it can (5 to 30 times that here). Previews always run as fast as they can")
    perception_noise: str | None = Field(
        None, pattern=r"^(default|none|(10(\.0+)?|\d(\.\d+)?))$",
        description="The head camera's sensor model: default (a Kinect-class sensor), "
                    "none (perfect depth), or a factor of the default noise from 0 to 10; "
                    "the server's (serve --perception-noise) if left out")
    outcomes: dict[str, list[str]] = Field(
        default_factory=dict, description='Outcomes to follow, "graph.node" -> outcome names '
        "(a counterexample of verify): each Op is performed on the robot, then takes the next "
        "outcome of its list, so the run follows that path; a trace record says followed, and "
        "actual where the robot's own outcome differed")


class NodeRef(_In):
    graph: Ident
    node: Ident


class BreakpointIn(NodeRef):
    condition: str | None = Field(
        None, max_length=2000, description="Stop only where this bool expression over the "
        "graph's variables holds (language version 2), e.g. \"thrown >= 2\"")


class ConditionIn(_In):
    condition: str | None = Field(None, max_length=2000, description=(
        "Stop only where this bool expression over the graph's variables holds; none: "
        "always"))


class SessionIn(_In):
    program: str | None = Field(None, pattern=NAME_PATTERN,
                                description="A saved program's name")
    inline: dict[str, Any] | None = Field(
        None, description="Or a program file document; neither (sim world only): a session "
                          "for teaching the robot, with no program")
    world: DryWorldIn | SimWorldIn = Field(discriminator="kind")
    max_steps: int = Field(DEFAULT_MAX_STEPS, ge=0)
    max_depth: int = Field(DEFAULT_MAX_DEPTH, ge=1, le=100_000)
    breakpoints: list[BreakpointIn] = Field(default_factory=list)


class SessionOut(BaseModel):
    id: str
    world: str
    program: str
    state: SessionState


class RewindIn(_In):
    step: int = Field(ge=0)


class ForceIn(_In):
    graph: Ident
    node: Ident
    outcome: Ident | None = Field(description="None undoes a forced outcome")


class TracePage(BaseModel):
    total: int
    offset: int
    records: list[dict[str, Any]]


def checked_program(store: ProgramStore, program: str | None, inline: dict[str, Any] | None,
                    ) -> tuple[Checked, str]:
    """The program a request names (a saved one) or holds (a document), read, linked
    and valid, with its name; an ApiError that lists the problems otherwise."""
    if (program is None) == (inline is None):
        raise ApiError(422, "give exactly one of program (a saved program's name) or inline "
                            "(a program document)")
    try:
        if program is not None:
            doc = store.document(program)
            name = program
        else:
            doc = load_document(inline)
            name = doc.name or "inline"
    except StoreError as exc:
        raise ApiError(exc.status, str(exc)) from None
    except ProgramError as exc:
        raise ApiError(422, "the program cannot be read", code="E000",
                       problems=[p.to_json() for p in exc.problems]) from None
    checked = check_document(doc, store.find, REGISTRY)
    if not checked.valid:
        raise ApiError(422, f"program '{name}' is not valid, so it cannot run: fix the "
                            f"problems listed", problems=[p.to_json() for p in checked.problems
                                                          if p.is_error])
    return checked, name


def _out(entry: Entry, state: dict[str, Any] | None = None) -> SessionOut:
    return SessionOut(id=entry.id, world=entry.world, program=entry.program,
                      state=session_state(entry.state() if state is None else state))


@router.post("", status_code=201, response_model=SessionOut, summary="Start a session",
             responses=problem_responses(404, 413, 422, 429, 503))
async def create_session(body: SessionIn, settings: SettingsDep, store: StoreDep,
                         manager: SessionsDep, library: LibraryDep) -> SessionOut:
    if body.max_steps > settings.max_steps:
        raise ApiError(422, f"max_steps may be at most {settings.max_steps} on this server")
    teaching = body.program is None and body.inline is None and body.world.kind == "sim"
    program: Program | None
    if teaching:
        program, name = None, "teaching"
    else:
        checked, name = checked_program(store, body.program, body.inline)
        program = checked.program
    world = body.world
    make: Callable[[], Session | RemoteSession]
    if isinstance(world, DryWorldIn):
        assert program is not None
        try:
            script = check_outcome_script(world.outcomes, program, REGISTRY)
        except OutcomeScriptError as exc:
            raise ApiError(422, f"outcomes: {exc}") from None
        dry_program = program

        def make() -> Session | RemoteSession:
            return Session(dry_program, REGISTRY, lambda: DryWorld(script),
                           max_steps=body.max_steps, max_depth=body.max_depth)
    else:
        from roboflow.worlds.sim.scene import SceneError, load_scene
        from roboflow.worlds.sim.world import add_scene_locations

        scene_name = world.scene or settings.scene
        if "/" in scene_name or scene_name.endswith(".json"):
            raise ApiError(422, "scene: name one of the shipped scenes (see /api/scenes)")
        try:
            scene = load_scene(scene_name)
        except SceneError as exc:
            raise ApiError(422, str(exc)) from None
        library = add_scene_locations(library, scene)
        missing = [] if program is None else \
            check_library(program, library, "of this server (or the scene)")
        if missing:
            raise ApiError(422, "the program uses procedures the library lacks",
                           problems=[p.to_json() for p in missing])
        follow: dict[str, list[str]] = {}
        if world.outcomes:
            if program is None:
                raise ApiError(422, "outcomes: a teaching session has no program to follow "
                                    "them in: name a program, or leave outcomes out")
            try:
                follow = check_outcome_script(world.outcomes, program, REGISTRY)
            except OutcomeScriptError as exc:
                raise ApiError(422, f"outcomes: {exc}") from None
        spec = SimSpec(None if program is None else print_program(program), scene_name,
                       world.seed, str(settings.library_dir), body.max_steps, body.max_depth,
                       world.grasp_slip, world.perception_noise or settings.perception_noise,
                       follow, world.speed)

        def make() -> Session | RemoteSession:
            return RemoteSession(spec, call_timeout=settings.sim_call_timeout,
                                 stall_timeout=settings.sim_stall_timeout)

    _check_breakpoints(program, body.breakpoints)
    entry = await manager.create(make, world.kind, name)
    for b in body.breakpoints:
        await manager.run(entry, functools.partial(entry.session.set_breakpoint, b.graph, b.node,
                                                   True, b.condition))
    return _out(entry)


def _check_breakpoints(program: Program | None, breakpoints: list[BreakpointIn]) -> None:
    """Breakpoints name nodes of the program, their conditions hold expressions of
    their graphs (422 before any session starts)."""
    if not breakpoints:
        return
    if program is None:
        raise ApiError(422, "breakpoints: a teaching session has no program to stop in")
    for i, b in enumerate(breakpoints):
        try:
            program.graph(b.graph).node(b.node)
        except KeyError:
            raise ApiError(422, f"breakpoints.{i}: the program has no node "
                                f"{b.graph}.{b.node}") from None
        if b.condition and b.condition.strip():
            try:
                parse_condition(program.graph(b.graph), b.condition)
            except ConditionError as exc:
                raise ApiError(422, f"breakpoints.{i}.condition: {exc}") from None


@router.get("", response_model=list[SessionOut], summary="Open sessions")
async def list_sessions(manager: SessionsDep) -> list[SessionOut]:
    """Answered from what each session last reported: a busy or stuck session is
    listed as it was, at once."""
    return [_out(e) for e in manager.list()]


@router.get("/{sid}", response_model=SessionOut, summary="A session's state",
            responses=problem_responses(404))
async def get_session(sid: SessionId, manager: SessionsDep) -> SessionOut:
    return _out(manager.get(sid))


@router.delete("/{sid}", status_code=204, summary="Close a session",
               responses=problem_responses(404))
def delete_session(sid: SessionId, manager: SessionsDep) -> Response:
    manager.delete(sid)
    return Response(status_code=204)


COMMAND_ERRORS = problem_responses(404, 409, 503)


async def _command(manager: SessionManager, sid: str, name: str, *args: Any,
                   background: bool = False) -> SessionOut:
    entry = manager.get(sid)
    fn = getattr(entry.session, name)
    result = await manager.run(entry, lambda: fn(*args), background=background)
    if result is None:
        return _out(entry, {**entry.state(), "running": True})
    return _out(entry, result)


@router.post("/{sid}/step", response_model=SessionOut, summary="One small step",
             responses=COMMAND_ERRORS)
async def step(sid: SessionId, manager: SessionsDep) -> SessionOut:
    return await _command(manager, sid, "step")


@router.post("/{sid}/step_over", response_model=SessionOut, summary="Run a Call to its return",
             responses=COMMAND_ERRORS)
async def step_over(sid: SessionId, manager: SessionsDep) -> SessionOut:
    return await _command(manager, sid, "step_over")


@router.post("/{sid}/step_out", response_model=SessionOut,
             summary="Run until the current graph returns", responses=COMMAND_ERRORS)
async def step_out(sid: SessionId, manager: SessionsDep) -> SessionOut:
    return await _command(manager, sid, "step_out")


@router.post("/{sid}/continue", response_model=SessionOut, status_code=202,
             summary="Run to a breakpoint, the end or a limit (in the background)",
             responses=COMMAND_ERRORS)
async def continue_(sid: SessionId, manager: SessionsDep) -> SessionOut:
    return await _command(manager, sid, "continue_", background=True)


@router.post("/{sid}/pause", response_model=SessionOut, summary="Interrupt a running session",
             responses=problem_responses(404))
async def pause(sid: SessionId, manager: SessionsDep) -> SessionOut:
    entry = manager.get(sid)
    entry.session.pause()
    if entry.busy is not None:
        with contextlib.suppress(TimeoutError, ApiError):
            await asyncio.wait_for(asyncio.shield(asyncio.wrap_future(entry.busy)), 10.0)
    return _out(entry)


@router.post("/{sid}/restart", response_model=SessionOut, summary="Start the run again",
             responses=COMMAND_ERRORS)
async def restart(sid: SessionId, manager: SessionsDep) -> SessionOut:
    return await _command(manager, sid, "restart")


@router.post("/{sid}/rewind", response_model=SessionOut,
             summary="Back to an earlier step, world restored", responses=COMMAND_ERRORS)
async def rewind(sid: SessionId, body: RewindIn, manager: SessionsDep) -> SessionOut:
    return await _command(manager, sid, "rewind", body.step)


NodePath = Annotated[str, Path(pattern=r"^[A-Za-z_][A-Za-z0-9_]*$", max_length=200)]


@router.put("/{sid}/breakpoints/{graph}/{node}", response_model=SessionOut,
            summary="Set a breakpoint", responses=COMMAND_ERRORS)
async def set_breakpoint(sid: SessionId, graph: NodePath, node: NodePath,
                         manager: SessionsDep, body: ConditionIn | None = None) -> SessionOut:
    return await _breakpoint(manager, sid, graph, node, True,
                             None if body is None else body.condition)


@router.delete("/{sid}/breakpoints/{graph}/{node}", response_model=SessionOut,
               summary="Clear a breakpoint", responses=COMMAND_ERRORS)
async def clear_breakpoint(sid: SessionId, graph: NodePath, node: NodePath,
                           manager: SessionsDep) -> SessionOut:
    return await _breakpoint(manager, sid, graph, node, False)


async def _breakpoint(manager: SessionManager, sid: str, graph: str, node: str,
                      on: bool, condition: str | None = None) -> SessionOut:
    entry = manager.get(sid)
    session = entry.session
    if isinstance(session, Session):  # local: may change while running
        try:
            session.set_breakpoint(graph, node, on, condition)
        except Exception as exc:  # noqa: BLE001 - SessionError, answered as 409
            raise ApiError(409, str(exc)) from None
        return _out(entry)
    await manager.run(entry, lambda: session.set_breakpoint(graph, node, on, condition))
    return _out(entry)


@router.post("/{sid}/force", response_model=SessionOut,
             summary="Force the outcome of an Op the next time it runs",
             responses=COMMAND_ERRORS)
async def force(sid: SessionId, body: ForceIn, manager: SessionsDep) -> SessionOut:
    entry = manager.get(sid)
    await manager.run(entry,
                      lambda: entry.session.force(body.graph, body.node, body.outcome))
    return _out(entry)


@router.get("/{sid}/trace", response_model=TracePage, summary="The trace, paged and filtered",
            responses=problem_responses(404))
def trace(sid: SessionId, manager: SessionsDep, offset: Annotated[int, Query(ge=0)] = 0,
          limit: Annotated[int, Query(ge=1, le=10_000)] = 500,
          graph: Annotated[str | None, Query(max_length=200)] = None,
          node: Annotated[str | None, Query(max_length=200)] = None,
          rule: Annotated[Literal["op", "call", "success", "failure"] | None, Query()] = None,
          ) -> TracePage:
    log = manager.get(sid).session.trace
    if graph is None and node is None and rule is None:
        return TracePage(total=len(log), offset=offset, records=log[offset:offset + limit])
    found = log.where(graph, node, rule)
    return TracePage(total=len(found), offset=offset,
                     records=[log[i] for i in found[offset:offset + limit]])


@router.get("/{sid}/trace.jsonl", summary="The trace as JSON Lines (spec format plus timing)",
            response_class=Response,
            responses={200: {"content": {"application/jsonl": {"schema": {"type": "string"}}}},
                       **problem_responses(404)})
async def trace_jsonl(sid: SessionId, manager: SessionsDep) -> Response:
    entry = manager.get(sid)
    lines = [json.dumps(r) for r in entry.session.trace]
    result = entry.state().get("result")
    if result:
        lines.append(json.dumps(result))
    return Response("\n".join(lines) + ("\n" if lines else ""), media_type="application/jsonl",
                    headers={"Content-Disposition": f'attachment; filename="{sid}.jsonl"'})


@router.get("/{sid}/camera/{view}.png", summary="The head camera or a third-person view",
            response_class=Response,
            responses={200: {"content": {"image/png": {"schema": {"type": "string",
                                                                  "format": "binary"}}}},
                       **problem_responses(404, 409, 503)})
async def camera(sid: SessionId, view: Literal["head", "overview"], manager: SessionsDep,
                 width: Annotated[int, Query(ge=16, le=1280)] = 320,
                 height: Annotated[int, Query(ge=16, le=960)] = 240) -> Response:
    entry = manager.get(sid)
    session = entry.session
    if not isinstance(session, RemoteSession):
        raise ApiError(409, "a dry session has no camera: start a sim session to see the robot")
    if session.running:  # the run goes on: its latest frame, if it pushed one yet
        png = session.frames.get(view)
        if png is None:
            raise ApiError(503, "the simulator is busy and has no frame yet: try again",
                           headers={"Retry-After": "1"})
    else:
        png = await manager.read(entry, lambda: session.camera_png(view, width, height))
    return Response(png, media_type="image/png", headers={"Cache-Control": "no-store"})


class ProgramNameIn(_In):
    name: str = Field(pattern=NAME_PATTERN,
                      description="The name to save the default program under")


@router.post("/{sid}/teach_program", summary="Save the default program of the recorded run",
             responses=problem_responses(404, 409, 422))
async def teach_program(sid: SessionId, body: ProgramNameIn, manager: SessionsDep,
                        store: StoreDep) -> dict[str, Any]:
    from roboflow.lang import Document, dump_document, parse

    entry = manager.get(sid)
    session = entry.session
    if not isinstance(session, RemoteSession):
        raise ApiError(409, "only a sim session has a robot to teach")
    rf = await manager.run(entry, session.default_program)
    if rf is None:
        raise ApiError(503, "the robot is still busy: try again", headers={"Retry-After": "1"})
    doc = dump_document(Document(parse(rf), name=body.name,
                                 metadata={"description": "made from a demonstrated run"}))
    try:
        saved = store.put(body.name, doc, create_only=True)
    except StoreError as exc:
        raise ApiError(exc.status, str(exc)) from None
    return {"name": saved.name, "etag": saved.etag, "program": saved.data}


async def events(websocket: WebSocket, sid: str) -> None:
    """Each step, state change and progress report of a session, as JSON messages:
    batched (at most one batch every BATCH_EVERY seconds), bounded (a watcher that
    falls behind skips old steps and is told how many: ``dropped``)."""
    manager: SessionManager = websocket.app.state.sessions
    try:
        entry = manager.get(sid)
    except ApiError as exc:
        await websocket.close(code=4404, reason=exc.detail[:120])
        return
    await websocket.accept()
    log: EventLog = entry.events
    watcher = log.watch(asyncio.get_running_loop())
    entry.watchers += 1
    gone = asyncio.Event()

    async def listen() -> None:  # notice a client that leaves while nothing happens
        while (await websocket.receive())["type"] != "websocket.disconnect":
            pass
        gone.set()
        watcher.wake.set()

    reader = asyncio.create_task(listen())
    try:
        await websocket.send_json({"type": "state", "data": state_json(entry.state())})
        while not gone.is_set():
            if log.wait(watcher):
                await watcher.wake.wait()
                continue
            batch, dropped = log.read(watcher)
            for text in messages(batch, dropped):
                await websocket.send_text(text)
            if any(e.event["type"] == "closed" for e in batch):
                await websocket.close()
                return
            # spread over the interval, so that many watchers woken by one event do
            # not all send at the same moment again and again
            await asyncio.sleep(max(BATCH_EVERY, 0.005 * entry.watchers)
                                * random.uniform(0.5, 1.5))
    except (WebSocketDisconnect, RuntimeError):
        pass
    finally:
        reader.cancel()
        log.forget(watcher)
        entry.watchers -= 1
