"""Worlds: denotations of operations. ``dry`` scripts outcomes; ``sim`` (PyBullet)
performs them on a simulated PR2."""

from .dry import DryWorld, OutcomeScriptError, load_outcome_script

__all__ = ["DryWorld", "OutcomeScriptError", "load_outcome_script"]
