"""Immutable JSON values for operation parameters.

Programs are immutable values, so the parameters of an operation (arbitrary
JSON) are frozen on the way in: lists become tuples and objects become
:class:`Params` mappings. ``thaw`` turns them back into plain JSON for files.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping
from typing import Any

JSONValue = Any
"""A JSON value: None, bool, int, float, str, list/tuple or mapping of JSON values."""

MAX_NESTING = 64
"""The deepest a JSON value may nest (arrays and objects inside one another). Far
beyond what any program needs, and far below where recursive code (pydantic,
``json``, :func:`freeze`) would run out of stack: a deeper value is refused on
the way in, with E000, instead of being written and then failing to load."""


def json_problem(value: JSONValue, where: str = "") -> str | None:
    """Why ``value`` cannot be kept as plain JSON, or None if it can: nested deeper
    than :data:`MAX_NESTING`, a number that is not finite (NaN, Infinity, 1e400),
    or a key that is not a string. The answer names where, as a dotted path.

    Walks iteratively, so any depth is safe to check."""
    todo: list[tuple[JSONValue, int, tuple[str | int, ...]]] = [(value, 0, ())]
    while todo:
        v, depth, path = todo.pop()
        if isinstance(v, float):
            if not math.isfinite(v):
                return f"{_path(where, path)}: {v} is not a finite number; JSON has no NaN " \
                       f"or Infinity, so give a number"
        elif isinstance(v, Mapping | list | tuple):
            if depth >= MAX_NESTING:
                return f"{_path(where, path)}: nested more than {MAX_NESTING} levels deep; " \
                       f"flatten it"
            if isinstance(v, Mapping):
                for k, item in v.items():
                    if not isinstance(k, str):
                        return f"{_path(where, path)}: key {k!r} is not a string"
                    todo.append((item, depth + 1, (*path, k)))
            else:
                todo.extend((item, depth + 1, (*path, i)) for i, item in enumerate(v))
    return None


def _path(where: str, path: tuple[str | int, ...]) -> str:
    if len(path) > 10:
        path = (*path[:7], "...", *path[-2:])
    return ".".join(str(p) for p in (where, *path) if p != "") or "the value"


class VarRef:
    """``$x``: an operation parameter whose value is the variable ``x`` of the running
    frame (spec 7.1). Immutable and hashable, like the frozen JSON around it."""

    __slots__ = ("name",)
    name: str

    def __init__(self, name: str) -> None:
        object.__setattr__(self, "name", name)

    def __setattr__(self, key: str, value: object) -> None:
        raise AttributeError("VarRef is immutable")

    def __eq__(self, other: object) -> bool:
        return isinstance(other, VarRef) and other.name == self.name

    def __hash__(self) -> int:
        return hash(("$", self.name))

    def __repr__(self) -> str:
        return f"${self.name}"


class Params(Mapping[str, JSONValue]):
    """An immutable, hashable mapping from parameter names to frozen JSON values.

    Insertion order is kept (it is how the user wrote them, and the printer
    keeps it), but equality ignores order, like JSON objects.
    """

    __slots__ = ("_items", "_hash")

    def __init__(self, items: Mapping[str, JSONValue] | None = None) -> None:
        self._items: dict[str, JSONValue] = (
            {k: freeze(v) for k, v in items.items()} if items else {}
        )
        self._hash: int | None = None

    def __getitem__(self, key: str) -> JSONValue:
        return self._items[key]

    def __iter__(self) -> Iterator[str]:
        return iter(self._items)

    def __len__(self) -> int:
        return len(self._items)

    def __eq__(self, other: object) -> bool:
        if isinstance(other, Params):
            return self._items == other._items
        if isinstance(other, Mapping):
            return self._items == dict(other)
        return NotImplemented

    def __hash__(self) -> int:
        if self._hash is None:
            self._hash = hash(frozenset(self._items.items()))
        return self._hash

    def __repr__(self) -> str:
        return f"Params({self._items!r})"


def freeze(value: JSONValue) -> JSONValue:
    """Return an immutable copy of a JSON value (lists to tuples, objects to Params)."""
    if isinstance(value, list | tuple):
        return tuple(freeze(v) for v in value)
    if isinstance(value, Params | VarRef):
        return value
    if isinstance(value, Mapping):
        return Params(value)
    return value


def thaw(value: JSONValue) -> JSONValue:
    """Return plain JSON (lists and dicts) for a frozen value."""
    if isinstance(value, tuple | list):
        return [thaw(v) for v in value]
    if isinstance(value, Mapping):
        return {k: thaw(v) for k, v in value.items()}
    return value
