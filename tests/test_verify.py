"""`roboflow verify` (issue 19): the state space over every outcome, the built-in
checks, the property patterns with their scopes, and counterexamples that
replay in the dry world. Its exploration agrees with brute-force enumeration of
outcome choices by the independent reference interpreter."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from reference import run as reference_run
from test_state_properties import v2_program

from conftest import PROGRAMS
from roboflow.lang import Machine, OpSite, Program, check_file, parse, print_program
from roboflow.lang.monitor import PropertyMonitor
from roboflow.lang.properties import PropertyError, parse_property
from roboflow.lang.verify import StateSpace, outcomes_of, verify
from roboflow.procedures import REGISTRY
from roboflow.worlds import DryWorld

TYPES = list(REGISTRY)
DRAWER = "after Manipulate(open_drawer)=success eventually Manipulate(close_drawer) before end"


def broken(text: str, *props: str, checks: bool = False) -> list[dict[str, Any]]:
    """The violations of a program given as .rf text."""
    report = verify(parse(text), REGISTRY, [parse_property(p, TYPES) for p in props],
                    checks=checks)
    assert report.complete
    return [v.to_json() for v in report.violations]


def replay(program: Program, outcomes: dict[str, list[str]]) -> list[dict[str, Any]]:
    """The reference interpreter's trace of a run with these dry-world outcomes."""
    return reference_run(program, REGISTRY, DryWorld(outcomes), max_steps=500)


PICK_THROW = """
main {{
  look  -> Op(LookAt(pose="table"), [pick])
  pick  -> Op(Manipulate(action="pick"), [{after_pick}, look, fail, fail])
  throw -> Op(Manipulate(action="throw"), [done, fail, fail, fail])
  done  -> Success
  fail  -> Failure
}}
"""
KEEPS = PICK_THROW.format(after_pick="throw")
# a planted mistake: the not_found branch throws what it never picked
SKIPS = KEEPS.replace("[throw, look, fail, fail]", "[throw, throw, fail, fail]")

CASES = [
    # pattern, property, a program that keeps it, one that breaks it
    ("absence", "never Navigate(trash)", KEEPS,
     KEEPS.replace("[done, fail, fail, fail])", "[done, fail, fail, bin])\n"
                   "  bin   -> Op(Navigate(location=\"trash\"), [fail, fail])")),
    ("existence", "eventually Manipulate(pick)", KEEPS,
     "main {\n  look -> Op(LookAt(pose=\"table\"), [done])\n  done -> Success\n}\n"),
    ("universality", "always {n <= 2}",
     "main {\n  var n: int[0..3] = 0\n  look -> Op(LookAt(pose=\"table\"), [t])\n"
     "  t -> Test(n < 2, inc, done)\n  inc -> Set(n, n + 1, look)\n  done -> Success\n}\n",
     "main {\n  var n: int[0..3] = 0\n  look -> Op(LookAt(pose=\"table\"), [t])\n"
     "  t -> Test(n < 3, inc, done)\n  inc -> Set(n, n + 1, look)\n  done -> Success\n}\n"),
    ("precedence", "Manipulate(pick)=success precedes Manipulate(throw)", KEEPS, SKIPS),
    ("response", "after Manipulate(pick)=success eventually Manipulate(throw) before end",
     KEEPS, KEEPS.replace("[throw, look, fail, fail]", "[done, look, throw, fail]")),
]


@pytest.mark.parametrize(("pattern", "prop", "keeps", "breaks"), CASES,
                         ids=[c[0] for c in CASES])
def test_each_pattern_holds_of_one_program_and_is_broken_by_another(
        pattern: str, prop: str, keeps: str, breaks: str) -> None:
    assert parse_property(prop, TYPES).pattern == pattern
    assert broken(keeps, prop) == []
    [v] = broken(breaks, prop)
    assert v["check"] == "property" and v["property"] == prop
    # the counterexample replays: the reference interpreter takes the same steps
    program = parse(breaks)
    trace = replay(program, v["outcomes"])
    stepped = [f"{r['graph']}.{r['node']}" + (f" -> {r['outcome']}" if "outcome" in r else "")
               for r in trace if "graph" in r]
    assert stepped[:len(v["path"])] == v["path"]
    # a real run with those outcomes, watched as eval watches one, breaks it too;
    # every run of the program that keeps it keeps it (a few scripts)
    assert watched(program, prop, v["outcomes"]) is False
    for script in ({}, v["outcomes"], {"main.pick": ["not_found", "success"]}):
        assert watched(parse(keeps), prop, script) is True


