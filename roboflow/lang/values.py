"""Immutable JSON values for operation parameters.

Programs are immutable values, so the parameters of an operation (arbitrary
JSON) are frozen on the way in: lists become tuples and objects become
:class:`Params` mappings. ``thaw`` turns them back into plain JSON for files.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from typing import Any

JSONValue = Any
"""A JSON value: None, bool, int, float, str, list/tuple or mapping of JSON values."""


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
    if isinstance(value, Params):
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
