// The canvas model: React Flow's boxes and wires drawn from the open graph of the
// document, with what the checks and the run say of each box, and React Flow's
// changes turned back into edits of the document. Boxes and wires are reused
// while nothing of theirs changes: React Flow then does no work for them, which
// keeps dragging and panning smooth with hundreds of boxes.

import type { Connection, Edge, EdgeChange, NodeChange } from "@xyflow/react";
import { useCallback, useMemo, useRef, useState } from "react";
import { FRAME, isFrame, type BoxData, type BoxNode, type FrameNode } from "../boxes";
import { START, boxesIn, connect, deleteFrames, deleteNodes, framesOf, outputs, problemsByNode, setFrame, setPositions, targets, outcomesIn } from "../doc";
import { useEditor, type CheckPath } from "../store";
import { outputIndex, wire } from "./useAddBox";
import type { NodeFile, Pos, TraceRecord } from "../types";

type Size = { width: number; height: number };

/** The boxes and wires of graph `gid` a counterexample goes through. A wire is
 *  "source|outcome|target" (outcome empty for a step with none, a Set or a Call);
 *  the steps in between in other graphs (a Call's callee) do not break it. */
export function pathIn(path: CheckPath | null, gid: string): { nodes: Set<string>; edges: Set<string> } {
  const nodes = new Set<string>();
  const wires = new Set<string>();
  let prev: CheckPath[number] | null = null;
  for (const step of path ?? []) {
    if (step.graph !== gid) continue;
    nodes.add(step.node);
    if (prev) wires.add(`${prev.node}|${prev.outcome ?? ""}|${step.node}`);
    prev = step;
  }
  return { nodes, edges: wires };
}

const onPathWire = (path: { edges: Set<string> }, source: string, outcome: string, target: string) =>
  path.edges.has(`${source}|${outcome}|${target}`) || path.edges.has(`${source}||${target}`);

/** How often each box ran and each wire was taken in the run so far (the run's
 *  coverage, as Groot2's monitor shows it), and the last outcome of each box. */
function coverage(trace: TraceRecord[], gid: string) {
  const runs = new Map<string, number>();
  const taken = new Map<string, number>();
  const lastOutcome = new Map<string, string>();
  for (const r of trace) {
    if (r.graph !== gid || (r.rule !== "op" && r.rule !== "call" && r.rule !== "set" && r.rule !== "test")) continue;
    runs.set(r.node, (runs.get(r.node) ?? 0) + 1);
    if (r.outcome) {
      const key = `${r.node}:${r.outcome}`;
      taken.set(key, (taken.get(key) ?? 0) + 1);
      lastOutcome.set(r.node, r.outcome);
    }
  }
  return { runs, taken, lastOutcome };
}

/** What a box says of what it does, under its name. */
function boxDetail(n: NodeFile): string | undefined {
  switch (n.type) {
    case "Op":
      return [...Object.entries(n.operation.params).map(([k, v]) => `${k}=${JSON.stringify(v)}`),
        ...Object.entries(n.operation.bind ?? {}).map(([k, v]) => `${k}=$${v}`)].join(", ");
    case "Call":
      return `calls ${n.graph}${n.args?.length ? `(${n.args.join(", ")})` : ""}`;
    case "Set":
      return `${n.var} ← ${n.expr}`;
    case "Test":
      return `${n.expr} ?`;
    default:
      return undefined;
  }
}

/** The object kept for each key while a new one is the same: React Flow does no
 *  work for a box or wire whose object did not change. */
class Kept<T> {
  private items = new Map<string, T>();
  keep(key: string, value: T, same: (old: T, value: T) => boolean): T {
    const old = this.items.get(key);
    if (old !== undefined && same(old, value)) return old;
    this.items.set(key, value);
    return value;
  }
}

function sameBox(a: BoxData, b: BoxData): boolean {
  for (const k of Object.keys(b) as (keyof BoxData)[]) {
    const x = a[k];
    const y = b[k];
    if (Array.isArray(x) && Array.isArray(y)) {
      if (x.length !== y.length || x.some((v, i) => v !== y[i])) return false;
    } else if (x !== y) return false;
  }
  return true;
}

