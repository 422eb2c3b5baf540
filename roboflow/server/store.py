"""The program store: saved programs with their full history.

``DIR/NAME.json`` is the current version of program NAME; every save first
keeps the version it replaces under ``DIR/.history/NAME/N.json`` (N counting
up), so no edit is ever lost and any version can be read or restored. Writes
are atomic, a per-program lock orders concurrent saves, and each version has an
ETag (a hash of its bytes) for optimistic concurrency (``If-Match``).

Names follow the one rule of :mod:`roboflow.names` (a Call names a program by
its name), which also means no name can reach outside the directory. A save
that changes nothing makes no new version. When the store opens it finishes
what a killed process left half done: temporary files are removed, and a kept
copy of the current version that was never replaced (killed between keeping
the old version and writing the new) is dropped, so no two adjacent versions
are ever the same.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import threading
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from roboflow.atomic import atomic_write_text
from roboflow.lang import Document, parse_document
from roboflow.names import InvalidName, is_name
from roboflow.names import check_name as _check_name


class StoreError(Exception):
    """A store request that cannot be done: ``status`` is the HTTP status to answer."""

    def __init__(self, status: int, message: str) -> None:
        super().__init__(message)
        self.status = status


def check_name(name: str) -> str:
    try:
        return _check_name(name, "program name")
    except InvalidName as exc:
        raise StoreError(422, str(exc)) from None


def etag_of(text: str) -> str:
    return '"' + hashlib.sha256(text.encode("utf-8")).hexdigest()[:32] + '"'


@dataclass(frozen=True)
class Saved:
    name: str
    text: str
    etag: str
    version: int

    @property
    def data(self) -> dict[str, Any]:
        return dict(json.loads(self.text))


class ProgramStore:
    """Programs in a directory (see the module docstring)."""

    def __init__(self, directory: Path) -> None:
        self.dir = Path(directory)
        self.dir.mkdir(parents=True, exist_ok=True)
        self._locks: defaultdict[str, threading.Lock] = defaultdict(threading.Lock)
        self._guard = threading.Lock()
        self._repair()

    def _repair(self) -> None:
        """Undo what a killed process left half done (see the module docstring).

        Temporary files (``.NAME.json.*.tmp``) go: the file they were to replace is
        still whole. A newest kept version equal to the current one goes too: the
        save (or delete) that kept it never happened, and the text is still current."""
        history = self.dir / ".history"
        kept = sorted(p for p in history.iterdir() if p.is_dir()) if history.is_dir() else []
        for folder in (self.dir, *kept):
            for tmp in folder.glob(".*.tmp"):
                with contextlib.suppress(OSError):
                    tmp.unlink()
        for folder in kept:
            if not is_name(folder.name):
                continue
            versions = self._versions(folder.name)
            current = self._path(folder.name)
            if not versions or not current.is_file():
                continue
            newest = folder / f"{versions[-1]}.json"
            with contextlib.suppress(OSError):
                if newest.read_bytes() == current.read_bytes():
                    newest.unlink()

    def _lock(self, name: str) -> threading.Lock:
        with self._guard:
            return self._locks[name]

    def _path(self, name: str) -> Path:
        return self.dir / f"{check_name(name)}.json"

    def _history(self, name: str) -> Path:
        return self.dir / ".history" / check_name(name)

    def _versions(self, name: str) -> list[int]:
        h = self._history(name)
        if not h.is_dir():
            return []
        return sorted(int(p.stem) for p in h.glob("*.json") if p.stem.isdigit())

    # -- reading ---------------------------------------------------------------------

    def names(self) -> list[str]:
        return sorted(p.stem for p in self.dir.glob("*.json") if is_name(p.stem))

    def get(self, name: str) -> Saved:
        with self._lock(name):  # the text and the version number of one moment
            saved = self._current_unlocked(name)
            if saved is None:
                deleted = bool(self._versions(name))
                raise StoreError(404, f"there is no program '{name}'" + (
                    ": it was deleted, and its versions can still be read and restored "
                    f"(GET /api/history/{name})" if deleted else ""))
        return saved

    def document(self, name: str) -> Document:
        """The program as a document (raises ProgramError if the file is malformed)."""
        return parse_document(self.get(name).text, ".json", name=name)

    def find(self, name: str) -> Document | None:
        """A linking finder: the saved program of that name, or None (raises
        ProgramError when it exists but is malformed)."""
        if not is_name(name):
            return None
        with self._lock(name):
            saved = self._current_unlocked(name)
        return None if saved is None else parse_document(saved.text, ".json", name=name)

    def history(self, name: str) -> list[dict[str, Any]]:
        """Every version, oldest first; a deleted program keeps its history (with no
        current version), so it can still be restored."""
        with self._lock(name):
            current = self._current_unlocked(name)
            versions = self._versions(name)
            if current is None and not versions:
                raise StoreError(404, f"there is no program '{name}', and none of that "
                                      f"name was ever deleted")
            out = []
            for v in versions:
                text = (self._history(name) / f"{v}.json").read_text(encoding="utf-8")
                out.append({"version": v, "etag": etag_of(text), "current": False})
        if current is not None:
            out.append({"version": current.version, "etag": current.etag, "current": True})
        return out

    def _current_unlocked(self, name: str) -> Saved | None:
        path = self._path(name)
        try:
            text = path.read_text(encoding="utf-8")
        except FileNotFoundError:
            return None
        versions = self._versions(name)
        return Saved(name, text, etag_of(text), (versions[-1] + 1) if versions else 1)

    def version(self, name: str, version: int) -> Saved:
        with self._lock(name):
            current = self._current_unlocked(name)
        if current is not None and version == current.version:
            return current
        path = self._history(name) / f"{version}.json"
        if not path.is_file():
            raise StoreError(404, f"program '{name}' has no version {version}: see its history")
        text = path.read_text(encoding="utf-8")
        return Saved(name, text, etag_of(text), version)

    # -- writing ---------------------------------------------------------------------

    def put(self, name: str, data: dict[str, Any], if_match: str | None = None,
            *, create_only: bool = False) -> Saved:
        """Save ``data`` (a program document, valid or not) as the new current version.

        With ``if_match``, the save happens only if the current version's ETag is
        that one (412 otherwise, and nothing changes)."""
        path = self._path(name)
        data = {**data, "name": name}
        text = json.dumps(data, indent=2, ensure_ascii=False, allow_nan=False) + "\n"
        with self._lock(name):
            exists = path.is_file()
            old = path.read_text(encoding="utf-8") if exists else None
            if create_only and exists:
                raise StoreError(409, f"a program '{name}' exists already: choose another name")
            if if_match is not None:
                current = etag_of(old) if old is not None else None
                if if_match != "*" and current != if_match:
                    raise StoreError(412, f"program '{name}' was changed by someone else "
                                          f"since you loaded it (it is now {current}): reload "
                                          f"it, or save under another name")
            versions = self._versions(name)
            if old == text:  # nothing changes: no new version
                return Saved(name, text, etag_of(text), (versions[-1] + 1) if versions else 1)
            if old is not None:
                self._keep(name, versions, old)
            atomic_write_text(path, text)
        return Saved(name, text, etag_of(text), (versions[-1] + 1) if versions else 1)

    def _keep(self, name: str, versions: list[int], text: str) -> None:
        """Add ``text`` to the history as its newest version, unless it is that already
        (a save killed after keeping the old version, before writing the new)."""
        history = self._history(name)
        if versions and (history / f"{versions[-1]}.json").read_text(encoding="utf-8") == text:
            return
        history.mkdir(parents=True, exist_ok=True)
        n = (versions[-1] + 1) if versions else 1
        atomic_write_text(history / f"{n}.json", text)
        versions.append(n)

    def delete(self, name: str, if_match: str | None = None) -> None:
        """Remove the program; its last version is kept in its history."""
        path = self._path(name)
        with self._lock(name):
            if not path.is_file():
                raise StoreError(404, f"there is no program '{name}'")
            text = path.read_text(encoding="utf-8")
            if if_match is not None and if_match not in ("*", etag_of(text)):
                raise StoreError(412, f"program '{name}' was changed since you loaded it: "
                                      f"reload before deleting")
            self._keep(name, self._versions(name), text)
            path.unlink()

    def restore(self, name: str, version: int, if_match: str | None = None) -> Saved:
        """Make an earlier version current again (as a new version: nothing is lost)."""
        old = self.version(name, version)
        return self.put(name, old.data, if_match)

