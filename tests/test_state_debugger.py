"""The debugger with program state (issue 17): every frame's variables in the
state, step/over/out across Set and Test, rewind restoring the variables, a
Test's outcome forced like an Op's, and breakpoints with a condition; through
the session itself and through the server's HTTP API."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient
from test_server import wait_idle
from test_state import TIDY

from conftest import doc, problem, serve, start
from roboflow.debug import Session, SessionError
from roboflow.lang import parse
from roboflow.procedures import REGISTRY
from roboflow.worlds import DryWorld


def session() -> Session:
    return Session(parse(TIDY), REGISTRY, DryWorld)


def frames(state: dict[str, Any]) -> list[tuple[str, dict[str, Any]]]:
    return [(f["graph"], {v["name"]: v["value"] for v in f["variables"]})
            for f in state["stack"]]


def test_the_state_shows_every_frames_variables_with_their_types() -> None:
    s = session()
    s.step()  # into tidy
    st = s.state()
    assert frames(st) == [("tidy", {"where": "table_1", "thrown": 0}), ("main", {})]
    assert st["stack"][0]["variables"][0] == {"name": "where",
                                              "type": 'enum("table_1", "table_2")',
                                              "value": "table_1"}
    assert st["stack"][0]["variables"][1]["type"] == "int[0..10]"


def test_step_over_and_out_across_set_and_test() -> None:
    s = session()
    s.set_breakpoint("tidy", "count")
    st = s.continue_()
    assert (st["node"], st["kind"]) == ("count", "Set")
    st = s.step_over()  # a Set is one step
    assert (st["node"], st["kind"], st["steps"]) == ("full", "Test", 6)
    assert frames(st)[0][1]["thrown"] == 1
    st = s.step_over()  # so is a Test
    assert st["node"] == "look" and st["steps"] == 7
    s.set_breakpoint("tidy", "count", on=False)
    st = s.step_out()
    assert st["graph"] == "main" and st["node"] == "b"


def test_a_conditional_breakpoint_stops_where_its_condition_holds() -> None:
    s = session()
    s.set_breakpoint("tidy", "full", condition="thrown >= 3")
    st = s.continue_()
    assert st["node"] == "full" and frames(st)[0][1]["thrown"] == 3
    assert st["breakpoints"] == [{"graph": "tidy", "node": "full", "condition": "thrown >= 3"}]
    st = s.continue_()  # holds again at 4
    assert frames(st)[0][1]["thrown"] == 4
    s.set_breakpoint("tidy", "full", condition="where == \"table_2\" and thrown == 1")
    st = s.continue_()
    assert frames(st)[0][1] == {"where": "table_2", "thrown": 1}


@pytest.mark.parametrize(("condition", "fragment"), [
    ("thrown >", "expected an expression"),
    ("count > 1", "has no variable 'count'"),
    ("thrown + 1", "true or false"),
    ("where == \"table_3\"", "not a symbol"),
])
def test_a_condition_that_is_not_a_bool_expression_of_the_graph_is_refused(
        condition: str, fragment: str) -> None:
    s = session()
    with pytest.raises(SessionError, match=fragment):
        s.set_breakpoint("tidy", "full", condition=condition)
    assert s.breakpoints == set()


def test_a_tests_outcome_is_forced_like_an_ops_and_rewind_restores_the_variables() -> None:
    s = session()
    s.set_breakpoint("tidy", "full")
    s.continue_()
    s.force("tidy", "full", "true")  # thrown is 1: the Test would say false
    with pytest.raises(SessionError, match="no outcome 'maybe'"):
        s.force("tidy", "full", "maybe")
    with pytest.raises(SessionError, match="Set node"):
        s.force("tidy", "count", "true")
    s.set_breakpoint("tidy", "full", on=False)
    st = s.step()
    assert st["node"] == "done"
    record = s.trace[-1]
    assert record["rule"] == "test" and record["outcome"] == "true" and record["forced"]
    st = s.rewind(6)  # back before the Test: thrown is 1 again; the force, later, is gone
    assert st["node"] == "full" and frames(st)[0][1]["thrown"] == 1
    assert s.step()["node"] == "look"
    st = s.rewind(3)
    assert frames(st)[0][1]["thrown"] == 0


@pytest.fixture
def client(programs: Path) -> Iterator[TestClient]:
    with serve(programs) as c:
        yield c


def test_the_api_carries_variables_conditions_and_forced_tests(client: TestClient) -> None:
    assert client.put("/api/programs/tidy", json=doc(TIDY)).status_code == 201
    bad = start_error(client, [{"graph": "tidy", "node": "full", "condition": "nope > 1"}])
    assert "breakpoints.0.condition" in bad["detail"] and "nope" in bad["detail"]
    sid = start(client, program="tidy",
                breakpoints=[{"graph": "tidy", "node": "full", "condition": "thrown == 2"}])["id"]
    client.post(f"/api/sessions/{sid}/continue")
    st = wait_idle(client, sid)
    assert st["node"] == "full" and frames(st)[0] == ("tidy", {"where": "table_1",
                                                                "thrown": 2})
    r = client.post(f"/api/sessions/{sid}/force",
                    json={"graph": "tidy", "node": "full", "outcome": "true"})
    assert r.json()["state"]["forced"] == [{"graph": "tidy", "node": "full", "outcome": "true"}]
    problem(client.put(f"/api/sessions/{sid}/breakpoints/tidy/full",
                       json={"condition": "thrown +"}), 409)
    r = client.put(f"/api/sessions/{sid}/breakpoints/tidy/full",
                   json={"condition": "where == \"table_2\""})
    assert r.json()["state"]["breakpoints"][0]["condition"] == "where == \"table_2\""
    client.post(f"/api/sessions/{sid}/continue")
    st = wait_idle(client, sid)
    assert frames(st)[0] == ("tidy", {"where": "table_2", "thrown": 1})
    trace = client.get(f"/api/sessions/{sid}/trace").json()["records"]
    forced = [r for r in trace if r.get("forced")]
    assert [(r["node"], r["outcome"]) for r in forced] == [("full", "true")]
    sets = [r for r in trace if r["rule"] == "set"]
    assert [r["value"] for r in sets] == [1, 2, 1]


def start_error(client: TestClient, breakpoints: list[dict[str, Any]]) -> dict[str, Any]:
    r = client.post("/api/sessions", json={"program": "tidy", "world": {"kind": "dry"},
                                           "breakpoints": breakpoints})
    return problem(r, 422)
