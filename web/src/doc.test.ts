import { describe, expect, it } from "vitest";
import {
  START, addGraph, addNode, autoLayout, callersOf, deleteGraph, graphNameProblem, renameGraph, bindParam, connect, copy, deleteNodes, emptyProgram, extractProgram,
  graphOf, history, outputs, paste, problemsByNode, push, redo, renameNode, setNodeFields, setVariables,
  fits, targets, typeText, undo, variablesFor,
} from "./doc";
import type { Problem, ProgramFile } from "./types";

const fig8a = (): ProgramFile => {
  let doc = emptyProgram("blocks");
  let look: string, find: string, done: string, fail: string;
  [doc, look] = addNode(doc, "main", { type: "Op", opType: "LookAt", params: { pan: 0, tilt: 0.6 }, outcomes: 1, base: "look" }, { x: 0, y: 0 });
  [doc, find] = addNode(doc, "main", { type: "Op", opType: "Manipulate", params: { action: "block_into_box" }, outcomes: 4, base: "find" }, { x: 200, y: 0 });
  [doc, done] = addNode(doc, "main", { type: "Success" }, { x: 400, y: 0 });
  [doc, fail] = addNode(doc, "main", { type: "Failure" }, { x: 400, y: 100 });
  doc = connect(doc, "main", look, 0, find);
  doc = connect(doc, "main", find, 0, look);
  doc = connect(doc, "main", find, 1, done);
  doc = connect(doc, "main", find, 2, fail);
  doc = connect(doc, "main", find, 3, fail);
  return doc;
};

describe("editing a graph", () => {
  it("builds the paper's Fig. 8(a)", () => {
    const g = graphOf(fig8a(), "main");
    expect(g.entry).toBe("look");
    expect(g.nodes.map((n) => n.id)).toEqual(["look", "find", "done", "fail"]);
    const find = g.nodes[1];
    expect(find.type === "Op" && find.next).toEqual(["look", "done", "fail", "fail"]);
  });

  it("keeps one edge per output: a new one replaces the old", () => {
    const doc = connect(fig8a(), "main", "find", 1, "fail");
    const find = graphOf(doc, "main").nodes[1];
    expect(find.type === "Op" && find.next[1]).toBe("fail");
  });

  it("makes the start's target the entry, first in the list", () => {
    const doc = connect(fig8a(), "main", START, 0, "find");
    const g = graphOf(doc, "main");
    expect(g.entry).toBe("find");
    expect(g.nodes[0].id).toBe("find");
  });

  it("cuts the edges into deleted nodes", () => {
    const doc = deleteNodes(fig8a(), "main", ["fail"]);
    const find = graphOf(doc, "main").nodes[1];
    expect(find.type === "Op" && find.next).toEqual(["look", "done", null, null]);
    expect(doc.layout.main.fail).toBeUndefined();
  });

  it("renames a node and every edge to it", () => {
    const doc = renameNode(fig8a(), "main", "look", "scan");
    const g = graphOf(doc, "main");
    expect(g.entry).toBe("scan");
    expect(g.nodes[1].type === "Op" && g.nodes[1].next[0]).toBe("scan");
    expect(renameNode(doc, "main", "scan", "find")).toBe(doc); // a clash changes nothing
  });
});

describe("copy and paste", () => {
  it("renames clashing ids and keeps only inner edges", () => {
    const doc = fig8a();
    const clip = copy(doc, "main", ["look", "find"]);
    const [out, ids] = paste(doc, "main", clip);
    expect(ids).toEqual(["look2", "find2"]);
    const g = graphOf(out, "main");
    const find2 = g.nodes.find((n) => n.id === "find2");
    expect(find2?.type === "Op" && find2.next).toEqual(["look2", null, null, null]);
    expect(out.layout.main.look2).toEqual({ x: 40, y: 40 });
  });

  it("pastes into another program", () => {
    const clip = copy(fig8a(), "main", ["find", "done"]);
    const [out, ids] = paste(emptyProgram("other"), "main", clip);
    expect(ids).toEqual(["find", "done"]);
    expect(graphOf(out, "main").entry).toBe("find");
  });

  it("makes a new program from a selection", () => {
    const out = extractProgram(fig8a(), "main", ["look", "find", "done"], "sub");
    expect(out.name).toBe("sub");
    expect(graphOf(out, "main").nodes.map((n) => n.id)).toEqual(["look", "find", "done"]);
  });
});