def watched(program: Program, prop: str, outcomes: dict[str, list[str]]) -> bool:
    """Whether one dry run with these outcomes kept ``prop``, by :class:`PropertyMonitor`
    (what `roboflow eval` reports of each run)."""
    machine = Machine(program, REGISTRY, DryWorld({k: v for k, v in outcomes.items()
                                                   if k.split(".")[1] in dict(
                                                       program.graphs[0].nodes)}),
                      max_steps=500)
    monitor = PropertyMonitor(program, [parse_property(prop, TYPES)], machine.frame_values)
    machine.observers.append(monitor)
    machine.run()
    return monitor.verdicts()[prop]


LOOP = """
main {
  var n: int[0..3] = 0
  look  -> Op(LookAt(pose="table"), [pick])
  pick  -> Op(Manipulate(action="pick"), [throw, look, fail, fail])
  throw -> Op(Manipulate(action="throw"), [count, fail, fail, fail])
  count -> Set(n, n + 1, more)
  more  -> Test(n < 2, look, done)
  done  -> Success
  fail  -> Failure
}
"""


def test_the_scopes_before_after_and_between() -> None:
    """Two cups picked and thrown in a loop."""
    # nothing is thrown before a pick succeeded; after a throw, the loop picks again
    assert broken(LOOP, "never Manipulate(throw) before Manipulate(pick)=success") == []
    [v] = broken(LOOP, "never Manipulate(pick) after Manipulate(throw)")
    assert v["path"][-1].startswith("main.pick") and v["path"].count("main.count") == 1
    # each stretch from a look to a throw has a pick in it
    assert broken(LOOP, "eventually Manipulate(pick) between LookAt and Manipulate(throw)") \
        == []
    # a stretch the run leaves open does not count (Dwyer et al.'s between): after a
    # failed pick no throw comes, but no success closes the stretch either
    assert broken(LOOP, "eventually Manipulate(throw) between Manipulate(pick)=failed and "
                        "success") == []
    # before R where no run has an R: nothing to keep (vacuous)
    assert broken(LOOP, "never Manipulate(pick) before Navigate(trash)") == []
    # before success: every run that succeeds threw
    [v] = broken(LOOP, "never Manipulate(throw) before success")
    assert v["result"] == "success" and v["path"][-1] == "main.done"
    # a variable: it reaches 2 on a successful run, never 3
    assert broken(LOOP, "always {n <= 2}") == []
    assert broken(LOOP, "eventually {n == 2} before success") == []
    [v] = broken(LOOP, "never {n == 2}")
    assert v["outcomes"] == {"main.look": ["success"] * 2, "main.pick": ["success"] * 2,
                             "main.throw": ["success"] * 2}


def test_the_drawer_programs_close_the_drawer_on_every_path_to_the_end() -> None:
    """The promise the hand-written test kept (every way to the end passes a
    drawer_close), as a property of the shipped programs over every outcome; a
    mutation that skips the close after the block went in is caught, and its
    counterexample, run with `roboflow run --world dry --outcomes`, ends without
    closing."""
    for name in ("put_block_in_drawer", "take_block_out_of_drawer"):
        program = check_file(PROGRAMS / f"{name}.json", REGISTRY).program
        assert program is not None
        report = verify(program, REGISTRY, [parse_property(DRAWER, TYPES)])
        assert report.holds, [v.message for v in report.violations]
    text = print_program(check_file(PROGRAMS / "put_block_in_drawer.json", REGISTRY).program)
    mutated = text.replace('[close, close_anyway, close_anyway, close_anyway]',
                           '[done, close_anyway, close_anyway, close]')
    assert mutated != text
    [v] = broken(mutated, DRAWER)
    assert v["result"] == "success"
    assert v["path"][-1] == "main.done"


