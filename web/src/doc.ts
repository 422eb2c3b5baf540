// Editing a program document: pure functions from one document to the next, so
// undo/redo is a list of documents and every operation is easy to test.

import type { FrameBox, GraphFile, JsonSchema, LocalFile, NodeFile, OpNode, ParamFile, Pos, Problem, ProgramFile, Registry, VarType } from "./types";

export const START = "__start";

export function emptyProgram(name: string): ProgramFile {
  return { format_version: 1, name, graphs: [{ id: "main", entry: null, nodes: [] }], layout: {}, metadata: {} };
}

// -- graphs ---------------------------------------------------------------------------

/** A name of a box or a graph, as the file format takes it (its `Ident`). */
const NAME = /^[A-Za-z_][A-Za-z0-9_]{0,199}$/;
const NAME_RULE = "a name is letters, digits and _, and does not start with a digit";

/** Why a graph of the program cannot be named `to` (null: it can). */
export function graphNameProblem(doc: ProgramFile, to: string, from?: string): string | null {
  if (!NAME.test(to)) return NAME_RULE;
  if (to !== from && doc.graphs.some((g) => g.id === to)) return `this program has a graph named ${to} already`;
  return null;
}

/** The program with a new, empty graph `id` after the others (the first one stays main). */
export function addGraph(doc: ProgramFile, id: string): ProgramFile {
  if (graphNameProblem(doc, id)) return doc;
  return { ...doc, graphs: [...doc.graphs, { id, entry: null, nodes: [] }] };
}

/** Where the graph `id` is called from ("graph.node"), in this program. */
export function callersOf(doc: ProgramFile, id: string): string[] {
  return doc.graphs.flatMap((g) => g.nodes.filter((n) => n.type === "Call" && n.graph === id).map((n) => `${g.id}.${n.id}`));
}

/** The program with graph `from` named `to`: its Calls, boxes' places and frames go
 *  with it. The main graph keeps its name (a program starts there). */
export function renameGraph(doc: ProgramFile, from: string, to: string): ProgramFile {
  if (from === to || from === doc.graphs[0]?.id || graphNameProblem(doc, to, from)) return doc;
  const rekey = <T,>(m: Record<string, T> | undefined): Record<string, T> | undefined =>
    m && Object.fromEntries(Object.entries(m).map(([k, v]) => [k === from ? to : k, v]));
  const graphs = doc.graphs.map((g) => ({
    ...(g.id === from ? { ...g, id: to } : g),
    nodes: g.nodes.map((n) => (n.type === "Call" && n.graph === from ? { ...n, graph: to } : n)),
  }));
  const out: ProgramFile = { ...doc, graphs, layout: rekey(doc.layout) ?? {} };
  if (doc.frames) out.frames = rekey(doc.frames);
  return out;
}

/** The program without graph `id` (not main, and not while a Call names it). */
export function deleteGraph(doc: ProgramFile, id: string): ProgramFile {
  if (id === doc.graphs[0]?.id || callersOf(doc, id).length) return doc;
  const without = <T,>(m: Record<string, T>) => Object.fromEntries(Object.entries(m).filter(([k]) => k !== id));
  const out: ProgramFile = { ...doc, graphs: doc.graphs.filter((g) => g.id !== id), layout: without(doc.layout) };
  if (doc.frames) out.frames = without(doc.frames);
  return out;
}

export function graphOf(doc: ProgramFile, gid: string): GraphFile {
  const g = doc.graphs.find((x) => x.id === gid);
  if (!g) throw new Error(`no graph ${gid}`);
  return g;
}

function withGraph(doc: ProgramFile, gid: string, f: (g: GraphFile) => GraphFile): ProgramFile {
  return { ...doc, graphs: doc.graphs.map((g) => (g.id === gid ? f(g) : g)) };
}

/** The outcomes of each operation type, as the registry names them ([] for a type
 *  it does not have): what `outputs` takes. */
export function outcomesIn(registry: Registry | null): (type: string) => string[] {
  return (type) => registry?.operations.find((o) => o.name === type)?.outcomes ?? [];
}

/** The outputs of a node: outcome names for an Op, success/failure for a Call,
 *  next for a Set, true/false for a Test. */
