"""RoboFlow: a flow-based visual programming language for mobile manipulation.

The public API: the language (``roboflow.lang``), the operation types
(``roboflow.procedures``) and the worlds (``roboflow.worlds``).
"""

from roboflow.lang import *  # noqa: F403
from roboflow.lang import __all__ as _lang_all
from roboflow.procedures import LOOK_AT, MANIPULATE, NAVIGATE, REGISTRY
from roboflow.worlds import DryWorld, OutcomeScriptError, load_outcome_script

__version__ = "0.1.0"

__all__ = [
    *_lang_all, "DryWorld", "LOOK_AT", "MANIPULATE", "NAVIGATE", "OutcomeScriptError",
    "REGISTRY", "load_outcome_script",
]
