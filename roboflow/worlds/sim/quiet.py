"""Silence what PyBullet's C code prints on standard output.

PyBullet writes its build banner and URDF warnings straight to file descriptor
1, which would corrupt a JSON Lines trace written to stdout. Importing and
loading go through :func:`quiet_stdout`, which points fd 1 at /dev/null for the
duration (Python's own ``sys.stdout`` is flushed first and then keeps working).
"""

from __future__ import annotations

import contextlib
import os
import sys
import threading
from collections.abc import Iterator

_lock = threading.Lock()


@contextlib.contextmanager
def quiet_stdout() -> Iterator[None]:
    """Send C-level writes to fd 1 (and fd 2) to /dev/null while the block runs."""
    with _lock:
        for stream in (sys.stdout, sys.stderr):
            with contextlib.suppress(Exception):
                stream.flush()
        saved = [os.dup(1), os.dup(2)]
        devnull = os.open(os.devnull, os.O_WRONLY)
        try:
            os.dup2(devnull, 1)
            os.dup2(devnull, 2)
            yield
        finally:
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
            for fd in (*saved, devnull):
                os.close(fd)