export function outputs(node: NodeFile, outcomesOf: (type: string) => string[]): string[] {
  switch (node.type) {
    case "Op": return outcomesOf(node.operation.type);
    case "Call": return ["success", "failure"];
    case "Set": return ["next"];
    case "Test": return ["true", "false"];
    default: return [];
  }
}

export function targets(node: NodeFile): (string | null)[] {
  switch (node.type) {
    case "Op": return node.next;
    case "Call": return [node.success, node.failure];
    case "Set": return [node.next];
    case "Test": return [node.true, node.false];
    default: return [];
  }
}

/** The node with each of its targets mapped by `f` (renames, pastes). */
function mapTargets(node: NodeFile, f: (t: string | null) => string | null): NodeFile {
  switch (node.type) {
    case "Op": return { ...node, next: node.next.map(f) };
    case "Call": return { ...node, success: f(node.success), failure: f(node.failure) };
    case "Set": return { ...node, next: f(node.next) };
    case "Test": return { ...node, true: f(node.true), false: f(node.false) };
    default: return node;
  }
}

function setTarget(node: NodeFile, index: number, target: string | null): NodeFile {
  switch (node.type) {
    case "Op": {
      const next = [...node.next];
      while (next.length <= index) next.push(null);
      next[index] = target;
      return { ...node, next };
    }
    case "Call": return index === 0 ? { ...node, success: target } : { ...node, failure: target };
    case "Set": return { ...node, next: target };
    case "Test": return index === 0 ? { ...node, true: target } : { ...node, false: target };
    default: return node;
  }
}

/** A node id not yet used in the graph, from a base such as "look". */
export function uniqueId(g: GraphFile, base: string): string {
  const clean = base.replace(/[^A-Za-z0-9_]/g, "_").replace(/^([0-9])/, "_$1") || "node";
  const used = new Set(g.nodes.map((n) => n.id));
  if (!used.has(clean)) return clean;
  for (let i = 2; ; i++) if (!used.has(`${clean}${i}`)) return `${clean}${i}`;
}

export type NewNode =
  | { type: "Op"; opType: string; params: Record<string, unknown>; outcomes: number; base?: string }
  | { type: "Call"; graph: string }
  | { type: "Set" | "Test" }
  | { type: "Success" | "Failure" };

export function addNode(doc: ProgramFile, gid: string, spec: NewNode, pos: Pos): [ProgramFile, string] {
  const g = graphOf(doc, gid);
  let node: NodeFile;
  if (spec.type === "Op") {
    const id = uniqueId(g, spec.base ?? spec.opType.toLowerCase());
    node = { id, type: "Op", operation: { type: spec.opType, params: spec.params }, next: Array(spec.outcomes).fill(null) };
  } else if (spec.type === "Call") {
    const callee = doc.graphs.find((x) => x.id === spec.graph);
    const args = (callee?.params ?? []).map((p) => defaultText(p.type));
    node = { id: uniqueId(g, spec.graph), type: "Call", graph: spec.graph, ...(args.length ? { args } : {}), success: null, failure: null };
  } else if (spec.type === "Set") {
    const v = variablesOf(g)[0];
    node = { id: uniqueId(g, "set"), type: "Set", var: v?.name ?? "", expr: v ? defaultText(v.type) : "", next: null };
  } else if (spec.type === "Test") {
    const v = variablesOf(g)[0];
    node = { id: uniqueId(g, "test"), type: "Test", expr: v ? `${v.name} == ${defaultText(v.type)}` : "true", true: null, false: null };
  } else {
    node = { id: uniqueId(g, spec.type === "Success" ? "done" : "fail"), type: spec.type };
  }
  let out = withGraph(doc, gid, (x) => ({ ...x, nodes: [...x.nodes, node], entry: x.entry ?? (node.type === "Success" || node.type === "Failure" ? null : node.id) }));
  out = setPositions(out, gid, { [node.id]: pos });
  return [out, node.id];
}

/** Connect output ``index`` of ``source`` to ``target`` (replacing its old edge);
 *  ``source`` START makes ``target`` the graph's entry. */
