"""Previews of the next operation on the simulated PR2 (issue 20), in real PyBullet
scenes: a preview plans and performs the operation on a checkpoint of the world,
which is then put back exactly (the world's state hash, the trace and the step
count are unchanged), and what it predicts is what the step then does when
nothing changes in between; until bodies press on each other (PRESSING), a
previewed run is bit for bit the run never previewed. Also the 3D view's stream
of frames during a long Manipulate.

`make test` runs the first scenario of three programs (with perception, a grasp, a
drawer and a Navigate among them); --all-scenarios (make
test-all) the first and the last scenario of every sample program with
scenarios (the last is a varied scene of each)."""

from __future__ import annotations

import time
from typing import Any

import pytest

from conftest import PROGRAMS
from roboflow.debug.remote import RemoteSession, SimSpec
from roboflow.debug.session import Session, SessionError
from roboflow.evaluation import load_scenarios
from roboflow.evaluation.scenarios import apply_settings
from roboflow.lang import DEFAULT_MAX_DEPTH, check_file, print_program
from roboflow.procedures import REGISTRY
from roboflow.procedures.library import Library
from roboflow.worlds.sim import checkpoint
from roboflow.worlds.sim.scene import load_scene, vary_scene
from roboflow.worlds.sim.world import SimWorld

SCENARIOS = PROGRAMS / "scenarios"
ALL = sorted(p.stem for p in SCENARIOS.glob("*.json"))
QUICK = ("two_blocks_into_box", "drawer_open", "navigate_with_recovery")


def _session(name: str, which: int = 0) -> tuple[Session, Session]:
    """Two sessions of a scenario of ``name`` (its first): one to preview, one never
    previewed."""
    scenario = load_scenarios(SCENARIOS / f"{name}.json")[which]
    checked = check_file(PROGRAMS / f"{name}.json", REGISTRY)
    assert checked.program is not None
    program = apply_settings(checked.program, scenario.set)
    scene = vary_scene(load_scene(scenario.scene), scenario.vary)
    library = Library.load(PROGRAMS / "library")

    def world() -> SimWorld:
        return SimWorld(scene, scenario.seed, library, grasp_slip=scenario.grasp_slip,
                        perception_noise=scenario.perception_noise or "default")

    return (Session(program, REGISTRY, world, max_steps=scenario.max_steps),
            Session(program, REGISTRY, world, max_steps=scenario.max_steps))


def _differs(a: dict[str, bytes], b: dict[str, bytes]) -> list[str]:
    return sorted(k for k in a.keys() | b.keys() if a.get(k) != b.get(k))


@pytest.mark.parametrize(("name", "which"), [(n, 0) for n in ALL] + [(n, -1) for n in ALL],
                         ids=[f"{n}-first" for n in ALL] + [f"{n}-last" for n in ALL])
def test_a_preview_predicts_each_step_and_leaves_no_trace(
        name: str, which: int, request: pytest.FixtureRequest) -> None:
    """At each operation of a scenario's run: its first (three programs in make
    test, every one with --all-scenarios), and its last, a varied scene of its
    own (--all-scenarios), never looked at while previews were built."""
    if (which != 0 or name not in QUICK) and not request.config.getoption("--all-scenarios"):
        pytest.skip("every sample program: make test-all (pytest --all-scenarios)")
    previewed, plain = _session(name, which)
    ops = 0
    exact = True  # the run is still the very run of one never previewed
    try:
        while not previewed.machine.halted:
            world = previewed.world
            assert isinstance(world, SimWorld) and isinstance(plain.world, SimWorld)
            if previewed.machine.pending()[0] == "Op":
                before = checkpoint.state_parts(world)
                steps, trace = previewed.machine.steps, list(previewed.trace)
                exact = exact and not _pressing(world)  # see PRESSING
                result = previewed.preview("op")
                assert _differs(before, checkpoint.state_parts(world)) == [], result["node"]
                assert (previewed.machine.steps, list(previewed.trace)) == (steps, trace)
                previewed.step()
                plain.step()
                record = previewed.trace[-1]
                assert record["predicted"] == result["outcome"] == record["outcome"], record
                assert result["frames"] and len(result["frames"][0]["joints"]) == len(
                    result["joints"])
                if result["outcome"] == "success" and \
                        previewed.program.graph(record["graph"]).node(
                            record["node"]).operation.type == "Navigate":
                    assert len(result["base_path"]) >= 2  # the base's way there
                ops += 1
            else:
                previewed.step()
                plain.step()
            if exact:
                assert _differs(checkpoint.state_parts(world),
                                checkpoint.state_parts(plain.world)) == []
        assert ops >= 1
    finally:
        previewed.close()
        plain.close()


