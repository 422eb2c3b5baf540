"""How the benchmark scripts print their figures: a table of measure, figure, goal,
and whether the goal was met."""

from __future__ import annotations

Row = tuple[str, str, str, bool | None]


def print_table(rows: list[Row]) -> None:
    width = max(len(r[0]) for r in rows)
    print(f"{'measure'.ljust(width)}  {'figure':>22}  goal")
    for name, figure, goal, ok in rows:
        mark = "" if ok is None else ("  ok" if ok else "  MISSED")
        print(f"{name.ljust(width)}  {figure:>22}  {goal}{mark}")
