"""The RoboFlow language: program model, ``.rf`` syntax, file format, validation,
small-step semantics and trace events. It knows no robot, no web and no files
beyond parsing; worlds and operation types are handed in."""

from .events import JsonLinesTrace, Observer, RunResult, StepEvent, TraceRecorder
from .fileformat import FORMAT_VERSION, Document, dump_document, json_schema, load_document
from .files import (
    Checked,
    FileError,
    check_document,
    check_file,
    format_document,
    parse_document,
    read_document,
)
from .linking import Finder, link
from .model import Call, Failure, Graph, Node, Op, Operation, Program, Success, is_ident
from .operations import CALL_OUTCOMES, OperationType, Registry
from .problems import CODES, Problem, ProgramError, has_errors
from .semantics import (
    BOTTOM,
    DEFAULT_MAX_DEPTH,
    DEFAULT_MAX_STEPS,
    TOP,
    Frame,
    Machine,
    State,
    run,
)
from .syntax import format_node, parse, print_program
from .validate import validate
from .values import Params, freeze, thaw
from .world import CAUSES, Configuration, OpSite, Outcome, World, WorldFault

__all__ = [
    "BOTTOM", "CALL_OUTCOMES", "CAUSES", "CODES", "DEFAULT_MAX_DEPTH", "DEFAULT_MAX_STEPS",
    "FORMAT_VERSION", "TOP", "Call", "Checked", "Configuration", "Document", "Failure",
    "FileError", "Finder", "Frame", "Graph", "JsonLinesTrace", "Machine", "Node", "Observer",
    "Op", "OpSite", "Operation", "Outcome", "OperationType", "Params", "Problem", "Program",
    "ProgramError", "Registry", "RunResult", "State", "StepEvent", "Success", "TraceRecorder",
    "World", "WorldFault", "check_document", "check_file", "dump_document", "format_document",
    "format_node", "freeze", "has_errors", "is_ident", "json_schema", "link", "load_document",
    "parse", "parse_document", "print_program", "read_document", "run", "thaw", "validate",
]