export function connect(doc: ProgramFile, gid: string, source: string, index: number, target: string | null): ProgramFile {
  if (source === START) return target ? setEntry(doc, gid, target) : doc;
  return withGraph(doc, gid, (g) => ({ ...g, nodes: g.nodes.map((n) => (n.id === source ? setTarget(n, index, target) : n)) }));
}

/** The entry is the first node (spec: entry(G) is the first node of G). */
export function setEntry(doc: ProgramFile, gid: string, nid: string): ProgramFile {
  return withGraph(doc, gid, (g) => {
    const node = g.nodes.find((n) => n.id === nid);
    if (!node) return g;
    return { ...g, entry: nid, nodes: [node, ...g.nodes.filter((n) => n.id !== nid)] };
  });
}

export function deleteNodes(doc: ProgramFile, gid: string, ids: string[]): ProgramFile {
  const gone = new Set(ids);
  let out = withGraph(doc, gid, (g) => {
    const nodes = g.nodes
      .filter((n) => !gone.has(n.id))
      .map((n) => targets(n).reduce<NodeFile>((m, t, i) => (t && gone.has(t) ? setTarget(m, i, null) : m), n));
    const entry = g.entry && !gone.has(g.entry) ? g.entry : (nodes[0]?.id ?? null);
    return { ...g, nodes, entry };
  });
  const boxes = { ...(out.layout[gid] ?? {}) };
  for (const id of ids) delete boxes[id];
  out = { ...out, layout: { ...out.layout, [gid]: boxes } };
  return out;
}

export function setParams(doc: ProgramFile, gid: string, nid: string, params: Record<string, unknown>): ProgramFile {
  return withGraph(doc, gid, (g) => ({
    ...g,
    nodes: g.nodes.map((n) => (n.id === nid && n.type === "Op" ? { ...n, operation: { ...n.operation, params } } : n)),
  }));
}

/** Why a box of graph `gid` cannot be renamed `to`, or null if it can. */
export function renameProblem(doc: ProgramFile, gid: string, from: string, to: string): string | null {
  if (!NAME.test(to)) return NAME_RULE;
  if (to !== from && graphOf(doc, gid).nodes.some((n) => n.id === to)) return `this graph already has a box named ${to}`;
  return null;
}

export function renameNode(doc: ProgramFile, gid: string, from: string, to: string): ProgramFile {
  if (from === to || renameProblem(doc, gid, from, to)) return doc;
  const swap = (t: string | null) => (t === from ? to : t);
  let out = withGraph(doc, gid, (x) => ({
    ...x,
    entry: swap(x.entry),
    nodes: x.nodes.map((n) => {
      const m = n.id === from ? { ...n, id: to } : n;
      return mapTargets(m, swap);
    }),
  }));
  const boxes = { ...(out.layout[gid] ?? {}) };
  if (boxes[from]) {
    boxes[to] = boxes[from];
    delete boxes[from];
  }
  out = { ...out, layout: { ...out.layout, [gid]: boxes } };
  return out;
}

// -- program state (language version 2) -----------------------------------------------

/** A graph's variables: its parameters, then its locals. */
export function variablesOf(g: GraphFile): (ParamFile | LocalFile)[] {
  return [...(g.params ?? []), ...(g.locals ?? [])];
}

/** A type as the text syntax writes it: bool, int[0..10], enum("a", "b"). */
export function typeText(t: VarType): string {
  if (t.kind === "bool") return "bool";
  if (t.kind === "int") return `int[${t.lo}..${t.hi}]`;
  return `enum(${t.symbols.map((s) => JSON.stringify(s)).join(", ")})`;
}

/** The first value of a type, as an expression: what a new Set or argument starts with. */
export function defaultText(t: VarType): string {
  if (t.kind === "bool") return "false";
  if (t.kind === "int") return String(Math.max(t.lo, Math.min(0, t.hi)));
  return JSON.stringify(t.symbols[0] ?? "");
}

/** The first value of a type: a new local's initial value. */
export function defaultValue(t: VarType): boolean | number | string {
  if (t.kind === "bool") return false;
  if (t.kind === "int") return Math.max(t.lo, Math.min(0, t.hi));
  return t.symbols[0] ?? "";
}

