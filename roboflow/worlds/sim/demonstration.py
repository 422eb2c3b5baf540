"""Recording demonstrated actions in the simulator (programming by demonstration).

A demonstration starts by perceiving the scene: the detected objects are the
candidate landmarks, described as perception measured them. Each time the
demonstrator saves a pose, the tool frame is stored relative to the nearest
landmark within ``LANDMARK_RADIUS`` (the pr2_pbd rule the paper builds on;
the landmark's frame is its top centre, turned by its yaw, see
``manipulation.landmark_frame``), otherwise relative to the robot base, with the
gripper state and the arm's joint values as the IK seed. Only landmarks some
pose is relative to are kept, each with the yaw of its frame relative to the
robot, so that a replay turns the frame the same way on the object it matches.

The action also records its effect, for the robot to check by looking again
after a replay (post-conditions): for each landmark the hand took and let go,
where the top of what stood under the hand ended, in the frame of the landmark
it was let go at, and whether that was inside a container; for what was let
go where no landmark was near (put down on a table), where it stands relative
to the robot's base; and whether the hand ended holding something.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from roboflow.procedures.criteria import Criteria
from roboflow.procedures.library import Action, ActionPose, Effect, Landmark

from .kinematics import rot_to_quat
from .manipulation import frame_yaw, landmark_frame, move_arm, unchanged
from .perception import Camera, Detection
from .selection import is_inside
from .simulation import Simulation

LANDMARK_RADIUS = 0.3  # m
DROP_RADIUS = 0.12  # m: what the hand let go lies this close below where it opened
HELD = "held"  # the landmark name of what the hand held when the action began


@dataclass
class Recorder:
    """Records one action's key poses on one arm."""

    sim: Simulation
    camera: Camera
    side: str = "r"
    detections: list[Detection] = field(default_factory=list)
    poses: list[tuple[str, ActionPose]] = field(default_factory=list)
    tools: list[np.ndarray] = field(default_factory=list)  # the hand at each pose (world)

    def perceive(self) -> list[Detection]:
        """Look with the head camera; what is seen becomes the candidate landmarks."""
        self.detections = self.camera.look()
        return self.detections

    def _yaw(self, d: Detection) -> float:
        """The yaw of a detection's frame relative to the robot base now."""
        rot = self.sim.base_transform().rotation
        return frame_yaw(d, math.atan2(rot[1, 0], rot[0, 0]), None, d.symmetry)

    def landmark_name(self, d: Detection) -> str:
        return d.name.rstrip("0123456789") or d.name

    def save_pose(self, gripper: str) -> ActionPose:
        """Store the tool frame now, relative to the nearest landmark or the base."""
        sim = self.sim
        tool = sim.tool_pose(self.side)
        nearest: tuple[float, Detection] | None = None
        for d in self.detections:
            dist = float(np.linalg.norm(tool.translation - np.array(d.position)))
            if dist <= LANDMARK_RADIUS and (nearest is None or dist < nearest[0]):
                nearest = (dist, d)
        base = sim.base_transform()
        self.tools.append(np.array(tool.translation))
        if nearest is None:
            frame_name, rel = "base", base.actInv(tool)
        else:
            d = nearest[1]
            frame = landmark_frame(base, d, self._yaw(d))
            frame_name, rel = self.landmark_name(d), frame.actInv(tool)
        pose = ActionPose(
            frame=frame_name,
            position=tuple(float(v) for v in rel.translation),
            orientation=tuple(float(v) for v in rot_to_quat(rel.rotation)),
            gripper=gripper,
            seed=tuple(round(float(v), 5) for v in sim.robot.arm_angles(self.side)),
        )
        self.poses.append((nearest[1].name if nearest else "base", pose))
        return pose

    def move_to(self, target: pin.SE3, seed: np.ndarray | None = None) -> bool:
        """Move the tool frame to a world pose (IK and a real motion): how a scripted
        demonstrator guides the arm."""
        local = self.sim.base_transform().actInv(target)
        solution = self.sim.arms[self.side].ik(local, seed if seed is not None
                                               else self.sim.robot.arm_angles(self.side))
        return solution is not None and move_arm(self.sim, self.side, solution.q)

    def effects(self, after: list[Detection], names: dict[str, str]) -> tuple[Effect, ...]:
        """What the demonstration did (see the module docstring), from ``after``, a
        look once it is over; ``names`` maps detections to landmark names."""
        out = []
        base = self.sim.base_transform()
        taken: str | None = None
        previous = "open"
        for (body, pose), tool in zip(self.poses, self.tools, strict=True):
            if pose.gripper == "closed" and previous == "open":
                taken = body
            elif pose.gripper == "open" and previous == "closed" and taken is not None \
                    and body == "base":
                put = self._put_down(after, tool, names.get(taken, HELD))
                if put is not None:
                    out.append(put)
                taken = None
            elif pose.gripper == "open" and previous == "closed" and taken not in (None, "base") \
                    and body != "base":
                near = [d for d in after if math.dist(d.position[:2], tool[:2]) <= DROP_RADIUS
                        and not unchanged(d, self.detections)]
                at = next(d for d in self.detections if d.name == body)
                if near:
                    ended = min(near, key=lambda d: (d.role != "object",
                                                     math.dist(d.position[:2], tool[:2])))
                    rel = landmark_frame(base, at, self._yaw(at)).actInv(ended.top)
                    out.append(Effect(landmark=names[str(taken)], frame=names[body],
                                      top=tuple(round(float(v), 4) for v in rel),
                                      inside=is_inside(ended, after)))
                taken = None
            previous = pose.gripper
        return tuple(out)

    def _put_down(self, after: list[Detection], tool: np.ndarray, landmark: str
                  ) -> Effect | None:
        """The effect of letting go where no landmark is near (``tool``: the hand, world
        frame): what stands under the hand after, relative to the robot's base, so
        that a replay checks it stands where the robot put it. Nothing when what
        was let go is not seen, or is seen inside a container (a cup dropped into a
        trash can, whose walls hide most of it: its place in there is no effect
        to see again)."""
        near = [d for d in after if d.role == "object" and not unchanged(d, self.detections)
                and math.dist(d.position[:2], tool[:2]) <= DROP_RADIUS]
        if not near:
            return None
        ended = min(near, key=lambda d: math.dist(d.position[:2], tool[:2]))
        if is_inside(ended, after):
            return None
        rel = self.sim.base_transform().actInv(np.asarray(ended.top))
        return Effect(landmark=landmark, frame="base",
                      top=tuple(round(float(v), 4) for v in rel), inside=False)

    def landmarks(self) -> tuple[list[Detection], dict[str, str]]:
        """The detections the saved poses refer to, in the order first used, and the
        landmark name of each (detection name to landmark name). Two landmarks
        of one kind (a cup to pick up, a cup to put it on) are told apart by a
        number: ``cylinder`` and ``cylinder2``."""
        used: list[Detection] = []
        for body_name, _ in self.poses:
            d = next((d for d in self.detections if d.name == body_name), None)
            if d is not None and d not in used:
                used.append(d)
        names: dict[str, str] = {}
        for d in used:
            base_name, n = self.landmark_name(d), 1
            while (candidate := base_name if n == 1 else f"{base_name}{n}") in names.values():
                n += 1
            names[d.name] = candidate
        return used, names

    def action(self, name: str, description: str = "", after: list[Detection] | None = None,
               holding: bool | None = None,
               criteria: Mapping[str, Criteria] | None = None) -> Action:
        """The recorded action, with the landmarks its poses refer to
        (:meth:`landmarks`). With ``after`` (a look once the
        demonstration is over) it records its effects, and ``holding`` whether the
        hand ended holding something."""
        used, names = self.landmarks()
        poses = tuple(p if body == "base" else p.model_copy(update={"frame": names[body]})
                      for body, p in self.poses)
        landmarks = tuple(
            Landmark(name=names[d.name], shape=d.shape,
                     size=tuple(round(v, 4) for v in d.size),
                     color=tuple(round(min(max(v, 0.0), 1.0), 4) for v in d.color),
                     inside=is_inside(d, self.detections),
                     yaw=round(self._yaw(d), 5))
            for d in used)
        effects = self.effects(after, names) if after is not None else ()
        return Action(name=name, arm=self.side, description=description,
                      landmarks=landmarks, poses=poses, effects=effects, holding=holding,
                      criteria=dict(criteria or {}))
