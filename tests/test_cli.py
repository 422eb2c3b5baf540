"""The command-line contract of spec section 6, run as a real process."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import pytest

from conftest import PROGRAMS, ROOT

FIG = PROGRAMS / "blocks_into_box.json"


def rf(cmd: list[str], *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*cmd, *args], capture_output=True, text=True, timeout=60)


def write(tmp: Path, name: str, text: str) -> str:
    path = tmp / name
    path.write_text(text)
    return str(path)


def test_check_valid_exits_0(roboflow_cmd: list[str]) -> None:
    out = rf(roboflow_cmd, "check", str(FIG))
    assert out.returncode == 0 and "valid (0 errors, 0 warnings)" in out.stdout


def test_check_json_reports_every_problem(roboflow_cmd: list[str], tmp_path: Path) -> None:
    path = write(tmp_path, "bad.rf",
                 "main { a -> Op(Navigate(location=\"t\"), [s]) s -> Success x -> Failure }")
    out = rf(roboflow_cmd, "check", path, "--json")
    assert out.returncode == 2
    report = json.loads(out.stdout)
    assert report["valid"] is False
    assert {(p["code"], p["graph"], p["node"]) for p in report["problems"]} == {
        ("E006", "main", "a"), ("E009", "main", "x")}
    assert all(set(p) == {"code", "severity", "graph", "node", "message"}
               for p in report["problems"])


def test_check_warnings_only_is_valid(roboflow_cmd: list[str], tmp_path: Path) -> None:
    path = write(tmp_path, "w.rf", "main { a -> Call(main, s, f) s -> Success f -> Failure }")
    out = rf(roboflow_cmd, "check", path, "--json")
    assert out.returncode == 0
    assert json.loads(out.stdout) == {"valid": True, "problems": [{
        "code": "W104", "severity": "warning", "graph": "main", "node": "a",
        "message": json.loads(out.stdout)["problems"][0]["message"]}]}


def test_check_syntax_error_is_e000_with_line(roboflow_cmd: list[str], tmp_path: Path) -> None:
    path = write(tmp_path, "syn.rf", "main {\n  a -> Op(LookAt(), [s]\n}\n")
    out = rf(roboflow_cmd, "check", path, "--json")
    assert out.returncode == 2
    [p] = json.loads(out.stdout)["problems"]
    assert p["code"] == "E000" and p["message"].startswith("line 3, column 1")


def test_run_success_exits_0_with_trace(roboflow_cmd: list[str], tmp_path: Path) -> None:
    script = write(tmp_path, "o.json", '{"main.find": ["success", "success", "not_found"]}')
    out = rf(roboflow_cmd, "run", str(FIG), "--world", "dry", "--outcomes", script,
             "--trace", "-")
    assert out.returncode == 0, out.stderr
    lines = [json.loads(line) for line in out.stdout.splitlines()]
    assert lines[0] == {"step": 1, "graph": "main", "node": "look", "rule": "op",
                        "outcome": "success", "depth": 1}
    assert list(lines[0]) == ["step", "graph", "node", "rule", "outcome", "depth"]
    assert lines[-1] == {"result": "success", "steps": 7}
    assert lines[-2] == {"step": 7, "graph": "main", "node": "done", "rule": "success",
                         "depth": 1}


def test_run_failure_exits_1(roboflow_cmd: list[str], tmp_path: Path) -> None:
    script = write(tmp_path, "o.json", '{"main.find": ["failed"]}')
    trace = tmp_path / "trace.jsonl"
    out = rf(roboflow_cmd, "run", str(FIG), "--world", "dry", "--outcomes", script,
             "--trace", str(trace))
    assert out.returncode == 1
    assert json.loads(trace.read_text().splitlines()[-1]) == {"result": "failure", "steps": 3}
    assert "failure after 3 steps" in out.stdout


def test_run_invalid_program_exits_2_without_a_step(
    roboflow_cmd: list[str], tmp_path: Path
) -> None:
    path = write(tmp_path, "bad.rf", "main { s -> Success }")
    out = rf(roboflow_cmd, "run", path, "--world", "dry", "--trace", "-")
    assert out.returncode == 2 and out.stdout == ""
    assert "E005" in out.stderr


def test_run_limit_exits_3(roboflow_cmd: list[str]) -> None:
    out = rf(roboflow_cmd, "run", str(FIG), "--world", "dry", "--max-steps", "5",
             "--trace", "-")
    assert out.returncode == 3
    last = json.loads(out.stdout.splitlines()[-1])
    assert last["result"] == "error" and last["steps"] == 5 and "max_steps" in last["error"]


def test_run_depth_limit_exits_3(roboflow_cmd: list[str], tmp_path: Path) -> None:
    path = write(tmp_path, "r.rf", "main { a -> Call(main, s, f) s -> Success f -> Failure }")
    out = rf(roboflow_cmd, "run", path, "--world", "dry", "--max-depth", "4", "--trace", "-")
    assert out.returncode == 3
    last = json.loads(out.stdout.splitlines()[-1])
    assert last["steps"] == 3 and "max_depth" in last["error"]


@pytest.mark.parametrize(
    ("args", "fragment"),
    [
        (["check", "nope.rf"], "no such file"),
        (["check", "prog.txt"], "must end in .rf or .json"),
        (["run", "{fig}", "--world", "moon"], "invalid choice"),
        (["run", "{fig}", "--world", "dry", "--outcomes", "missing.json"], "no such file"),
        (["run", "{fig}", "--world", "dry", "--outcomes", "{notjson}"], "not valid JSON"),
        (["run", "{fig}", "--world", "dry", "--outcomes", "{badname}"], "has no outcome"),
        (["run", "{fig}", "--world", "dry", "--max-steps", "-1"], "at least 0"),
        (["run", "{fig}", "--world", "dry", "--max-depth", "x"], "whole number"),
        (["run", "{fig}", "--world", "dry", "--trace", "/no/such/dir/t"], "cannot be written"),
        (["fmt", "{fig}", "out.txt"], "must end in .rf or .json"),
    ],
)
def test_bad_input_gets_one_clear_line_and_exit_2(
    roboflow_cmd: list[str], tmp_path: Path, args: list[str], fragment: str
) -> None:
    paths = {
        "fig": str(FIG),
        "notjson": write(tmp_path, "n.json", "{nope"),
        "badname": write(tmp_path, "b.json", '{"main.find": ["exploded"]}'),
    }
    out = subprocess.run([*roboflow_cmd, *(a.format(**paths) for a in args)],
                         capture_output=True, text=True, timeout=60, cwd=tmp_path)
    assert out.returncode == 2
    assert fragment in out.stderr
    assert "Traceback" not in out.stderr


def test_fmt_converts_both_ways(roboflow_cmd: list[str], tmp_path: Path) -> None:
    rf_path = tmp_path / "b.rf"
    json_path = tmp_path / "b.json"
    assert rf(roboflow_cmd, "fmt", str(FIG), str(rf_path)).returncode == 0
    assert rf_path.read_text().startswith("main {\n  look -> Op(LookAt(pan=0.0, tilt=0.6)")
    assert rf(roboflow_cmd, "fmt", str(rf_path), str(json_path)).returncode == 0
    assert json.loads(json_path.read_text())["graphs"] == json.loads(FIG.read_text())["graphs"]
    out = rf(roboflow_cmd, "fmt", str(rf_path), "-", "--to", "rf")
    assert out.stdout == rf_path.read_text()


def test_fmt_refuses_a_syntax_error(roboflow_cmd: list[str], tmp_path: Path) -> None:
    path = write(tmp_path, "s.rf", "main {")
    out = rf(roboflow_cmd, "fmt", path, str(tmp_path / "o.json"))
    assert out.returncode == 2 and "E000" in out.stderr
    assert not (tmp_path / "o.json").exists()


def test_help_describes_every_option(roboflow_cmd: list[str]) -> None:
    top = rf(roboflow_cmd, "--help").stdout
    for word in ("check", "run", "fmt", "schema"):
        assert word in top
    run_help = rf(roboflow_cmd, "run", "--help").stdout
    for option in ("--world", "--outcomes", "--max-steps", "--max-depth", "--trace",
                   "--scene", "--seed"):
        assert option in run_help
    assert "--json" in rf(roboflow_cmd, "check", "--help").stdout
    assert "--to" in rf(roboflow_cmd, "fmt", "--help").stdout


def test_schema_prints_json_schema(roboflow_cmd: list[str]) -> None:
    out = rf(roboflow_cmd, "schema")
    assert out.returncode == 0 and json.loads(out.stdout)["title"] == "RoboFlow program"


@pytest.mark.parametrize(
    ("args", "fragment"),
    [
        (["--world", "sim"], "needs --scene"),
        (["--world", "sim", "--scene", "moon"], "no scene named 'moon'"),
        (["--world", "sim", "--scene", "blocks", "--outcomes", "x.json"], "for --world dry"),
        (["--world", "dry", "--scene", "blocks"], "for --world sim"),
        (["--world", "sim", "--scene", "blocks", "--grasp-slip", "2"], "from 0 to 1"),
        (["--world", "sim", "--scene", "blocks", "--library", "/no/such"], "no such directory"),
        (["--world", "sim", "--scene", "blocks", "--perception-noise", "loud"],
         "use default, none, or a number"),
        (["--world", "sim", "--scene", "blocks", "--perception-noise", "11"], "from 0 to 10"),
        (["--world", "dry", "--perception-noise", "none"], "for --world sim"),
    ],
)
def test_sim_run_bad_input_exits_2(roboflow_cmd: list[str], args: list[str],
                                   fragment: str) -> None:
    out = rf(roboflow_cmd, "run", str(FIG), *args)
    assert out.returncode == 2 and fragment in out.stderr and "Traceback" not in out.stderr


def test_eval_refuses_a_bad_perception_noise(roboflow_cmd: list[str]) -> None:
    out = rf(roboflow_cmd, "eval", str(PROGRAMS / "blocks_into_box.json"), "--scene", "blocks",
             "--perception-noise", "-1")
    assert out.returncode == 2 and "perception-noise" in out.stderr
    assert "Traceback" not in out.stderr


def test_sim_run_refuses_procedures_the_library_lacks(
    roboflow_cmd: list[str], tmp_path: Path
) -> None:
    path = write(tmp_path, "p.rf", 'main { a -> Op(Manipulate(action="juggle"), [s, f, f, f]) '
                                   "s -> Success f -> Failure }")
    out = rf(roboflow_cmd, "run", path, "--world", "sim", "--scene", "blocks",
             "--library", str(PROGRAMS / "library"))
    assert out.returncode == 2 and "action 'juggle'" in out.stderr


def test_check_library_reports_unknown_entries(roboflow_cmd: list[str], tmp_path: Path) -> None:
    path = write(tmp_path, "p.rf", 'main { a -> Op(Navigate(location="mars"), [b, f]) '
                                   'b -> Op(LookAt(pose="table"), [s]) s -> Success f -> Failure }')
    out = rf(roboflow_cmd, "check", path, "--json", "--library", str(PROGRAMS / "library"))
    assert out.returncode == 2
    [p] = json.loads(out.stdout)["problems"]
    assert (p["code"], p["node"]) == ("E010", "a") and "location 'mars'" in p["message"]
    assert rf(roboflow_cmd, "check", str(FIG), "--library",
              str(PROGRAMS / "library")).returncode == 0


def test_scenes_lists_the_shipped_scenes(roboflow_cmd: list[str]) -> None:
    out = rf(roboflow_cmd, "scenes")
    assert out.returncode == 0 and out.stdout.startswith("blocks ")


def test_a_scene_whose_draw_cannot_be_placed_is_a_clear_error(
        roboflow_cmd: list[str], tmp_path: Path) -> None:
    scene = json.loads((ROOT / "roboflow/worlds/sim/scenes/blocks.json").read_text())
    scene["objects"][0]["region"] = {"min": [0.5, 0.0], "max": [0.52, 0.02]}  # 2 cm square
    path = tmp_path / "crowded.json"
    path.write_text(json.dumps(scene), encoding="utf-8")
    out = rf(roboflow_cmd, "run", str(FIG), "--world", "sim", "--scene", str(path),
             "--seed", "3", "--library", str(PROGRAMS / "library"))
    assert out.returncode == 2
    assert "Traceback" not in out.stderr
    assert f"--scene {path} --seed 3: cannot place 3 'block' in its region" in out.stderr