/** Replace a graph's parameters and locals (empty lists are left out of the file). */
export function setVariables(doc: ProgramFile, gid: string, params: ParamFile[], locals: LocalFile[]): ProgramFile {
  return withGraph(doc, gid, (g) => {
    const { params: _p, locals: _l, ...rest } = g;
    void _p; void _l;
    return { ...rest, ...(params.length ? { params } : {}), ...(locals.length ? { locals } : {}) };
  });
}

/** Change a Set's variable or expression, a Test's expression, or a Call's arguments. */
export function setNodeFields(doc: ProgramFile, gid: string, nid: string,
  patch: { var?: string; expr?: string; args?: string[] }): ProgramFile {
  return withGraph(doc, gid, (g) => ({
    ...g,
    nodes: g.nodes.map((n) => {
      if (n.id !== nid) return n;
      if (n.type === "Set") return { ...n, ...(patch.var !== undefined ? { var: patch.var } : {}), ...(patch.expr !== undefined ? { expr: patch.expr } : {}) };
      if (n.type === "Test" && patch.expr !== undefined) return { ...n, expr: patch.expr };
      if (n.type === "Call" && patch.args !== undefined) {
        const { args: _a, ...rest } = n;
        void _a;
        return patch.args.length ? { ...rest, args: patch.args } : rest;
      }
      return n;
    }),
  }));
}

/** Give an Op's parameter the value of a variable ($x), or (null) take it back. */
export function bindParam(doc: ProgramFile, gid: string, nid: string, param: string, variable: string | null): ProgramFile {
  return withGraph(doc, gid, (g) => ({
    ...g,
    nodes: g.nodes.map((n) => {
      if (n.id !== nid || n.type !== "Op") return n;
      const bind = { ...(n.operation.bind ?? {}) };
      const params = { ...n.operation.params };
      if (variable === null) delete bind[param];
      else {
        bind[param] = variable;
        delete params[param];
      }
      const { bind: _b, ...op } = n.operation;
      void _b;
      return { ...n, operation: { ...op, params, ...(Object.keys(bind).length ? { bind } : {}) } };
    }),
  }));
}

/** The variables of graph `g` that may stand for a parameter of this JSON Schema
 *  type: enums for a name, ints for a number, bools for a flag. */
export function variablesFor(g: GraphFile, schema: JsonSchema | undefined): string[] {
  return variablesOf(g).filter((v) => fits(v.type, schema)).map((v) => v.name);
}

/** A JSON Schema `pattern` as a RegExp (null: none, or one JavaScript cannot read). */
function pattern(source: string | undefined): RegExp | null {
  if (source === undefined) return null;
  try { return new RegExp(source, "u"); } catch { return null; }
}

/** Whether every value of type `t` is a valid value of a parameter of `schema` (so
 *  that `$x` cannot be E014): an int range within its bounds, an enum whose names
 *  all have its form, a bool for a flag. */
export function fits(t: VarType, schema: JsonSchema | undefined): boolean {
  switch (schema?.type) {
    case "number":
    case "integer":
      return t.kind === "int" && (schema.minimum === undefined || t.lo >= schema.minimum)
        && (schema.maximum === undefined || t.hi <= schema.maximum);
    case "string": {
      if (t.kind !== "enum") return false;
      const form = pattern(schema.pattern);
      return t.symbols.every((s) => (form === null || form.test(s))
        && s.length >= (schema.minLength ?? 0) && s.length <= (schema.maxLength ?? Infinity));
    }
    case "boolean":
      return t.kind === "bool";
    default:
      return false;
  }
}

export function setPositions(doc: ProgramFile, gid: string, positions: Record<string, Pos>): ProgramFile {
  return { ...doc, layout: { ...doc.layout, [gid]: { ...(doc.layout[gid] ?? {}), ...positions } } };
}

// -- comments and groups (frames) -----------------------------------------------------

/** A box's size on the canvas, where it was not measured (for frames and free spots). */
export const BOX_SIZE = { width: 200, height: 130 };
const FRAME_PAD = 30;

export function framesOf(doc: ProgramFile, gid: string): FrameBox[] {
  return doc.frames?.[gid] ?? [];
}

