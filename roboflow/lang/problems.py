"""Problems found in programs: the codes of spec section 5 and where they are."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

Severity = Literal["error", "warning"]

CODES: dict[str, tuple[Severity, str]] = {
    "E000": ("error", "syntax error or malformed file"),
    "E001": ("error", "two graphs with the same id"),
    "E002": ("error", "two nodes with the same id in one graph"),
    "E003": ("error", "a graph with no nodes (no start)"),
    "E004": ("error", "a graph with no Success node"),
    "E005": ("error", "a graph with no Op or Call node"),
    "E006": ("error", "an Op whose successor count differs from its operation's outcome count"),
    "E007": ("error", "a successor that names no node of the same graph"),
    "E008": ("error", "a Call to a graph that does not exist"),
    "E009": ("error", "a node other than the entry that no edge points at"),
    "E010": ("error", "an unknown operation type, or parameters that do not fit it"),
    "W101": ("warning", "a node that cannot be reached from the entry"),
    "W102": ("warning", "a node from which no terminal can be reached"),
    "W103": ("warning", "the main graph's Success cannot be reached from its entry"),
    "W104": ("warning", "graphs that call each other in a cycle (recursion)"),
    "E011": ("error", "a variable used but not declared in its graph, or declared twice"),
    "E012": ("error", "a type error: wrong kinds, a bad range, enum or initial value"),
    "E013": ("error", "a Call whose arguments do not match the callee's parameters, or a "
                      "main graph with parameters"),
    "E014": ("error", "an operation parameter $x that some value of x would make invalid"),
    "W105": ("warning", "a variable that is never read"),
    "W106": ("warning", "a property in the file's metadata that cannot be read"),
    "W107": ("warning", "a property in the file's metadata that some run breaks "
                        "(roboflow check and verify, issue 19)"),
}
"""Every problem code, with its severity and a one-line summary."""


@dataclass(frozen=True, slots=True)
class Problem:
    """One problem: a code, where it is (graph, node; line and column for syntax) and
    a message that says what to do about it."""

    code: str
    message: str
    graph: str | None = None
    node: str | None = None
    line: int | None = None
    column: int | None = None
    file: str | None = None

    @property
    def severity(self) -> Severity:
        return CODES[self.code][0]

    @property
    def is_error(self) -> bool:
        return self.severity == "error"

    def to_json(self) -> dict[str, object]:
        """The object of ``roboflow check --json`` (spec section 6)."""
        return {
            "code": self.code,
            "severity": self.severity,
            "graph": self.graph,
            "node": self.node,
            "message": self.message,
        }

    def __str__(self) -> str:
        where = []
        if self.file:
            where.append(self.file)
        # Syntax errors say their line and column in the message itself.
        if self.graph is not None:
            where.append(self.graph if self.node is None else f"{self.graph}.{self.node}")
        place = " ".join(where)
        return f"{self.code} {self.severity}{' ' + place if place else ''}: {self.message}"


class ProgramError(Exception):
    """Raised when a program cannot be read at all; carries the problems (E000, E001)."""

    def __init__(self, problems: list[Problem]) -> None:
        super().__init__("; ".join(str(p) for p in problems))
        self.problems = problems


def has_errors(problems: list[Problem]) -> bool:
    return any(p.is_error for p in problems)
