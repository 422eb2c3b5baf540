"""The program store: saved programs with their full history.

``DIR/NAME.json`` is the current version of program NAME; every save first
keeps the version it replaces under ``DIR/.history/NAME/N.json`` (N counting
up), so no edit is ever lost and any version can be read or restored. Writes
are atomic, a per-program lock orders concurrent saves, and each version has an
ETag (a hash of its bytes) for optimistic concurrency (``If-Match``).

Names are identifiers (a Call names a program by its name), which also means
no name can reach outside the directory.
"""

from __future__ import annotations

import hashlib
import json
import re
import threading
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from roboflow.atomic import atomic_write_text
from roboflow.lang import Document, parse_document

NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]{0,63}\Z")


class StoreError(Exception):
    """A store request that cannot be done: ``status`` is the HTTP status to answer."""

    def __init__(self, status: int, message: str) -> None:
        super().__init__(message)
        self.status = status


def check_name(name: str) -> str:
    if not NAME.match(name):
        raise StoreError(400, f"'{name[:80]}' is not a program name: use 1 to 64 letters, "
                              f"digits and _, not starting with a digit")
    return name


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
        return sorted(p.stem for p in self.dir.glob("*.json") if NAME.match(p.stem))

    def get(self, name: str) -> Saved:
        path = self._path(name)
        try:
            text = path.read_text(encoding="utf-8")
        except FileNotFoundError:
            raise StoreError(404, f"there is no program '{name}'") from None
        versions = self._versions(name)
        return Saved(name, text, etag_of(text), (versions[-1] + 1) if versions else 1)

    def document(self, name: str) -> Document:
        """The program as a document (raises ProgramError if the file is malformed)."""
        return parse_document(self.get(name).text, ".json", name=name)

    def find(self, name: str) -> Document | None:
        """A linking finder: the saved program of that name, or None."""
        if not NAME.match(name) or not self._path(name).is_file():
            return None
        return self.document(name)

    def history(self, name: str) -> list[dict[str, Any]]:
        current = self.get(name)
        out = []
        for v in self._versions(name):
            text = (self._history(name) / f"{v}.json").read_text(encoding="utf-8")
            out.append({"version": v, "etag": etag_of(text), "current": False})
        out.append({"version": current.version, "etag": current.etag, "current": True})
        return out

    def version(self, name: str, version: int) -> Saved:
        current = self.get(name)
        if version == current.version:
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
        text = json.dumps(data, indent=2, ensure_ascii=False) + "\n"
        with self._lock(name):
            exists = path.is_file()
            if create_only and exists:
                raise StoreError(409, f"a program '{name}' exists already: choose another name")
            if if_match is not None:
                current = etag_of(path.read_text(encoding="utf-8")) if exists else None
                if if_match != "*" and current != if_match:
                    raise StoreError(412, f"program '{name}' was changed by someone else "
                                          f"since you loaded it (it is now {current}): reload "
                                          f"it, or save under another name")
            versions = self._versions(name)
            if exists:
                history = self._history(name)
                history.mkdir(parents=True, exist_ok=True)
                n = (versions[-1] + 1) if versions else 1
                atomic_write_text(history / f"{n}.json", path.read_text(encoding="utf-8"))
                versions.append(n)
            atomic_write_text(path, text)
        return Saved(name, text, etag_of(text), (versions[-1] + 1) if versions else 1)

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
            versions = self._versions(name)
            history = self._history(name)
            history.mkdir(parents=True, exist_ok=True)
            atomic_write_text(history / f"{(versions[-1] + 1) if versions else 1}.json", text)
            path.unlink()

    def restore(self, name: str, version: int, if_match: str | None = None) -> Saved:
        """Make an earlier version current again (as a new version: nothing is lost)."""
        old = self.version(name, version)
        return self.put(name, old.data, if_match)

