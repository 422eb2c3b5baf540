"""The one rule for names of things saved as files: programs, actions, locations
and head poses.

A saved thing's name becomes its file name (``NAME.json``) and is how programs
refer to it (a Call names a program, a Manipulate an action), so one rule holds
for all of them, checked here and nowhere else: an identifier of 1 to 64
characters. Such a name can never reach outside its folder (no ``/``, no
``..``, never empty or absolute).
"""

from __future__ import annotations

import re
from typing import Annotated

from pydantic import Field

NAME_PATTERN = r"^[A-Za-z_][A-Za-z0-9_]{0,63}$"
NAME_RULE = "1 to 64 letters, digits and _, not starting with a digit"
_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]{0,63}")

Name = Annotated[str, Field(pattern=NAME_PATTERN, description=f"A name: {NAME_RULE}")]
"""The pydantic type of a saved thing's name (a 422 at the edge of the server)."""


class InvalidName(ValueError):
    """A name that breaks the rule; the message says what is allowed."""


def is_name(name: object) -> bool:
    return isinstance(name, str) and _NAME.fullmatch(name) is not None


def check_name(name: str, what: str = "name") -> str:
    """``name`` if it follows the rule; :class:`InvalidName` otherwise."""
    if not is_name(name):
        shown = repr(name[:80]) if isinstance(name, str) else type(name).__name__
        raise InvalidName(f"{shown} is not a valid {what}: use {NAME_RULE}")
    return name
