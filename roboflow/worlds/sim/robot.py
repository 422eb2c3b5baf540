"""The simulated PR2 in one PyBullet client: base, torso, head, arms and grippers.

The base moves on three planar joints (x, y, yaw) driven by velocity-limited
position motors, so it collides for real and an obstacle stops it. Arms, head
and grippers are position-controlled with velocity limits: a motion is one
target per joint, reached at a realistic speed by the physics, with no Python
work between simulation steps.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from .assets import pr2_planar_urdf
from .bullet import p, quiet_stdout
from .kinematics import arm_joint_names, configuration, full_model

TUCKED = {
    "r": (-0.05, 1.10, -1.56, -2.12, -1.42, -1.84, 0.21),
    "l": (0.05, 1.25, 1.79, -1.68, -1.73, -0.10, -0.09),
}
"""Arms folded against the body: the posture for driving."""


def _ready(side: str) -> tuple[float, ...]:
    out = list(TUCKED[side])
    if side == "l":
        # The left arm tucks under the right; it swings out folded as the right arm
        # is (mirrored), or lifting it drives the elbow into the shoulder.
        r = TUCKED["r"]
        out[1:4], out[5] = [r[1], -r[2], r[3]], r[5]
    out[0] = -1.2 if side == "r" else 1.2  # swing the folded arm out to the side...
    out[1] = -0.3  # ...and lifted, clear of a table in front
    return tuple(out)


READY = {s: _ready(s) for s in "rl"}
"""The arm folded, out to the side and lifted: where teaching starts."""

GRIPPER_OPEN = 0.52
GRIPPER_CLOSED = 0.0
GRIPPER_EMPTY = 0.08
"""At or below this finger angle (rad) the gripper is shut on nothing: its pads are
under 5 mm apart, and the thinnest thing it takes, a drawer's 2 cm handle bar,
stops them at 0.16."""
GRIP_EFFORT = 2.2
"""N m at each finger joint while closing."""
GRIP_FORCE = GRIP_EFFORT / 0.11
"""N each pad presses with, the effort over the 11 cm from the finger's joint to
the middle of its pad: 20 N, the force of PR2 grasps of things in a kitchen (its
gripper gives up to 80 N)."""
GRIP_SPEED = 0.6  # rad/s the fingers close at until they meet something
LINKAGE = 10.0  # 1/s: how hard the closing fingers are kept alike (close_gripper)
FINGERS_STILL = 0.05  # rad/s: fingers slower than this have stopped closing
GRIP_STILL = 6  # controller ticks (0.1 s) the fingers must stand still to have closed
GRIP_TICK = 2  # physics steps (at 120 Hz) per tick of the gripper's controller: 60 Hz
HOLD_EFFORT = 50.0  # N m: a stalled gripper's fingers stay where they are
PAD_FRICTION = 1.0  # the fingertips' rubber pads
PAD_STIFFNESS = 1e4  # N/m, and N s/m: the pads are rubber, which gives a little. With
PAD_DAMPING = 100.0  # rigid pads a 20 g paper cup let them close 1.4 cm into it.
ARM_SPEED = 0.9  # rad/s, the fastest joint of a synchronized arm motion
BASE_SPEED = 0.5  # m/s
BASE_TURN_SPEED = 0.8  # rad/s

_ARM_GAINS = ([0.2] * 7, [1.0] * 7)  # position and velocity gains of the arm motors
_FINGERS = ("l_finger", "r_finger")  # the tips and parallel links are fixed (assets.py)
_PLURAL = {"targetPosition": "targetPositions", "targetVelocity": "targetVelocities",
           "force": "forces", "positionGain": "positionGains", "velocityGain": "velocityGains"}
Motor = tuple[int, dict[str, float]]
"""A joint's last motor command: PyBullet's control mode and its values by keyword."""


class Counterbalance:
    """The torque gravity puts on each arm joint in a posture (Pinocchio, on the
    model PyBullet simulates), which the PR2's counterbalance springs take."""

    def __init__(self) -> None:
        self.model = full_model()
        self.data = self.model.createData()
        self._v = {s: [self.model.joints[self.model.getJointId(n)].idx_v
                       for n in arm_joint_names(s)] for s in "rl"}

    def torques(self, side: str, posture: dict[str, float]) -> np.ndarray:
        g = pin.computeGeneralizedGravity(self.model, self.data, configuration(posture))
        return np.asarray(g[self._v[side]])


