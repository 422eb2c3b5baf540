"""Reading the JSON files users write (scenes, scenarios, outcome scripts, library
entries), with errors that say which file and what to fix."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from roboflow.lang.files import read_text_file
from roboflow.lang.values import MAX_NESTING, json_problem


class JsonFileError(ValueError):
    """A file that cannot be read as JSON; the message names the file and why."""


def _no_constant(name: str) -> Any:
    raise ValueError(f"{name} is not JSON: give a number")


def read_json(path: Path) -> Any:
    """The JSON value in ``path``: plain JSON only (no NaN or Infinity, numbers that
    fit a float, nested at most MAX_NESTING deep)."""
    try:
        value = json.loads(read_text_file(path), parse_constant=_no_constant)
    except FileNotFoundError:
        raise JsonFileError(f"{path}: no such file") from None
    except json.JSONDecodeError as exc:
        raise JsonFileError(f"{path}: not valid JSON (line {exc.lineno}, column "
                            f"{exc.colno}: {exc.msg})") from None
    except RecursionError:
        raise JsonFileError(f"{path}: nested more than {MAX_NESTING} levels deep") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise JsonFileError(f"{path}: cannot be read ({exc})") from None
    except ValueError as exc:
        raise JsonFileError(f"{path}: {exc}") from None
    unfit = json_problem(value)
    if unfit is not None:
        raise JsonFileError(f"{path}: {unfit}")
    return value


def first_error(exc: ValidationError) -> str:
    """The first problem pydantic found, as ``where.in.the.data: what is wrong``."""
    err = exc.errors()[0]
    return f"{'.'.join(str(x) for x in err['loc'])}: {err['msg']}"
