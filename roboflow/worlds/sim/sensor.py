"""The head camera as the Kinect-class RGB-D sensor a real PR2 carries.

The renderer's depth is exact; a structured-light sensor's is not. A
:class:`SensorModel` turns a perfect depth image into one such a sensor gives:

- noise whose standard deviation grows with the square of the distance
  (about 1.4 mm at 1 m and 5.7 mm at 2 m: Khoshelham and Oude Elberink, 2012);
- depth in steps that also grow with the square of the distance (the sensor
  measures disparity in whole sub-pixels: about 2.9 mm steps at 1 m);
- no return at many pixels on depth edges, where the projected pattern is
  split between two surfaces;
- a small error in where the head points (the encoders and the calibration are
  not perfect): a rotation of a few milliradians of each view.

It is seeded: the same seed gives the same images, so runs stay deterministic.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import pinocchio as pin

MISSING = np.nan
"""The depth of a pixel that returned nothing."""


@dataclass(frozen=True)
class SensorModel:
    """How far a sensor's depth image is from the truth (see the module docstring)."""

    depth_sigma: float = 1.425e-3  # m of noise at 1 m, growing with distance squared
    depth_step: float = 2.85e-3  # m between depth values at 1 m, growing likewise
    edge_dropout: float = 0.5  # chance that a pixel on a depth edge returns nothing
    edge_jump: float = 0.04  # m: a neighbour this much nearer or further makes an edge
    pointing_sigma: float = 0.003  # rad of head pointing error about each axis

    @classmethod
    def parse(cls, spec: str | float) -> SensorModel:
        """``default`` (a Kinect-class sensor), ``none`` (perfect), or a number that
        scales every error of the default (0.5: half as noisy)."""
        if isinstance(spec, str):
            if spec == "default":
                return cls()
            if spec == "none":
                return cls().scaled(0.0)
            try:
                spec = float(spec)
            except ValueError:
                raise ValueError(f"perception noise {spec!r}: use default, none, or a "
                                 f"number (a factor of the default noise)") from None
        if not 0.0 <= spec <= 10.0:
            raise ValueError(f"perception noise {spec}: a factor from 0 to 10")
        return cls().scaled(spec)

    def scaled(self, factor: float) -> SensorModel:
        return replace(self, depth_sigma=self.depth_sigma * factor,
                       depth_step=self.depth_step * factor,
                       edge_dropout=min(1.0, self.edge_dropout * factor),
                       pointing_sigma=self.pointing_sigma * factor)

    @property
    def perfect(self) -> bool:
        return self.depth_sigma == self.depth_step == self.edge_dropout == \
            self.pointing_sigma == 0.0

    def depth(self, depth: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """The depth image (metres along the optical axis) as the sensor gives it;
        pixels with no return are :data:`MISSING`."""
        if self.perfect:
            return depth
        # float32 throughout: a hundredth of a millimetre at 8 m, and half the work
        d = depth.astype(np.float32)
        square = d * d
        z = d + rng.standard_normal(d.shape, dtype=np.float32) \
            * (np.float32(self.depth_sigma) * square)
        if self.depth_step > 0:
            step = np.float32(self.depth_step) * square
            z = np.round(z / step) * step
        if self.edge_dropout > 0:
            jump = np.zeros(d.shape, dtype=bool)
            dv = np.abs(np.diff(d, axis=0)) > self.edge_jump
            du = np.abs(np.diff(d, axis=1)) > self.edge_jump
            jump[1:] |= dv
            jump[:-1] |= dv
            jump[:, 1:] |= du
            jump[:, :-1] |= du
            drop = jump & (rng.random(d.shape, dtype=np.float32) < self.edge_dropout)
            z[drop] = MISSING
        return np.asarray(z)

    def pointing(self, rng: np.random.Generator) -> pin.SE3:
        """The error of one view's camera pose, to compose with the pose the robot
        believes (a small rotation about the camera's centre)."""
        if self.pointing_sigma == 0.0:
            return pin.SE3.Identity()
        angles = rng.normal(0.0, self.pointing_sigma, 3)
        return pin.SE3(pin.utils.rpyToMatrix(*angles), np.zeros(3))
