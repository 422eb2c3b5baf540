"""Reading and writing program files: ``.rf`` text or ``.json`` documents.

This is parsing with a file name attached; which directory programs live in
and how they are stored safely is the caller's business (the CLI, the server's
store).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field, replace
from pathlib import Path

from .fileformat import Document, dump_document, load_document
from .linking import Finder, link
from .model import Program
from .operations import Registry
from .problems import Problem, ProgramError
from .properties import read_properties
from .syntax import parse, print_program
from .validate import validate
from .values import MAX_NESTING

SUFFIXES = (".json", ".rf")


class FileError(Exception):
    """A file cannot be read or written at all (missing, unreadable, wrong suffix)."""


def _no_constant(name: str) -> object:
    raise ValueError(f"{name} is not allowed in JSON")


def read_text_file(path: Path) -> str:
    """The UTF-8 text of ``path``, which must be a regular file: a FIFO or a device
    would block or never end, so it is refused (OSError) before it is opened."""
    path = Path(path)
    if path.exists() and not path.is_file():
        raise OSError("not a regular file (a folder, a FIFO or a device)")
    return path.read_text(encoding="utf-8")


def parse_document(text: str, suffix: str, name: str = "") -> Document:
    """Parse file contents by suffix; raises :class:`ProgramError` (E000)."""
    if suffix == ".rf":
        return Document(parse(text), name=name)
    try:
        data = json.loads(text, parse_constant=_no_constant)
    except RecursionError:
        raise ProgramError([Problem("E000", f"the JSON is nested more than {MAX_NESTING} "
                                            f"levels deep; flatten it")]) from None
    except ValueError as exc:
        line = getattr(exc, "lineno", None)
        col = getattr(exc, "colno", None)
        where = f"line {line}, column {col}: " if line is not None else ""
        msg = getattr(exc, "msg", str(exc))
        raise ProgramError([Problem(
            "E000", f"{where}not valid JSON ({msg})", line=line, column=col
        )]) from None
    doc = load_document(data)
    return doc if doc.name else replace(doc, name=name)


def read_document(path: Path) -> Document:
    """Read a ``.rf`` or ``.json`` program file. Raises :class:`FileError` when it
    cannot be read and :class:`ProgramError` (E000) when it is malformed."""
    if path.suffix not in SUFFIXES:
        raise FileError(f"{path}: a program file must end in .rf or .json")
    try:
        text = read_text_file(path)
    except FileNotFoundError:
        raise FileError(f"{path}: no such file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise FileError(f"{path}: cannot be read ({exc})") from None
    try:
        return parse_document(text, path.suffix, name=path.stem)
    except ProgramError as exc:
        raise ProgramError([replace(p, file=str(path)) for p in exc.problems]) from None


def format_document(doc: Document, suffix: str) -> str:
    """The text of a document in the format of ``suffix``."""
    if suffix == ".rf":
        return print_program(doc.program)
    return json.dumps(dump_document(doc), indent=2, ensure_ascii=False) + "\n"


def directory_finder(directory: Path) -> Finder:
    """A :data:`~roboflow.lang.linking.Finder` over the program files of a directory."""

    def find(name: str) -> Document | None:
        for suffix in SUFFIXES:
            path = directory / f"{name}{suffix}"
            if path.is_file():
                try:
                    return read_document(path)
                except FileError as exc:
                    raise ProgramError([Problem("E000", str(exc))]) from None
        return None

    return find


@dataclass(frozen=True)
class Checked:
    """A program file read, linked with the programs it calls, and validated."""

    document: Document
    program: Program
    problems: list[Problem] = field(default_factory=list)

    @property
    def valid(self) -> bool:
        return not any(p.is_error for p in self.problems)


def check_document(doc: Document, find: Finder, registry: Registry) -> Checked:
    """Link a document with the programs it calls (found by ``find``) and validate
    the whole: the one way every caller (CLI, store, sessions) checks a program."""
    program, problems = link(doc, find)
    _, unread = read_properties(doc.metadata, list(registry))
    return Checked(doc, program, problems + validate(program, registry)
                   + [Problem("W106", message) for message in unread])


def check_file(path: Path, registry: Registry) -> Checked:
    """Read, link and validate a program file. Malformed files come back with their
    E000 problems and an empty program; only :class:`FileError` is raised."""
    try:
        doc = read_document(path)
    except ProgramError as exc:
        return Checked(Document(Program(), name=path.stem), Program(), exc.problems)
    return check_document(doc, directory_finder(path.parent), registry)
