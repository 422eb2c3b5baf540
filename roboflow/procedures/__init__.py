"""Procedures: the operation types (outcomes, parameter schemas) that programs use."""

from .operations import LOOK_AT, MANIPULATE, NAVIGATE, REGISTRY

__all__ = ["LOOK_AT", "MANIPULATE", "NAVIGATE", "REGISTRY"]
