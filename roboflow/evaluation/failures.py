"""Why a run missed: one failure class per run, from its trace.

A run misses when it ends in an error, in Failure, or in success with its
scene's goal unmet. What sent it there is the last Op that did not succeed
(its node, outcome and the world's reason): a Failure node is reached through
it, and a program that goes on after it (Fig. 7(a) moves to the next table
when a cup is not picked up) ends with that cup left behind. Its class is the
world's cause (perception, reach, motion, grasp, effect, navigation). A run
that missed with no Op failing, or that stopped on an error (a step limit, a
world fault), missed by its program's own logic: ``program``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from roboflow.lang import CAUSES

CLASSES = (*CAUSES, "program")
"""Every failure class, in the order reports list them."""


def missed(record: dict[str, Any]) -> bool:
    """Whether the run did not come to a good end: an error, a Failure, or its
    scene's goal unmet."""
    return record["result"] != "success" or record.get("goal") is False


def expected_to_miss(record: dict[str, Any]) -> bool:
    """Whether the run's scenario says it should miss (a box out of reach): its
    miss is where the program is expected to stop, not a failure."""
    expect = record.get("expect") or {}
    return expect.get("goal") is False or expect.get("result") in ("failure", "error")


def classify(record: dict[str, Any]) -> dict[str, Any] | None:
    """The run's failure: ``class``, and the ``node``, ``outcome`` and ``detail``
    that sent it there (None for a run that did not miss)."""
    if not missed(record):
        return None
    if record["result"] == "error":
        return {"class": "program", "node": None, "outcome": None,
                "detail": record.get("error") or "the run stopped with an error"}
    reasons = [r for r in record.get("reasons", []) if r.get("cause") in CAUSES]
    if not reasons:
        what = ("ended in Failure" if record["result"] == "failure"
                else "succeeded with the goal unmet")
        return {"class": "program", "node": None, "outcome": None,
                "detail": f"the run {what}, and no operation failed"}
    last = reasons[-1]
    return {"class": last["cause"], "node": last["node"], "outcome": last["outcome"],
            "detail": last["detail"]}


def count(records: Sequence[dict[str, Any]]) -> dict[str, int]:
    """How many runs missed that were not expected to, by class (every class,
    zero when none)."""
    out = dict.fromkeys(CLASSES, 0)
    for r in records:
        f = r.get("failure")
        if f is not None and not expected_to_miss(r):
            out[f["class"]] += 1
    return out