class PR2:
    """The robot's body in a physics client, with its joint and link indices."""

    def __init__(self, client: int, pose: Sequence[float] = (0.0, 0.0, 0.0),
                 torso: float = 0.2) -> None:
        self.client = client
        with quiet_stdout():
            self.id = p.loadURDF(
                str(pr2_planar_urdf()), useFixedBase=True,
                flags=p.URDF_USE_INERTIA_FROM_FILE | p.URDF_MERGE_FIXED_LINKS,
                physicsClientId=client,
            )
        self.joint: dict[str, int] = {}
        self.link: dict[str, int] = {}
        self.limits: dict[str, tuple[float, float]] = {}
        self.effort: dict[str, float] = {}
        for i in range(p.getNumJoints(self.id, physicsClientId=client)):
            info = p.getJointInfo(self.id, i, physicsClientId=client)
            self.link[info[12].decode()] = i
            if info[2] != p.JOINT_FIXED:
                name = info[1].decode()
                self.joint[name] = i
                self.limits[name] = (info[8], info[9])
                self.effort[name] = info[10]
        self.base_joints = [self.joint[n] for n in ("base_x_joint", "base_y_joint",
                                                    "base_yaw_joint")]
        self.arm = {s: [self.joint[n] for n in arm_joint_names(s)] for s in "rl"}
        self._arm_effort = {s: np.array([self.effort[n] for n in arm_joint_names(s)])
                            for s in "rl"}
        self._gravity = Counterbalance()
        self.motors: dict[int, Motor] = {}
        """Each joint's last motor command (:meth:`_command`)."""
        self.fingers = {s: [self.joint[f"{s}_gripper_{f}_joint"] for f in _FINGERS]
                        for s in "rl"}
        self.head = [self.joint["head_pan_joint"], self.joint["head_tilt_joint"]]
        self.torso_height = torso
        self.palm = {s: self.link.get(f"{s}_gripper_palm_link", self.link[f"{s}_wrist_roll_link"])
                     for s in "rl"}
        self.pads = {s: [self.link[f"{s}_gripper_{f}_link"] for f in _FINGERS] for s in "rl"}
        """The links whose tips hold things: each finger with its tip (merged)."""
        for s in "rl":
            for link in self.pads[s]:
                p.changeDynamics(self.id, link, lateralFriction=PAD_FRICTION,
                                 contactStiffness=PAD_STIFFNESS, contactDamping=PAD_DAMPING,
                                 physicsClientId=client)
        # Start: everything still, arms tucked, grippers open.
        self.reset_joint(self.base_joints, list(pose))
        self.reset_joint([self.joint["torso_lift_joint"]], [torso])
        for s in "rl":
            self.reset_joint(self.arm[s], TUCKED[s])
            self.reset_joint(self.fingers[s], [GRIPPER_OPEN] * len(_FINGERS))
        self.reset_joint(self.head, [0.0, 0.0])
        self.hold_all()

    # -- low level -------------------------------------------------------------

    def reset_joint(self, joints: Sequence[int], values: Sequence[float]) -> None:
        for j, v in zip(joints, values, strict=True):
            p.resetJointState(self.id, j, v, 0.0, physicsClientId=self.client)

    def positions(self, joints: Sequence[int]) -> np.ndarray:
        states = p.getJointStates(self.id, joints, physicsClientId=self.client)
        return np.array([s[0] for s in states])

    def drive(self, joints: Sequence[int], targets: Sequence[float],
              speeds: Sequence[float], forces: Sequence[float]) -> None:
        """Position motors towards ``targets`` with per-joint velocity limits."""
        self._command(joints, p.POSITION_CONTROL, targetPosition=targets,
                      maxVelocity=[max(v, 1e-3) for v in speeds], force=forces,
                      positionGain=[0.3] * len(joints))

    def _command(self, joints: Sequence[int], mode: int, **values: Sequence[float]) -> None:
        """Command the motors of ``joints`` (each keyword's values, one per joint) and
        remember each joint's command in :attr:`motors`: PyBullet's saveState keeps
        no motors, so a checkpoint puts them back from there. A velocity limit
        goes through the one-joint call, the only one that takes it."""
        joints = list(joints)
        for i, j in enumerate(joints):
            self.motors[j] = (mode, {k: float(v[i]) for k, v in values.items()})
        self._issue(joints, mode)

    def _issue(self, joints: list[int], mode: int) -> None:
        if "maxVelocity" in self.motors[joints[0]][1]:
            for j in joints:
                p.setJointMotorControl2(self.id, j, mode, physicsClientId=self.client,
                                        **self.motors[j][1])
            return
        keys = self.motors[joints[0]][1]
        p.setJointMotorControlArray(
            self.id, joints, mode, physicsClientId=self.client,
            **{_PLURAL[k]: [self.motors[j][1][k] for j in joints] for k in keys})

    def restore_motors(self, joints: Sequence[int]) -> None:
        """Command the motors of ``joints`` as :attr:`motors` says (a checkpoint's
        restore: those commanded since)."""
        for j in joints:
            self._issue([j], self.motors[j][0])

    def hold_all(self) -> None:
        """Hold every joint where it is (the motors' initial targets)."""
        names = list(self.joint)
        joints = [self.joint[n] for n in names]
        for n, j, q in zip(names, joints, self.positions(joints), strict=True):
            force = 5000.0 if n.startswith("base_") else max(self.effort[n], 20.0)
            if "gripper" in n:
                force = 10.0
            self.drive([j], [q], [1.0], [force])

    # -- the body --------------------------------------------------------------

    def base_pose(self) -> tuple[float, float, float]:
        x, y, yaw = self.positions(self.base_joints)
        return float(x), float(y), float(math.atan2(math.sin(yaw), math.cos(yaw)))

    def base_yaw_unwrapped(self) -> float:
        return float(self.positions(self.base_joints[2:])[0])

    def head_angles(self) -> tuple[float, float]:
        pan, tilt = self.positions(self.head)
        return float(pan), float(tilt)

    def posture(self) -> dict[str, float]:
        """Every joint's angle (or position) by name: the robot as its encoders
        tell it."""
        names = list(self.joint)
        return dict(zip(names, self.positions([self.joint[n] for n in names]).tolist(),
                        strict=True))

    def arm_angles(self, side: str) -> np.ndarray:
        return self.positions(self.arm[side])

    def command_arm(self, side: str, targets: Sequence[float] | np.ndarray,
                    velocities: Sequence[float] | np.ndarray) -> None:
        """Set the arm's motors towards ``targets`` with ``velocities`` fed forward.
        Each motor's effort is the PR2's (its URDF limit), plus what the arm's
        counterbalance carries: the real arm hangs on springs that hold its weight
        in any posture, so its motors only move it (:class:`Counterbalance`)."""
        forces = self._arm_effort[side] + np.abs(self._gravity.torques(side, self.posture()))
        self._command(self.arm[side], p.POSITION_CONTROL, targetPosition=list(targets),
                      targetVelocity=list(velocities), force=forces.tolist(),
                      positionGain=_ARM_GAINS[0], velocityGain=_ARM_GAINS[1])

    def gripper_opening(self, side: str) -> float:
        """How far the fingers of ``side`` stand open (rad, as commanded: 0 closed)."""
        return float(np.mean(self.positions(self.fingers[side])))

    def feels_held(self, side: str) -> bool:
        """Whether the fingers of ``side`` stopped around something (neither open nor
        shut): what the gripper's encoders tell the robot, and all they tell it."""
        return GRIPPER_EMPTY < self.gripper_opening(side) < GRIPPER_OPEN - 0.1

    def command_gripper(self, side: str, opening: float) -> None:
        """Move the fingers of ``side`` to ``opening`` (rad): to open them."""
        self.drive(self.fingers[side], [opening] * len(_FINGERS), [1.5] * len(_FINGERS),
                   [10.0] * len(_FINGERS))

    def close_gripper(self, side: str) -> None:
        """One tick of the gripper's controller, closing the fingers of ``side``
        under an effort limit: each closes at GRIP_SPEED until its pad meets
        something, then presses with GRIP_EFFORT.

        The PR2's fingers are one linkage, so they close alike and centre what they
        take. Two motors of their own would not: pressing equally, they let what
        they hold drift to one side until a finger reaches its stop. So a finger
        ahead of the other is slowed, or backed off, by LINKAGE times the gap
        between them. Velocity motors, not a position target beyond the object:
        a position motor squeezing a light object drove one pad 2 cm into it with
        the solver iterations we run, while a velocity target stops at the surface,
        within a few millimetres."""
        q = self.positions(self.fingers[side])
        speeds = -GRIP_SPEED - LINKAGE * (q - q.mean())
        self._command(self.fingers[side], p.VELOCITY_CONTROL, targetVelocity=speeds.tolist(),
                      force=[GRIP_EFFORT] * len(_FINGERS))

    def fingers_still(self, side: str) -> bool:
        """Whether the fingers of ``side`` have stopped (closed on something, or shut)."""
        states = p.getJointStates(self.id, self.fingers[side], physicsClientId=self.client)
        return bool(max(abs(s[1]) for s in states) < FINGERS_STILL)

    def hold_fingers(self, side: str) -> None:
        """Hold the fingers of ``side`` where they stopped: the PR2's gripper holds
        a stalled grasp where it is, so what it holds cannot push one finger open
        as it closes the other (two motors each pressing with its own effort let a
        held thing drift to one side until a finger reached its stop)."""
        q = self.positions(self.fingers[side])
        self._command(self.fingers[side], p.POSITION_CONTROL, targetPosition=q.tolist(),
                      force=[HOLD_EFFORT] * len(_FINGERS), positionGain=[0.3] * len(_FINGERS))

    def command_head(self, pan: float, tilt: float) -> tuple[float, float]:
        """Turn the head towards (pan, tilt), clipped to its limits; returns the target."""
        lo_p, hi_p = self.limits["head_pan_joint"]
        lo_t, hi_t = self.limits["head_tilt_joint"]
        target = (min(max(pan, lo_p), hi_p), min(max(tilt, lo_t), hi_t))
        self._command(self.head, p.POSITION_CONTROL, targetPosition=list(target),
                      force=[60.0, 60.0], positionGain=[0.1, 0.1], velocityGain=[1.0, 1.0])
        return target

    def command_base(self, x: float, y: float, yaw: float, speed: float = BASE_SPEED) -> float:
        """Drive the base towards (x, y, yaw) along a straight line; returns the duration."""
        cx, cy, _ = self.base_pose()
        cyaw = self.base_yaw_unwrapped()
        dyaw = math.atan2(math.sin(yaw - cyaw), math.cos(yaw - cyaw))
        dist = math.hypot(x - cx, y - cy)
        duration = max(dist / speed, abs(dyaw) / BASE_TURN_SPEED, 0.05)
        speeds = [abs(x - cx) / duration, abs(y - cy) / duration, abs(dyaw) / duration]
        self.drive(self.base_joints, [x, y, cyaw + dyaw], speeds, [3000.0, 3000.0, 3000.0])
        return duration
