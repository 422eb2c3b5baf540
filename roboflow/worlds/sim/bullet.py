"""The one import of PyBullet: every module of the simulator takes ``p`` from here.

PyBullet prints its build banner on file descriptor 1 when it is imported,
which would corrupt a JSON Lines trace written to standard output; importing
it here, inside :func:`quiet_stdout`, keeps that out. Modules that wrote
``import pybullet as p`` relied on having this done first by an import above
theirs; taking ``p`` from this module makes the order irrelevant.
"""

from __future__ import annotations

from .quiet import quiet_stdout

with quiet_stdout():
    import pybullet as p

__all__ = ["p", "quiet_stdout"]
