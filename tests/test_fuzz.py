"""`roboflow fuzz` (issue 19): the knobs a scene declares, drawn within its ranges
and turned into scenarios a real scene takes; the search keeps what takes new
branches and stops at a failure; delta debugging keeps the part of a variation
that fails; and on the simulated PR2, a failing variation is reduced and written
as a scenario file that `roboflow eval` runs to the same failure, with its trace."""

from __future__ import annotations

import json
import random
import subprocess
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import pytest

from conftest import PROGRAMS
from roboflow.evaluation import Job, RunRecord
from roboflow.evaluation.fuzz import Found, Fuzzer, knobs, local_runner, scenario_of, write_found
from roboflow.evaluation.scenarios import load_scenarios
from roboflow.worlds.sim.scene import concrete, load_scene, resolve, vary_scene

LIBRARY = PROGRAMS / "library"
GRAB = """main {
  look  -> Op(LookAt(pose="table"), [grasp])
  grasp -> Op(Manipulate(action="right_grasp_bottle"), [done, fail, fail, fail])
  done  -> Success
  fail  -> Failure
}
"""


def record(ok: bool, coverage: dict[str, dict[str, int]] | None = None) -> RunRecord:
    return {"result": "success" if ok else "failure", "goal": ok, "steps": 3, "sim_time": 1.0,
            "coverage": coverage or {"main.look": {"success": 1}}, "properties": {},
            "error": None, "failure": None}


class Fake:
    """A runner that fails a run when its scenario has every one of ``needs`` (keys of
    the scenario, or of its vary), counting the runs."""

    def __init__(self, needs: Sequence[str], branch: str = "") -> None:
        self.needs = needs
        self.branch = branch
        self.jobs: list[Job] = []

    def __call__(self, jobs: Sequence[Job]) -> list[RunRecord]:
        self.jobs += jobs
        out = []
        for j in jobs:
            s = j.scenario
            have = {k for k, v in s.items() if v not in (None, {}, 0)} | set(s["vary"])
            cov = {"main.look": {"success": 1}}
            if self.branch and self.branch in have:
                cov["main.find"] = {"not_found": 1}
            out.append(record(not all(n in have for n in self.needs), cov))
        return out


def test_the_knobs_are_the_scenes_declared_ranges_and_the_faults() -> None:
    scene = load_scene("blocks")
    table = {k.name: k for k in knobs(scene)}
    assert set(table) == {"robot start", "block where", "block size", "block colour",
                          "block yaw", "block appears", "container box", "perception noise",
                          "grasp slip"}
    rng = random.Random(0)
    for _ in range(30):
        edge = rng.random() < 0.5
        v = {name: k.draw(rng, edge) for name, k in table.items()}
        x, y, yaw = v["robot start"]
        (sx, sy), syaw = scene.robot.spread.xy, scene.robot.spread.yaw
        assert abs(x - scene.robot.pose[0]) <= sx + 1e-9
        assert abs(y - scene.robot.pose[1]) <= sy + 1e-9
        assert abs(yaw - scene.robot.pose[2]) <= syaw + 1e-9
        assert 1 - 0.05 - 1e-9 <= v["block size"] <= 1 + 0.05 + 1e-9
        assert 0 <= v["perception noise"] <= 3 and 0.05 <= v["grasp slip"] <= 0.5
        (ax, ay), (bx, by) = v["block where"]  # a part of the region with room for 3
        (x0, y0), (x1, y1) = scene.objects[0].region.min, scene.objects[0].region.max
        assert x0 - 1e-9 <= ax <= bx <= x1 + 1e-9 and y0 - 1e-9 <= ay <= by <= y1 + 1e-9
        assert bx - ax >= 0.5 * (x1 - x0) and by - ay >= 0.5 * (y1 - y0)
        scenario = scenario_of(scene, 4, v, table, "x", {"result": "success"})
        assert scenario.grasp_slip == v["grasp slip"]
        assert scenario.perception_noise == str(v["perception noise"])
        varied = vary_scene(scene, scenario.vary)  # a scene the simulator takes
        placed = resolve(concrete(varied, 4), 4)
        assert len([p for p in placed if p.name.startswith("block")]) == 3
        assert varied.robot.pose == pytest.approx(v["robot start"])
    # one bottle: its where is a part of its region, down to a point at an end
    bottle = load_scene("bottle")
    where = {k.name: k for k in knobs(bottle)}["bottle where"]
    (x0, y0), (x1, y1) = bottle.objects[0].region.min, bottle.objects[0].region.max
    for edge in (False, True) * 10:
        (ax, ay), (bx, by) = where.draw(rng, edge)
        assert x0 - 1e-9 <= ax <= bx <= x1 + 1e-9 and y0 - 1e-9 <= ay <= by <= y1 + 1e-9
        if edge:
            assert (ax, ay) == (bx, by) and ax in (x0, x1) and ay in (y0, y1)


