"""The dry world: operations do nothing but return a scripted outcome.

For testing program logic without a robot (spec section 6). The script maps
``"gid.nid"`` to a list of outcome names; each time that Op node runs it takes
the next name of its list; a node not listed, or whose list is used up, takes
its first (success) outcome.

The configuration σ is how far each listed node has read its list: an
immutable mapping, replaced (never changed) when a listed node runs, so a
snapshot of σ is just a reference and rewinding a dry run is free.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from roboflow.jsonfile import JsonFileError, read_json
from roboflow.lang import Op, OpSite, Program, Registry

DryConfig = Mapping[str, int]


class OutcomeScriptError(ValueError):
    """An outcomes script that does not fit the program: says which key and why."""


class DryWorld:
    """A world whose operations return scripted outcomes."""

    def __init__(self, script: Mapping[str, Sequence[str]] | None = None) -> None:
        self.script: dict[str, tuple[str, ...]] = {
            key: tuple(names) for key, names in (script or {}).items() if names
        }

    def perform(self, site: OpSite, config: DryConfig | None) -> tuple[DryConfig | None, str]:
        names = self.script.get(site.key)
        if names is None:
            return config, site.outcomes[0]
        used = config.get(site.key, 0) if config else 0
        if used >= len(names):
            return config, site.outcomes[0]
        return {**(config or {}), site.key: used + 1}, names[used]


def check_outcome_script(
    script: Any, program: Program, registry: Registry
) -> dict[str, list[str]]:
    """Check a parsed outcomes script against a program; return it as a plain dict.

    Raises :class:`OutcomeScriptError` naming the first key or name that does not fit.
    """
    if not isinstance(script, dict):
        raise OutcomeScriptError(
            'the outcomes file must hold a JSON object such as {"main.find": ["not_found"]}'
        )
    ops: dict[str, tuple[str, ...]] = {}
    for g in program.graphs:
        for nid, node in g.nodes:
            if isinstance(node, Op) and node.operation.type in registry:
                ops.setdefault(f"{g.id}.{nid}", registry[node.operation.type].outcomes)
    out: dict[str, list[str]] = {}
    for key, names in script.items():
        if key not in ops:
            raise OutcomeScriptError(
                f"key '{key}' names no Op node of the program: use \"graph.node\" of an Op"
            )
        if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
            raise OutcomeScriptError(f"the value of '{key}' must be a list of outcome names")
        for name in names:
            if name not in ops[key]:
                raise OutcomeScriptError(
                    f"'{key}' has no outcome '{name}': its outcomes are {', '.join(ops[key])}"
                )
        out[key] = list(names)
    return out


def load_outcome_script(path: Path, program: Program, registry: Registry) -> dict[str, list[str]]:
    """Read and check an outcomes file (``--outcomes FILE``)."""
    try:
        data = read_json(path)
    except JsonFileError as exc:
        raise OutcomeScriptError(str(exc)) from None
    try:
        return check_outcome_script(data, program, registry)
    except OutcomeScriptError as exc:
        raise OutcomeScriptError(f"{path}: {exc}") from None
