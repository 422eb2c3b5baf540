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
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from roboflow.procedures.library import Action, ActionPose, Landmark

from .kinematics import rot_to_quat
from .manipulation import frame_yaw, is_inside, landmark_frame, move_arm
from .perception import Camera, Detection
from .simulation import Simulation

LANDMARK_RADIUS = 0.3  # m


@dataclass
class Recorder:
    """Records one action's key poses on one arm."""

    sim: Simulation
    camera: Camera
    side: str = "r"
    detections: list[Detection] = field(default_factory=list)
    poses: list[tuple[str, ActionPose]] = field(default_factory=list)

    def perceive(self) -> list[Detection]:
        """Look with the head camera; what is seen becomes the candidate landmarks."""
        self.detections = self.camera.look()
        return self.detections

    def _yaw(self, d: Detection) -> float:
        """The yaw of a detection's frame relative to the robot base now."""
        rot = self.sim.base_transform().rotation
        return frame_yaw(d, math.atan2(rot[1, 0], rot[0, 0]), None)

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

    def action(self, name: str, description: str = "") -> Action:
        """The recorded action, with the landmarks its poses refer to. Two landmarks
        of one kind (a cup to pick up, a cup to put it on) are told apart by a
        number: ``cup`` and ``cup2``."""
        used = []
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
        poses = tuple(p if body == "base" else p.model_copy(update={"frame": names[body]})
                      for body, p in self.poses)
        landmarks = tuple(
            Landmark(name=names[d.name], shape=d.shape,
                     size=tuple(round(v, 4) for v in d.size),
                     color=tuple(round(min(max(v, 0.0), 1.0), 4) for v in d.color),
                     inside=is_inside(d, self.detections),
                     yaw=round(self._yaw(d), 5))
            for d in used)
        return Action(name=name, arm=self.side, description=description,
                      landmarks=landmarks, poses=poses)