export function useCanvasModel() {
  const doc = useEditor((s) => s.hist.present);
  const gid = useEditor((s) => s.gid);
  const registry = useEditor((s) => s.registry);
  const problems = useEditor((s) => s.problems);
  const sstate = useEditor((s) => s.sstate);
  const trace = useEditor((s) => s.trace);
  const selection = useEditor((s) => s.selection);
  const breakpointList = useEditor((s) => s.breakpoints);
  const checkPath = useEditor((s) => s.checkPath);
  const { edit, toggleSelected } = useEditor.getState();
  const [drag, setDrag] = useState<Record<string, Pos>>({});
  const dragging = useRef<Record<string, Pos>>({}); // the drag's positions so far, for its end
  // a group being dragged: where it started and the boxes it takes along
  const group = useRef<{ id: string; start: Pos; boxes: Record<string, Pos> } | null>(null);
  const [resized, setResized] = useState<Record<string, Size & Pos>>({});
  const [sizes, setSizes] = useState<Record<string, Size>>({});

  const graph = doc.graphs.find((g) => g.id === gid) ?? doc.graphs[0];
  const outcomesOf = useMemo(() => outcomesIn(registry), [registry]);
  const breakpoints = useMemo(() => new Set(breakpointList.filter((b) => b.graph === gid).map((b) => b.node)), [breakpointList, gid]);
  const forced = useMemo(() => new Map((sstate?.forced ?? []).filter((f) => f.graph === gid).map((f) => [f.node, f.outcome])), [sstate, gid]);
  const cover = useMemo(() => coverage(trace, gid), [trace, gid]);
  const path = useMemo(() => pathIn(checkPath, gid), [checkPath, gid]);
  const preview = useEditor((s) => s.preview);
  const last = useMemo(() => {
    for (let i = trace.length - 1; i >= 0; i--) if (trace[i].graph === gid && (trace[i].rule === "op" || trace[i].rule === "test" || trace[i].rule === "set")) return trace[i];
    return undefined;
  }, [trace, gid]);

  const [keptData] = useState(() => new Kept<BoxData>());
  const [keptNodes] = useState(() => new Kept<BoxNode>());
  const [keptFrames] = useState(() => new Kept<FrameNode>());
  const [keptEdges] = useState(() => new Kept<Edge>());
  const boxData = useMemo(() => {
    const byNode = problemsByNode(problems, graph?.id ?? "");
    const out = new Map<string, BoxData>();
    if (!graph) return out;
    const here = sstate && sstate.graph === graph.id ? sstate.node : null;
    const running = !!sstate?.running;
    const fresh = (d: BoxData) => out.set(d.nid, keptData.keep(d.nid, d, sameBox));
    fresh({ nid: START, kind: "Start", label: "Start", outputs: ["start"], connected: [!!graph.entry], problems: [], current: false, running: false, breakpoint: false, taken: null, forced: null, runs: 0, lastOutcome: null, onPath: false });
    for (const n of graph.nodes) {
      const outs = outputs(n, outcomesOf);
      const tg = targets(n);
      const taken = last && last.node === n.id && last.outcome ? outs.indexOf(last.outcome) : -1;
      const detail = boxDetail(n);
      fresh({
        nid: n.id, kind: n.type, opType: n.type === "Op" ? n.operation.type : undefined,
        label: n.id, detail, outputs: outs, connected: outs.map((_, i) => !!tg[i]),
        problems: byNode.get(n.id) ?? [], current: here === n.id && !running, running: here === n.id && running,
        breakpoint: breakpoints.has(n.id), taken: taken >= 0 ? taken : null, forced: forced.get(n.id) ?? null,
        runs: cover.runs.get(n.id) ?? 0, lastOutcome: cover.lastOutcome.get(n.id) ?? null,
        onPath: path.nodes.has(n.id),
      });
    }
    return out;
  }, [graph, problems, outcomesOf, sstate, breakpoints, last, forced, cover, keptData, path]);

  const nodes: BoxNode[] = useMemo(() => {
    if (!graph) return [];
    const layout = doc.layout[graph.id] ?? {};
    const place = (id: string, i: number): Pos => drag[id] ?? layout[id] ?? { x: (i % 6) * 280, y: Math.floor(i / 6) * 170 };
    const startSpot = (): Pos => {
      // left of the entry; in a new program, where the first view shows it
      if (!graph.entry) return { x: 20, y: 40 };
      const at = place(graph.entry, graph.nodes.findIndex((n) => n.id === graph.entry));
      return { x: at.x - 170, y: at.y + 30 };
    };
    // frames first, so they are drawn behind the boxes
    const frames = framesOf(doc, graph.id).map((f, index): FrameNode => {
      const id = `${FRAME}${index}`;
      const r = resized[id];
      const node: FrameNode = {
        id, type: "frame", position: r ?? drag[id] ?? { x: f.x, y: f.y }, data: { index, title: f.title, color: f.color },
        width: r?.width ?? f.width, height: r?.height ?? f.height, selected: selection.has(id), zIndex: -2000, // behind the boxes, selected too
      };
      return keptFrames.keep(id, node, (old, n) => old.position.x === n.position.x && old.position.y === n.position.y
        && old.width === n.width && old.height === n.height && old.selected === n.selected
        && old.data.title === n.data.title && old.data.color === n.data.color && old.data.index === n.data.index);
    });
    return [...frames, ...[START, ...graph.nodes.map((n) => n.id)].map((id, i): BoxNode => {
      const data = boxData.get(id)!;
      const position = id === START ? drag[id] ?? layout[id] ?? startSpot() : place(id, i - 1);
      const node: BoxNode = {
        id, position, data, measured: sizes[id], selected: selection.has(id), deletable: id !== START,
        type: id === START ? "start" : data.kind === "Success" || data.kind === "Failure" ? "terminal"
          : data.kind === "Test" ? "decision" : data.kind === "Set" ? "assign" : "procedure",
      };
      return keptNodes.keep(id, node, (old, n) => old.data === n.data && old.position.x === n.position.x
        && old.position.y === n.position.y && old.selected === n.selected && old.measured === n.measured && old.type === n.type);
    })];
  }, [graph, doc, drag, boxData, selection, sizes, keptNodes, keptFrames, resized]);

  const edges: Edge[] = useMemo(() => {
    if (!graph) return [];
    const ids = new Set(graph.nodes.map((n) => n.id));
    const out: Edge[] = [];
    if (graph.entry) out.push({ id: `${START}:0`, source: START, sourceHandle: "start", target: graph.entry, targetHandle: "in", deletable: false, className: "start-edge" });
    for (const n of graph.nodes) {
      const outs = outputs(n, outcomesOf);
      targets(n).forEach((t, i) => {
        if (!t || !ids.has(t) || i >= outs.length) return;
        const taken = !!last && last.node === n.id && last.outcome === outs[i];
        const count = cover.taken.get(`${n.id}:${outs[i]}`) ?? 0;
        const id = `${n.id}:${i}`;
        const predicted = !!preview && preview.graph === gid && preview.node === n.id && preview.outcome === outs[i];
        const className = `${outs[i]}${taken ? " taken" : ""}${onPathWire(path, n.id, outs[i], t) ? " on-path" : ""}${predicted ? " predicted" : ""}`;
        const label = count ? `${count}×` : undefined;
        const edge: Edge = { id, source: n.id, sourceHandle: outs[i], target: t, targetHandle: "in", className, animated: taken, selected: selection.has(id), label, type: "flow" };
        out.push(keptEdges.keep(id, edge, (old, e) => old.target === e.target && old.className === e.className
          && old.selected === e.selected && old.sourceHandle === e.sourceHandle && old.label === e.label));
      });
    }
    return out;
  }, [graph, outcomesOf, last, selection, cover, keptEdges, path, preview, gid]);

  const onNodesChange = useCallback((changes: NodeChange<BoxNode>[]) => {
    const moved: Record<string, Pos> = {};
    const measured: Record<string, Size> = {};
    let ended = false;
    const here = useEditor.getState().hist.present;
    for (const c of changes) {
      if (c.type === "select") toggleSelected(c.id, c.selected);
      if (c.type === "dimensions" && isFrame(c.id)) {
        // a frame resized by its handles: one edit when the resize ends (a frame
        // only measured, resizing undefined, keeps the size it has)
        if (!c.dimensions || c.resizing === undefined) continue;
        const index = Number(c.id.slice(FRAME.length));
        const f = framesOf(here, gid)[index];
        if (!f) continue;
        const at = { ...(resized[c.id] ?? f), ...c.dimensions };
        if (c.resizing === false) {
          edit((x) => setFrame(x, gid, index, { x: at.x, y: at.y, width: at.width, height: at.height }));
          setResized((r) => { const n = { ...r }; delete n[c.id]; return n; });
        } else setResized((r) => ({ ...r, [c.id]: at }));
        continue;
      }
      if (c.type === "dimensions" && c.dimensions) measured[c.id] = c.dimensions;
      if (c.type === "position" && c.position && isFrame(c.id) && resized[c.id]) {
        const p = c.position;
        setResized((r) => ({ ...r, [c.id]: { ...r[c.id], x: p.x, y: p.y } }));
        continue;
      }
      if (c.type === "position" && c.position) {
        moved[c.id] = c.position;
        if (isFrame(c.id)) {
          // a group takes the boxes in it along
          const f = framesOf(here, gid)[Number(c.id.slice(FRAME.length))];
          if (f && group.current?.id !== c.id) {
            const layout = here.layout[gid] ?? {};
            group.current = { id: c.id, start: { x: f.x, y: f.y }, boxes: Object.fromEntries(boxesIn(here, gid, f).map((b) => [b, layout[b]])) };
          }
          const g = group.current;
          if (g) for (const [b, p] of Object.entries(g.boxes)) moved[b] = { x: p.x + c.position.x - g.start.x, y: p.y + c.position.y - g.start.y };
        }
      }
      if (c.type === "position" && c.dragging === false) ended = true;
    }
    if (Object.keys(measured).length) setSizes((m) => ({ ...m, ...measured }));
    if (Object.keys(moved).length) dragging.current = { ...dragging.current, ...moved };
    if (ended) {
      // the drag's end is one edit of the document; the positions while dragging are the canvas's own
      const all = dragging.current;
      dragging.current = {};
      group.current = null;
      const boxes = Object.fromEntries(Object.entries(all).filter(([id]) => !isFrame(id)));
      const frames = Object.entries(all).filter(([id]) => isFrame(id));
      if (Object.keys(all).length) {
        edit((x) => frames.reduce((d, [id, p]) => setFrame(d, gid, Number(id.slice(FRAME.length)), { x: p.x, y: p.y }), setPositions(x, gid, boxes)));
      }
      setDrag({});
    } else if (Object.keys(moved).length) setDrag((d) => ({ ...d, ...moved }));
  }, [edit, gid, toggleSelected, resized]);

  const onEdgesChange = useCallback((changes: EdgeChange[]) => {
    for (const c of changes) if (c.type === "select") toggleSelected(c.id, c.selected);
  }, [toggleSelected]);

  // What one Delete removes (the boxes selected, their wires and the wires
  // selected) is one edit, so one undo brings it all back: React Flow reports the
  // wires and the boxes as separate changes, and taken one by one they were one
  // undo step each (a box came back unwired).
  const onDelete = useCallback(({ nodes: boxes, edges: wires }: { nodes: BoxNode[]; edges: Edge[] }) => {
    const ids = boxes.map((n) => n.id).filter((id) => id !== START && !isFrame(id));
    const frames = boxes.map((n) => n.id).filter(isFrame).map((id) => Number(id.slice(FRAME.length)));
    const gone = new Set(ids);
    const cut = wires.filter((w) => w.source !== START && !gone.has(w.source));
    if (!ids.length && !cut.length && !frames.length) return;
    edit((x) => {
      const unwired = cut.reduce((d, w) => {
        const [source, index] = w.id.split(":");
        return connect(d, gid, source, Number(index), null);
      }, x);
      const boxesGone = ids.length ? deleteNodes(unwired, gid, ids) : unwired;
      return frames.length ? deleteFrames(boxesGone, gid, frames) : boxesGone;
    });
  }, [edit, gid]);

  const onConnect = useCallback((c: Connection) => { if (c.target) wire(c.source, c.sourceHandle, c.target); }, []);

  // a wire goes from an output to an input, never into Start (outputIndex reads
  // the document as it is when asked)
  const isValidConnection = useCallback((c: Connection | Edge) => c.target !== START && c.source !== undefined && outputIndex(c.source, c.sourceHandle ?? null) >= 0, []);

  return { nodes, edges, onNodesChange, onEdgesChange, onDelete, onConnect, isValidConnection };
}
