"""Routes for a program's dry-world outcomes: per Op box, the outcomes it takes in
turn when the program runs in the dry world (spec section 6), so its logic can be
tried without the robot. Kept as ``DIR/outcomes/NAME.json``, the file ``roboflow
run --world dry --outcomes`` reads, and checked against the saved program."""

from __future__ import annotations

import json
from typing import Annotated, Any

from fastapi import APIRouter, Body

from roboflow.atomic import atomic_write_text
from roboflow.jsonfile import JsonFileError, read_json
from roboflow.procedures import REGISTRY
from roboflow.worlds.dry import OutcomeScriptError, check_outcome_script

from .api_programs import ProgramName, store_call
from .deps import StoreDep
from .errors import ApiError, problem_responses

router = APIRouter(prefix="/api/outcomes", tags=["programs"])

Outcomes = dict[str, list[str]]


@router.get("/{name}", response_model=Outcomes, summary="A program's dry-world outcomes",
            responses=problem_responses(404))
def get_outcomes(name: ProgramName, store: StoreDep) -> Outcomes:
    """None set is an empty script: every box takes its first outcome."""
    store_call(store.get, name)
    path = store.dir / "outcomes" / f"{name}.json"
    if not path.is_file():
        return {}
    try:
        data: Any = read_json(path)
    except JsonFileError as exc:
        raise ApiError(422, f"the saved outcomes are not readable ({exc}): save new ones") \
            from None
    return {str(k): [str(o) for o in v] for k, v in data.items()} if isinstance(data, dict) \
        else {}


@router.put("/{name}", response_model=Outcomes, summary="Set a program's dry-world outcomes",
            responses=problem_responses(404, 422))
def put_outcomes(name: ProgramName, store: StoreDep,
                 script: Annotated[Outcomes, Body(description='"graph.node" -> outcome '
                                                  'names, taken in turn')]) -> Outcomes:
    """Checked against the saved program: each key an Op box of it, each name one of
    that box's outcomes. Lists left empty are dropped."""
    doc = store_call(store.document, name)
    try:
        checked = check_outcome_script({k: v for k, v in script.items() if v},
                                       doc.program, REGISTRY)
    except OutcomeScriptError as exc:
        raise ApiError(422, f"outcomes: {exc}") from None
    folder = store.dir / "outcomes"
    folder.mkdir(exist_ok=True)
    atomic_write_text(folder / f"{name}.json", json.dumps(checked, indent=2) + "\n")
    return checked
