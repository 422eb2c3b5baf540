"""Coverage-guided falsification in simulation (issue 19): ``roboflow fuzz``.

``verify`` explores every outcome a program's procedures may have; which of them
a real place gives is the world's business. Fuzzing searches the place instead:
it varies what the scene declares as variable, in the ranges it declares
(where the objects are, how many, their size, colour and yaw, the robot's
start, the containers and obstacles), plus the faults (perception noise, grasp
slip, an object appearing during the run, an obstacle the map does not know),
and runs the program on the simulated PR2 in each variation.

The search is guided, as coverage-guided fuzzers are (AFL; Meywerk et al.'s
plan fuzzing, ICAART 2023): a variation is kept in the corpus when its run takes
a branch (an Op's or Test's outcome) no run took before, or comes closer to
failing than any kept one (more Ops that did not succeed, recovered from, then
more simulated time). A new variation is drawn whole at random, or made from a
kept one (every knob at even odds, or one or two), its values often at the ends
of their ranges. It stops at the first run that fails:
an error, a failure, the scene's goal not reached, or a property the program
file keeps broken.

The failing variation is reduced to its smallest part (delta debugging,
Zeller and Hildebrandt's ddmin, over the knobs it changed: each test a run),
and written as a scenario file that ``roboflow eval`` runs, with its
expectation and the failing run's trace.
"""

from __future__ import annotations

import contextlib
import json
import math
import random
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from roboflow.worlds.sim.scene import Scene

from .runner import Job, RunRecord, run_job
from .scenarios import Scenario

Variation = dict[str, Any]
"""A knob's name -> its value; knobs left out keep the scene's own."""

RunMany = Callable[[Sequence[Job]], list[RunRecord]]
"""Makes runs (in parallel where it can) and returns their records in order."""

NOISE_MAX = 3.0  # the perception noise fuzzing tries: up to 3 times the default
SLIP_MAX = 0.5  # the grasp slip probability it tries
APPEAR_OPS = 4  # an object may appear before any of the run's first few operations


@dataclass(frozen=True)
class Knob:
    """One thing the scene declares as variable, or a fault: how to draw a value
    (anywhere in its range, or at one of its ends) and the scene changes (the
    scenario's ``vary``) or run settings a value makes."""

    name: str
    draw: Callable[[random.Random, bool], Any]  # (rng, at an end of the range) -> value
    changes: Callable[[Any], dict[str, Any]]


def _between(rng: random.Random, lo: float, hi: float, edge: bool) -> float:
    return (lo if rng.random() < 0.5 else hi) if edge else rng.uniform(lo, hi)


def knobs(scene: Scene) -> list[Knob]:
    """The scene's knobs (``roboflow scenes --describe`` lists what they vary)."""
    out: list[Knob] = []
    none = {"xy": [0.0, 0.0], "yaw": 0.0}

    def moved(name: str, path: str, xy: Sequence[float], yaw: float | None,
              spread: Any) -> None:
        dx, dy = spread.xy

        def draw(rng: random.Random, edge: bool) -> list[float]:
            v = [_between(rng, xy[0] - dx, xy[0] + dx, edge),
                 _between(rng, xy[1] - dy, xy[1] + dy, edge)]
            v += [_between(rng, yaw - spread.yaw, yaw + spread.yaw, edge)] \
                if yaw is not None else []
            return [round(c, 4) for c in v]

        key = "pose" if yaw is not None else "at"
        out.append(Knob(name, draw, lambda v: {f"{path}.{key}": v, f"{path}.spread": none}))

    if scene.robot.spread:
        moved("robot start", "robot", scene.robot.pose[:2], scene.robot.pose[2],
              scene.robot.spread)
    for i, k in enumerate(scene.containers):
        if k.spread:
            moved(f"container {k.name}", f"containers.{i}", k.at, None, k.spread)
    for i, o in enumerate(scene.obstacles):
        if o.spread:
            moved(f"obstacle {o.name}", f"obstacles.{i}", o.at, None, o.spread)
        if o.known:  # a fault: the map does not show it
            out.append(_unknown(o.name, i))
    for i, spec in enumerate(scene.objects):
        out += _object_knobs(i, spec)
    out.append(Knob("perception noise",
                    lambda rng, edge: round(_between(rng, 0.0, NOISE_MAX, edge), 2),
                    lambda v: {"perception_noise": str(v)}))
    out.append(Knob("grasp slip", lambda rng, edge: round(_between(rng, 0.05, SLIP_MAX, edge), 2),
                    lambda v: {"grasp_slip": v}))
    return out