describe("undo and redo", () => {
  it("walk the list of documents", () => {
    const a = emptyProgram("a");
    const [b] = addNode(a, "main", { type: "Success" }, { x: 0, y: 0 });
    let h = push(history(a), b);
    h = undo(h);
    expect(h.present).toBe(a);
    h = redo(h);
    expect(h.present).toBe(b);
    expect(undo(undo(h)).present).toBe(a);
    expect(redo(h)).toBe(h);
  });

  it("forget the future after a new edit", () => {
    const a = emptyProgram("a");
    const [b] = addNode(a, "main", { type: "Success" }, { x: 0, y: 0 });
    const [c] = addNode(a, "main", { type: "Failure" }, { x: 0, y: 0 });
    const h = push(undo(push(history(a), b)), c);
    expect(h.future).toEqual([]);
    expect(h.past).toEqual([a]);
  });
});

describe("problems on boxes", () => {
  it("maps problems to their nodes, graph problems to the graph", () => {
    const problems: Problem[] = [
      { code: "E007", severity: "error", graph: "main", node: "find", message: "x" },
      { code: "E004", severity: "error", graph: "main", node: null, message: "y" },
      { code: "E002", severity: "error", graph: "sub", node: "a", message: "z" },
    ];
    const m = problemsByNode(problems, "main");
    expect(m.get("find")?.map((p) => p.code)).toEqual(["E007"]);
    expect(m.get("")?.map((p) => p.code)).toEqual(["E004"]);
    expect(m.has("a")).toBe(false);
  });
});

describe("auto-layout", () => {
  it("puts nodes in columns by distance from the entry", () => {
    const doc = autoLayout(fig8a(), "main");
    const l = doc.layout.main;
    expect(l.look.x).toBeLessThan(l.find.x);
    expect(l.find.x).toBeLessThan(l.done.x);
    expect(l.done.x).toBe(l.fail.x);
  });
});

describe("program state (language version 2)", () => {
  const counting = (): ProgramFile => {
    let doc = setVariables(emptyProgram("count"), "main", [], [{ name: "n", type: { kind: "int", lo: 0, hi: 3 }, init: 0 }]);
    let set: string, test: string;
    [doc, set] = addNode(doc, "main", { type: "Set" }, { x: 0, y: 0 });
    [doc, test] = addNode(doc, "main", { type: "Test" }, { x: 200, y: 0 });
    doc = setNodeFields(doc, "main", set, { expr: "n + 1" });
    doc = setNodeFields(doc, "main", test, { expr: "n >= 3" });
    doc = connect(doc, "main", set, 0, test);
    doc = connect(doc, "main", test, 1, set);
    return doc;
  };

  it("makes Set and Test boxes with their outputs, on the graph's first variable", () => {
    const g = graphOf(counting(), "main");
    const [set, test] = g.nodes;
    expect(set).toEqual({ id: "set", type: "Set", var: "n", expr: "n + 1", next: "test" });
    expect(test).toEqual({ id: "test", type: "Test", expr: "n >= 3", true: null, false: "set" });
    expect(outputs(test, () => [])).toEqual(["true", "false"]);
    expect(targets(set)).toEqual(["test"]);
  });

  it("renames a box in the wires of Sets and Tests, and pastes them wired", () => {
    let doc = renameNode(counting(), "main", "set", "bump");
    const g = graphOf(doc, "main");
    expect(targets(g.nodes[1])).toEqual([null, "bump"]);
    [doc] = paste(doc, "main", copy(doc, "main", ["bump", "test"]));
    const pasted = graphOf(doc, "main").nodes.slice(2);
    expect(pasted.map((n) => [n.id, targets(n)])).toEqual([["bump2", ["test2"]], ["test2", [null, "bump2"]]]);
  });

  it("binds a parameter to a variable and back", () => {
    let doc = setVariables(emptyProgram("b"), "main", [], [{ name: "where", type: { kind: "enum", symbols: ["a", "b"] }, init: "a" }]);
    let go: string;
    [doc, go] = addNode(doc, "main", { type: "Op", opType: "Navigate", params: { location: "a" }, outcomes: 2 }, { x: 0, y: 0 });
    doc = bindParam(doc, "main", go, "location", "where");
    const op = graphOf(doc, "main").nodes[0];
    expect(op.type === "Op" && op.operation).toEqual({ type: "Navigate", params: {}, bind: { location: "where" } });
    expect(variablesFor(graphOf(doc, "main"), { type: "string" })).toEqual(["where"]);
    expect(variablesFor(graphOf(doc, "main"), { type: "number" })).toEqual([]);
    doc = bindParam(doc, "main", go, "location", null);
    const back = graphOf(doc, "main").nodes[0];
    expect(back.type === "Op" && back.operation).toEqual({ type: "Navigate", params: {} });
    expect(typeText({ kind: "enum", symbols: ["a", "b"] })).toBe('enum("a", "b")');
  });

  it("offers $x only where every value of x's type fits the parameter", () => {
    const tilt = { type: "number", minimum: -0.471, maximum: 1.397 };
    expect(fits({ kind: "int", lo: 0, hi: 1 }, tilt)).toBe(true);
    expect(fits({ kind: "int", lo: 0, hi: 2 }, tilt)).toBe(false); // 2 rad is past the tilt's stop
    expect(fits({ kind: "int", lo: -1, hi: 1 }, tilt)).toBe(false);
    expect(fits({ kind: "bool" }, tilt)).toBe(false);
    const location = { type: "string", pattern: "^[A-Za-z0-9_][A-Za-z0-9_.-]*$", minLength: 1, maxLength: 200 };
    expect(fits({ kind: "enum", symbols: ["table1", "table2"] }, location)).toBe(true);
    expect(fits({ kind: "enum", symbols: ["table1", "the sink"] }, location)).toBe(false); // no spaces
    expect(fits({ kind: "int", lo: 0, hi: 3 }, location)).toBe(false);
    expect(fits({ kind: "bool" }, { type: "boolean" })).toBe(true);
    expect(fits({ kind: "bool" }, undefined)).toBe(false);
  });

  it("gives a Call one argument per parameter of the graph it calls", () => {
    let doc = emptyProgram("c");
    doc = { ...doc, graphs: [...doc.graphs, { id: "g", entry: null, nodes: [], params: [{ name: "k", type: { kind: "int", lo: 1, hi: 5 } }] }] };
    let call: string;
    [doc, call] = addNode(doc, "main", { type: "Call", graph: "g" }, { x: 0, y: 0 });
    const node = graphOf(doc, "main").nodes.find((n) => n.id === call);
    expect(node?.type === "Call" && node.args).toEqual(["1"]);
    doc = setNodeFields(doc, "main", call, { args: [] });
    const none = graphOf(doc, "main").nodes.find((n) => n.id === call);
    expect(none && "args" in none).toBe(false);
  });
});

