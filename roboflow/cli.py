"""The ``roboflow`` command: check, run, verify, eval, fuzz, fmt, serve and schema (spec
section 6).

Every bad input ends in one line on standard error that says what to fix and
exit status 2; no traceback reaches the user.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import IO, Any

from roboflow.atomic import atomic_write_text
from roboflow.lang import (
    DEFAULT_MAX_DEPTH,
    DEFAULT_MAX_STEPS,
    Checked,
    FileError,
    JsonLinesTrace,
    Machine,
    Observer,
    Problem,
    ProgramError,
    check_file,
    format_document,
    json_schema,
    read_document,
)
from roboflow.procedures import REGISTRY
from roboflow.procedures.library import Library, LibraryError, check_library
from roboflow.worlds.dry import DryWorld, OutcomeScriptError, load_outcome_script

EXIT_SUCCESS, EXIT_FAILURE, EXIT_INVALID, EXIT_ERROR = 0, 1, 2, 3


class UsageError(Exception):
    """Bad input the user must fix: printed as one line, exit status 2."""


def _count(n: int, word: str) -> str:
    return f"{n} {word}{'s' * (n != 1)}"


def _print_problems(problems: Sequence[Problem], stream: IO[str]) -> None:
    for p in problems:
        print(str(p), file=stream)


def _limit(minimum: int, what: str, maximum: int | None = None):  # type: ignore[no-untyped-def]
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            msg = f"{what} must be a whole number, not {text!r}"
            raise argparse.ArgumentTypeError(msg) from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"{what} must be at least {minimum}, not {value}")
        if maximum is not None and value > maximum:
            raise argparse.ArgumentTypeError(f"{what} must be at most {maximum}, not {value}")
        return value

    return parse


def _seconds(what: str):  # type: ignore[no-untyped-def]
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{what} must be a number of seconds, "
                                             f"not {text!r}") from None
        if not 0.1 <= value <= 86400:
            raise argparse.ArgumentTypeError(f"{what} must be from 0.1 to 86400 seconds")
        return value

    return parse


def _probability(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number from 0 to 1, not {text!r}") from None
    if not 0.0 <= value <= 1.0:
        raise argparse.ArgumentTypeError(f"must be from 0 to 1, not {value}")
    return value


def _perception_noise(text: str) -> str:
    """``default``, ``none`` or a factor of the default sensor noise (checked here,
    so a bad one is a usage error before anything runs)."""
    from roboflow.worlds.sim.sensor import SensorModel

    try:
        SensorModel.parse(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return text


NOISE_HELP = ("sim world: the head camera's sensor model: default (a Kinect-class "
              "sensor's noise, quantization, missing edge returns and pointing error), "
              "none (perfect depth), or a factor of the default (0.5: half as noisy)")


def cmd_check(args: argparse.Namespace) -> int:
    checked = check_file(Path(args.program), REGISTRY)
    if args.library is not None:
        library, where = _library(args, Path(args.program))
        checked = replace(checked, problems=[
            *checked.problems, *check_library(checked.program, library, str(where))])
    if checked.valid:
        checked = replace(checked, problems=[*checked.problems, *_broken_properties(checked)])
    if args.json:
        json.dump(
            {"valid": checked.valid, "problems": [p.to_json() for p in checked.problems]},
            sys.stdout,
        )
        sys.stdout.write("\n")
    else:
        _print_problems(checked.problems, sys.stdout)
        errors = sum(p.is_error for p in checked.problems)
        warnings = len(checked.problems) - errors
        verdict = "valid" if checked.valid else "invalid"
        print(f"{args.program}: {verdict} ({_count(errors, 'error')}, "
              f"{_count(warnings, 'warning')})")
    return EXIT_SUCCESS if checked.valid else EXIT_INVALID


def _broken_properties(checked: Checked) -> list[Problem]:
    """W107 for each property the file keeps that some run breaks (verify's
    exploration, properties only; a program too large to explore says so)."""
    from roboflow.lang.properties import read_properties
    from roboflow.lang.verify import verify

    props, _ = read_properties(checked.document.metadata, list(REGISTRY))
    if not props:
        return []
    report = verify(checked.program, REGISTRY, props, checks=False)
    out = [Problem("W107", f"property '{v.prop}' is broken by a run with outcomes "
                           f"{json.dumps(v.outcomes)}: 'roboflow verify' shows it step by step")
           for v in report.violations if v.check == "property"]
    if not report.complete:
        out.append(Problem("W107", "the program has too many states to check its properties "
                                   "here: run 'roboflow verify --max-states N'"))
    return out


def _library(args: argparse.Namespace, program: Path) -> tuple[Library, Path]:
    directory = Path(args.library) if args.library else program.resolve().parent / "library"
    if args.library and not directory.is_dir():
        raise UsageError(f"--library {args.library}: no such directory")
    try:
        return Library.load(directory), directory
    except LibraryError as exc:
        raise UsageError(f"library: {exc}") from None


def _open_world(args: argparse.Namespace, library: Library) -> Any:
    """The world of ``--world``; the sim world is imported only when asked for."""
    if args.world == "dry":
        if args.scene is not None or args.seed is not None or args.gui \
                or args.grasp_slip is not None or args.perception_noise is not None:
            raise UsageError("--scene, --seed, --gui, --grasp-slip and --perception-noise "
                             "are for --world sim")
        return None
    if args.outcomes is not None:
        raise UsageError("--outcomes is for --world dry")
    if args.scene is None:
        raise UsageError("--world sim needs --scene SCENE (one of the shipped scenes, "
                         "or a path to a .json scene)")
    from roboflow.worlds.sim.scene import SceneError, load_scene
    from roboflow.worlds.sim.world import SimWorld

    try:
        scene = load_scene(args.scene)
    except SceneError as exc:
        raise UsageError(f"--scene {exc}") from None
    try:
        return SimWorld(scene, args.seed or 0, library, gui=args.gui,
                        grasp_slip=args.grasp_slip,
                        perception_noise=args.perception_noise or "default")
    except SceneError as exc:  # this seed's draw cannot be placed
        raise UsageError(f"--scene {args.scene} --seed {args.seed or 0}: {exc}") from None


def cmd_run(args: argparse.Namespace) -> int:
    program_path = Path(args.program)
    checked = check_file(program_path, REGISTRY)
    if not checked.valid:
        _print_problems([p for p in checked.problems if p.is_error], sys.stderr)
        print(f"roboflow: {args.program} is not valid; nothing was run "
              f"(see 'roboflow check {args.program}')", file=sys.stderr)
        return EXIT_INVALID
    library, where = _library(args, program_path)
    sim_world = _open_world(args, library)
    if sim_world is not None:
        problems = check_library(checked.program, sim_world.library, f"{where} (or the scene)")
        if problems:
            sim_world.close()
            _print_problems(problems, sys.stderr)
            print(f"roboflow: {args.program} uses procedures the library lacks; nothing was run",
                  file=sys.stderr)
            return EXIT_INVALID
    script = {}
    if args.outcomes is not None:
        try:
            script = load_outcome_script(Path(args.outcomes), checked.program, REGISTRY)
        except OutcomeScriptError as exc:
            raise UsageError(f"--outcomes {exc}") from None
    world = sim_world if sim_world is not None else DryWorld(script)
    observers: list[Observer] = []
    trace_file: IO[str] | None = None
    if args.trace == "-":
        observers.append(JsonLinesTrace(sys.stdout))
    elif args.trace is not None:
        try:
            trace_file = open(args.trace, "w", encoding="utf-8")  # noqa: SIM115
        except OSError as exc:
            raise UsageError(f"--trace {args.trace}: cannot be written ({exc.strerror})") from None
        observers.append(JsonLinesTrace(trace_file))
    try:
        machine = Machine(
            checked.program, REGISTRY, world,
            max_steps=args.max_steps, max_depth=args.max_depth, observers=observers,
            final_fields=sim_world.final_fields if sim_world is not None else None,
        )
        result = machine.run()
    finally:
        if trace_file is not None:
            trace_file.close()
        if sim_world is not None:
            sim_world.close()
    if args.trace != "-":
        detail = f": {result.error}" if result.error else ""
        extra = "".join(f", {k} {v}" for k, v in result.extra.items())
        print(f"{result.result} after {_count(result.steps, 'step')}{extra}{detail}")
    elif result.error:
        print(f"roboflow: {result.error}", file=sys.stderr)
    return {"success": EXIT_SUCCESS, "failure": EXIT_FAILURE}.get(result.result, EXIT_ERROR)


def cmd_eval(args: argparse.Namespace) -> int:
    from roboflow.evaluation import (
        BackendError,
        ScenarioError,
        evaluate,
        load_scenarios,
        print_table,
        seed_scenarios,
        write_html,
        write_json,
    )

    program = Path(args.program)
    if not program.is_file():
        raise UsageError(f"{args.program}: no such file")
    if (args.scenarios is None) == (args.scene is None):
        raise UsageError("give --scenarios FILE, or --scene SCENE with --seeds A..B")
    if args.scenarios is not None and args.seeds is not None:
        raise UsageError("--seeds goes with --scene, not with --scenarios")
    if args.json == "-" and args.html == "-":
        raise UsageError("only one of --json and --html can go to standard output (-)")
    if args.address is not None and args.backend != "ray":
        raise UsageError("--address is for --backend ray")
    try:
        if args.scenarios is not None:
            scenarios = load_scenarios(Path(args.scenarios))
        else:
            scenarios = seed_scenarios(args.scene, args.seeds or "0")
    except ScenarioError as exc:
        raise UsageError(str(exc)) from None
    outputs = {}
    for flag, name in (("--json", args.json), ("--html", args.html)):
        if name is not None and name != "-":
            try:
                outputs[flag] = open(name, "w", encoding="utf-8")  # noqa: SIM115
            except OSError as exc:
                raise UsageError(f"{flag} {name}: cannot be written ({exc.strerror})") from None
    try:
        library = Path(args.library) if args.library else program.resolve().parent / "library"
        live = sys.stderr.isatty()

        def progress(done: int, total: int, record: dict[str, Any]) -> None:
            goal = {True: "goal", False: "no goal", None: ""}[record["goal"]]
            if live:
                filled = round(30 * done / total)
                print(f"\r[{'#' * filled}{'.' * (30 - filled)}] {done}/{total} "
                      f"{record['name'][:40]:40}", end="" if done < total else "\n",
                      file=sys.stderr, flush=True)
            else:
                print(f"[{done}/{total}] {record['name']}: {record['result']} {goal}".rstrip(),
                      file=sys.stderr, flush=True)

        report = evaluate(program, scenarios, library, workers=args.workers,
                          backend=args.backend, address=args.address, progress=progress,
                          perception_noise=args.perception_noise)
        for flag, write in (("--json", write_json), ("--html", write_html)):
            if flag in outputs:  # the files first: the terminal may be gone
                write(report, outputs[flag])
        if args.json == "-":
            write_json(report, sys.stdout)
        elif args.html == "-":
            write_html(report, sys.stdout)
        else:
            print_table(report, sys.stdout)
    except (ScenarioError, BackendError) as exc:
        raise UsageError(str(exc)) from None
    finally:
        for stream in outputs.values():
            stream.close()
    return EXIT_SUCCESS if report["met"] == len(report["runs"]) else EXIT_FAILURE


def cmd_fuzz(args: argparse.Namespace) -> int:
    from roboflow.evaluation import BackendError
    from roboflow.evaluation.fuzz import fuzz, local_runner, ray_runner, why, write_found
    from roboflow.worlds.sim.scene import SceneError, load_scene

    program = Path(args.program)
    checked = check_file(program, REGISTRY) if program.is_file() else None
    if checked is None:
        raise UsageError(f"{args.program}: no such file")
    if not checked.valid:
        _print_problems([p for p in checked.problems if p.is_error], sys.stderr)
        raise UsageError(f"{program} is not valid: fix it first ('roboflow check')")
    if args.address is not None and args.backend != "ray":
        raise UsageError("--address is for --backend ray")
    try:
        scene = load_scene(args.scene)
    except SceneError as exc:
        raise UsageError(f"--scene {exc}") from None
    library = Path(args.library) if args.library else program.resolve().parent / "library"
    if not library.is_dir():
        raise UsageError(f"--library {library}: no such directory")
    out = Path(args.out) if args.out else Path(f"fuzz-{program.stem}-{scene.name}")
    runner = local_runner(args.workers) if args.backend == "local" else \
        ray_runner(args.workers, args.address)
    try:
        with runner as run:
            fz, found = fuzz(program, library, scene, run, budget=args.budget, seed=args.seed,
                             rng_seed=args.rng_seed, batch=args.workers,
                             log=lambda line: print(line, file=sys.stderr, flush=True))
            if found is None:
                print(f"no failure in {fz.runs} runs of {program} on {scene.name}: "
                      f"{len(fz.seen)} branches taken, {len(fz.corpus)} variations kept")
                return EXIT_SUCCESS
            written = write_found(fz, found, out, run)
    except BackendError as exc:
        raise UsageError(str(exc)) from None
    print(f"{program} fails on {scene.name} after {found.runs_to_find} runs: "
          f"{why(found.record)}")
    print(f"reduced in {found.runs_to_reduce} runs to: "
          + (", ".join(f"{k} = {json.dumps(v)}" for k, v in sorted(found.reduced.items()))
             or "the scene as it is"))
    print(f"wrote {written} (run it: roboflow eval {program} --scenarios {written}) and "
          f"{written.parent / 'trace.jsonl'}")
    return EXIT_FAILURE


def cmd_fmt(args: argparse.Namespace) -> int:
    source = Path(args.input)
    try:
        doc = read_document(source)
    except ProgramError as exc:
        _print_problems(exc.problems, sys.stderr)
        return EXIT_INVALID
    if args.output == "-":
        suffix = "." + (args.to or ("json" if source.suffix == ".rf" else "rf"))
    else:
        suffix = Path(args.output).suffix
        if suffix not in (".rf", ".json"):
            raise UsageError(f"{args.output}: the output must end in .rf or .json")
    try:
        text = format_document(doc, suffix)
    except ProgramError as exc:
        _print_problems(exc.problems, sys.stderr)
        return EXIT_INVALID
    if suffix == ".rf" and (doc.layout or doc.metadata):
        print("roboflow: note: .rf text keeps the graphs only; layout and metadata are "
              "not written", file=sys.stderr)
    if args.output == "-":
        sys.stdout.write(text)
    else:
        try:
            atomic_write_text(Path(args.output), text)
        except OSError as exc:
            raise UsageError(f"{args.output}: cannot be written ({exc.strerror})") from None
    return EXIT_SUCCESS


def cmd_serve(args: argparse.Namespace) -> int:
    import gc
    import os

    import uvicorn

    from roboflow.server import Settings, create_app, is_loopback
    from roboflow.server.settings import MIN_TOKEN, hosts_for

    token = os.environ.get("ROBOFLOW_TOKEN") or None
    if not is_loopback(args.host) and not token:
        raise UsageError(f"--host {args.host} lets other machines in: set ROBOFLOW_TOKEN to a "
                         f"secret first (every request must then carry it), or use 127.0.0.1")
    if not is_loopback(args.host) and token is not None and len(token) < MIN_TOKEN:
        raise UsageError(f"ROBOFLOW_TOKEN is {len(token)} characters long: with --host "
                         f"{args.host} other machines can guess at it, so make it at least "
                         f"{MIN_TOKEN} (for example: python3 -c 'import secrets; "
                         f"print(secrets.token_urlsafe(24))')")
    programs = Path(args.programs)
    if not programs.is_dir():
        raise UsageError(f"--programs {args.programs}: no such directory")
    editor = Path(args.editor) if args.editor else \
        Path(__file__).resolve().parent.parent / "web" / "dist"
    settings = Settings(programs=programs.resolve(),
                        library=Path(args.library).resolve() if args.library else None,
                        token=token, cors_origins=tuple(args.cors or ()), editor=editor,
                        allowed_hosts=hosts_for(args.host, tuple(args.allow_host or ())),
                        max_sessions=args.max_sessions, idle_timeout=args.idle_timeout,
                        sim_call_timeout=args.sim_timeout,
                        sim_stall_timeout=args.sim_stall_timeout, scene=args.scene,
                        perception_noise=args.perception_noise)
    from roboflow.worlds.sim.scene import SceneError, load_scene

    try:
        load_scene(args.scene)
    except SceneError as exc:
        raise UsageError(f"--scene {exc}") from None
    print(f"roboflow: serving {programs} on http://{args.host}:{args.port}/", file=sys.stderr)
    app = create_app(settings)
    # What the server built at start lives as long as it does: freeze it out of the
    # garbage collector's sweeps, which would otherwise walk it all, holding the
    # event loop, every time a long run has made enough garbage (bench/hardening.py).
    gc.collect()
    gc.freeze()
    # No per-message deflate on WebSockets: compressing every batch for every
    # watcher would take the event loop from everyone else.
    uvicorn.run(app, host=args.host, port=args.port, log_level="warning",
                ws_per_message_deflate=False)
    return EXIT_SUCCESS


def cmd_verify(args: argparse.Namespace) -> int:
    from roboflow.lang.properties import PropertyError, parse_property, read_properties
    from roboflow.lang.verify import verify

    path = Path(args.program)
    checked = check_file(path, REGISTRY)
    if not checked.valid or checked.program is None:
        _print_problems([p for p in checked.problems if p.is_error], sys.stderr)
        print(f"roboflow: {path} is not valid: fix it first ('roboflow check')",
              file=sys.stderr)
        return EXIT_INVALID
    kept, unread = read_properties(read_document(path).metadata, list(REGISTRY))
    if unread:
        raise UsageError(f"{path}: {unread[0]}")
    try:
        props = [*kept, *(parse_property(t, list(REGISTRY)) for t in args.property)]
    except PropertyError as exc:
        raise UsageError(f"--property {exc}") from None
    report = verify(checked.program, REGISTRY, props, checks=not args.properties_only,
                    max_depth=args.max_depth, max_states=args.max_states)
    if args.json:
        json.dump(report.to_json(), sys.stdout)
        sys.stdout.write("\n")
    else:
        for verdict in report.verdicts:
            what = verdict.get("property") or verdict["check"]
            print(f"{'holds' if verdict['holds'] else 'BROKEN':6} {what}")
        for v in report.violations:
            print(f"\n{v.check}: {v.message}")
            if v.path:
                print("  run: " + ", ".join(str(step) for step in v.path))
                print(f"  outcomes: {json.dumps(v.outcomes)}")
        summary = "everything holds" if report.holds else \
            _count(len(report.violations), "violation")
        print(f"\n{path}: {_count(report.states, 'state')}, "
              f"{_count(report.transitions, 'step')} explored in {report.seconds:.3f} s: "
              f"{summary}")
    return EXIT_SUCCESS if report.holds else EXIT_FAILURE


def cmd_scenes(args: argparse.Namespace) -> int:
    from roboflow.worlds.sim.scene import describe, list_scenes, load_scene

    for name in list_scenes():
        scene = load_scene(name)
        print(f"{name:24} {scene.description}")
        if args.describe:
            for line in describe(scene):
                print(f"{'':24}   varies: {line}")
    return EXIT_SUCCESS


def cmd_schema(args: argparse.Namespace) -> int:
    json.dump(json_schema(), sys.stdout, indent=2)
    sys.stdout.write("\n")
    return EXIT_SUCCESS


def _add_runner_args(p: argparse.ArgumentParser) -> None:
    """Where and how eval's and fuzz's simulated runs go: one set of options."""
    p.add_argument("--workers", type=_limit(1, "--workers"), default=1, metavar="K",
                   help="runs at once (default 1)")
    p.add_argument("--backend", choices=["local", "ray"], default="local",
                   help="local: processes of this machine; ray: Ray tasks (default local)")
    p.add_argument("--address", metavar="ADDR",
                   help="ray backend: the cluster to join (default: start a local Ray)")
    p.add_argument("--library", metavar="DIR",
                   help="the procedure library (default: library/ beside PROGRAM)")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="roboflow",
        description="RoboFlow: flow-based visual programming for mobile manipulation. "
                    "Check, run and convert programs (.rf text or .json files).",
        epilog="Exit status of run: 0 success, 1 failure, 2 invalid program or input, "
               "3 the run stopped with an error (a limit or a world fault).",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)

    p = sub.add_parser(
        "check", help="report every problem of a program",
        description="Validate a program and report every problem at once, each with its "
                    "code, graph, node and message. Exit 0 when valid (warnings allowed), "
                    "2 when not.",
    )
    p.add_argument("program", metavar="PROGRAM", help="a .rf or .json program file")
    p.add_argument("--json", action="store_true",
                   help='print {"valid": bool, "problems": [...]} as one JSON object')
    p.add_argument("--library", metavar="DIR",
                   help="also report actions, locations and head poses that the procedure "
                        "library DIR does not have (E010)")
    p.set_defaults(func=cmd_check)

    p = sub.add_parser(
        "run", help="run a program headlessly",
        description="Run a program in a world. Exit 0 success, 1 failure, 2 invalid "
                    "program or input (nothing run), 3 stopped with an error.",
    )
    p.add_argument("program", metavar="PROGRAM", help="a .rf or .json program file")
    p.add_argument("--world", required=True, choices=["dry", "sim"],
                   help="dry: operations return scripted outcomes; sim: the simulated PR2")
    p.add_argument("--outcomes", metavar="FILE",
                   help='dry world: JSON object mapping "graph.node" to a list of outcome '
                        "names, taken one per run of that Op; unlisted or used up: success")
    p.add_argument("--max-steps", type=_limit(0, "--max-steps"), default=DEFAULT_MAX_STEPS,
                   metavar="N", help=f"stop with an error after N steps "
                                     f"(default {DEFAULT_MAX_STEPS})")
    p.add_argument("--max-depth", type=_limit(1, "--max-depth"), default=DEFAULT_MAX_DEPTH,
                   metavar="N", help=f"stop with an error when a call would make the stack "
                                     f"deeper than N frames (default {DEFAULT_MAX_DEPTH})")
    p.add_argument("--trace", metavar="-|FILE",
                   help="write the trace as JSON Lines to standard output (-) or FILE")
    p.add_argument("--scene", metavar="SCENE",
                   help="sim world: a shipped scene's name (see 'roboflow scenes') or a "
                        ".json scene file")
    p.add_argument("--seed", type=_limit(0, "--seed", 2**31 - 1), metavar="N",
                   help="sim world: the randomization seed, a whole number from 0 (default 0)")
    p.add_argument("--library", metavar="DIR",
                   help="sim world: the procedure library (default: library/ beside PROGRAM)")
    p.add_argument("--gui", action="store_true",
                   help="sim world: show the PyBullet window (needs a display)")
    p.add_argument("--grasp-slip", type=_probability, metavar="P",
                   help="sim world: fault injection, the probability that a grasp slips "
                        "(overrides the scene's)")
    p.add_argument("--perception-noise", type=_perception_noise, metavar="NOISE",
                   help=NOISE_HELP + " (default: default)")
    p.set_defaults(func=cmd_run)

    p = sub.add_parser(
        "eval", help="run a program over many scenarios and report how it does",
        description="Run a program on the simulated PR2 over scenarios (a scenarios file, "
                    "or one scene over a range of seeds), in parallel processes, and report "
                    "the goal rate, the results, which outcome of each node was ever taken "
                    "(branch coverage), simulated and wall time. Exit 0 when every run met "
                    "its scenario's expectation, 1 when one did not, 2 on bad input.",
    )
    p.add_argument("program", metavar="PROGRAM", help="a .rf or .json program file")
    p.add_argument("--scenarios", metavar="FILE",
                   help='a JSON file {"scenarios": [{"name", "scene", "seed", "expect", '
                        '"set", "grasp_slip", "max_steps"}, ...]} (see docs/evaluation.md)')
    p.add_argument("--scene", metavar="SCENE", help="instead of --scenarios: one scene ...")
    p.add_argument("--seeds", metavar="A..B", help="... over the seeds A to B (default 0)")
    _add_runner_args(p)
    p.add_argument("--json", metavar="FILE", help="write the JSON report to FILE (- stdout)")
    p.add_argument("--html", metavar="FILE", help="write the HTML report to FILE (- stdout)")
    p.add_argument("--perception-noise", type=_perception_noise, default="default",
                   metavar="NOISE", help=NOISE_HELP + " (default: default)")
    p.set_defaults(func=cmd_eval)

    p = sub.add_parser(
        "fuzz", help="search a scene's variations for one where the program fails",
        description="Coverage-guided falsification on the simulated PR2: vary what the scene "
                    "declares as variable (where objects are, how many, their size, colour "
                    "and yaw, the robot's start, containers, obstacles) and the faults "
                    "(perception noise, grasp slip, an object that appears, an obstacle the "
                    "map lacks), keeping variations that take new branches or come closer "
                    "to failing, until a run fails (an error, a failure, the goal missed, a "
                    "kept property broken). The failing variation is reduced by delta "
                    "debugging and written as a scenario file for 'roboflow eval', with its "
                    "trace. Exit 1 when a failure was found, 0 when none was in the budget, "
                    "2 on bad input.",
    )
    p.add_argument("program", metavar="PROGRAM", help="a .rf or .json program file")
    p.add_argument("--scene", metavar="SCENE", required=True,
                   help="a shipped scene's name or a .json scene file")
    p.add_argument("--budget", type=_limit(1, "--budget"), default=50, metavar="N",
                   help="runs to search at most, before reducing (default 50)")
    _add_runner_args(p)
    p.add_argument("--seed", type=_limit(0, "--seed"), default=0, metavar="N",
                   help="the scene's seed before any variation (default 0)")
    p.add_argument("--rng-seed", type=_limit(0, "--rng-seed"), default=0, metavar="N",
                   help="the search's own random seed (default 0)")
    p.add_argument("--out", metavar="DIR",
                   help="where to write scenario.json and trace.jsonl "
                        "(default fuzz-PROGRAM-SCENE)")
    p.set_defaults(func=cmd_fuzz)

    p = sub.add_parser(
        "fmt", help="convert between .rf and .json",
        description="Convert a program between the .rf text syntax and the .json file "
                    "format (by the output's suffix), or reformat it. Layout and metadata "
                    "exist only in .json.",
    )
    p.add_argument("input", metavar="IN", help="a .rf or .json program file")
    p.add_argument("output", metavar="OUT", help="a .rf or .json file to write, or - for stdout")
    p.add_argument("--to", choices=["rf", "json"],
                   help="with OUT -, the format to print (default: the other one)")
    p.set_defaults(func=cmd_fmt)

    p = sub.add_parser(
        "serve", help="start the server (API and editor)",
        description="Serve the editor and the HTTP/WebSocket API. Binds to 127.0.0.1; any "
                    "other address needs the environment variable ROBOFLOW_TOKEN, which every "
                    "request must then carry (Authorization: Bearer TOKEN).",
    )
    p.add_argument("--host", default="127.0.0.1", help="address to bind (default 127.0.0.1)")
    p.add_argument("--port", type=_limit(0, "--port", 65535), default=8000,
                   help="port (default 8000)")
    p.add_argument("--programs", default="programs", metavar="DIR",
                   help="the program store (default ./programs)")
    p.add_argument("--library", metavar="DIR",
                   help="the procedure library (default: library/ in the program store)")
    p.add_argument("--cors", action="append", metavar="ORIGIN",
                   help="allow cross-origin requests from ORIGIN (repeatable; off by default)")
    p.add_argument("--editor", metavar="DIR",
                   help="the built editor to serve at / (default: web/dist)")
    p.add_argument("--scene", default="blocks", metavar="SCENE",
                   help="the scene of sim sessions that name none (default blocks)")
    p.add_argument("--max-sessions", type=_limit(1, "--max-sessions"), default=32, metavar="N",
                   help="the most debugging sessions open at once (default 32)")
    p.add_argument("--idle-timeout", type=_seconds("--idle-timeout"), default=1800.0,
                   metavar="S",
                   help="close a session after S seconds without a request (default 1800)")
    p.add_argument("--sim-timeout", type=_seconds("--sim-timeout"), default=600.0, metavar="S",
                   help="stop a simulator command that takes longer than S seconds in all, "
                        "and end its session (default 600)")
    p.add_argument("--sim-stall-timeout", type=_seconds("--sim-stall-timeout"), default=15.0,
                   metavar="S",
                   help="a simulator process that says nothing for S seconds is hung: it is "
                        "killed and its session ends with that error (default 15; a working "
                        "one says it is alive every second)")
    p.add_argument("--allow-host", action="append", metavar="NAME",
                   help="also answer requests whose Host header is NAME (repeatable; by "
                        "default a loopback server answers only to 127.0.0.1, localhost and "
                        "::1, which keeps web pages on other names out)")
    p.add_argument("--perception-noise", type=_perception_noise, default="default",
                   metavar="NOISE", help=NOISE_HELP.replace("sim world: ", "sim sessions: ")
                   + " for the sessions that name none (default: default)")
    p.set_defaults(func=cmd_serve)

    p = sub.add_parser(
        "verify", help="check a program over every outcome of its procedures",
        description="Explore every run of a program in the dry world, where each Op may "
                    "take any of its outcomes: check that every node is reachable, that "
                    "a run can succeed, that no loop of Set, Test and Call steps runs for "
                    "ever and that no range error can happen, and check each property "
                    "(--property, and the program's metadata.properties). Each "
                    "violation comes with the shortest run that shows it, as an outcomes "
                    "file for 'roboflow run --world dry --outcomes'. Exit 0 when "
                    "everything holds, 1 when something is broken, 2 on invalid input.",
        epilog="Properties (docs/verification.md): 'never A', 'eventually A', 'always A', "
               "'A precedes B', 'after A eventually B' (or 'A leads to B'), each "
               "optionally 'before A', 'after A' or 'between A and B'. Atoms: success, "
               "failure, end; TYPE(VALUE)[=OUTCOME] such as Manipulate(open_drawer)=success; "
               "node GRAPH.NODE[=OUTCOME]; {EXPR} over variables.",
    )
    p.add_argument("program", metavar="PROGRAM", help="a .rf or .json program file")
    p.add_argument("--property", metavar="P", action="append", default=[],
                   help="a property to check (repeat for more)")
    p.add_argument("--properties-only", action="store_true",
                   help="check the properties only, not the built-in checks")
    p.add_argument("--json", action="store_true",
                   help='print one JSON object: {"holds", "verdicts", "violations", ...}')
    p.add_argument("--max-depth", type=_limit(1, "--max-depth", 10_000),
                   default=DEFAULT_MAX_DEPTH, help="call stack limit (default: %(default)s)")
    p.add_argument("--max-states", type=_limit(1, "--max-states", 100_000_000),
                   default=1_000_000, help="states to explore at most (default: %(default)s)")
    p.set_defaults(func=cmd_verify)

    p = sub.add_parser("scenes", help="list the scenes shipped with the simulator",
                       description="List the simulator's scenes with their descriptions.")
    p.add_argument("--describe", action="store_true",
                   help="also say what each scene varies with --seed, and how much")
    p.set_defaults(func=cmd_scenes)

    p = sub.add_parser("schema", help="print the JSON Schema of program files",
                       description="Print the JSON Schema of .json program files.")
    p.set_defaults(func=cmd_schema)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except (UsageError, FileError) as exc:
        print(f"roboflow: {exc}", file=sys.stderr)
        return EXIT_INVALID
    except BrokenPipeError:
        return EXIT_ERROR
    except KeyboardInterrupt:
        print("roboflow: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
