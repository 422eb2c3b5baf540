"""Reading the JSON files users write (scenes, scenarios, outcome scripts, library
entries), with errors that say which file and what to fix."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from pydantic import ValidationError


class JsonFileError(ValueError):
    """A file that cannot be read as JSON; the message names the file and why."""


def read_json(path: Path) -> Any:
    """The JSON value in ``path``."""
    try:
        return json.loads(Path(path).read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise JsonFileError(f"{path}: no such file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise JsonFileError(f"{path}: cannot be read ({exc})") from None
    except json.JSONDecodeError as exc:
        raise JsonFileError(f"{path}: not valid JSON (line {exc.lineno}, column "
                            f"{exc.colno}: {exc.msg})") from None


def first_error(exc: ValidationError) -> str:
    """The first problem pydantic found, as ``where.in.the.data: what is wrong``."""
    err = exc.errors()[0]
    return f"{'.'.join(str(x) for x in err['loc'])}: {err['msg']}"