def test_delta_debugging_keeps_the_part_of_a_variation_that_fails() -> None:
    scene = load_scene("blocks")
    fake = Fake(["grasp_slip", "perception_noise"])
    fz = Fuzzer(Path("p.json"), LIBRARY, scene, fake, batch=2)
    whole = {"grasp slip": 0.3, "perception noise": 2.0, "robot start": [0.01, 0.0, 0.02],
             "block colour": [0.8, 0.1, 0.1], "seed": 5, "block yaw": 0.2}
    reduced, rec = fz.reduce(whole)
    assert reduced == {"grasp slip": 0.3, "perception noise": 2.0}
    assert rec["result"] == "failure"
    assert 3 <= fz.runs <= 20  # each test a run


def test_the_search_keeps_new_branches_and_stops_at_the_first_failure() -> None:
    scene = load_scene("blocks")
    fake = Fake(["grasp_slip", "perception_noise"])
    fz = Fuzzer(Path("p.json"), LIBRARY, scene, fake, rng_seed=3, batch=2)
    hit = fz.search(200)
    assert hit is not None
    variation, rec = hit
    assert {"grasp slip", "perception noise"} <= set(variation) and rec["result"] == "failure"
    assert fz.runs == len(fake.jobs) <= 200
    # the first run is the scene as it is
    assert fake.jobs[0].scenario["vary"] == {} and fake.jobs[0].scenario["grasp_slip"] is None
    # nothing fails: the budget is kept to, and what is kept is what took a new
    # branch (a slip, here, the first time only: the others come no closer)
    calm = Fake(["nothing"], branch="grasp_slip")
    fz = Fuzzer(Path("p.json"), LIBRARY, scene, calm, rng_seed=1, batch=2)
    assert fz.search(12) is None and fz.runs == 12
    kept = [v for v, _ in fz.corpus[1:]]
    assert len(kept) == 1 and "grasp slip" in kept[0]
    slipped = [j for j in calm.jobs if j.scenario["grasp_slip"] is not None]
    assert len(slipped) >= 2  # tried again, not kept again


def test_a_failing_variation_on_the_robot_is_reduced_and_written_for_eval(
        tmp_path: Path, roboflow_cmd: list[str]) -> None:
    """Seed 7 of the bottle scene puts the bottle where the head camera does not see
    it whole: a right grasp alone fails there. Reduced, the robot start, colour and
    slip that came with it go; the scenario file runs under `roboflow eval` to the
    same failure, and the trace shows the grasp's outcome."""
    program = tmp_path / "grab.rf"
    program.write_text(GRAB)
    scene = load_scene("bottle")
    with local_runner(2) as run:
        fz = Fuzzer(program, LIBRARY, scene, run, batch=2)
        reduced, rec = fz.reduce({"seed": 7, "grasp slip": 0.05,
                                  "robot start": [0.0, 0.0, 0.0]})
        assert reduced == {"seed": 7} and rec["result"] == "failure"
        path = write_found(fz, Found({"seed": 7}, reduced, rec, 1, fz.runs), tmp_path / "out",
                           run)
    [scenario] = load_scenarios(path)
    assert scenario.seed == 7 and scenario.expect.result == "success"
    trace = [json.loads(line) for line in (tmp_path / "out" / "trace.jsonl").read_text()
             .splitlines()]
    grasp = [r for r in trace if r.get("node") == "grasp"]
    assert grasp and grasp[0]["outcome"] != "success"
    out = subprocess.run([*roboflow_cmd, "eval", str(program), "--scenarios", str(path),
                          "--library", str(LIBRARY)], capture_output=True, text=True)
    assert out.returncode == 1 and "NOT MET" in out.stdout, out.stdout + out.stderr


@pytest.mark.parametrize(("args", "says"), [
    (["--scene", "moon"], "no scene named 'moon'"),
    (["--scene", "bottle", "--budget", "0"], "--budget must be at least 1"),
    (["--scene", "bottle", "--address", "x:1"], "--address is for --backend ray"),
    (["--scene", "bottle", "--library", "/nowhere"], "no such directory"),
])
def test_fuzz_bad_input_is_one_line(tmp_path: Path, roboflow_cmd: list[str], args: list[str],
                                    says: str) -> None:
    program = tmp_path / "grab.rf"
    program.write_text(GRAB)
    out = subprocess.run([*roboflow_cmd, "fuzz", str(program), *args], capture_output=True,
                         text=True)
    assert out.returncode == 2 and says in out.stderr and "Traceback" not in out.stderr


def test_fuzz_on_the_command_line_writes_what_fails(tmp_path: Path,
                                                   roboflow_cmd: list[str]) -> None:
    """From seed 7, where the scene as it is already fails: found in the first runs,
    nothing to reduce, written with its expectation."""
    program = tmp_path / "grab.rf"
    program.write_text(GRAB)
    out = subprocess.run([*roboflow_cmd, "fuzz", str(program), "--scene", "bottle", "--seed",
                          "7", "--budget", "4", "--workers", "2", "--library", str(LIBRARY),
                          "--out", str(tmp_path / "found")], capture_output=True, text=True)
    assert out.returncode == 1, out.stdout + out.stderr
    assert "fails on bottle after" in out.stdout and "the scene as it is" in out.stdout
    doc: dict[str, Any] = json.loads((tmp_path / "found" / "scenario.json").read_text())
    [s] = doc["scenarios"]
    assert s["seed"] == 7 and s["vary"] == {} and s["expect"]["result"] == "success"
    assert "roboflow fuzz" in doc["description"]
