"""Fingerprints of the dry-world traces of the shipped programs: what
``tests/test_state.py`` holds language version 2 to (every version 1 program
keeps its trace exactly, spec section 7).

For each version 1 program of ``programs/`` and each of three outcome scripts (every Op
succeeds; every Op takes its second outcome, then its last, then succeeds;
every Op takes its last outcome twice), the JSON Lines trace of a run of at most
300 steps, as a SHA-256 of its text and its step count. Written by the version 1
interpreter (commit 012d354) to ``tests/data/v1_traces.json``:

    .venv/bin/python scripts/v1_traces.py > tests/data/v1_traces.json
"""

from __future__ import annotations

import hashlib
import io
import json
from pathlib import Path

from roboflow.lang import JsonLinesTrace, Machine, Op, check_file
from roboflow.procedures import REGISTRY
from roboflow.worlds import DryWorld

ROOT = Path(__file__).resolve().parent.parent
MAX_STEPS = 300


def scripts(program: object) -> dict[str, dict[str, list[str]]]:
    ops = {f"{g.id}.{nid}": REGISTRY[node.operation.type].outcomes
           for g in program.graphs for nid, node in g.nodes  # type: ignore[attr-defined]
           if isinstance(node, Op)}
    return {
        "success": {},
        "second-last": {k: [o[min(1, len(o) - 1)], o[-1]] for k, o in ops.items()},
        "last-twice": {k: [o[-1], o[-1]] for k, o in ops.items()},
    }


def is_v1(path: Path) -> bool:
    """Whether a shipped program is one of language version 1 (the version 1
    interpreter cannot read one of version 2; a version 2 program has no version 1
    trace to keep)."""
    checked = check_file(path, REGISTRY)
    return checked.valid and getattr(checked.program, "version", 1) == 1


def trace(path: Path, script: dict[str, list[str]]) -> tuple[str, int]:
    checked = check_file(path, REGISTRY)
    out = io.StringIO()
    Machine(checked.program, REGISTRY, DryWorld(script), max_steps=MAX_STEPS,
            observers=[JsonLinesTrace(out)]).run()
    text = out.getvalue()
    return hashlib.sha256(text.encode()).hexdigest(), text.count("\n") - 1


def main() -> None:
    table = {}
    for path in sorted((ROOT / "programs").glob("*.json")):
        if not is_v1(path):
            continue
        program = check_file(path, REGISTRY).program
        for name, script in scripts(program).items():
            digest, steps = trace(path, script)
            table[f"{path.stem}/{name}"] = {"sha256": digest, "steps": steps}
    print(json.dumps(table, indent=1, sort_keys=True))


if __name__ == "__main__":
    main()