PRESSING = """A preview taken while bodies press on each other (what the hand holds,
nested cups) puts back every state PyBullet shows, but Bullet's contact warm
start between them is not in a saved state: from there on the run drifts from
one never previewed by about 1e-6 m (a save and restore with nothing in between
does it too). Before that, the two runs are equal bit for bit."""


def _pressing(world: SimWorld) -> bool:
    """Whether the robot touches an object, or two objects touch (see PRESSING)."""
    from roboflow.worlds.sim.bullet import p

    sim = world.sim
    objects = {b.id for b in sim.bodies.values() if b.role == "object"}
    for cp in p.getContactPoints(physicsClientId=sim.client):
        a, b = cp[1], cp[2]
        if (a in objects or a == sim.robot.id) and (b in objects or b == sim.robot.id):
            return True
    return False


def test_a_preview_of_a_call_runs_it_to_its_return_and_undoes_it() -> None:
    previewed, plain = _session("put_block_in_drawer")
    try:
        while previewed.machine.pending()[0] != "Call":
            previewed.step()
            plain.step()
        with pytest.raises(SessionError, match="not an operation"):
            previewed.preview("op")
        world = previewed.world
        assert isinstance(world, SimWorld)
        before = checkpoint.state_parts(world)
        result = previewed.preview("call")
        assert result["outcome"] in ("success", "failure")
        assert result["sim_seconds"] > 1.0 and len(result["frames"]) > 30
        assert len(result["base_path"]) >= 1 and len(result["base_path"][0]) == 3
        assert _differs(before, checkpoint.state_parts(world)) == []
        depth = previewed.machine.depth
        previewed.step_over()
        plain.step_over()
        returned = [r for r in previewed.trace if r.get("predicted") is not None]
        assert [(r["rule"], r["depth"]) for r in returned] == [(result["outcome"], depth + 1)]
        assert isinstance(plain.world, SimWorld)
        assert _differs(checkpoint.state_parts(world), checkpoint.state_parts(plain.world)) == []
    finally:
        previewed.close()
        plain.close()


def test_a_step_that_does_other_than_its_preview_says_so() -> None:
    """An object taken away between the preview and the step: the preview found it,
    the robot does not, and the step's record has both."""
    previewed, plain = _session("blocks_into_box", 2)
    plain.close()
    try:
        while True:
            kind, site = previewed.machine.pending()
            if kind == "Op" and site is not None and site.operation.type == "Manipulate":
                break
            previewed.step()
        result = previewed.preview("op")
        assert result["outcome"] == "success"
        world = previewed.world
        assert isinstance(world, SimWorld)
        from roboflow.worlds.sim.bullet import p
        for body in world.sim.bodies.values():  # the blocks leave the table
            if body.role == "object":
                p.resetBasePositionAndOrientation(body.id, [9, 9, 0.1], [0, 0, 0, 1],
                                                  physicsClientId=world.sim.client)
        previewed.step()
        record = previewed.trace[-1]
        assert record["predicted"] == "success" and record["outcome"] != "success", record
    finally:
        previewed.close()


def test_a_rewind_moves_again_what_a_hand_moved_before_and_forgets_the_rest() -> None:
    """An object moved by hand after the look is part of the run: a rewind to after
    the next step moves it again where it was moved, and the world is bit for bit
    the one the run had there; a rewind to before the move forgets it."""
    session, plain = _session("blocks_into_box", 2)
    plain.close()
    try:
        world = session.world
        assert isinstance(world, SimWorld)
        session.step()  # look
        on_table = checkpoint.state_parts(world)
        rest = session.put("block1", [0.3, 1.0])
        assert rest[2] < 0.05
        session.step()
        after = checkpoint.state_parts(session.world)  # type: ignore[arg-type]
        session.rewind(2)
        assert _differs(after, checkpoint.state_parts(session.world)) == []  # type: ignore[arg-type]
        session.rewind(1)
        assert _differs(on_table, checkpoint.state_parts(session.world)) == []  # type: ignore[arg-type]
        with pytest.raises(SessionError, match="fixed in place"):
            session.put("box", [0.5, 0.0])
    finally:
        session.close()


