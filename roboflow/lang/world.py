"""What the interpreter needs from a world: the denotation of operations.

A world is an object with one job, ``[[o]](σ, ns)``: given the operation at a
node and the configuration σ, perform it and say which outcome happened. The
interpreter maps the outcome to the node's successor; it never asks what kind
of world it runs in.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol

from .model import Operation

Configuration = Any
"""The world configuration σ; opaque to the language (each world has its own)."""


@dataclass(frozen=True, slots=True)
class OpSite:
    """An operation where it stands in the program: what a world is asked to perform.

    ``key`` is ``"graph.node"``, the name scripts and fault injection use for it.
    """

    graph: str
    node: str
    operation: Operation
    outcomes: tuple[str, ...]
    key: str


class World(Protocol):
    """The denotation of operations."""

    def perform(self, site: OpSite, config: Configuration) -> tuple[Configuration, str]:
        """Perform ``site.operation`` in ``config``; return the new configuration and
        the outcome that happened (one of ``site.outcomes``)."""
        ...


class WorldFault(Exception):
    """A world could not perform an operation (a simulator fault, a bad answer).

    The run stops with result ``error``; the message says where and why.
    """
