"""The RoboFlow language: program model, ``.rf`` syntax, file format, validation,
small-step semantics and trace events. It knows no robot, no web and no files
beyond parsing; worlds and operation types are handed in."""

from .events import JsonLinesTrace, Observer, RunResult, StepEvent, TraceRecorder
from .expressions import eval_expr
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
from .model import (
    Binary,
    BoolType,
    Call,
    EnumType,
    Expr,
    Failure,
    Graph,
    IntType,
    Lit,
    Local,
    Node,
    Op,
    Operation,
    Param,
    Program,
    Set,
    Success,
    Test,
    Type,
    Unary,
    Value,
    Var,
    is_ident,
)
from .monitor import PropertyMonitor
from .operations import CALL_OUTCOMES, OperationType, Registry
from .problems import CODES, Problem, ProgramError, has_errors
from .properties import Property, PropertyError, parse_property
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
from .syntax import format_expr, format_node, parse, parse_expr, parse_type, print_program
from .validate import validate
from .validate_state import ConditionError, parse_condition
from .values import Params, VarRef, freeze, thaw
from .verify import Report, Violation, verify
from .world import CAUSES, Configuration, OpSite, Outcome, World, WorldFault

__all__ = [
    "BOTTOM", "CALL_OUTCOMES", "CAUSES", "CODES", "DEFAULT_MAX_DEPTH", "DEFAULT_MAX_STEPS",
    "FORMAT_VERSION", "TOP", "Binary", "BoolType", "Call", "Checked", "ConditionError",
    "Configuration", "Document", "EnumType", "Expr", "Failure", "FileError", "Finder", "Frame",
    "Graph", "IntType", "JsonLinesTrace", "Lit", "Local", "Machine", "Node", "Observer", "Op",
    "OpSite", "Operation", "OperationType", "Outcome", "Param", "Params", "Problem", "Program",
    "PropertyMonitor",
    "ProgramError", "Property", "PropertyError", "Registry", "Report", "RunResult", "Set",
    "State", "StepEvent", "Success", "Test", "Violation",
    "TraceRecorder", "Type", "Unary", "Value", "Var", "VarRef", "World", "WorldFault",
    "check_document", "check_file", "dump_document", "eval_expr", "format_document",
    "format_expr", "format_node", "freeze", "has_errors", "is_ident", "json_schema", "link",
    "load_document", "parse", "parse_condition", "parse_document", "parse_expr",
    "parse_property", "parse_type", "print_program", "read_document", "run", "thaw",
    "validate", "verify",
]
