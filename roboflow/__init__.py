"""RoboFlow: a flow-based visual programming language for mobile manipulation.

The public API: the language (``roboflow.lang``), the operation types
(``roboflow.procedures``), the worlds (``roboflow.worlds``) and evaluation over
scenarios (``roboflow.evaluation``).
"""

from roboflow.evaluation import Scenario, evaluate, load_scenarios
from roboflow.lang import *  # noqa: F403
from roboflow.lang import __all__ as _lang_all
from roboflow.procedures import LOOK_AT, MANIPULATE, NAVIGATE, REGISTRY
from roboflow.worlds import DryWorld, OutcomeScriptError, load_outcome_script

__version__ = "0.1.0"

__all__ = [
    *_lang_all, "DryWorld", "LOOK_AT", "MANIPULATE", "NAVIGATE", "OutcomeScriptError",
    "REGISTRY", "Scenario", "evaluate", "load_outcome_script", "load_scenarios",
]
