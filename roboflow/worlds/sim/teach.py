"""Instantiating procedures on the simulated robot (paper Sec. III-D): the teacher.

The same operations back the editor's teaching controls and scripts:

- look-at: a point clicked in the camera image turns the head to centre it, and
  the pan and tilt are saved as a head pose;
- navigate: the base is jogged (forward, sideways, turning: under physics, so
  collisions are real) or sent to a spot, and its pose is saved as a location;
- manipulate: the gripper is jogged in 6 DoF (IK keeps the arm following; an
  unreachable target is refused and says so), opened and closed, and key poses
  are saved with the demonstration recorder, then saved as an action and
  replayed at once.

While recording is on, every procedure saved is also appended to a demonstrated
run, whose default program :func:`~roboflow.procedures.bottom_up.default_program`
builds (bottom-up programming).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
from pydantic import BaseModel

from roboflow.lang import Operation, Program
from roboflow.procedures import REGISTRY
from roboflow.procedures.bottom_up import default_program
from roboflow.procedures.criteria import Criteria, Description, Relation
from roboflow.procedures.library import Action, HeadPose, Library, Location

from . import manipulation, navigation, selection
from .collision import together
from .demonstration import Recorder
from .perception import FOV, HEIGHT, WIDTH, Detection, render
from .robot import GRIPPER_OPEN, READY
from .scene import Scene
from .teach_commands import (
    COMMANDS,
    DescribeAtPixel,
    Detect,
    Drive,
    GoTo,
    Gripper,
    JogArm,
    LookAtPixel,
    LookAtPose,
    MoveGripperTo,
    ProposeRelations,
    Replay,
    SaveAction,
    SaveHeadPose,
    SaveLocation,
    SavePose,
    SetRecording,
    StartAction,
    TeachCommand,
    TeachState,
    Which,
)
from .world import SimWorld

JOG_SPEED = 0.3  # m/s of the base while jogging
JOG_TURN = 0.6  # rad/s


class TeachError(ValueError):
    """A teaching request that cannot be done: says why."""


@dataclass
class Teacher:
    """Teaching on one simulated world; saves into ``library_dir`` (if given)."""

    world: SimWorld
    library_dir: Path | None = None
    recorder: Recorder | None = None
    recording: bool = False
    run: list[Operation] = field(default_factory=list)

    @property
    def sim(self) -> Any:
        return self.world.sim

    def _save(self, entry: Action | HeadPose | Location) -> None:
        if self.library_dir is not None:
            self.world.library.save(self.library_dir, entry)
        else:
            getattr(self.world.library, {Action: "actions", HeadPose: "head_poses",
                                         Location: "locations"}[type(entry)])[entry.name] = entry

    def _record(self, op: Operation) -> None:
        if self.recording:
            self.run.append(op)

    # -- look-at ------------------------------------------------------------------------

    def look_at_pixel(self, u: float, v: float, width: int = 320, height: int = 240
                      ) -> tuple[float, float]:
        """Turn the head to centre what is at pixel (u, v) of the head camera image."""
        if not (0 <= u < width and 0 <= v < height):
            raise TeachError(f"pixel ({u}, {v}) is outside the {width}x{height} image")
        frame = render(self.sim, width, height)
        f = (height / 2) / math.tan(math.radians(FOV) / 2)
        depth = float(frame.depth[int(v), int(u)])
        depth = min(depth, 6.0)  # nothing there: a point far along the ray
        local = np.array([(u + 0.5 - width / 2) / f * depth, (v + 0.5 - height / 2) / f * depth,
                          depth])
        point = self.sim.camera_pose().act(local)
        self.world.look_at({"target": point.tolist()})
        self.world.last_detections = self.world.camera.look()  # outlined in the robot view
        pan, tilt = self.sim.robot.head_angles()
        return float(pan), float(tilt)

    def look_at_pose(self, name: str) -> tuple[float, float]:
        """Point the head as the head pose ``name`` says, and look: what is seen is
        outlined (and recorded in a run, as a LookAt)."""
        if name not in self.world.library.head_poses:
            raise TeachError(f"the library has no head pose '{name}' (it has: "
                             f"{', '.join(sorted(self.world.library.head_poses)) or 'none'})")
        self.world.look_at({"pose": name})
        self.world.last_detections = self.world.camera.look()
        self._record(Operation("LookAt", {"pose": name}))
        pan, tilt = self.sim.robot.head_angles()
        return float(pan), float(tilt)

    def save_head_pose(self, name: str) -> HeadPose:
        pan, tilt = self.sim.robot.head_angles()
        pose = HeadPose(name=name, pan=round(pan, 4), tilt=round(tilt, 4))
        self._save(pose)
        self._record(Operation("LookAt", {"pose": name}))
        return pose

    # -- navigate -----------------------------------------------------------------------

    def drive(self, forward: float = 0.0, left: float = 0.0, turn: float = 0.0,
              seconds: float = 0.5) -> dict[str, float]:
        """Jog the base for ``seconds`` (speeds as fractions of the jog speed, -1..1),
        under physics: an obstacle stops it."""
        self.world.tuck()
        x, y, yaw = self.sim.robot.base_pose()
        dx, dy = forward * JOG_SPEED * seconds, left * JOG_SPEED * seconds
        gx = x + dx * math.cos(yaw) - dy * math.sin(yaw)
        gy = y + dx * math.sin(yaw) + dy * math.cos(yaw)
        self.sim.robot.command_base(gx, gy, self.sim.robot.base_yaw_unwrapped()
                                    + turn * JOG_TURN * seconds)
        self.sim.settle(seconds + 0.3)
        bx, by, byaw = self.sim.robot.base_pose()
        return {"x": round(bx, 4), "y": round(by, 4), "yaw": round(byaw, 4)}

    def go_to(self, x: float, y: float, yaw: float = 0.0) -> bool:
        """Send the base to a spot (as Navigate does); False if it cannot get there."""
        self.world.tuck()
        return navigation.navigate(self.sim, x, y, yaw) is None

    def save_location(self, name: str) -> Location:
        x, y, yaw = self.sim.robot.base_pose()
        loc = Location(name=name, x=round(x, 4), y=round(y, 4), yaw=round(yaw, 4))
        self._save(loc)
        self._record(Operation("Navigate", {"location": name}))
        return loc

    # -- manipulate ---------------------------------------------------------------------

    def start_action(self, side: str = "r") -> list[dict[str, Any]]:
        """Begin demonstrating an action: perceive the landmarks, untuck the arm."""
        if side not in ("r", "l"):
            raise TeachError("side is r (right arm) or l (left arm)")
        self.recorder = Recorder(self.sim, self.world.camera, side)
        seen = self.recorder.perceive()
        self.world.last_detections = seen
        if manipulation.is_tucked(self.sim, side):
            stuck = manipulation.reach(self.sim, side, np.array(READY[side]), self.world.known())
            if stuck is not None:
                raise TeachError(f"the arm cannot be unfolded: {stuck}")
        return [d.to_json() for d in seen]

    def _need_recorder(self) -> Recorder:
        if self.recorder is None:
            raise TeachError("start an action first (start_action)")
        return self.recorder

    def jog_arm(self, dx: float = 0.0, dy: float = 0.0, dz: float = 0.0, droll: float = 0.0,
                dpitch: float = 0.0, dyaw: float = 0.0) -> bool:
        """Move the gripper by a small step in the base frame (metres, radians); False
        (and no motion) if the target is out of reach or the arm would collide
        there (:meth:`_go`)."""
        rec = self._need_recorder()
        now = self.sim.arms[rec.side].fk(self.sim.robot.arm_angles(rec.side))
        turn = pin.utils.rpyToMatrix(droll, dpitch, dyaw)
        return self._go(pin.SE3(turn @ now.rotation, now.translation + np.array([dx, dy, dz])),
                        restarts=2)

    def move_gripper_to(self, position: list[float], orientation: list[float]) -> bool:
        """Move the gripper to a pose in the world (x, y, z; quaternion x, y, z, w), as
        dragging a target in the view does; False (no motion) if out of reach or
        the arm would collide there (:meth:`_go`)."""
        from .kinematics import quat_to_rot

        target = self.sim.base_transform().actInv(
            pin.SE3(quat_to_rot(np.array(orientation)), np.array(position, dtype=float)))
        return self._go(target, restarts=16)

    def _go(self, target: pin.SE3, restarts: int) -> bool:
        """Move the tool to ``target`` (base frame). A posture that collides with what
        the robot knows is refused (a replay could not take it; the hand may touch
        the objects seen when the action started). The arm goes on a
        collision-free path, or straight where it starts touching something
        (holding what it just grasped, say): the demonstrator guides it out."""
        rec = self._need_recorder()
        known = self.world.known()
        held = self.sim.held(rec.side)
        handles = [d.name for d in rec.detections if d.role == "handle"] \
            if held is not None and held.role == "drawer" else []
        moving = together(known, handles)  # it goes with the hand
        known = [k for k in known if not k.of(moving)]
        check = manipulation.planner(self.sim, rec.side, known, self._touchable()).checker(
            manipulation.carried(self.sim, rec.side))
        here = self.sim.robot.arm_angles(rec.side)
        solution = self.sim.arms[rec.side].ik(target, here, restarts=restarts,
                                              accept=lambda q: not check.collides(q))
        if solution is None:
            return False
        if check.collides(here):
            return manipulation.move_arm(self.sim, rec.side, solution.q)
        return manipulation.reach(self.sim, rec.side, solution.q, known,
                                  self._touchable()) is None

    def _touchable(self) -> set[str]:
        """What the demonstrator's hand may touch: the objects seen at the start of
        the action (a demonstration grasps and pushes them), and the drawer of a
        handle among them."""
        rec = self._need_recorder()
        return together(self.world.known(), [d.name for d in rec.detections])

    def gripper(self, open: bool) -> str | None:  # noqa: A002 - the API's own word
        """Open or close the gripper; closing on an object grasps it. Returns what the
        hand holds."""
        rec = self._need_recorder()
        if open:
            self.sim.release(rec.side)
            self.sim.robot.command_gripper(rec.side, GRIPPER_OPEN)
            self.sim.settle(manipulation.GRIP_TIME)
        else:
            manipulation.grip(self.sim, rec.side)
        held = self.sim.held(rec.side)
        return held.name if held else None

    def save_pose(self) -> dict[str, Any]:
        """Save the gripper's pose now (relative to the nearest landmark, or the base)."""
        rec = self._need_recorder()
        gripper = "closed" if self.sim.held(rec.side) is not None else "open"
        return dict(rec.save_pose(gripper).model_dump(mode="json"))

    def propose_relations(self) -> dict[str, list[dict[str, Any]]]:
        """By landmark of the action being demonstrated: the relations that held, when
        the demonstration began, of its object to the others seen
        (:func:`selection.proposals`), each with the seen object it holds to; the
        teacher keeps or drops them at save."""
        rec = self._need_recorder()
        used, names = rec.landmarks()
        base = self.sim.base_transform()
        return {names[d.name]: [_relation_json(r, y) for r, y in
                                selection.proposals(d, rec.detections, base, names)]
                for d in used}

    def save_action(self, name: str, description: str = "", keep_holding: bool = False,
                    criteria: Mapping[str, Criteria] | None = None) -> Action:
        """Save the demonstrated action and fold the arm; what the hand holds is let
        go unless ``keep_holding`` (an action that ends holding what it picked up).
        ``criteria``: by landmark, what the teacher kept of the proposed relations
        (:meth:`propose_relations`), saved with the action."""
        rec = self._need_recorder()
        if not rec.poses:
            raise TeachError("save at least one pose before saving the action")
        _, names = rec.landmarks()
        unknown = sorted(set(criteria or {}) - set(names.values()))
        if unknown:
            raise TeachError(f"criteria for {', '.join(unknown)}, which the action has no "
                             f"landmark of (it has: {', '.join(names.values()) or 'none'})")
        if self.sim.held(rec.side) is not None and not keep_holding:
            self.sim.release(rec.side)
            self.sim.robot.command_gripper(rec.side, GRIPPER_OPEN)
            self.sim.settle(manipulation.GRIP_TIME)
        stuck = manipulation.tuck(self.sim, rec.side, self.world.known())
        if stuck is not None:
            raise TeachError(f"the arm cannot be folded: {stuck}")
        # what the action did, seen as a replay will see it: arm folded, hand at rest
        holding = self.sim.robot.feels_held(rec.side)
        action = rec.action(name, description, after=rec.camera.look(), holding=holding,
                            criteria=criteria)
        self._save(action)
        self._record(Operation("Manipulate", {"action": name}))
        self.recorder = None
        return action

    def replay(self, name: str, similarity: float = 0.8) -> str:
        """Perform a saved action at once, as Manipulate would: its outcome."""
        if name not in self.world.library.actions:
            raise TeachError(f"the library has no action '{name}'")
        return self.world.manipulate({"action": name, "similarity": similarity})

    # -- which object: describing, detecting, outlining ----------------------------------

    def describe_at_pixel(self, u: float, v: float, width: int = 320, height: int = 240
                          ) -> dict[str, Any]:
        """Look, and describe the object seen at pixel (u, v): the detection whose box in
        the image holds the pixel (the smallest, if boxes overlap), as a description,
        and the relations it stands in to the others seen."""
        if not (0 <= u < width and 0 <= v < height):
            raise TeachError(f"pixel ({u}, {v}) is outside the {width}x{height} image")
        self.world.last_detections = seen = self.world.camera.look()
        px, py = u / width * WIDTH, v / height * HEIGHT
        under = [d for d in seen if d.bbox[0] <= px <= d.bbox[2] and d.bbox[1] <= py <= d.bbox[3]]
        if not under:
            raise TeachError("the camera sees no object there: click inside one of the "
                             f"outlined objects ({len(seen)} seen)" if seen else
                             "the camera sees no object: point the head at some first")
        d = min(under, key=lambda d: (d.bbox[2] - d.bbox[0]) * (d.bbox[3] - d.bbox[1]))
        self.world.last_found = [d.name]
        base = self.sim.base_transform()
        return {"object": d.name,
                "description": selection.describe(d).model_dump(mode="json"),
                "relations": [_relation_json(r, y) for r, y in selection.proposals(d, seen, base)]}

    def detect(self, params: Detect) -> dict[str, Any]:
        """Look as a Detect would: its outcome, what fits (the one found first), why not."""
        out = self.world.detect(params.model_dump(mode="json", exclude={"command"}))
        return {"outcome": str(out), "found": list(self.world.last_found),
                "reason": out.detail}

    def which(self, action: str | None, landmark: str | None, criteria: Criteria,
              similarity: float = 0.8, looks: Description | None = None
              ) -> list[dict[str, Any]]:
        """Which objects of the last look fit ``landmark`` of ``action`` (or a Detect's
        description, ``looks``) under ``criteria``, each with the relations that make
        it fit and the objects they hold to; nothing moves or looks again."""
        seen = self.world.last_detections
        fits: Callable[[Detection], bool]
        if looks is not None:
            others = selection.described_only(seen)
            desc = looks.model_copy(update={"properties": criteria.properties}) \
                if criteria.properties is not None else looks
            fits = lambda d: selection.fit_score(desc, d) is not None  # noqa: E731
        else:
            entry = self.world.library.actions.get(action or "")
            if entry is None:
                raise TeachError(f"the library has no action '{action}'")
            lm = next((m for m in entry.landmarks if m.name == landmark), None)
            if lm is None:
                raise TeachError(f"action '{action}' has no landmark '{landmark}' (it has: "
                                 f"{', '.join(m.name for m in entry.landmarks) or 'none'})")
            crits = {**entry.criteria, lm.name: criteria}
            others = manipulation.landmark_others(entry.landmarks, seen, similarity, crits)
            fits = lambda d: manipulation.landmark_fit(  # noqa: E731
                lm, criteria, d, seen, similarity)[1]
        base = self.sim.base_transform()
        out: list[dict[str, Any]] = []
        for d in seen:
            if not fits(d):
                continue
            shown = selection.witnesses(criteria.where, d, others, base)
            if shown is not None:
                out.append({"object": d.name, "relations": [
                    _relation_json(r, y) for r, y in shown]})
        if criteria.rank is not None:
            key = selection.rank_key(criteria.rank, base)
            order = {d.name: key(d) for d in seen}
            out.sort(key=lambda o: order[o["object"]])
        return out

    # -- bottom-up ----------------------------------------------------------------------

    def default_program(self) -> Program:
        """The default program of the run recorded so far."""
        if not self.run:
            raise TeachError("nothing was recorded: turn recording on and save procedures")
        return default_program(self.run, REGISTRY)

    def state(self) -> dict[str, Any]:
        return {**self.world.summary(), "recording": self.recording,
                "run": [{"type": op.type, "params": dict(op.params)} for op in self.run],
                "demonstrating": None if self.recorder is None else {
                    "side": self.recorder.side, "poses": len(self.recorder.poses)}}


