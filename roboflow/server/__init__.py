"""The RoboFlow server: a FastAPI app over the program store, the library, and
debugging sessions."""

from .app import create_app
from .settings import Settings, is_loopback

__all__ = ["Settings", "create_app", "is_loopback"]