function withFrames(doc: ProgramFile, gid: string, f: (frames: FrameBox[]) => FrameBox[]): ProgramFile {
  const frames = { ...(doc.frames ?? {}), [gid]: f(framesOf(doc, gid)) };
  if (!frames[gid].length) delete frames[gid];
  return { ...doc, frames };
}

/** A frame around the boxes `ids` (their laid-out places), or at `at` if none. */
export function frameAround(doc: ProgramFile, gid: string, ids: string[], title = "", at: Pos = { x: 0, y: 0 }): FrameBox {
  const layout = doc.layout[gid] ?? {};
  const places = ids.map((id) => layout[id]).filter((p): p is Pos => !!p);
  if (!places.length) return { title, color: "#8756c4", x: at.x, y: at.y, width: 320, height: 160 };
  const x0 = Math.min(...places.map((p) => p.x)) - FRAME_PAD;
  const y0 = Math.min(...places.map((p) => p.y)) - FRAME_PAD - 24;
  const x1 = Math.max(...places.map((p) => p.x + BOX_SIZE.width)) + FRAME_PAD;
  const y1 = Math.max(...places.map((p) => p.y + BOX_SIZE.height)) + FRAME_PAD;
  return { title, color: "#8756c4", x: x0, y: y0, width: x1 - x0, height: y1 - y0 };
}

export function addFrame(doc: ProgramFile, gid: string, frame: FrameBox): [ProgramFile, number] {
  return [withFrames(doc, gid, (fs) => [...fs, frame]), framesOf(doc, gid).length];
}

export function setFrame(doc: ProgramFile, gid: string, index: number, patch: Partial<FrameBox>): ProgramFile {
  return withFrames(doc, gid, (fs) => fs.map((f, i) => (i === index ? { ...f, ...patch } : f)));
}

export function deleteFrames(doc: ProgramFile, gid: string, indices: number[]): ProgramFile {
  const gone = new Set(indices);
  return withFrames(doc, gid, (fs) => fs.filter((_, i) => !gone.has(i)));
}

/** The boxes whose laid-out place lies inside a frame: a group moves with them. */
export function boxesIn(doc: ProgramFile, gid: string, frame: FrameBox): string[] {
  return Object.entries(doc.layout[gid] ?? {})
    .filter(([, p]) => p.x >= frame.x && p.y >= frame.y && p.x + BOX_SIZE.width / 2 <= frame.x + frame.width && p.y + BOX_SIZE.height / 2 <= frame.y + frame.height)
    .map(([id]) => id);
}

/** The room a box takes on the canvas, for finding a free spot. */
const ROOM = { width: BOX_SIZE.width + 20, height: BOX_SIZE.height };

/** The first spot from `want` (going down, then right) where a box overlaps none
 *  of the boxes at `taken`. */
export function freeSpot(want: Pos, taken: Pos[]): Pos {
  const overlaps = (p: Pos) => taken.some((t) => Math.abs(t.x - p.x) < ROOM.width && Math.abs(t.y - p.y) < ROOM.height);
  for (let col = 0; col < 20; col++) {
    for (let row = 0; row < 20; row++) {
      const p = { x: want.x + col * (ROOM.width + 40), y: want.y + row * (ROOM.height + 30) };
      if (!overlaps(p)) return p;
    }
  }
  return want;
}

// -- copy and paste ------------------------------------------------------------------

export type Clip = { nodes: NodeFile[]; positions: Record<string, Pos> };

export function copy(doc: ProgramFile, gid: string, ids: string[]): Clip {
  const keep = new Set(ids.filter((i) => i !== START));
  const g = graphOf(doc, gid);
  const nodes = g.nodes.filter((n) => keep.has(n.id));
  const positions: Record<string, Pos> = {};
  for (const n of nodes) positions[n.id] = doc.layout[gid]?.[n.id] ?? { x: 0, y: 0 };
  return { nodes, positions };
}

/** Paste a clip (from this program or another): ids are renamed where they clash,
 *  edges inside the clip follow, edges that left it are cut. Returns the new ids. */
