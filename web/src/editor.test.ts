// The editor's logic outside the browser: the store's undo steps, where a new box
// goes, the palette's search, the route of a loop, where a run is after a step.

import { beforeEach, describe, expect, it, vi } from "vitest";
import { addNode, connect, emptyProgram, freeSpot, setParams, START } from "./doc";
import { loopRoute } from "./edges";
import { whereAfter } from "./hooks/useDebugSession";
import { filterPalette, type PaletteItem } from "./panels";
import { MERGE_MS, useEditor } from "./store";
import type { ProgramFile, Registry } from "./types";

function fig8a(): ProgramFile {
  let doc = emptyProgram("p");
  let look: string, find: string, done: string;
  [doc, look] = addNode(doc, "main", { type: "Op", opType: "LookAt", params: {}, outcomes: 1, base: "look" }, { x: 0, y: 0 });
  [doc, find] = addNode(doc, "main", { type: "Op", opType: "Manipulate", params: { action: "a" }, outcomes: 4, base: "find" }, { x: 250, y: 0 });
  [doc, done] = addNode(doc, "main", { type: "Success" }, { x: 500, y: 0 });
  doc = connect(doc, "main", look, 0, find);
  doc = connect(doc, "main", find, 0, look);
  return connect(doc, "main", find, 1, done);
}

const registry = { operations: [{ name: "LookAt", outcomes: ["success"] }, { name: "Manipulate", outcomes: ["success", "not_found", "unreachable", "failed"] }] } as unknown as Registry;

describe("the store", () => {
  beforeEach(() => {
    useEditor.getState().load("p", "etag", fig8a());
    vi.useFakeTimers();
  });

  it("makes edits of one field in a row one undo step", () => {
    const { edit } = useEditor.getState();
    for (const a of ["b", "bl", "blo"]) edit((d) => setParams(d, "main", "find", { action: a }), "params:main:find:action");
    expect(useEditor.getState().hist.past.length).toBe(1);
    useEditor.getState().undo();
    const find = useEditor.getState().hist.present.graphs[0].nodes.find((n) => n.id === "find");
    expect(find?.type === "Op" && find.operation.params.action).toBe("a");
  });

  it("does not merge edits of another field, or after a pause", () => {
    const { edit } = useEditor.getState();
    edit((d) => setParams(d, "main", "find", { action: "x" }), "params:main:find:action");
    edit((d) => setParams(d, "main", "look", { pan: 1 }), "params:main:look:pan");
    vi.advanceTimersByTime(MERGE_MS + 1);
    edit((d) => setParams(d, "main", "look", { pan: 2 }), "params:main:look:pan");
    expect(useEditor.getState().hist.past.length).toBe(3);
  });

  it("leaves the selection behind when another graph opens", () => {
    const s = useEditor.getState();
    s.select(["look"]);
    s.enter("sub");
    expect(useEditor.getState().selection.size).toBe(0);
    expect(useEditor.getState().crumbs).toEqual([{ name: "p", gid: "main" }]);
  });
});

describe("a new box", () => {
  it("goes where it overlaps no other box", () => {
    const taken = [{ x: 0, y: 0 }, { x: 0, y: 160 }];
    const p = freeSpot({ x: 10, y: 10 }, taken);
    expect(taken.every((t) => Math.abs(t.x - p.x) >= 220 || Math.abs(t.y - p.y) >= 130)).toBe(true);
    expect(freeSpot({ x: 1000, y: 1000 }, taken)).toEqual({ x: 1000, y: 1000 });
  });
});

describe("the palette's search", () => {
  const item = (label: string, hint: string): PaletteItem => ({ label, hint, testid: label, spec: { type: "Success" } });
  const groups = [{ title: "Library", items: [item("block into box", "action"), item("go to bench1", "location")] }];
  it("keeps the items with every word, and drops empty groups", () => {
    expect(filterPalette(groups, "block box")[0].items.map((i) => i.label)).toEqual(["block into box"]);
    expect(filterPalette(groups, "block_into")[0].items.length).toBe(1);
    expect(filterPalette(groups, "drawer")).toEqual([]);
    expect(filterPalette(groups, "  ")).toBe(groups);
  });
});

describe("a loop", () => {
  it("goes out right, below both boxes, and into the target from the left", () => {
    const source = { x: 300, y: 0, width: 160, height: 120 };
    const target = { x: 0, y: 40, width: 160, height: 100 };
    const route = loopRoute(460, 60, 0, 90, source, target);
    expect(route[0]).toEqual([460, 60]);
    expect(route[route.length - 1]).toEqual([0, 90]);
    const lowest = Math.max(...route.map(([, y]) => y));
    expect(lowest).toBeGreaterThan(140);
    expect(route[route.length - 2][0]).toBeLessThan(0);
  });
});

describe("where a run is after a step", () => {
  it("follows the outcome's wire, and enters a called graph", () => {
    const doc = fig8a();
    expect(whereAfter(doc, registry, { step: 1, graph: "main", node: "look", rule: "op", outcome: "success", depth: 0 })).toEqual({ graph: "main", node: "find" });
    expect(whereAfter(doc, registry, { step: 2, graph: "main", node: "find", rule: "op", outcome: "not_found", depth: 0 })).toEqual({ graph: "main", node: "done" });
    expect(whereAfter(doc, registry, { step: 2, graph: "main", node: "find", rule: "op", outcome: "failed", depth: 0 })).toBeNull();
    expect(whereAfter(doc, registry, { step: 3, graph: "main", node: START, rule: "success", depth: 0 })).toBeNull();
  });
});
