"""The evaluation report: figures from the run records, as JSON, a terminal
table and an HTML page with a chart."""

from __future__ import annotations

import html
import json
import math
from collections.abc import Sequence
from typing import IO, Any, assert_never

from roboflow.lang import (
    CALL_OUTCOMES,
    CAUSES,
    Call,
    Failure,
    Op,
    Program,
    Registry,
    Set,
    Success,
    Test,
)

from . import failures
from .runner import RunRecord

Z95 = 1.959964  # the normal distribution's 97.5th percentile: a 95 % interval


def wilson(k: int, n: int) -> tuple[float, float]:
    """The 95 % Wilson score interval of a rate of ``k`` in ``n``: unlike the
    normal approximation it stays within 0 and 1 and is honest at 50 of 50 (it
    says 93 % to 100 %, not 100 % flat)."""
    if n == 0:
        return 0.0, 1.0
    p, z2 = k / n, Z95 * Z95
    mid = (p + z2 / (2 * n)) / (1 + z2 / n)
    half = Z95 * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n)) / (1 + z2 / n)
    return max(0.0, mid - half), min(1.0, mid + half)


def branches(program: Program, registry: Registry) -> dict[str, list[str]]:
    """Every branch of the program: ``graph.node`` -> the outcomes it may take."""
    out: dict[str, list[str]] = {}
    for g in program.graphs:
        for nid, node in g.nodes:
            match node:
                case Op(operation=o) if o.type in registry:
                    out[f"{g.id}.{nid}"] = list(registry[o.type].outcomes)
                case Call():
                    out[f"{g.id}.{nid}"] = list(CALL_OUTCOMES)
                case Test():
                    out[f"{g.id}.{nid}"] = ["true", "false"]
                case Op() | Set() | Success() | Failure():
                    pass  # one way on (an unknown operation is E010)
                case _:
                    assert_never(node)
    return out


def build_report(program_name: str, program: Program, registry: Registry,
                 records: Sequence[RunRecord], *, backend: str, workers: int,
                 wall_time: float) -> dict[str, Any]:
    """The JSON report: ``runs``, ``goal_rate``, ``results``, ``coverage`` keyed by
    ``graph.node`` then outcome (zero for outcomes never taken), ``properties``
    (each kept property: runs that kept it, runs that watched it), and times."""
    runs = sorted(records, key=lambda r: r["index"])
    coverage = {key: dict.fromkeys(outs, 0) for key, outs in branches(program, registry).items()}
    for r in runs:
        for key, by in r["coverage"].items():
            slot = coverage.setdefault(key, {})
            for outcome, n in by.items():
                slot[outcome] = slot.get(outcome, 0) + n
    with_goal = [r for r in runs if r["goal"] is not None]
    results = {"success": 0, "failure": 0, "error": 0}
    for r in runs:
        results[r["result"]] = results.get(r["result"], 0) + 1
    taken = sum(1 for by in coverage.values() for n in by.values() if n)
    total = sum(len(by) for by in coverage.values())
    return {
        **_causes(runs),
        "failures": failures.count(runs),
        "program": program_name, "backend": backend, "workers": workers,
        "runs": runs,
        "goal_rate": (sum(1 for r in with_goal if r["goal"]) / len(with_goal)
                      if with_goal else None),
        "results": results,
        "met": sum(1 for r in runs if r["met"]),
        "coverage": coverage,
        "branches_taken": [taken, total],
        "properties": _properties(runs),
        "sim_time": round(sum(r["sim_time"] for r in runs), 3),
        "run_wall_time": round(sum(r["wall_time"] for r in runs), 3),
        "wall_time": round(wall_time, 3),
    }


def _properties(runs: Sequence[RunRecord]) -> dict[str, list[int]]:
    """``properties``: each property the program file keeps -> [runs that kept it,
    runs that watched it] (a run that could not start watched none)."""
    out: dict[str, list[int]] = {}
    for r in runs:
        for text, held in r.get("properties", {}).items():
            slot = out.setdefault(text, [0, 0])
            slot[0] += bool(held)
            slot[1] += 1
    return out


def _causes(runs: Sequence[RunRecord]) -> dict[str, Any]:
    """``causes``: how many Ops did not succeed, by the class of the world's reason
    (perception, reach, motion, grasp, effect, navigation; ``other`` when the world
    gave none), over all runs."""
    causes = dict.fromkeys(CAUSES, 0)
    for r in runs:
        for reason in r.get("reasons", []):
            key = reason.get("cause") or "other"
            causes[key] = causes.get(key, 0) + 1
    return {"causes": causes}


def failure_text(f: dict[str, Any]) -> str:
    """One run's failure as a line: its class, then what sent the run there."""
    where = f"{f['node']} {f['outcome']}: " if f.get("node") else ""
    return f"{f['class']}: {where}{f['detail']}"