def _relation_json(relation: Relation, to: Detection) -> dict[str, Any]:
    """A relation as the editor shows it: the relation, and the seen object it holds to."""
    return {"relation": relation.model_dump(mode="json"), "object": to.name}


def library_teacher(scene: Scene | str, seed: int, library_dir: Path) -> Teacher:
    """A teacher on a fresh world of ``scene`` (a scene, or its name), saving into
    ``library_dir``."""
    library = Library.load(library_dir) if library_dir.is_dir() else Library()
    return Teacher(SimWorld(scene, seed, library), library_dir)


# -- performing the commands a client sends ------------------------------------------


__all__ = ["COMMANDS", "TeachError", "Teacher", "library_teacher", "perform"]


def perform(teacher: Teacher, cmd: TeachCommand) -> Any:
    """Do one teaching command; what it returns, as plain JSON."""
    value: Any
    match cmd:
        case LookAtPixel():
            value = teacher.look_at_pixel(cmd.u, cmd.v, cmd.width, cmd.height)
        case LookAtPose():
            value = teacher.look_at_pose(cmd.name)
        case SaveHeadPose():
            value = teacher.save_head_pose(cmd.name)
        case Drive():
            value = teacher.drive(cmd.forward, cmd.left, cmd.turn, cmd.seconds)
        case GoTo():
            value = teacher.go_to(cmd.x, cmd.y, cmd.yaw)
        case SaveLocation():
            value = teacher.save_location(cmd.name)
        case StartAction():
            value = teacher.start_action(cmd.side)
        case JogArm():
            value = teacher.jog_arm(cmd.dx, cmd.dy, cmd.dz, cmd.droll, cmd.dpitch, cmd.dyaw)
        case MoveGripperTo():
            value = teacher.move_gripper_to(list(cmd.position), list(cmd.orientation))
        case Gripper():
            value = teacher.gripper(cmd.open)
        case SavePose():
            value = teacher.save_pose()
        case ProposeRelations():
            value = teacher.propose_relations()
        case SaveAction():
            value = teacher.save_action(cmd.name, cmd.description, cmd.keep_holding,
                                        cmd.criteria)
        case DescribeAtPixel():
            value = teacher.describe_at_pixel(cmd.u, cmd.v, cmd.width, cmd.height)
        case Detect():
            value = teacher.detect(cmd)
        case Which():
            value = teacher.which(cmd.action, cmd.landmark, cmd.criteria, cmd.similarity,
                                  cmd.object)
        case Replay():
            value = teacher.replay(cmd.name, cmd.similarity)
        case SetRecording():
            teacher.recording = cmd.on
            if cmd.clear:
                teacher.run.clear()
            value = None
        case TeachState():
            value = None
        case _:
            raise TeachError(f"no teaching command {type(cmd).__name__}")
    if isinstance(value, BaseModel):
        value = value.model_dump(mode="json")
    return value