def test_verify_on_the_command_line_exits_by_what_holds_and_its_outcomes_replay(
        tmp_path: Path, roboflow_cmd: list[str]) -> None:
    text = print_program(check_file(PROGRAMS / "put_block_in_drawer.json", REGISTRY).program)
    mutated = tmp_path / "mutated.rf"
    mutated.write_text(text.replace('[close, close_anyway, close_anyway, close_anyway]',
                                    '[done, close_anyway, close_anyway, close]'))
    ok = subprocess.run([*roboflow_cmd, "verify", str(PROGRAMS / "put_block_in_drawer.json"),
                         "--property", DRAWER], capture_output=True, text=True)
    assert ok.returncode == 0, ok.stderr
    assert "everything holds" in ok.stdout
    bad = subprocess.run([*roboflow_cmd, "verify", str(mutated), "--property", DRAWER,
                          "--json"], capture_output=True, text=True)
    assert bad.returncode == 1, bad.stderr
    report = json.loads(bad.stdout)
    [v] = report["violations"]
    outcomes = tmp_path / "counterexample.json"
    outcomes.write_text(json.dumps(v["outcomes"]))
    trace = tmp_path / "trace.jsonl"
    run = subprocess.run([*roboflow_cmd, "run", str(mutated), "--world", "dry", "--outcomes",
                          str(outcomes), "--trace", str(trace)], capture_output=True, text=True)
    assert run.returncode == 0  # the run succeeds ...
    records = [json.loads(line) for line in trace.read_text().splitlines()]
    ops = [r for r in records if r.get("rule") == "op"]
    assert [r["node"] for r in ops] == ["look", "move", "look", "move"]
    assert not any(r.get("graph") == "drawer_close" for r in records)  # ... without closing
    # bad input: exit 2, one line that says what to fix
    for args in (["--property", "sometimes Manipulate(x)"],
                 ["--property", "never Teleport(home)"]):
        out = subprocess.run([*roboflow_cmd, "verify", str(mutated), *args],
                             capture_output=True, text=True)
        assert out.returncode == 2 and "Traceback" not in out.stderr
        assert out.stderr.count("\n") == 1 and "roboflow:" in out.stderr


def test_properties_kept_in_the_program_file_are_checked(tmp_path: Path,
                                                         roboflow_cmd: list[str]) -> None:
    doc = json.loads((PROGRAMS / "put_block_in_drawer.json").read_text())
    doc["metadata"]["properties"] = [DRAWER, "never Manipulate(block_into_drawer) "
                                             "before Manipulate(open_drawer)=success"]
    path = tmp_path / "kept.json"
    path.write_text(json.dumps(doc))
    out = subprocess.run([*roboflow_cmd, "verify", str(path), "--json"], capture_output=True,
                         text=True)
    report = json.loads(out.stdout)
    assert [v.get("property") for v in report["verdicts"] if v["check"] == "property"] == \
        doc["metadata"]["properties"]
    # the block goes in only after the drawer opened: it does, when the open succeeds;
    # when it fails, close_anyway runs and no block goes in
    assert out.returncode == 0, report["violations"]
    checked = subprocess.run([*roboflow_cmd, "check", str(path), "--json"],
                             capture_output=True, text=True)
    assert checked.returncode == 0 and json.loads(checked.stdout)["problems"] == []


def test_check_runs_the_kept_properties_and_reports_what_breaks_them(
        tmp_path: Path, roboflow_cmd: list[str]) -> None:
    """`roboflow check` reads metadata.properties (W106 for one it cannot read) and
    runs them (W107 for one a run breaks, with that run's outcomes); warnings, so
    the program stays valid and runs."""
    doc = json.loads((PROGRAMS / "put_block_in_drawer.json").read_text())
    move = next(n for n in doc["graphs"][0]["nodes"] if n["id"] == "move")
    move["next"] = ["done", "close_anyway", "close_anyway", "close"]  # skips the close
    doc["metadata"]["properties"] = [DRAWER, "sometimes Manipulate(x)", 7]
    path = tmp_path / "mutated.json"
    path.write_text(json.dumps(doc))
    out = subprocess.run([*roboflow_cmd, "check", str(path), "--json"], capture_output=True,
                         text=True)
    assert out.returncode == 0, out.stderr
    problems = json.loads(out.stdout)["problems"]
    assert sorted(p["code"] for p in problems) == ["W106", "W106", "W107"]
    [broken_one] = [p for p in problems if p["code"] == "W107"]
    assert DRAWER in broken_one["message"] and '"main.move": ["success"' in broken_one["message"]
    unread = [p["message"] for p in problems if p["code"] == "W106"]
    assert any("metadata.properties[1]" in m and "is not a property" in m for m in unread)
    assert any("metadata.properties[2] is not a text" in m for m in unread)


