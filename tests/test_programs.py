"""The paper's sample programs (Sec. IV-A) over their scenarios (Sec. IV-B).

Every program in programs/ checks against the library; every one with a
scenarios file (programs/scenarios/NAME.json) reaches what each of its first
:data:`QUICK` scenarios expects on the simulated PR2. With --all-scenarios (make
test-all), every scenario of each, and each over a sweep of seeds of its scenes,
where no run may end in an error."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from conftest import PROGRAMS
from roboflow.evaluation import evaluate, load_scenarios, seed_scenarios
from roboflow.lang import check_file
from roboflow.procedures import REGISTRY
from roboflow.procedures.library import Library, check_library

LIBRARY = PROGRAMS / "library"
SCENARIOS = PROGRAMS / "scenarios"
PROGRAM_FILES = sorted(PROGRAMS.glob("*.json"))
EVALUATED = sorted(p.stem for p in SCENARIOS.glob("*.json"))


def test_every_scenarios_file_has_its_program() -> None:
    assert EVALUATED, "no scenarios shipped"
    assert set(EVALUATED) <= {p.stem for p in PROGRAM_FILES}


@pytest.mark.parametrize("path", PROGRAM_FILES, ids=lambda p: p.stem)
def test_program_checks_against_the_library(path: Path) -> None:
    checked = check_file(path, REGISTRY)
    assert checked.valid, [str(p) for p in checked.problems]
    assert check_library(checked.program, _library_with_scene_locations(), "library") == []


def _library_with_scene_locations() -> Library:
    """The library and every shipped scene's locations, as a sim world sees them."""
    from roboflow.worlds.sim.scene import list_scenes, load_scene
    from roboflow.worlds.sim.world import add_scene_locations

    library = Library.load(LIBRARY)
    for name in list_scenes():
        library = add_scene_locations(library, load_scene(name))
    return library


KNOWN_MISSES: dict[tuple[str, str], str] = {}
"""Scenarios whose expectation is right and which the robot does not meet yet, with
why: the test fails when one of them starts to pass (take it off the list) or
another one misses."""


QUICK = 6
"""Scenarios per program in `make test` (the first ones of its file, where each file
puts its plain cases before its stress cases); `make test-all` runs them all."""


@pytest.mark.parametrize("name", EVALUATED)
def test_program_meets_every_scenario(name: str, request: pytest.FixtureRequest) -> None:
    scenarios = load_scenarios(SCENARIOS / f"{name}.json")
    if not request.config.getoption("--all-scenarios"):
        scenarios = scenarios[:QUICK]
    report = evaluate(PROGRAMS / f"{name}.json", scenarios, LIBRARY, workers=2)
    missed = {r["name"] for r in report["runs"] if not r["met"]}
    assert missed == {s for (program, s) in KNOWN_MISSES if program == name}
    assert report["results"]["error"] == 0
    # the scenarios exercise different traces
    assert len({json.dumps(r["coverage"], sort_keys=True) for r in report["runs"]}) >= 3


@pytest.mark.parametrize("name", EVALUATED)
def test_program_over_a_sweep_of_seeds(name: str, request: pytest.FixtureRequest) -> None:
    if not request.config.getoption("--all-scenarios"):
        pytest.skip("a sweep of seeds: make test-all (pytest --all-scenarios)")
    scenes = sorted({s.scene for s in load_scenarios(SCENARIOS / f"{name}.json")})
    sweep = [s for scene in scenes for s in seed_scenarios(scene, "0..9")]
    report = evaluate(PROGRAMS / f"{name}.json", sweep, LIBRARY, workers=2)
    errors = [(r["name"], r["error"]) for r in report["runs"] if r["result"] == "error"]
    assert not errors


REUSED = {"put_block_in_drawer": ("drawer_open", "drawer_close"),
          "take_block_out_of_drawer": ("drawer_open", "drawer_close"),
          "stack_cups_into_box": ("stack_cups",)}


@pytest.mark.parametrize("name", sorted(REUSED))
def test_programs_reuse_the_shipped_programs_they_call(name: str) -> None:
    """Fig. 6 and 8(b): a program that Calls drawer_open, drawer_close or stack_cups
    holds each as a graph exactly as that program is shipped."""
    graphs = {g["id"]: g for g in json.loads((PROGRAMS / f"{name}.json").read_text())["graphs"]}
    assert set(graphs) == {"main", *REUSED[name]}
    for called in REUSED[name]:
        shipped = json.loads((PROGRAMS / f"{called}.json").read_text())["graphs"]
        assert [g["id"] for g in shipped] == ["main"]
        assert {**graphs[called], "id": "main"} == shipped[0]


FETCH = """
fetch_{t} {{
  go   -> Op(Navigate(location="{t}"), [look, no])
  look -> Op(LookAt(pose="table"), [pick])
  pick -> Op(Manipulate(action="pick_paper_cup"), [got, no, no, no])
  got  -> Success
  no   -> Failure
}}
"""
FORGETFUL = """\
main {
  first  -> Call(fetch_table1, show, second)
  second -> Call(fetch_table2, show, none)
  show   -> Op(Navigate(location="user"), [back, lost])
  back   -> Op(Navigate(location="table1"), [aim, lost])
  aim    -> Op(LookAt(pose="table"), [down])
  down   -> Op(Manipulate(action="put_down"), [done, lost, lost, lost])
  done   -> Success
  none   -> Failure
  lost   -> Failure
}
""" + FETCH.format(t="table1") + FETCH.format(t="table2")
"""show_and_return as version 1 writes it without copying the way back per table:
both fetches merge at ``show``, and from there nothing tells which table it was."""


def test_show_and_return_puts_the_cup_back_where_a_program_without_state_cannot(
        tmp_path: Path) -> None:
    forgetful = tmp_path / "forgetful.rf"
    forgetful.write_text(FORGETFUL, encoding="utf-8")
    scenarios = load_scenarios(SCENARIOS / "show_and_return.json")[:2]
    assert [s.name for s in scenarios] == ["the cup on table1: back on table1",
                                           "the cup on table2: back on table2"]
    ours = evaluate(PROGRAMS / "show_and_return.json", scenarios, LIBRARY, workers=2)
    theirs = evaluate(forgetful, scenarios, LIBRARY, workers=2)
    assert [(r["result"], r["goal"]) for r in ours["runs"]] == [("success", True)] * 2
    # the cup from table2 is put down on table1: the run succeeds, the goal is missed
    assert [(r["result"], r["goal"]) for r in theirs["runs"]] == [("success", True),
                                                                 ("success", False)]
