"""The simulated PR2 world (PyBullet for physics and the camera, Pinocchio for
kinematics). PyBullet is imported in one place, :mod:`.bullet`, which silences
its banner on standard output."""

from .bullet import quiet_stdout

__all__ = ["quiet_stdout"]