describe("the graphs of a program", () => {
  const withCallee = (): ProgramFile => {
    let doc = addGraph(emptyProgram("t"), "tidy");
    let call: string;
    [doc] = addNode(doc, "tidy", { type: "Op", opType: "LookAt", params: { pose: "table" }, outcomes: 1, base: "look" }, { x: 5, y: 6 });
    [doc, call] = addNode(doc, "main", { type: "Call", graph: "tidy" }, { x: 0, y: 0 });
    doc = { ...doc, frames: { tidy: [{ title: "look", color: "#000", x: 0, y: 0, width: 10, height: 10 }] } };
    expect(call).toBe("tidy");
    return doc;
  };

  it("adds an empty graph after main, under a name that is free and well formed", () => {
    const doc = addGraph(emptyProgram("t"), "tidy");
    expect(doc.graphs.map((g) => [g.id, g.entry, g.nodes.length])).toEqual([["main", null, 0], ["tidy", null, 0]]);
    expect(graphNameProblem(doc, "tidy")).toMatch(/already/);
    expect(graphNameProblem(doc, "2nd")).toMatch(/letters, digits/);
    expect(graphNameProblem(doc, "tidy", "tidy")).toBeNull(); // its own name
    expect(addGraph(doc, "tidy")).toBe(doc);
  });

  it("renames a graph with its Calls, boxes' places and frames; main keeps its name", () => {
    const doc = renameGraph(withCallee(), "tidy", "clean");
    expect(doc.graphs.map((g) => g.id)).toEqual(["main", "clean"]);
    const call = graphOf(doc, "main").nodes[0];
    expect(call.type === "Call" && call.graph).toBe("clean");
    expect(doc.layout.clean).toEqual({ look: { x: 5, y: 6 } });
    expect(doc.layout.tidy).toBeUndefined();
    expect(doc.frames?.clean?.[0].title).toBe("look");
    expect(callersOf(doc, "clean")).toEqual(["main.tidy"]);
    const same = withCallee();
    expect(renameGraph(same, "main", "start")).toBe(same);
    expect(renameGraph(same, "tidy", "main")).toBe(same); // taken
  });

  it("deletes a graph no Call names, never main", () => {
    const doc = withCallee();
    expect(deleteGraph(doc, "tidy")).toBe(doc); // main.tidy calls it
    const uncalled = { ...doc, graphs: doc.graphs.map((g) => (g.id === "main" ? { ...g, nodes: [], entry: null } : g)) };
    const out = deleteGraph(uncalled, "tidy");
    expect(out.graphs.map((g) => g.id)).toEqual(["main"]);
    expect(out.layout.tidy).toBeUndefined();
    expect(out.frames?.tidy).toBeUndefined();
    expect(deleteGraph(out, "main")).toBe(out);
  });
});
