"""Debugging: run sessions over any world (stepping, breakpoints, forced outcomes,
rewind), in this process or, for the simulator, in a process of their own."""

from .remote import RemoteSession, SessionCrashed
from .session import Listener, Session, SessionError

__all__ = ["Listener", "RemoteSession", "Session", "SessionCrashed", "SessionError"]