def _room(spec: Any, width: float, depth: float) -> float:
    """The least part of a region (a fraction of each side) that still holds every
    object of ``spec`` apart, twice over (placing is drawn at random): 0 for one
    object, 1 where only the whole region does."""
    most = spec.count if isinstance(spec.count, int) else spec.count.max
    if most <= 1:
        return 0.0
    s = spec.min_spacing
    for k in range(1, 21):
        f = k / 20
        if (math.floor(f * width / s) + 1) * (math.floor(f * depth / s) + 1) >= 2 * most:
            return f
    return 1.0


def _unknown(name: str, i: int) -> Knob:
    return Knob(f"obstacle {name} unknown", lambda rng, edge: True,
                lambda v: {f"obstacles.{i}.known": not v})


def _object_knobs(i: int, spec: Any) -> list[Knob]:
    p = f"objects.{i}"
    out: list[Knob] = []
    if spec.region is not None:
        (x0, y0), (x1, y1) = spec.region.min, spec.region.max
        least = _room(spec, x1 - x0, y1 - y0)
        def region(rng: random.Random, edge: bool) -> list[list[float]]:
            # a part of the region, down to a point (one object): a corner at an end
            f = least if edge else rng.uniform(least, 1.0)
            w, h = (x1 - x0) * f, (y1 - y0) * f
            ax = x0 + _between(rng, 0.0, (x1 - x0) - w, edge)
            ay = y0 + _between(rng, 0.0, (y1 - y0) - h, edge)
            return [[round(ax, 4), round(ay, 4)], [round(ax + w, 4), round(ay + h, 4)]]

        if least < 1.0:
            out.append(Knob(f"{spec.name} where", region,
                            lambda v: {f"{p}.region": {"min": v[0], "max": v[1]}}))
    if not isinstance(spec.count, int):
        lo, hi = spec.count.min, spec.count.max
        out.append(Knob(f"{spec.name} count", lambda rng, edge: (
            rng.choice((lo, hi)) if edge else rng.randint(lo, hi)),
            lambda v: {f"{p}.count": v}))
    j = spec.jitter
    if j.size:
        out.append(Knob(f"{spec.name} size", lambda rng, edge: round(
            _between(rng, 1 - j.size, 1 + j.size, edge), 3), lambda v: {
            f"{p}.size": [round(s * v, 4) for s in spec.size], f"{p}.jitter.size": 0.0}))
    if j.color:
        def color(rng: random.Random, edge: bool) -> list[float]:
            return [round(min(1.0, max(0.0, c + _between(rng, -j.color, j.color, edge))), 3)
                    for c in spec.color]
        out.append(Knob(f"{spec.name} colour", color,
                        lambda v: {f"{p}.color": v, f"{p}.jitter.color": 0.0}))
    if j.yaw:
        out.append(Knob(f"{spec.name} yaw", lambda rng, edge: round(
            _between(rng, spec.yaw - j.yaw, spec.yaw + j.yaw, edge), 3),
            lambda v: {f"{p}.yaw": v, f"{p}.jitter.yaw": 0.0}))
    if spec.appear_at is None and spec.appear_at_op is None:  # a fault: it comes later
        out.append(Knob(f"{spec.name} appears", lambda rng, edge: rng.randint(1, APPEAR_OPS),
                        lambda v: {f"{p}.appear_at_op": v}))
    return out


def scenario_of(scene: Scene, seed: int, variation: Variation, table: dict[str, Knob],
                name: str, expect: dict[str, Any]) -> Scenario:
    """The evaluation scenario of a variation (what ``roboflow eval`` runs)."""
    vary: dict[str, Any] = {}
    settings: dict[str, Any] = {}
    for knob, value in sorted(variation.items()):
        if knob == "seed":
            continue
        for key, v in table[knob].changes(value).items():
            (settings if key in ("grasp_slip", "perception_noise") else vary)[key] = v
    return Scenario(name=name, scene=scene.name, seed=int(variation.get("seed", seed)),
                    vary=vary, expect=expect, **settings)


def unbuilt(record: RunRecord) -> bool:
    """A variation whose scene could not be built (no step made): not the program's
    failure, and not kept."""
    return bool(record["result"] == "error" and record["steps"] == 0)


def failed(record: RunRecord) -> bool:
    """Whether a run fails: an error, a failure, its goal missed, a kept property broken."""
    return not unbuilt(record) and (
        record["result"] != "success" or record["goal"] is False
        or not all(record.get("properties", {}).values()))


