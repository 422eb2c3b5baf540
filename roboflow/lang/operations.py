"""Operation types: the outcomes and parameter schema each operation declares.

The language only needs to know, for an operation type, its ordered outcomes
(the first is the success outcome) and how to check its parameters. The
concrete types (Manipulate, Navigate, LookAt) are declared once in
``roboflow.procedures`` and handed to the validator and the interpreter as a
:data:`Registry`, so the language stays free of any robot.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from pydantic import BaseModel, ValidationError

from .values import Params, thaw

CALL_OUTCOMES: tuple[str, str] = ("success", "failure")
"""The outcomes of a Call node, in order: the callee reached Success or Failure."""


@dataclass(frozen=True)
class OperationType:
    """What an operation type declares: its outcomes, in order, and its parameters."""

    name: str
    outcomes: tuple[str, ...]
    params: type[BaseModel]
    description: str = ""

    def check_params(self, params: Params) -> list[str]:
        """Messages saying what is wrong with ``params``; empty when they fit."""
        try:
            self.params.model_validate(thaw(params))
        except ValidationError as exc:
            return [_describe(err) for err in exc.errors()]
        return []

    def params_schema(self) -> dict[str, Any]:
        """The JSON Schema of the parameters (for the editor's side panel)."""
        return self.params.model_json_schema()


Registry = Mapping[str, OperationType]
"""Operation types by name."""


def _describe(err: Any) -> str:
    loc = ".".join(str(p) for p in err.get("loc", ()) if p != "__root__")
    msg = str(err.get("msg", "invalid"))
    if err.get("type") == "extra_forbidden":
        return f"unknown parameter '{loc}'"
    if err.get("type") == "missing":
        return f"missing parameter '{loc}'"
    msg = msg.removeprefix("Value error, ")
    return f"parameter '{loc}': {msg}" if loc else msg
