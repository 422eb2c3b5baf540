"""The simulated PR2 world (PyBullet for physics and the camera, Pinocchio for
kinematics). Importing it silences PyBullet's banner on standard output first."""

from .quiet import quiet_stdout  # noqa: F401,I001  (before anything imports pybullet)