def why(record: RunRecord) -> str:
    if record["result"] == "error":
        return f"error: {record['error']}"
    broken = [t for t, held in record.get("properties", {}).items() if not held]
    if broken:
        return f"property broken: {broken[0]}"
    if record["result"] != "success":
        f = record.get("failure") or {}
        return f"failure ({f.get('class', '?')}: {f.get('detail', '')})"
    return "the goal is not reached"


def branches(record: RunRecord) -> set[str]:
    return {f"{key}.{o}" for key, by in record["coverage"].items() for o, n in by.items() if n}


def closeness(record: RunRecord) -> tuple[int, float]:
    """How near a run that succeeded came to failing: the Ops that did not succeed
    (each one recovered from), then the simulated time it took (a robot that
    struggles, backing out and planning again, takes longer)."""
    return (sum(n for by in record["coverage"].values() for o, n in by.items()
                if o not in ("success", "true", "false")), round(record["sim_time"], 1))


@dataclass
class Found:
    """What fuzz found: the failing variation, reduced, its record, and the runs."""

    variation: Variation
    reduced: Variation
    record: RunRecord
    runs_to_find: int
    runs_to_reduce: int


@dataclass
class Fuzzer:
    """The search (see the module docstring)."""

    program: Path
    library: Path
    scene: Scene
    run: RunMany
    seed: int = 0  # the scene seed of the unchanged scene
    rng_seed: int = 0  # the search's own random stream
    batch: int = 1  # variations run at once (the workers)
    knob_names: Sequence[str] | None = None  # only these knobs (None: every one)
    log: Callable[[str], None] = lambda line: None
    runs: int = 0
    corpus: list[tuple[Variation, tuple[int, float]]] = field(default_factory=list)
    seen: set[str] = field(default_factory=set)

    def __post_init__(self) -> None:
        self.table = {k.name: k for k in knobs(self.scene) if self.knob_names is None
                      or k.name in self.knob_names}
        self.table["seed"] = Knob("seed", lambda rng, edge: rng.randrange(2**31 - 1),
                                  lambda v: {})
        self.rng = random.Random(self.rng_seed)
        self.expect = {"result": "success", "goal": True if self.scene.goal else None}

    def _jobs(self, variations: Sequence[Variation], trace: str | None = None) -> list[Job]:
        return [Job(self.runs + i, str(self.program), str(self.library),
                    scenario_of(self.scene, self.seed, v, self.table, f"fuzz {self.runs + i}",
                                {k: x for k, x in self.expect.items() if x is not None}
                                ).model_dump(), trace=trace)
                for i, v in enumerate(variations)]

    def run_variations(self, variations: Sequence[Variation]) -> list[RunRecord]:
        records = self.run(self._jobs(variations))
        self.runs += len(variations)
        return records

    def _child(self) -> Variation:
        """A new variation, one of three kinds in turn at random:

        - fresh: every knob drawn anew, from no parent (random testing's
          breadth: failures that many variations share are found at once);
        - havoc, as AFL calls it: a kept variation with each knob changed at
          even odds (faults and far corners tried together);
        - a step: a kept variation with one or two knobs changed (near what took
          a new branch or came closer to failing).

        A kept parent is the closest to failing half the time, else any."""
        names = sorted(self.table)
        kind = self.rng.random()
        if kind < 1 / 3:
            return {n: self.table[n].draw(self.rng, self.rng.random() < 0.4) for n in names}
        best = max(self.corpus, key=lambda e: e[1])
        parent = best[0] if self.rng.random() < 0.5 else self.rng.choice(self.corpus)[0]
        child = dict(parent)
        if kind < 2 / 3:
            chosen = [n for n in names if self.rng.random() < 0.5] or [self.rng.choice(names)]
        else:
            chosen = self.rng.sample(names, k=1 if self.rng.random() < 0.7 else 2)
        for name in chosen:
            child[name] = self.table[name].draw(self.rng, self.rng.random() < 0.4)
        return child

    def search(self, budget: int) -> tuple[Variation, RunRecord] | None:
        """Run variations until one fails (returned with its record) or ``budget``
        runs were made (None)."""
        todo: list[Variation] = [{}]  # the scene as it is first, and made from it
        if not self.corpus:
            self.corpus.append(({}, (0, 0.0)))
        while self.runs < budget:
            while len(todo) < min(self.batch, budget - self.runs):
                todo.append(self._child())
            batch, todo = todo, []
            for variation, record in zip(batch, self.run_variations(batch), strict=True):
                got = branches(record)
                new = got - self.seen
                self.seen |= got
                near = closeness(record)
                if unbuilt(record):
                    self.log(f"[{self.runs}/{budget}] not built ({record['error']}): "
                             f"{_show(variation)}")
                    continue
                self.log(f"[{self.runs}/{budget}] {record['result']}"
                         f"{' goal missed' if record['goal'] is False else ''}"
                         f"{f', {len(new)} new branches' if new else ''}: {_show(variation)}")
                if failed(record):
                    return variation, record
                if not variation:
                    self.corpus[0] = ({}, near)
                elif new or near > max(n for _, n in self.corpus):
                    self.corpus.append((variation, near))
        return None

    def reduce(self, variation: Variation) -> tuple[Variation, RunRecord]:
        """The smallest part of a failing variation that still fails (ddmin over its
        knobs; the subsets of one granularity are run at once)."""
        keys = sorted(variation)
        record = None
        n = 2
        while len(keys) >= 2:
            size = math.ceil(len(keys) / n)
            parts = [keys[i:i + size] for i in range(0, len(keys), size)]
            candidates = parts + ([[k for k in keys if k not in p] for p in parts]
                                  if n > 2 else [])
            records = self.run_variations([{k: variation[k] for k in c} for c in candidates])
            hit = next((i for i, r in enumerate(records) if failed(r)), None)
            if hit is not None:
                keys = candidates[hit]
                record = records[hit]
                n = 2 if hit < len(parts) else max(n - 1, 2)
            elif n < len(keys):
                n = min(len(keys), 2 * n)
            else:
                break
        reduced = {k: variation[k] for k in keys}
        if record is None:
            [record] = self.run_variations([reduced])
        return reduced, record


