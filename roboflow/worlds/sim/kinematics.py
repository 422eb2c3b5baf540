"""Kinematics of the PR2 with Pinocchio: forward kinematics and inverse kinematics
of each arm's tool frame, and the head camera's pose.

IK works in the base frame (base_footprint) with the torso at a given height: a
model reduced to the seven joints of one arm, solved by damped least squares
with joint limits, seeded by demonstrated joint values and restarted from
random configurations (a fixed-seed generator, so results are reproducible).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import pinocchio as pin

from .assets import pr2_planar_urdf

ARM_JOINTS = ("shoulder_pan", "shoulder_lift", "upper_arm_roll", "elbow_flex",
              "forearm_roll", "wrist_flex", "wrist_roll")
CAMERA_FRAME = "high_def_optical_frame"


def arm_joint_names(side: str) -> tuple[str, ...]:
    """The seven joint names of arm ``side`` ('r' or 'l'), shoulder to wrist."""
    return tuple(f"{side}_{j}_joint" for j in ARM_JOINTS)


@lru_cache(maxsize=1)
def full_model() -> pin.Model:
    """The whole PR2 (planar base, torso, head, arms, grippers) as a Pinocchio model."""
    return pin.buildModelFromUrdf(str(pr2_planar_urdf()))


def configuration(angles: Mapping[str, float]) -> np.ndarray:
    """A configuration of the whole PR2 model from joint angles by name (the
    others at zero: a name the model lacks is left out); continuous joints take (cos, sin)."""
    model = full_model()
    q = pin.neutral(model)
    for name, value in angles.items():
        if not model.existJointName(name):
            continue
        joint = model.joints[model.getJointId(name)]
        if joint.nq == 2:
            q[joint.idx_q], q[joint.idx_q + 1] = math.cos(value), math.sin(value)
        else:
            q[joint.idx_q] = value
    return np.asarray(q)


def quat_to_rot(quat: np.ndarray) -> np.ndarray:
    """A rotation matrix from a quaternion (x, y, z, w)."""
    x, y, z, w = quat
    return np.array(pin.Quaternion(w, x, y, z).normalized().matrix())


def rot_to_quat(rot: np.ndarray) -> np.ndarray:
    q = pin.Quaternion(rot)
    q.normalize()
    return np.array([q.x, q.y, q.z, q.w])


@dataclass
class IKResult:
    q: np.ndarray
    iterations: int
    restarts: int


class ArmKinematics:
    """FK and IK of one arm's tool frame in the base frame, torso fixed."""

    def __init__(self, side: str, torso: float = 0.2) -> None:
        model = full_model()
        self.side = side
        self.joint_names = arm_joint_names(side)
        keep = {model.getJointId(n) for n in self.joint_names}
        lock = [j for j in range(1, model.njoints) if j not in keep]
        reference = pin.neutral(model)
        torso_id = model.getJointId("torso_lift_joint")
        reference[model.joints[torso_id].idx_q] = torso
        self.model = pin.buildReducedModel(model, lock, reference)
        self.data = self.model.createData()
        self.frame = self.model.getFrameId(f"{side}_gripper_tool_frame")
        joints = [self.model.joints[self.model.getJointId(n)] for n in self.joint_names]
        self._idx_q = [j.idx_q for j in joints]
        self._continuous = [j.nq == 2 for j in joints]
        lo = np.array([self.model.lowerPositionLimit[i] for i in self._idx_q])
        hi = np.array([self.model.upperPositionLimit[i] for i in self._idx_q])
        cont = np.array(self._continuous)
        self.lower = np.where(cont, -np.pi, lo)
        self.upper = np.where(cont, np.pi, hi)
        self._bounded = ~cont
        self.continuous = cont
        """Which joints turn without limits (forearm roll, wrist roll)."""

    def nearest(self, start: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """``goal`` with each continuous joint's angle the one nearest ``start``'s
        (a turn more or less is the same posture)."""
        out = np.array(goal, dtype=float)
        d = (out - start + np.pi) % (2 * np.pi) - np.pi
        out[self.continuous] = np.asarray(start)[self.continuous] + d[self.continuous]
        return out

    def _q(self, theta: np.ndarray) -> np.ndarray:
        q = np.zeros(self.model.nq)
        for i, (idx, cont) in enumerate(zip(self._idx_q, self._continuous, strict=True)):
            if cont:
                q[idx], q[idx + 1] = np.cos(theta[i]), np.sin(theta[i])
            else:
                q[idx] = theta[i]
        return q

    def fk(self, theta: np.ndarray) -> pin.SE3:
        """The tool frame's pose in the base frame for arm joint angles ``theta``."""
        pin.framesForwardKinematics(self.model, self.data, self._q(np.asarray(theta)))
        return self.data.oMf[self.frame].copy()

    def ik(
        self,
        target: pin.SE3,
        seed: np.ndarray | None = None,
        *,
        restarts: int = 8,
        max_iterations: int = 60,
        tolerance: tuple[float, float] = (1e-3, 5e-3),
        accept: Callable[[np.ndarray], bool] | None = None,
    ) -> IKResult | None:
        """Joint angles reaching ``target`` (base frame) within limits, or None.

        ``tolerance`` is (position in metres, rotation in radians). A solution
        ``accept`` refuses (one in collision) is dropped, and the search restarts
        from the next random posture.
        """
        model, data, frame = self.model, self.data, self.frame
        rng = np.random.default_rng(7)
        start = np.clip(seed if seed is not None else (self.lower + self.upper) / 2,
                        self.lower, self.upper)
        damping = 1e-4 * np.eye(6)
        total = 0
        for attempt in range(restarts + 1):
            theta = start.copy() if attempt == 0 else rng.uniform(self.lower, self.upper)
            for _ in range(max_iterations):
                total += 1
                q = self._q(theta)
                pin.framesForwardKinematics(model, data, q)
                err = pin.log6(data.oMf[frame].actInv(target)).vector
                if np.linalg.norm(err[:3]) < tolerance[0] and \
                        np.linalg.norm(err[3:]) < tolerance[1]:
                    if accept is None or accept(theta):
                        return IKResult(theta, total, attempt)
                    break
                jac = pin.computeFrameJacobian(model, data, q, frame, pin.LOCAL)
                step = jac.T @ np.linalg.solve(jac @ jac.T + damping, err)
                theta = theta + np.clip(step, -0.5, 0.5)
                theta[self._bounded] = np.clip(theta[self._bounded], self.lower[self._bounded],
                                               self.upper[self._bounded])
                cont = ~self._bounded
                theta[cont] = (theta[cont] + np.pi) % (2 * np.pi) - np.pi
        return None


class HeadKinematics:
    """The head camera's pose in the base frame for given pan, tilt and torso."""

    def __init__(self) -> None:
        self.model = full_model()
        self.data = self.model.createData()
        self.frame = self.model.getFrameId(CAMERA_FRAME)
        self._pan = self.model.joints[self.model.getJointId("head_pan_joint")].idx_q
        self._tilt = self.model.joints[self.model.getJointId("head_tilt_joint")].idx_q
        self._torso = self.model.joints[self.model.getJointId("torso_lift_joint")].idx_q
        self._q = pin.neutral(self.model)

    def camera(self, pan: float, tilt: float, torso: float) -> pin.SE3:
        """The optical frame (z forward, x right, y down) in the base frame."""
        q = self._q
        q[self._pan], q[self._tilt], q[self._torso] = pan, tilt, torso
        pin.framesForwardKinematics(self.model, self.data, q)
        return self.data.oMf[self.frame].copy()

    def aim(self, point: np.ndarray, torso: float) -> tuple[float, float]:
        """Pan and tilt that centre ``point`` (base frame) in the camera image."""
        pan = tilt = 0.0
        for _ in range(20):
            cam = self.camera(pan, tilt, torso)
            local = cam.actInv(point)  # in the optical frame
            d_pan = -np.arctan2(local[0], local[2])
            d_tilt = np.arctan2(local[1], local[2])
            pan, tilt = pan + d_pan, tilt + d_tilt
            if abs(d_pan) < 1e-5 and abs(d_tilt) < 1e-5:
                break
        return float(pan), float(tilt)