BUILTIN = {
    "reachable": "main {\n  var x: int[0..3] = 0\n  t -> Test(x == 1, never, done)\n"
                 "  never -> Op(LookAt(pose=\"table\"), [done])\n  done -> Success\n}\n",
    # (its Success is then reached by no run either)
    "success": "main {\n  var x: bool = false\n  t -> Test(x, done, look)\n"
               "  look -> Op(LookAt(pose=\"table\"), [fail])\n  done -> Success\n"
               "  fail -> Failure\n}\n",
    # a miss loops between t and s for ever: nothing in the loop sets x
    "livelock": "main {\n  var x: bool = false\n"
                "  pick -> Op(Manipulate(action=\"pick\"), [yes, t, t, t])\n"
                "  yes -> Set(x, true, t)\n  t -> Test(x, done, s)\n  s -> Set(x, false, t)\n"
                "  done -> Success\n}\n",
    "error": "main {\n  var n: int[0..2] = 0\n"
             "  find -> Op(Manipulate(action=\"pick\"), [done, inc, inc, inc])\n"
             "  inc -> Set(n, n + 1, find)\n  done -> Success\n}\n",
}


@pytest.mark.parametrize("check", sorted(BUILTIN))
def test_each_built_in_check_is_triggered(check: str) -> None:
    found = [v for v in broken(BUILTIN[check], checks=True)
             if check == "reachable" or v["check"] != "reachable"]
    assert [v["check"] for v in found] == [check], found
    [v] = found
    if check == "reachable":
        assert "main.never" in v["message"]
    if check == "error":  # the third miss would store 3 in n: the shortest such run
        assert v["outcomes"] == {"main.find": ["not_found"] * 3}
        trace = replay(parse(BUILTIN[check]), v["outcomes"])
        assert trace[-1]["result"] == "error"
    if check == "livelock":
        assert v["path"][-2:] == ["main.t -> false", "main.s"]
    # the shipped sample programs pass every built-in check
    assert broken(KEEPS, checks=True) == []


def test_the_shipped_programs_pass_the_built_in_checks_and_their_properties() -> None:
    """Every sample program: every node reachable, success reachable, no livelock,
    no range error (clear_table had one: its ninth try would store 9 in an
    int[0..8], found by verify and fixed), and the properties its file keeps (the
    drawer programs: the drawer is closed on every way to the end once it opened,
    and nothing goes in or comes out before it opened: this replaced a
    hand-written test of the graph)."""
    kept = 0
    for path in sorted(PROGRAMS.glob("*.json")):
        program = check_file(path, REGISTRY).program
        assert program is not None
        texts = json.loads(path.read_text())["metadata"].get("properties", [])
        kept += len(texts)
        report = verify(program, REGISTRY, [parse_property(t, TYPES) for t in texts])
        assert report.holds, (path.stem, [v.message for v in report.violations])
    assert kept >= 4


def test_properties_that_cannot_be_read_say_what_to_write() -> None:
    for text, says in [("", "empty"), ("sometimes LookAt", "is not a property"),
                       ("never Teleport(x)", "no operation type 'Teleport'"),
                       ("never {x >", "expression"), ("never node main", "GRAPH.NODE")]:
        with pytest.raises(PropertyError, match=says):
            parse_property(text, TYPES)


# -- the exploration agrees with brute force ----------------------------------------


class _Choices:
    """A world answering the outcomes of a prefix of choices, then each Op's first,
    noting how many outcomes each Op past the prefix had (to branch on)."""

    def __init__(self, prefix: tuple[int, ...]) -> None:
        self.prefix = prefix
        self.taken: list[int] = []  # how many outcomes each Op had, in order

    def perform(self, site: OpSite, config: Any) -> tuple[Any, str]:
        k = len(self.taken)
        self.taken.append(len(site.outcomes))
        return config, site.outcomes[self.prefix[k] if k < len(self.prefix) else 0]