def _show(v: Variation) -> str:
    return ", ".join(f"{k}={json.dumps(x)}" for k, x in sorted(v.items())) or "the scene as it is"


def fuzz(program: Path, library: Path, scene: Scene, run: RunMany, *, budget: int,
         seed: int = 0, rng_seed: int = 0, batch: int = 1,
         log: Callable[[str], None] = lambda line: None) -> tuple[Fuzzer, Found | None]:
    """Search, and reduce what fails (see the module docstring)."""
    fz = Fuzzer(program.resolve(), library.resolve(), scene, run, seed=seed,
                rng_seed=rng_seed, batch=batch, log=log)
    hit = fz.search(budget)
    if hit is None:
        return fz, None
    variation, record = hit
    to_find = fz.runs
    reduced, again = fz.reduce(variation) if variation else (variation, record)
    if not failed(again):  # not reproduced alone: keep the whole
        reduced, again = variation, record
    return fz, Found(variation, reduced, again, to_find, fz.runs - to_find)


def write_found(fz: Fuzzer, found: Found, out: Path, run: RunMany) -> Path:
    """The reduced failing variation as a scenario file (``scenario.json``), with
    the trace of its run (``trace.jsonl``); returns the scenario file."""
    out.mkdir(parents=True, exist_ok=True)
    scenario = scenario_of(fz.scene, fz.seed, found.reduced, fz.table, "fuzz: " + why(
        found.record), {k: x for k, x in fz.expect.items() if x is not None})
    doc = {"description": f"Found by roboflow fuzz of {fz.program.name} on scene "
                          f"{fz.scene.name} in {found.runs_to_find} runs, reduced in "
                          f"{found.runs_to_reduce} more to {_show(found.reduced)}; the run "
                          f"fails: {why(found.record)}",
           "scenarios": [scenario.model_dump(exclude_none=True, exclude_defaults=False)]}
    path = out / "scenario.json"
    path.write_text(json.dumps(doc, indent=2) + "\n")
    trace = out / "trace.jsonl"
    job = Job(0, str(fz.program), str(fz.library), scenario.model_dump(), trace=str(trace))
    run([job])
    return path


@contextlib.contextmanager
def local_runner(workers: int) -> Iterator[RunMany]:
    """Runs on ``workers`` processes of this machine, kept for the whole search (a
    process starts once, not for each batch)."""
    import multiprocessing

    with ProcessPoolExecutor(max_workers=max(1, workers),
                             mp_context=multiprocessing.get_context("spawn")) as pool:
        yield lambda jobs: list(pool.map(run_job, jobs))


@contextlib.contextmanager
def ray_runner(workers: int, address: str | None) -> Iterator[RunMany]:
    from .backends import run_ray

    def run(jobs: Sequence[Job]) -> list[RunRecord]:
        by = {r["index"]: r for r in run_ray(jobs, workers, address)}
        return [by[j.index] for j in jobs]

    yield run


Backend = Literal["local", "ray"]

__all__ = ["Found", "Fuzzer", "Knob", "failed", "fuzz", "knobs", "local_runner", "ray_runner",
           "scenario_of", "why", "write_found"]
