"""roboflow eval: scenarios, coverage, reports, both backends, and bad input.

Runs are real: spawned worker processes (or Ray tasks) running the simulated PR2."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import PROGRAMS, ROOT
from roboflow.evaluation import (
    Coverage,
    ScenarioError,
    apply_settings,
    load_scenarios,
    seed_scenarios,
)
from roboflow.evaluation.failures import CLASSES, classify, count
from roboflow.evaluation.report import wilson
from roboflow.lang import Machine, Op, parse
from roboflow.procedures import REGISTRY
from roboflow.worlds import DryWorld
from roboflow.worlds.sim.scene import SceneError, load_scene, vary_scene

BLOCKS = PROGRAMS / "blocks_into_box.json"
NAV = PROGRAMS / "navigate_with_recovery.json"


def rf(cmd: list[str], *args: str, timeout: float = 300) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*cmd, *args], capture_output=True, text=True, timeout=timeout)


def write_scenarios(tmp: Path, scenarios: list[dict[str, object]]) -> str:
    path = tmp / "scenarios.json"
    path.write_text(json.dumps({"scenarios": scenarios}))
    return str(path)


# -- the parts ---------------------------------------------------------------------


def test_coverage_counts_op_outcomes_and_call_returns() -> None:
    program = parse("""
        main { a -> Op(LookAt(pan=0.0, tilt=0.0), [c]) c -> Call(sub, ok, ko)
               ok -> Success ko -> Failure }
        sub { n -> Op(Navigate(location="x"), [s, f]) s -> Success f -> Failure }""")
    coverage = Coverage()
    result = Machine(program, REGISTRY, DryWorld({"sub.n": ["failed"]}),
                     observers=[coverage]).run()
    assert result.result == "failure"
    assert coverage.counts == {"main.a": {"success": 1}, "sub.n": {"failed": 1},
                               "main.c": {"failure": 1}}


def test_settings_change_one_parameter_and_name_what_is_wrong() -> None:
    program = parse('main { a -> Op(Manipulate(action="x"), [s, s, s, s]) s -> Success }')
    changed = apply_settings(program, {"main.a.similarity": 0.4})
    node = changed.graph("main").node("a")
    assert isinstance(node, Op) and dict(node.operation.params) == {"action": "x",
                                                                    "similarity": 0.4}
    for key, message in (("main.b.similarity", "no Op node main.b"),
                         ("main.s.x", "is a Success node"), ("a.similarity", "graph.node.param")):
        with pytest.raises(ScenarioError, match=message):
            apply_settings(program, {key: 1})


def test_scenario_files_are_checked(tmp_path: Path) -> None:
    bad = {
        "missing.json": None,
        "notjson.json": "{",
        "field.json": json.dumps({"scenarios": [{"name": "a", "scene": "blocks", "sede": 1}]}),
        "empty.json": json.dumps({"scenarios": []}),
        "twice.json": json.dumps({"scenarios": [{"name": "a", "scene": "blocks"},
                                                {"name": "a", "scene": "blocks"}]}),
    }
    messages = {"missing.json": "no such file", "notjson.json": "not valid JSON",
                "field.json": "sede", "empty.json": "at least 1",
                "twice.json": "used twice: a"}
    for name, text in bad.items():
        if text is not None:
            (tmp_path / name).write_text(text)
        with pytest.raises(ScenarioError, match=messages[name]):
            load_scenarios(tmp_path / name)
    assert [s.seed for s in seed_scenarios("blocks", "3..5")] == [3, 4, 5]
    assert [s.seed for s in seed_scenarios("blocks", "7")] == [7]
    for seeds in ("5..3", "a..b", "1-3"):
        with pytest.raises(ScenarioError, match="--seeds"):
            seed_scenarios("blocks", seeds)


def test_scene_variants_by_dotted_path() -> None:
    blocks = load_scene("blocks")
    assert vary_scene(blocks, {"objects.0.count": 5}).objects[0].count == 5
    with pytest.raises(SceneError, match="objects.0.cuont"):
        vary_scene(blocks, {"objects.0.cuont": 5})
    with pytest.raises(SceneError, match="objects.3.count"):
        vary_scene(blocks, {"objects.3.count": 5})
    with pytest.raises(SceneError, match="count"):
        vary_scene(blocks, {"objects.0.count": -1})


# -- the command --------------------------------------------------------------------


def test_eval_reports_runs_goal_rate_results_and_coverage(
        roboflow_cmd: list[str], tmp_path: Path) -> None:
    scenarios = write_scenarios(tmp_path, [
        {"name": "none", "scene": "blocks", "seed": 1, "vary": {"objects.0.count": 0},
         "expect": {"result": "success", "goal": True}},
        {"name": "one", "scene": "blocks", "seed": 1, "vary": {"objects.0.count": 1},
         "expect": {"result": "success", "goal": True}},
        {"name": "green, strict", "scene": "blocks", "seed": 1,
         "vary": {"objects.0.count": 1, "objects.0.color": [0.15, 0.65, 0.2]},
         "expect": {"goal": False}},
    ])
    doc = json.loads(BLOCKS.read_text())  # with two properties kept, which eval watches
    doc["metadata"]["properties"] = ["never failure", "eventually node main.find=success"]
    program = tmp_path / "blocks_into_box.json"
    program.write_text(json.dumps(doc))
    out = rf(roboflow_cmd, "eval", str(program), "--scenarios", scenarios, "--workers", "2",
             "--library", str(PROGRAMS / "library"),
             "--json", str(tmp_path / "r.json"), "--html", str(tmp_path / "r.html"))
    assert out.returncode == 0, out.stderr
    assert "property kept by 3 of 3 runs: never failure" in out.stdout
    assert ("property kept by 1 of 3 runs: eventually node main.find=success; broken by "
            "none, green, strict") in out.stdout
    assert "none" in out.stdout and "expectations met 3/3" in out.stdout
    assert "goal reached in 67% (95 % CI 21%-94%)" in out.stdout
    assert "[3/3]" in out.stderr  # progress, one line per run when not on a terminal
    report = json.loads((tmp_path / "r.json").read_text())
    assert [r["name"] for r in report["runs"]] == ["none", "one", "green, strict"]
    assert report["goal_rate"] == pytest.approx(2 / 3)
    assert report["results"] == {"success": 3, "failure": 0, "error": 0}
    find = report["coverage"]["main.find"]
    assert find == {"success": 1, "not_found": 3, "unreachable": 0, "failed": 0}
    assert report["coverage"]["main.look"] == {"success": 4}
    assert report["branches_taken"] == [3, 5]
    assert report["properties"] == {"never failure": [3, 3],
                                    "eventually node main.find=success": [1, 3]}
    assert [r["properties"]["eventually node main.find=success"] for r in report["runs"]] \
        == [False, True, False]
    one = report["runs"][1]
    assert one["steps"] == 5 and one["sim_time"] > 0 and one["goal"] is True
    page = (tmp_path / "r.html").read_text()
    assert "<svg" in page and "green, strict" in page and "main.find" in page
    # the strict green run missed as its scenario expects: classed, and not counted
    green = report["runs"][2]
    assert green["failure"]["class"] == "perception"
    assert (green["failure"]["node"], green["failure"]["outcome"]) == ("main.find", "not_found")
    assert "block" in green["failure"]["detail"]
    assert report["runs"][0]["failure"] is None and report["runs"][1]["failure"] is None
    assert report["failures"] == dict.fromkeys(CLASSES, 0)
    assert 'aria-label="goal rate per scenario"' in page
    assert 'aria-label="runs that missed, by failure class"' in page
    assert "perception: main.find not_found: block" in page


def test_eval_exits_1_when_a_run_misses_its_expectation(
        roboflow_cmd: list[str], tmp_path: Path) -> None:
    scenarios = write_scenarios(tmp_path, [
        {"name": "wrong", "scene": "corridor_closed", "expect": {"result": "success"}},
    ])
    out = rf(roboflow_cmd, "eval", str(NAV), "--scenarios", scenarios, "--json", "-")
    assert out.returncode == 1
    report = json.loads(out.stdout)
    (wrong,) = report["runs"]
    assert wrong["result"] == "failure" and wrong["met"] is False
    assert wrong["failure"]["class"] == "navigation"
    assert report["failures"]["navigation"] == 1


def test_the_goal_rate_s_interval_is_wilson_s() -> None:
    assert wilson(50, 50) == pytest.approx((0.9287, 1.0), abs=1e-4)
    assert wilson(0, 10) == pytest.approx((0.0, 0.2775), abs=1e-4)
    assert wilson(45, 50) == pytest.approx((0.7864, 0.9565), abs=1e-4)
    assert wilson(0, 0) == (0.0, 1.0)


def test_a_run_is_classed_by_what_sent_it_to_failure() -> None:
    """The last Op that did not succeed, and ``program`` when none did or the run
    stopped on an error; a run that reached its goal has no failure."""
    seen = {"step": 3, "node": "main.find", "outcome": "not_found", "cause": "perception",
            "detail": "block: best match 0.42 < 0.80"}
    grasp = {"step": 9, "node": "main.pick", "outcome": "failed", "cause": "grasp",
             "detail": "nothing grasped at pose 3"}
    base = {"result": "success", "goal": True, "reasons": [seen], "error": None, "expect": {}}
    assert classify(base) is None
    assert classify({**base, "goal": None}) is None
    assert classify({**base, "goal": False, "reasons": [seen, grasp]}) == {
        "class": "grasp", "node": "main.pick", "outcome": "failed",
        "detail": "nothing grasped at pose 3"}
    assert classify({**base, "result": "failure", "goal": None})["class"] == "perception"
    logic = classify({**base, "result": "failure", "goal": False, "reasons": []})
    assert logic is not None and logic["class"] == "program"
    assert "ended in Failure, and no operation failed" in logic["detail"]
    stopped = classify({**base, "result": "error", "error": "step limit 100 reached"})
    assert stopped == {"class": "program", "node": None, "outcome": None,
                       "detail": "step limit 100 reached"}
    runs = [{**base, "goal": False, "failure": classify({**base, "goal": False})},
            {**base, "goal": False, "expect": {"goal": False},
             "failure": classify({**base, "goal": False})}]
    assert count(runs) == {**dict.fromkeys(CLASSES, 0), "perception": 1}


@pytest.mark.parametrize("scenario, message", [
    ({"scene": "atlantis"}, "scenario 'bad': scene no scene named 'atlantis'"),
    ({"scene": "blocks", "vary": {"objects.9.count": 2}}, "vary: objects.9.count"),
    ({"scene": "blocks", "set": {"main.nowhere.similarity": 0.5}}, "no Op node main.nowhere"),
    ({"scene": "blocks", "set": {"main.find.similarity": "high"}}, "set: E010"),
    ({"scene": "blocks", "seed": -1}, "seed: Input should be greater than or equal to 0"),
])
def test_eval_checks_every_scenario_before_running_any(
        roboflow_cmd: list[str], tmp_path: Path, scenario: dict[str, object],
        message: str) -> None:
    """A typo in one scenario is one clear error up front (exit 2), not a failed run
    per scenario after the good ones ran."""
    scenarios = write_scenarios(tmp_path, [
        {"name": "fine", "scene": "blocks"}, {"name": "bad", **scenario}])
    out = rf(roboflow_cmd, "eval", str(BLOCKS), "--scenarios", scenarios, timeout=60)
    assert out.returncode == 2, out.stderr
    assert message in out.stderr and "Traceback" not in out.stderr
    assert "[1/" not in out.stderr  # no run was made


@pytest.mark.parametrize("args, message", [
    ([], "give --scenarios FILE, or --scene SCENE"),
    (["--scene", "blocks", "--seeds", "9..1"], "ends before it starts"),
    (["--scene", "blocks", "--seeds=-2..3"], "seeds are whole numbers from 0"),
    (["--scene", "atlantis"], "no scene named 'atlantis'"),
    (["--scene", "blocks", "--scenarios", "x.json"], "give --scenarios FILE, or --scene"),
    (["--scenarios", "nowhere.json"], "no such file"),
    (["--scene", "blocks", "--address", "1.2.3.4:6379"], "--address is for --backend ray"),
    (["--scene", "blocks", "--workers", "0"], "--workers"),
    (["--scene", "blocks", "--json", "-", "--html", "-"], "only one of --json and --html"),
])
def test_eval_bad_input_is_one_line(roboflow_cmd: list[str], args: list[str],
                                    message: str) -> None:
    out = rf(roboflow_cmd, "eval", str(BLOCKS), *args, timeout=60)
    assert out.returncode == 2
    assert message in out.stderr and "Traceback" not in out.stderr


def test_eval_of_a_missing_or_invalid_program(roboflow_cmd: list[str], tmp_path: Path) -> None:
    out = rf(roboflow_cmd, "eval", str(tmp_path / "none.json"), "--scene", "blocks")
    assert out.returncode == 2 and "no such file" in out.stderr
    bad = tmp_path / "bad.rf"
    bad.write_text('main { a -> Op(Navigate(location="x"), [s]) s -> Success }')
    out = rf(roboflow_cmd, "eval", str(bad), "--scene", "blocks")
    assert out.returncode == 2 and "is not valid" in out.stderr and "E006" in out.stderr


def test_ray_backend_gives_the_local_backend_s_results(
        roboflow_cmd: list[str], tmp_path: Path) -> None:
    """A local Ray runs the same work as the process pool, with the same results."""
    reports = {}
    for backend in ("local", "ray"):
        out = rf(roboflow_cmd, "eval", str(NAV), "--scene", "corridor_two_crates",
                 "--seeds", "0..2", "--workers", "2", "--backend", backend, "--json", "-")
        assert out.returncode == 0, out.stderr
        reports[backend] = json.loads(out.stdout)
    key = [(r["name"], r["result"], r["goal"], r["steps"], r["sim_time"], r["coverage"])
           for r in reports["local"]["runs"]]
    assert key == [(r["name"], r["result"], r["goal"], r["steps"], r["sim_time"], r["coverage"])
                   for r in reports["ray"]["runs"]]
    assert reports["ray"]["backend"] == "ray" and reports["local"]["goal_rate"] == 1.0


def test_the_robustness_table_and_its_page(tmp_path: Path) -> None:
    """scripts/robustness.py over two seeds of one program: the table's row, and
    the page's bar of goal rate for it and one bar per failure class."""
    page = tmp_path / "robustness.html"
    done = subprocess.run([sys.executable, str(ROOT / "scripts" / "robustness.py"), "--only",
                           "drawer_open", "--seeds", "0..1", "--print", "--html", str(page)],
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    assert "| `drawer_open` | drawer (closed drawer) | 2 / 2 | 34% – 100% | – |" in done.stdout
    text = page.read_text(encoding="utf-8")
    assert "<title>drawer_open | drawer (closed drawer): 2 of 2 (34% – 100%)</title>" in text
    assert all(f"<title>{k}: 0</title>" in text for k in CLASSES)