def brute_force(program: Program, max_depth: int, runs: int = 800, steps: int = 80
                ) -> tuple[set[tuple[str, str]], set[str], bool]:
    """By the reference interpreter, every run over every choice of outcomes (a tree
    walked prefix by prefix): the nodes stepped, the ends reached, and whether
    every run ended within the bounds (else the sets are a part)."""
    stepped: set[tuple[str, str]] = set()
    ends: set[str] = set()
    whole = True
    todo: list[tuple[int, ...]] = [()]
    while todo:
        if runs == 0:
            return stepped, ends, False
        runs -= 1
        prefix = todo.pop()
        world = _Choices(prefix)
        trace = reference_run(program, REGISTRY, world, max_steps=steps, max_depth=max_depth)
        stepped |= {(r["graph"], r["node"]) for r in trace if "graph" in r}
        end = trace[-1]
        if end.get("error") == "max_steps":
            whole = False
        else:
            ends.add(end["result"])
        for k in range(len(prefix), len(world.taken)):
            for j in range(1, world.taken[k]):
                todo.append((*prefix, *[0] * (k - len(prefix)), j))
    return stepped, ends, whole


WHOLE: list[bool] = []  # which examples brute force walked whole


@settings(max_examples=100, deadline=None,
          suppress_health_check=[HealthCheck.filter_too_much, HealthCheck.too_slow])
@given(v2_program())
def test_the_state_space_agrees_with_brute_force_enumeration(program: Program) -> None:
    space = StateSpace(program, REGISTRY, max_depth=3)
    assert space.complete
    mine = {space.node(space.source(e)) for e in range(space.transitions)
            if space.target[e] >= 0 or space.ends[e][0] != "error"}
    my_ends = {end[0] for end in space.ends.values()}
    theirs, their_ends, whole = brute_force(program, max_depth=3)
    assert theirs <= mine and their_ends <= my_ends
    WHOLE.append(whole)
    if whole:
        assert theirs == mine and their_ends == my_ends
    # and every state the exploration claims is reached by its shortest run
    for state in range(min(40, space.states)):
        graph, node = space.node(state)
        trace = reference_run(program, REGISTRY, DryWorld(outcomes_of(space.path_to(state))),
                              max_steps=len(space.path_to(state)) + 1, max_depth=3)
        at = [(r["graph"], r["node"]) for r in trace if "graph" in r]
        assert (graph, node) in at or trace[-1].get("result") == "error"


def test_brute_force_walked_a_good_part_of_the_examples_whole() -> None:
    """The agreement above is equality, not only inclusion, on a good part of the
    examples (run after it: the examples it saw; hypothesis draws others each run,
    and programs whose loops run long are walked in part: 46 to 60 of 100 seen)."""
    if not WHOLE:
        pytest.skip("run with the agreement test")
    assert sum(WHOLE) >= 0.3 * len(WHOLE), f"{sum(WHOLE)} of {len(WHOLE)}"


DEAD = """
main {
  var x: int[0..5] = 0
  pick  -> Op(Manipulate(action="pick"), [a, b, c, d])
  a     -> Set(x, 1, t)
  b     -> Set(x, 2, t)
  c     -> Set(x, 3, t)
  d     -> Set(x, 4, t)
  t     -> Test(x > 2, high, low)
  high  -> Op(LookAt(pose="table"), [done])
  low   -> Op(LookAt(pose="table"), [done])
  done  -> Success
}
"""


def test_states_that_differ_in_dead_variables_alone_are_one() -> None:
    """After the Test, nothing reads x again: the states at high (x = 3 or 4) and at
    low (x = 1 or 2) are one each, unless a property reads x, and what holds is
    the same either way."""
    program = parse(DEAD)
    reduced = StateSpace(program, REGISTRY)
    whole = StateSpace(program, REGISTRY, observed={"x"})
    at = [reduced.node(i)[1] for i in range(reduced.states)]
    assert at.count("high") == 1 and at.count("low") == 1
    assert [whole.node(i)[1] for i in range(whole.states)].count("high") == 2
    assert (reduced.states, whole.states) == (12, 17)  # high 2 -> 1, low 2 -> 1, done 4 -> 1
    prop = "always {x <= 4}"
    assert verify(program, REGISTRY, [parse_property(prop, TYPES)]).holds
    [v] = broken(DEAD.replace("Set(x, 4, t)", "Set(x, 5, t)"), "always {x <= 4}")
    assert v["path"][-1].startswith("main.d")