def _reason_text(reason: dict[str, Any]) -> str:
    return f"{reason['node']} {reason['outcome']} ({reason.get('cause') or 'other'}): " \
           f"{reason['detail']}"


def _interval(runs: Sequence[RunRecord]) -> str:
    """`` (95 % CI a-b %)`` for the goal rate of ``runs``; empty without goals."""
    with_goal = [r for r in runs if r["goal"] is not None]
    if not with_goal:
        return ""
    lo, hi = wilson(sum(1 for r in with_goal if r["goal"]), len(with_goal))
    return f" (95 % CI {lo:.0%}-{hi:.0%})"


def _goal(g: bool | None) -> str:
    return "-" if g is None else ("yes" if g else "no")


def print_table(report: dict[str, Any], out: IO[str]) -> None:
    """The terminal table of runs, then the summary and the branches never taken."""
    runs = report["runs"]
    width = max([8, *(len(r["name"]) for r in runs)])
    head = (f"{'scenario':{width}}  {'seed':>4}  {'result':8} {'goal':4} {'steps':>5} "
            f"{'sim s':>7} {'wall s':>7}  expected")
    print(head, file=out)
    print("-" * len(head), file=out)
    for r in runs:
        expected = "ok" if r["met"] else ("ERROR" if r["result"] == "error" else "NOT MET")
        if r["met"] and not r["expect"]:
            expected = "-"
        print(f"{r['name']:{width}}  {r['seed']:>4}  {r['result']:8} {_goal(r['goal']):4} "
              f"{r['steps']:>5} {r['sim_time']:>7.1f} {r['wall_time']:>7.1f}  {expected}",
              file=out)
        if r["error"]:
            print(f"{'':{width}}  error: {r['error']}", file=out)
        elif r.get("failure") is not None:
            print(f"{'':{width}}  missed, {failure_text(r['failure'])}", file=out)
        elif not r["met"]:  # why: the world's reasons, last first
            for reason in list(reversed(r.get("reasons", [])))[:3]:
                print(f"{'':{width}}  {_reason_text(reason)}", file=out)
    res = report["results"]
    rate = report["goal_rate"]
    taken, total = report["branches_taken"]
    print(file=out)
    print(f"{len(runs)} runs ({report['backend']}, {report['workers']} workers) in "
          f"{report['wall_time']:.1f} s: {res['success']} success, {res['failure']} failure, "
          f"{res['error']} error; goal reached in "
          f"{'-' if rate is None else f'{rate:.0%}'}{_interval(runs)}; expectations met "
          f"{report['met']}/{len(runs)}; {report['sim_time']:.1f} s simulated", file=out)
    never = [f"{k}.{o}" for k, by in report["coverage"].items() for o, n in by.items() if not n]
    print(f"branches taken: {taken} of {total}"
          + (f"; never: {', '.join(never)}" if never else ""), file=out)
    for text, (kept, watched) in report.get("properties", {}).items():
        broke = [r["name"] for r in runs if r.get("properties", {}).get(text) is False]
        print(f"property kept by {kept} of {watched} runs: {text}"
              + (f"; broken by {', '.join(broke[:5])}" if broke else ""), file=out)
    classes = {k: n for k, n in report.get("failures", {}).items() if n}
    if classes:
        print("runs that missed, by class: "
              + ", ".join(f"{k} {n}" for k, n in classes.items()), file=out)
    causes = {k: n for k, n in report.get("causes", {}).items() if n}
    if causes:
        print("outcomes other than success, by cause: "
              + ", ".join(f"{k} {n}" for k, n in causes.items()), file=out)


def write_json(report: dict[str, Any], out: IO[str]) -> None:
    json.dump(report, out, indent=2)
    out.write("\n")


CSS = """body{font:14px system-ui,sans-serif;margin:24px;color:#1f2633}
table{border-collapse:collapse;margin:12px 0}td,th{padding:3px 10px;border-bottom:1px solid #e3e6ec;
text-align:left}th{background:#f4f6fa}.num{text-align:right}.ok{color:#1e7a43}.bad{color:#c0392b}
.zero{background:#fdecea}h1{font-size:20px}.summary{font-size:15px}"""


def scenario_group(name: str) -> str:
    """A run's scenario without its seed (``one cup @31`` is of ``one cup``)."""
    return name.split(" @")[0]


def bars(rows: Sequence[tuple[str, float, str, str]], label: str) -> str:
    """Horizontal bars: (name, fraction of the width, colour, text beside it)."""
    if not rows:
        return ""
    bar, gap, left, width = 18, 6, 220, 360
    parts = []
    for i, (name, frac, color, text) in enumerate(rows):
        y = i * (bar + gap)
        w = max(1.0, width * frac)
        parts.append(
            f'<text x="{left - 8}" y="{y + 13}" text-anchor="end">{html.escape(name)}</text>'
            f'<rect x="{left}" y="{y}" width="{w:.1f}" height="{bar}" fill="{color}">'
            f'<title>{html.escape(name)}: {html.escape(text)}</title></rect>'
            f'<text x="{left + w + 6:.1f}" y="{y + 13}">{html.escape(text)}</text>')
    return (f'<svg width="{left + width + 120}" height="{len(rows) * (bar + gap)}" '
            f'font-size="12" role="img" aria-label="{html.escape(label)}">{"".join(parts)}</svg>')