def test_frames_stream_while_a_long_manipulate_runs() -> None:
    """The pose events of a sim session's process during a Manipulate: at least 20 a
    wall second over the whole operation, planning and looking included (frames
    sent again while the robot stands still say ``repeat``), and the robot moving
    from frame to frame in most of them."""
    checked = check_file(PROGRAMS / "blocks_into_box.json", REGISTRY)
    assert checked.program is not None
    manipulate = next(n for g in checked.program.graphs for n, node in g.nodes
                      if node.kind == "Op" and node.operation.type == "Manipulate")
    spec = SimSpec(print_program(checked.program), "blocks", 1, str(PROGRAMS / "library"),
                   max_steps=1000, max_depth=DEFAULT_MAX_DEPTH)
    session = RemoteSession(spec)
    frames: list[tuple[float, dict[str, Any]]] = []
    session.listeners.append(lambda kind, data: frames.append((time.monotonic(), data))
                             if kind == "pose" else None)
    try:
        while session.state()["node"] != manipulate:
            session.step()
        frames.clear()
        t0 = time.monotonic()
        session.step()
        took = time.monotonic() - t0
        assert session.trace[-1]["rule"] == "op" and took > 0.5
        during = [f for t, f in frames if t <= t0 + took]
        assert len(during) / took >= 20, (len(during), took)
        times = [t for t, _ in frames]
        assert max(b - a for a, b in zip(times, times[1:], strict=False)) < 0.2
        fresh = [f for f in during if not f.get("repeat")]
        assert len({tuple(f["joints"]) for f in fresh}) > len(during) / 3
    finally:
        session.close()


def test_a_paced_session_moves_at_its_speed_and_previews_at_full_speed() -> None:
    """A session started with speed 2 steps a Manipulate at two simulated seconds a
    wall second at most, and streams a fresh frame about every 1/30 s of it (the
    robot's motion in up to 15 frames a simulated second, not in the 3 to 6 of an
    unpaced run); its preview of the same operation runs as fast as it can."""
    checked = check_file(PROGRAMS / "blocks_into_box.json", REGISTRY)
    assert checked.program is not None
    spec = SimSpec(print_program(checked.program), "blocks", 1, str(PROGRAMS / "library"),
                   max_steps=1000, max_depth=DEFAULT_MAX_DEPTH, speed=2.0)
    session = RemoteSession(spec)
    fresh: list[float] = []
    session.listeners.append(lambda kind, data: fresh.append(data["t"])
                             if kind == "pose" and not data.get("repeat") else None)
    try:
        session.step()  # look: now at find, a Manipulate
        t0 = time.monotonic()
        preview = session.preview("op")
        previewed = time.monotonic() - t0
        sim_seconds = preview["sim_seconds"]
        assert preview["outcome"] == "success" and sim_seconds > 3
        assert previewed < sim_seconds / 2 * 0.6, (previewed, sim_seconds)
        fresh.clear()
        t0 = time.monotonic()
        session.step()
        took = time.monotonic() - t0
        assert session.trace[-1]["outcome"] == "success"
        assert took >= sim_seconds / 2 * 0.9, (took, sim_seconds)
        assert len(fresh) / sim_seconds >= 12, (len(fresh), sim_seconds)  # 13.5 measured
    finally:
        session.close()


def test_the_state_hash_sees_a_change() -> None:
    """The hash the preview tests rely on tells a moved block and a motor command."""
    world = SimWorld("blocks", 0)
    try:
        a = checkpoint.state_parts(world)
        world.sim.robot.command_head(0.3, 0.2)
        b = checkpoint.state_parts(world)
        assert _differs(a, b) == ["PR2.motors"]
        world.sim.step(10)
        moved = _differs(b, checkpoint.state_parts(world))
        assert f"body {world.sim.robot.id}" in moved and "Simulation.steps" in moved
    finally:
        world.close()