export function paste(doc: ProgramFile, gid: string, clip: Clip, offset: Pos = { x: 40, y: 40 }): [ProgramFile, string[]] {
  let g = graphOf(doc, gid);
  const rename: Record<string, string> = {};
  for (const n of clip.nodes) {
    const id = uniqueId(g, n.id);
    rename[n.id] = id;
    g = { ...g, nodes: [...g.nodes, { ...n, id }] }; // reserve the id
  }
  const map = (t: string | null) => (t !== null && t in rename ? rename[t] : null);
  const pasted = clip.nodes.map((n): NodeFile => mapTargets({ ...n, id: rename[n.id] }, map));
  let out = withGraph(doc, gid, (x) => ({ ...x, nodes: [...x.nodes, ...pasted], entry: x.entry ?? pasted[0]?.id ?? null }));
  const positions: Record<string, Pos> = {};
  for (const n of clip.nodes) {
    const p = clip.positions[n.id] ?? { x: 0, y: 0 };
    positions[rename[n.id]] = { x: p.x + offset.x, y: p.y + offset.y };
  }
  out = setPositions(out, gid, positions);
  return [out, pasted.map((n) => n.id)];
}

/** A new program made of the selected nodes: edges leaving the selection are cut. */
export function extractProgram(doc: ProgramFile, gid: string, ids: string[], name: string): ProgramFile {
  const clip = copy(doc, gid, ids);
  const [out] = paste(emptyProgram(name), "main", clip, { x: 0, y: 0 });
  return out;
}

// -- layout --------------------------------------------------------------------------

/** Layered layout: columns by distance from the entry, rows in order of discovery. */
export function autoLayout(doc: ProgramFile, gid: string): ProgramFile {
  const g = graphOf(doc, gid);
  const depth = new Map<string, number>();
  const order: string[] = [];
  const queue: string[] = g.entry ? [g.entry] : [];
  if (g.entry) depth.set(g.entry, 1);
  while (queue.length) {
    const id = queue.shift()!;
    order.push(id);
    const node = g.nodes.find((n) => n.id === id);
    if (!node) continue;
    for (const t of targets(node)) {
      if (t && !depth.has(t) && g.nodes.some((n) => n.id === t)) {
        depth.set(t, depth.get(id)! + 1);
        queue.push(t);
      }
    }
  }
  for (const n of g.nodes) if (!depth.has(n.id)) { depth.set(n.id, 1); order.push(n.id); }
  const rows = new Map<number, number>();
  const positions: Record<string, Pos> = { [START]: { x: -160, y: 0 } };
  for (const id of order) {
    const d = depth.get(id)!;
    const r = rows.get(d) ?? 0;
    rows.set(d, r + 1);
    positions[id] = { x: (d - 1) * 280, y: r * 170 };
  }
  return setPositions(doc, gid, positions);
}

// -- problems ------------------------------------------------------------------------

export type NodeProblems = Map<string, Problem[]>;

/** Problems of one graph by node; those that name no node are kept under "". */
export function problemsByNode(problems: Problem[], gid: string): NodeProblems {
  const out: NodeProblems = new Map();
  for (const p of problems) {
    if (p.graph !== gid && p.graph !== null) continue;
    const key = p.graph === gid && p.node ? p.node : "";
    out.set(key, [...(out.get(key) ?? []), p]);
  }
  return out;
}

export function isOp(n: NodeFile): n is OpNode {
  return n.type === "Op";
}

// -- undo and redo -------------------------------------------------------------------

export type History = { past: ProgramFile[]; present: ProgramFile; future: ProgramFile[] };

export const history = (present: ProgramFile): History => ({ past: [], present, future: [] });

export function push(h: History, next: ProgramFile, limit = 200): History {
  if (next === h.present) return h;
  return { past: [...h.past, h.present].slice(-limit), present: next, future: [] };
}

export function undo(h: History): History {
  if (!h.past.length) return h;
  return { past: h.past.slice(0, -1), present: h.past[h.past.length - 1], future: [h.present, ...h.future] };
}

export function redo(h: History): History {
  if (!h.future.length) return h;
  return { past: [...h.past, h.present], present: h.future[0], future: h.future.slice(1) };
}