def _goal_chart(runs: Sequence[RunRecord]) -> str:
    """Goal rate per scenario (its runs over all seeds)."""
    groups: dict[str, list[bool]] = {}
    for r in runs:
        if r["goal"] is not None:
            groups.setdefault(scenario_group(r["name"]), []).append(bool(r["goal"]))
    rows = [(name, sum(g) / len(g), "#2e9d5a" if all(g) else "#d68910",
             f"{sum(g)} of {len(g)}") for name, g in groups.items()]
    return bars(rows, "goal rate per scenario")


def failure_chart(counts: dict[str, int]) -> str:
    """One bar per failure class."""
    top = max([*counts.values(), 1])
    return bars([(k, n / top, "#c0392b", str(n)) for k, n in counts.items()],
                 "runs that missed, by failure class")


def _chart(runs: Sequence[RunRecord]) -> str:
    """Sim time per run as bars, green when the goal was reached."""
    top = max([*(r["sim_time"] for r in runs), 1e-9])
    return bars([(r["name"], r["sim_time"] / top,
                   {True: "#2e9d5a", False: "#c0392b", None: "#8a94a6"}[r["goal"]],
                   f"{r['sim_time']:.1f} s") for r in runs], "simulated time per run")


def write_html(report: dict[str, Any], out: IO[str]) -> None:
    """A page with the summary, a chart of simulated time per run (coloured by
    goal), the runs, and the branch coverage."""
    e = html.escape
    runs = report["runs"]
    res = report["results"]
    rate = report["goal_rate"]
    taken, total = report["branches_taken"]
    run_rows = "".join(
        f"<tr><td>{e(r['name'])}</td><td>{e(r['scene'])}</td><td class=num>{r['seed']}</td>"
        f"<td>{r['result']}</td><td>{_goal(r['goal'])}</td><td class=num>{r['steps']}</td>"
        f"<td class=num>{r['sim_time']:.1f}</td><td class=num>{r['wall_time']:.1f}</td>"
        f"<td class={'ok' if r['met'] else 'bad'}>{'met' if r['met'] else 'not met'}</td>"
        f"<td>{e(r['error'] or '')}"
        + (f"<div><b>{e(failure_text(r['failure']))}</b></div>" if r.get("failure") else "")
        + "".join(f"<div>{e(_reason_text(x))}</div>" for x in r.get("reasons", [])[-3:])
        + "</td></tr>" for r in runs)
    cause_rows = "".join(f"<tr><td>{e(k)}</td><td class=num>{n}</td></tr>"
                         for k, n in report.get("causes", {}).items())
    cov_rows = "".join(
        f"<tr><td>{e(key)}</td>" + "".join(
            f"<td class='num{' zero' if not n else ''}'>{e(o)}: {n}</td>" for o, n in by.items())
        + "</tr>" for key, by in report["coverage"].items())
    out.write(
        f"<!doctype html><html lang=en><meta charset=utf-8>"
        f"<title>{e(report['program'])}: evaluation</title><style>{CSS}</style>"
        f"<h1>{e(report['program'])}: {len(runs)} runs</h1>"
        f"<p class=summary>goal reached in <b>{'-' if rate is None else f'{rate:.0%}'}</b> of "
        f"runs; {res['success']} success, {res['failure']} failure, {res['error']} error; "
        f"expectations met {report['met']}/{len(runs)}; branches taken {taken} of {total}; "
        f"{report['sim_time']:.1f} s simulated in {report['wall_time']:.1f} s "
        f"({e(report['backend'])}, {report['workers']} workers)</p>"
        f"<h2>Goal reached, per scenario</h2>{_goal_chart(runs)}"
        f"<h2>Runs that missed, by failure class</h2>"
        f"<p>Not counted: runs whose scenario expects them to miss.</p>"
        f"{failure_chart(report.get('failures') or failures.count(runs))}"
        f"<h2>Simulated time per run</h2>{_chart(runs)}"
        f"<h2>Runs</h2><table><tr><th>scenario</th><th>scene</th><th>seed</th><th>result</th>"
        f"<th>goal</th><th>steps</th><th>sim s</th><th>wall s</th><th>expected</th>"
        f"<th>error, or the last reasons</th></tr>{run_rows}</table>"
        f"<h2>Outcomes other than success, by cause</h2><table>{cause_rows}</table>"
        f"<h2>Branch coverage</h2><p>Outcomes never taken are marked.</p>"
        f"<table>{cov_rows}</table></html>\n")
