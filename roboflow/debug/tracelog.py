"""A run's trace records, kept compactly so a long run does not fill memory.

A debugging session keeps every record of its run (the trace API pages and
filters them, rewinding rebuilds them). As dicts, a record costs about 300
bytes, so a million-step dry run held 300 MB, and a server allows many
sessions. A :class:`TraceLog` stores the fields of spec section 6 (plus the
debugger's timing) in typed arrays, with graph and node names and rules
interned: about 26 bytes a record. Fields it does not know are kept as they
are, beside the record's index. Reading a record builds its dict again, equal
to the one appended.
"""

from __future__ import annotations

import math
from array import array
from collections.abc import Iterator, Sequence
from typing import Any, overload

_KNOWN = frozenset({"step", "graph", "node", "rule", "outcome", "depth", "wall_time",
                    "sim_time"})
_NAN = math.nan


class TraceLog(Sequence[dict[str, Any]]):
    """Trace records in order (see the module docstring). Appending is for one
    thread; reading may happen from others while it appends."""

    def __init__(self) -> None:
        self._sites: dict[tuple[str, str], int] = {}
        self._site_names: list[tuple[str, str]] = []
        self._moves: dict[tuple[str, str | None], int] = {}
        self._move_names: list[tuple[str, str | None]] = []
        self._step = array("q")
        self._site = array("i")
        self._move = array("h")
        self._depth = array("i")
        self._wall = array("d")
        self._sim = array("d")
        self._extra: dict[int, dict[str, Any]] = {}
        self._n = 0

    def append(self, record: dict[str, Any]) -> None:
        site_key = (record["graph"], record["node"])
        site = self._sites.get(site_key)
        if site is None:
            site = self._sites[site_key] = len(self._site_names)
            self._site_names.append(site_key)
        move_key = (record["rule"], record.get("outcome"))
        move = self._moves.get(move_key)
        if move is None:
            move = self._moves[move_key] = len(self._move_names)
            self._move_names.append(move_key)
        self._step.append(record["step"])
        self._site.append(site)
        self._move.append(move)
        self._depth.append(record["depth"])
        self._wall.append(record.get("wall_time", _NAN))
        self._sim.append(record.get("sim_time", _NAN))
        if not _KNOWN.issuperset(record):
            self._extra[self._n] = {k: v for k, v in record.items() if k not in _KNOWN}
        self._n += 1  # last: a reader never sees a half-written record

    def __len__(self) -> int:
        return self._n

    def _record(self, i: int) -> dict[str, Any]:
        graph, node = self._site_names[self._site[i]]
        rule, outcome = self._move_names[self._move[i]]
        out: dict[str, Any] = {"step": self._step[i], "graph": graph, "node": node,
                               "rule": rule}
        if outcome is not None:
            out["outcome"] = outcome
        out["depth"] = self._depth[i]
        wall, sim = self._wall[i], self._sim[i]
        if wall == wall:  # not NaN
            out["wall_time"] = wall
        if sim == sim:
            out["sim_time"] = sim
        extra = self._extra.get(i)
        if extra:
            out.update(extra)
        return out

    @overload
    def __getitem__(self, index: int) -> dict[str, Any]: ...

    @overload
    def __getitem__(self, index: slice) -> list[dict[str, Any]]: ...

    def __getitem__(self, index: int | slice) -> dict[str, Any] | list[dict[str, Any]]:
        n = self._n
        if isinstance(index, slice):
            return [self._record(i) for i in range(*index.indices(n))]
        if index < 0:
            index += n
        if not 0 <= index < n:
            raise IndexError("trace record index out of range")
        return self._record(index)

    def __iter__(self) -> Iterator[dict[str, Any]]:
        for i in range(self._n):
            yield self._record(i)

    def where(self, graph: str | None = None, node: str | None = None,
              rule: str | None = None) -> list[int]:
        """The indices of the records at that graph, node and rule (None: any),
        found without building the records."""
        sites = {i for i, (g, n) in enumerate(self._site_names)
                 if (graph is None or g == graph) and (node is None or n == node)}
        moves = {i for i, (r, _) in enumerate(self._move_names) if rule is None or r == rule}
        site, move = self._site, self._move
        return [i for i in range(self._n) if site[i] in sites and move[i] in moves]

    def nbytes(self) -> int:
        """Roughly the memory the records take (for tests and the docs)."""
        arrays = (self._step, self._site, self._move, self._depth, self._wall, self._sim)
        return sum(a.itemsize * len(a) for a in arrays)
