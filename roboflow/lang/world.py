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


CAUSES = ("perception", "reach", "motion", "grasp", "effect", "navigation")
"""The classes of reasons a world gives for an outcome other than success."""


class Outcome(str):
    """An outcome name with the world's reason for it: what a world may answer in
    place of the bare name. It *is* the name (a ``str``, so the interpreter maps it
    to a successor as any name), and carries ``detail``, a short reason such as
    ``block: best match 0.74 < 0.80``, and ``cause``, its class (one of
    :data:`CAUSES`), for traces and reports."""

    detail: str | None
    cause: str | None

    def __new__(cls, name: str, detail: str | None = None, cause: str | None = None
                ) -> Outcome:
        self = super().__new__(cls, name)
        self.detail = detail
        self.cause = cause
        return self


class World(Protocol):
    """The denotation of operations."""

    def perform(self, site: OpSite, config: Configuration) -> tuple[Configuration, str]:
        """Perform ``site.operation`` in ``config``; return the new configuration and
        the outcome that happened (one of ``site.outcomes``, as a name or an
        :class:`Outcome` that says why)."""
        ...


class WorldFault(Exception):
    """A world could not perform an operation (a simulator fault, a bad answer).

    The run stops with result ``error``; the message says where and why.
    """
