// The RoboFlow editor: box-and-line programming with validation as you draw,
// and a debugger with a live robot view. The document being edited is the one
// source of truth; the canvas is drawn from it.

import {
  Background, Controls as FlowControls, MiniMap, ReactFlow, useReactFlow,
  type Connection, type Edge, type EdgeChange, type NodeChange,
} from "@xyflow/react";
import { useCallback, useEffect, useMemo, useRef, useState } from "react";
import { ApiError, api } from "./api";
import { boxTypes, type BoxData, type BoxNode } from "./boxes";
import {
  START, addNode, autoLayout, connect, copy, deleteNodes, emptyProgram, extractProgram, graphOf,
  history, outputs, paste, problemsByNode, push, redo, renameNode, setParams, setPositions, targets,
  undo, type Clip, type History, type NewNode,
} from "./doc";
import { CallStack, Controls, RobotView, Trace, type WorldChoice } from "./debugger";
import { Help, Inspector, Palette, ProblemList, paletteItems } from "./panels";
import { TeachPanel, type TeachState } from "./teach";
import { appendSteps } from "./trace";
import { useMovingLayer } from "./viewport";
import type { Pos, Problem, ProgramFile, Registry, SessionState, TraceRecord } from "./types";

const DRAFT = (name: string) => `roboflow:draft:${name}`;
const FIT = { padding: 0.2, maxZoom: 1 };
const CLIP = "roboflow:clipboard";

type Crumb = { name: string; gid: string };
type Conflict = { mine: ProgramFile };

export default function App() {
  const flow = useReactFlow();
  // React Flow hands out a new instance once its viewport is ready; `open` reads it
  // through a ref so that it stays one function and the first load runs once.
  const flowRef = useRef(flow);
  flowRef.current = flow;
  const [registry, setRegistry] = useState<Registry | null>(null);
  const [programs, setPrograms] = useState<{ name: string; valid: boolean | null }[]>([]);
  const [scenes, setScenes] = useState<{ name: string; description: string; default: boolean }[]>([]);
  const [name, setName] = useState<string>("");
  const [etag, setEtag] = useState<string | null>(null);
  const [saved, setSaved] = useState<ProgramFile | null>(null);
  const [hist, setHist] = useState<History>(history(emptyProgram("untitled")));
  const [crumbs, setCrumbs] = useState<Crumb[]>([]);
  const [gid, setGid] = useState("main");
  const [problems, setProblems] = useState<Problem[]>([]);
  const [rf, setRf] = useState("");
  const [selection, setSelection] = useState<Set<string>>(new Set());
  const [drag, setDrag] = useState<Record<string, Pos>>({});
  const [sizes, setSizes] = useState<Record<string, { width: number; height: number }>>({});
  const [message, setMessage] = useState<string | null>(null);
  const [draftOffer, setDraftOffer] = useState<{ doc: ProgramFile; time: string } | null>(null);
  const [conflict, setConflict] = useState<Conflict | null>(null);
  const [help, setHelp] = useState(false);
  const [menu, setMenu] = useState<{ x: number; y: number; nid: string } | null>(null);
  // debugging
  const [choice, setChoice] = useState<WorldChoice>({ kind: "dry", scene: "blocks", seed: 0 });
  const [session, setSession] = useState<string | null>(null);
  const [teaching, setTeaching] = useState(false);
  const [teachState, setTeachState] = useState<TeachState | null>(null);
  const [sstate, setSstate] = useState<SessionState | null>(null);
  const [trace, setTrace] = useState<TraceRecord[]>([]);
  const [frame, setFrame] = useState(0);
  const socket = useRef<WebSocket | null>(null);
  const lastFrame = useRef(0);

  const doc = hist.present;
  const dirty = saved !== null && JSON.stringify(doc) !== JSON.stringify(saved);
  const outcomesOf = useCallback((t: string) => registry?.operations.find((o) => o.name === t)?.outcomes ?? [], [registry]);
  const graph = doc.graphs.find((g) => g.id === gid) ?? doc.graphs[0];

  const edit = useCallback((f: (d: ProgramFile) => ProgramFile) => setHist((h) => push(h, f(h.present))), []);
  const flash = (text: string) => { setMessage(text); window.setTimeout(() => setMessage((m) => (m === text ? null : m)), 4000); };
  const fail = (e: unknown) => flash(e instanceof ApiError ? e.detail : String(e));

  // -- loading and saving ------------------------------------------------------------

  const refreshLists = useCallback(async () => {
    const [reg, progs] = await Promise.all([api.registry(), api.programs()]);
    setRegistry(reg);
    setPrograms(progs);
    return progs;
  }, []);

  const open = useCallback(async (n: string, graphId = "main", keepCrumbs = false) => {
    try {
      const s = await api.program(n);
      setName(n);
      setEtag(s.etag);
      setSaved(s.program);
      setHist(history(s.program));
      setGid(s.program.graphs.some((g) => g.id === graphId) ? graphId : s.program.graphs[0]?.id ?? "main");
      setSelection(new Set());
      if (!keepCrumbs) setCrumbs([]);
      const url = new URL(location.href);
      url.searchParams.set("program", n);
      history_replace(url);
      const raw = localStorage.getItem(DRAFT(n));
      if (raw) {
        const draft = JSON.parse(raw) as { doc: ProgramFile; time: string; etag: string };
        if (JSON.stringify(draft.doc) !== JSON.stringify(s.program)) setDraftOffer({ doc: draft.doc, time: draft.time });
        else localStorage.removeItem(DRAFT(n));
      } else setDraftOffer(null);
      window.setTimeout(() => {
        if (s.program.graphs.some((g) => g.nodes.length)) flowRef.current.fitView(FIT);
        else flowRef.current.setViewport({ x: 80, y: 60, zoom: 1 });
      }, 50);
    } catch (e) {
      fail(e);
    }
  }, []);

  useEffect(() => {
    (async () => {
      const progs = await refreshLists();
      const sc = await api.scenes();
      setScenes(sc);
      const def = sc.find((s) => s.default)?.name ?? "blocks";
      setChoice((c) => ({ ...c, scene: def }));
      const wanted = new URLSearchParams(location.search).get("program");
      const first = wanted ?? progs[0]?.name;
      if (first) await open(first);
    })().catch(fail);
  }, [open, refreshLists]);

  // a draft is kept across reloads; leaving with unsaved changes asks first
  useEffect(() => {
    if (!name || !dirty) return;
    localStorage.setItem(DRAFT(name), JSON.stringify({ doc, time: new Date().toLocaleString(), etag }));
  }, [doc, name, dirty, etag]);
  useEffect(() => {
    const warn = (e: BeforeUnloadEvent) => { if (dirty) { e.preventDefault(); e.returnValue = ""; } };
    window.addEventListener("beforeunload", warn);
    return () => window.removeEventListener("beforeunload", warn);
  }, [dirty]);

  const save = useCallback(async (over: string | null = etag, as: string = name, create = false) => {
    try {
      const s = await api.save(as, { ...doc, name: as }, create ? null : over, create);
      setName(as);
      setEtag(s.etag);
      setSaved(s.program);
      setHist((h) => ({ ...h, present: s.program }));
      localStorage.removeItem(DRAFT(as));
      setConflict(null);
      await refreshLists();
      flash(s.valid ? `Saved ${as}.` : `Saved ${as}, with problems to fix before it can run.`);
    } catch (e) {
      if (e instanceof ApiError && e.status === 412) setConflict({ mine: doc });
      else fail(e);
    }
  }, [doc, etag, name, refreshLists]);

  // -- validation and text, as you draw ----------------------------------------------

  const checking = useRef(0);
  useEffect(() => {
    const t = window.setTimeout(async () => {
      const ticket = ++checking.current; // answers to older documents are dropped
      try {
        const [v, c] = await Promise.all([api.validate(doc), api.convert(doc)]);
        if (ticket !== checking.current) return;
        setProblems(v.problems);
        setRf(c.rf);
      } catch (e) {
        if (e instanceof ApiError && ticket === checking.current) setProblems(e.problems);
      }
    }, 150);
    return () => window.clearTimeout(t);
  }, [doc]);

  // -- the canvas --------------------------------------------------------------------

  const breakpoints = useMemo(() => new Set((sstate?.breakpoints ?? []).filter((b) => b.graph === gid).map((b) => b.node)), [sstate, gid]);
  const last = useMemo(() => [...trace].reverse().find((r) => r.graph === gid && r.rule === "op"), [trace, gid]);

  const toggleBreakpoint = useCallback(async (nid: string) => {
    if (!session) { flash("Breakpoints belong to a run: press Run first."); return; }
    try {
      const s = await api.breakpoint(session, gid, nid, !breakpoints.has(nid));
      setSstate(s.state);
    } catch (e) { fail(e); }
  }, [session, gid, breakpoints]);

  const boxData = useMemo(() => {
    const byNode = problemsByNode(problems, graph?.id ?? "");
    const out = new Map<string, BoxData>();
    if (!graph) return out;
    const here = sstate && sstate.graph === graph.id ? sstate.node : null;
    out.set(START, { nid: START, kind: "Start", label: "Start", outputs: ["start"], connected: [!!graph.entry], problems: [], current: false, breakpoint: false, taken: null });
    for (const n of graph.nodes) {
      const outs = outputs(n, outcomesOf);
      const tg = targets(n);
      const taken = last && last.node === n.id && last.outcome ? outs.indexOf(last.outcome) : null;
      const detail = n.type === "Op"
        ? Object.entries(n.operation.params).map(([k, v]) => `${k}=${JSON.stringify(v)}`).join(", ")
        : n.type === "Call" ? `calls ${n.graph}` : undefined;
      out.set(n.id, {
        nid: n.id, kind: n.type, opType: n.type === "Op" ? n.operation.type : undefined,
        label: n.id, detail, outputs: outs, connected: outs.map((_, i) => !!tg[i]),
        problems: byNode.get(n.id) ?? [], current: here === n.id, breakpoint: breakpoints.has(n.id),
        taken: taken !== null && taken >= 0 ? taken : null, onBreakpoint: toggleBreakpoint,
      });
    }
    return out;
  }, [graph, problems, outcomesOf, sstate, breakpoints, last, toggleBreakpoint]);

  // Node objects are reused while nothing of theirs changes: React Flow then does
  // no work for them, which keeps dragging and panning smooth with hundreds of boxes.
  const canvasRef = useRef<HTMLElement | null>(null);
  const moving = useMovingLayer(canvasRef);
  const nodeCache = useRef(new Map<string, BoxNode>());
  const edgeCache = useRef(new Map<string, Edge>());
  const nodes: BoxNode[] = useMemo(() => {
    if (!graph) return [];
    const layout = doc.layout[graph.id] ?? {};
    const place = (id: string, i: number): Pos => drag[id] ?? layout[id] ?? { x: (i % 6) * 280, y: Math.floor(i / 6) * 170 };
    const startSpot = (): Pos => {
      const at = graph.entry ? place(graph.entry, graph.nodes.findIndex((n) => n.id === graph.entry)) : { x: 0, y: 0 };
      return { x: at.x - 170, y: at.y + 30 };
    };
    const cache = nodeCache.current;
    const out = [START, ...graph.nodes.map((n) => n.id)].map((id, i): BoxNode => {
      const kind = boxData.get(id)?.kind;
      const position = id === START ? drag[id] ?? layout[id] ?? startSpot() : place(id, i - 1);
      const old = cache.get(id);
      if (old && old.data === boxData.get(id) && old.position.x === position.x && old.position.y === position.y
        && old.selected === selection.has(id) && old.measured === sizes[id]) return old;
      const node: BoxNode = {
        id, position, data: boxData.get(id)!, measured: sizes[id], selected: selection.has(id), deletable: id !== START,
        type: id === START ? "start" : kind === "Success" || kind === "Failure" ? "terminal" : "procedure",
      };
      cache.set(id, node);
      return node;
    });
    return out;
  }, [graph, doc.layout, drag, boxData, selection, sizes]);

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
        const id = `${n.id}:${i}`;
        const className = `${outs[i]}${taken ? " taken" : ""}`;
        const old = edgeCache.current.get(id);
        if (old && old.target === t && old.className === className && old.selected === selection.has(id) && old.sourceHandle === outs[i]) {
          out.push(old);
          return;
        }
        const edge: Edge = { id, source: n.id, sourceHandle: outs[i], target: t, targetHandle: "in", className, animated: taken, selected: selection.has(id) };
        edgeCache.current.set(id, edge);
        out.push(edge);
      });
    }
    return out;
  }, [graph, outcomesOf, last, selection]);

  const onNodesChange = useCallback((changes: NodeChange<BoxNode>[]) => {
    const moved: Record<string, Pos> = {};
    let ended = false;
    setSelection((sel) => {
      let next = sel;
      for (const c of changes) {
        if (c.type === "select") {
          next = new Set(next);
          if (c.selected) next.add(c.id); else next.delete(c.id);
        }
      }
      return next;
    });
    const measured: Record<string, { width: number; height: number }> = {};
    for (const c of changes) {
      if (c.type === "dimensions" && c.dimensions) measured[c.id] = c.dimensions;
      if (c.type === "position" && c.position) moved[c.id] = c.position;
      if (c.type === "position" && c.dragging === false) ended = true;
    }
    if (Object.keys(measured).length) setSizes((m) => ({ ...m, ...measured }));
    if (Object.keys(moved).length) setDrag((d) => ({ ...d, ...moved }));
    if (ended) {
      setDrag((d) => {
        const all = { ...d, ...moved };
        if (Object.keys(all).length) edit((x) => setPositions(x, gid, all));
        return {};
      });
    }
  }, [edit, gid]);

  const onEdgesChange = useCallback((changes: EdgeChange[]) => {
    for (const c of changes) {
      if (c.type === "select") setSelection((sel) => { const n = new Set(sel); if (c.selected) n.add(c.id); else n.delete(c.id); return n; });
    }
  }, []);

  // What one Delete removes (the boxes selected, their wires and the wires
  // selected) is one edit, so one undo brings it all back: React Flow reports the
  // wires and the boxes as separate changes, and taken one by one they were one
  // undo step each (a box came back unwired).
  const onDelete = useCallback(({ nodes: boxes, edges: wires }: { nodes: BoxNode[]; edges: Edge[] }) => {
    const ids = boxes.map((n) => n.id).filter((id) => id !== START);
    const gone = new Set(ids);
    const cut = wires.filter((w) => w.source !== START && !gone.has(w.source));
    if (!ids.length && !cut.length) return;
    edit((x) => {
      const unwired = cut.reduce((d, w) => {
        const [source, index] = w.id.split(":");
        return connect(d, gid, source, Number(index), null);
      }, x);
      return ids.length ? deleteNodes(unwired, gid, ids) : unwired;
    });
  }, [edit, gid]);

  const outputIndex = useCallback((source: string, handle: string | null) => {
    if (source === START) return 0;
    const n = graph?.nodes.find((x) => x.id === source);
    return n ? outputs(n, outcomesOf).indexOf(handle ?? "") : -1;
  }, [graph, outcomesOf]);

  const onConnect = useCallback((c: Connection) => {
    const i = outputIndex(c.source, c.sourceHandle);
    if (i >= 0 && c.target) edit((x) => connect(x, gid, c.source, i, c.target));
  }, [edit, gid, outputIndex]);

  const isValidConnection = useCallback((c: Connection | Edge) => c.target !== START && c.source !== undefined && outputIndex(c.source, c.sourceHandle ?? null) >= 0, [outputIndex]);

  const addAt = useCallback((spec: NewNode, pos?: Pos) => {
    const at = pos ?? flow.screenToFlowPosition({ x: window.innerWidth / 2, y: window.innerHeight / 2 });
    let made = "";
    edit((x) => { const [d, id] = addNode(x, gid, spec, at); made = id; return d; });
    window.setTimeout(() => setSelection(new Set([made])), 0);
  }, [edit, flow, gid]);

  const onDrop = useCallback((e: React.DragEvent) => {
    e.preventDefault();
    const raw = e.dataTransfer.getData("application/roboflow");
    if (!raw) return;
    addAt(JSON.parse(raw) as NewNode, flow.screenToFlowPosition({ x: e.clientX, y: e.clientY }));
  }, [addAt, flow]);

  const openCallee = useCallback(async (nid: string) => {
    const n = graph?.nodes.find((x) => x.id === nid);
    if (!n || n.type !== "Call") return;
    if (doc.graphs.some((g) => g.id === n.graph)) {
      setCrumbs((c) => [...c, { name, gid }]);
      setGid(n.graph);
      window.setTimeout(() => flow.fitView(FIT), 50);
    } else if (programs.some((p) => p.name === n.graph)) {
      if (dirty && !window.confirm("This program has unsaved changes (kept as a draft). Open the callee?")) return;
      setCrumbs((c) => [...c, { name, gid }]);
      await open(n.graph, "main", true);
    } else flash(`'${n.graph}' is neither a graph of this program nor a saved program.`);
  }, [graph, doc.graphs, name, gid, programs, dirty, open, flow]);

  const back = useCallback(async (i: number) => {
    const target = crumbs[i];
    setCrumbs(crumbs.slice(0, i));
    if (target.name === name) setGid(target.gid);
    else await open(target.name, target.gid, true);
  }, [crumbs, name, open]);

  // -- clipboard and shortcuts ---------------------------------------------------------

  const copySelection = useCallback(() => {
    const ids = [...selection].filter((s) => !s.includes(":"));
    if (!ids.length) return;
    localStorage.setItem(CLIP, JSON.stringify(copy(doc, gid, ids)));
    flash(`Copied ${ids.length} box${ids.length > 1 ? "es" : ""}.`);
  }, [selection, doc, gid]);

  const pasteClip = useCallback(() => {
    const raw = localStorage.getItem(CLIP);
    if (!raw) return;
    let made: string[] = [];
    edit((x) => { const [d, ids] = paste(x, gid, JSON.parse(raw) as Clip); made = ids; return d; });
    window.setTimeout(() => setSelection(new Set(made)), 0);
  }, [edit, gid]);

  const fromSelection = useCallback(async () => {
    const ids = [...selection].filter((s) => !s.includes(":") && s !== START);
    if (!ids.length) { flash("Select the boxes to make a program of first."); return; }
    const n = window.prompt("Name of the new program (letters, digits, _):");
    if (!n) return;
    try {
      await api.save(n, extractProgram(doc, gid, ids, n), null, true);
      await refreshLists();
      const pos = doc.layout[gid]?.[ids[0]] ?? { x: 0, y: 0 };
      addAt({ type: "Call", graph: n }, { x: pos.x, y: pos.y + 220 });
      flash(`Made program ${n}; a Call to it was added.`);
    } catch (e) { fail(e); }
  }, [selection, doc, gid, refreshLists, addAt]);

  // -- debugging -----------------------------------------------------------------------

  const follow = useCallback((id: string) => {
    socket.current?.close();
    const ws = new WebSocket(api.eventsUrl(id));
    ws.onmessage = (m) => {
      const msg = JSON.parse(m.data);
      if (msg.type === "state" && msg.data && "graph" in msg.data) setSstate(msg.data);
      else if (msg.type === "state") setSstate((s) => (s ? { ...s, ...msg.data } : s));
      else if (msg.type === "steps") setTrace((t) => appendSteps(t, msg.records));
      else if (msg.type === "error") setSstate((s) => (s ? { ...s, error: msg.data.error, running: false } : s));
      if (msg.type === "progress" || (msg.type === "state" && msg.data?.running === false)) {
        const now = Date.now();
        if (now - lastFrame.current > 400 || msg.type === "state") { lastFrame.current = now; setFrame((f) => f + 1); }
      }
    };
    socket.current = ws;
  }, []);

  const start = useCallback(async () => {
    try {
      const checked = await api.validate(doc); // the document as it is now, not as last shown
      setProblems(checked.problems);
      const errors = checked.problems.filter((p) => p.severity === "error");
      if (errors.length) { flash(`Fix ${errors.length} problem${errors.length > 1 ? "s" : ""} before running.`); return; }
      const world = choice.kind === "dry" ? { kind: "dry" as const } : { kind: "sim" as const, scene: choice.scene, seed: choice.seed };
      const s = await api.startSession({ ...doc, name: name || "untitled" }, world, []);
      setSession(s.id);
      setSstate(s.state);
      setTrace([]);
      follow(s.id);
      setFrame((f) => f + 1);
    } catch (e) { fail(e); }
  }, [choice, doc, name, follow]);

  const command = useCallback(async (cmd: string, body?: unknown) => {
    if (!session) return;
    try {
      const s = await api.command(session, cmd, body);
      setSstate(s.state);
      if (cmd === "restart" || cmd === "rewind") setTrace((await api.trace(session)).records);
      setFrame((f) => f + 1);
    } catch (e) { fail(e); }
  }, [session]);

  const stop = useCallback(async () => {
    if (session) await api.closeSession(session).catch(() => undefined);
    socket.current?.close();
    setSession(null);
    setSstate(null);
    setTrace([]);
    setTeaching(false);
    setTeachState(null);
  }, [session]);

  const startTeaching = useCallback(async () => {
    try {
      const s = await api.startTeaching(choice.scene, choice.seed);
      setSession(s.id);
      setTeaching(true);
      setTeachState(s.state as unknown as TeachState);
      setSstate(null);
      setFrame((f) => f + 1);
    } catch (e) { fail(e); }
  }, [choice]);

  const teach = useCallback(async (command: string, body: Record<string, unknown> = {}) => {
    if (!session) return null;
    const out = await api.teach(session, command, body);
    if (out.state) setTeachState(out.state);
    if (out.state && sstate) setSstate({ ...sstate, world: { ...sstate.world, ...(out.state as object) } });
    setFrame((f) => f + 1);
    return out;
  }, [session, sstate]);

  const makeProgram = useCallback(async (n: string) => {
    if (!session) return;
    try {
      await api.teachProgram(session, n);
      await refreshLists();
      await open(n);
      flash(`Made ${n} from the demonstrated run: add loops and branches to it.`);
    } catch (e) { fail(e); }
  }, [session, refreshLists, open]);

  // while a run goes on, ask for the state too (an event may have come before the answer)
  useEffect(() => {
    if (!session || !sstate?.running) return;
    const t = window.setInterval(async () => {
      try {
        const s = await api.session(session);
        if (!s.state.running) { setSstate(s.state); setTrace((await api.trace(session)).records); }
      } catch { /* the next event or poll will tell */ }
    }, 400);
    return () => window.clearInterval(t);
  }, [session, sstate?.running]);

  // follow the current box into another graph of the program
  useEffect(() => {
    if (sstate?.graph && sstate.graph !== gid && doc.graphs.some((g) => g.id === sstate.graph) && !sstate.running) setGid(sstate.graph);
  }, [sstate?.graph, sstate?.running]); // eslint-disable-line react-hooks/exhaustive-deps

  const force = useCallback(async (nid: string, outcome: string) => {
    setMenu(null);
    if (!session) { flash("Forcing an outcome belongs to a run: press Run first."); return; }
    try {
      const s = await api.force(session, gid, nid, outcome);
      setSstate(s.state);
      flash(`The next time ${nid} runs it takes '${outcome}'.`);
    } catch (e) { fail(e); }
  }, [session, gid]);

  useEffect(() => {
    const key = (e: KeyboardEvent) => {
      const typing = e.target instanceof HTMLInputElement || e.target instanceof HTMLTextAreaElement || e.target instanceof HTMLSelectElement;
      const mod = e.ctrlKey || e.metaKey;
      if (mod && e.key.toLowerCase() === "s") { e.preventDefault(); void save(); return; }
      if (typing) return;
      if (mod && e.key.toLowerCase() === "z") { e.preventDefault(); setHist(e.shiftKey ? redo : undo); }
      else if (mod && e.key.toLowerCase() === "y") { e.preventDefault(); setHist(redo); }
      else if (mod && e.key.toLowerCase() === "c") copySelection();
      else if (mod && e.key.toLowerCase() === "v") pasteClip();
      else if (mod && e.key.toLowerCase() === "a") { e.preventDefault(); setSelection(new Set(graph?.nodes.map((n) => n.id) ?? [])); }
      else if (e.key === "?") setHelp((h) => !h);
      else if (e.key === "l" || e.key === "L") edit((x) => autoLayout(x, gid));
      else if (e.key === "f" || e.key === "F") flow.fitView(FIT);
      else if (e.key === "F10") { e.preventDefault(); void command("step"); }
      else if (e.key === "F11") { e.preventDefault(); void command(e.shiftKey ? "step_out" : "step_over"); }
      else if (e.key === "F8") { e.preventDefault(); void command("continue"); }
      else if (e.key === "Escape") { setMenu(null); setHelp(false); }
    };
    window.addEventListener("keydown", key);
    return () => window.removeEventListener("keydown", key);
  }, [save, copySelection, pasteClip, edit, gid, flow, graph, command]);

  // -- program commands ------------------------------------------------------------------

  const newProgram = async () => {
    const n = window.prompt("Name of the new program (letters, digits, _):");
    if (!n) return;
    try {
      await api.save(n, emptyProgram(n), null, true);
      await refreshLists();
      await open(n);
    } catch (e) { fail(e); }
  };
  const renameProgram = async () => {
    const n = window.prompt("New name:", name);
    if (!n || n === name) return;
    try {
      await api.save(n, { ...doc, name: n }, null, true);
      await api.remove(name);
      localStorage.removeItem(DRAFT(name));
      await refreshLists();
      await open(n);
    } catch (e) { fail(e); }
  };
  const deleteProgram = async () => {
    if (!window.confirm(`Delete program ${name}? (Its versions stay in the history on the server.)`)) return;
    try {
      await api.remove(name);
      localStorage.removeItem(DRAFT(name));
      const progs = await refreshLists();
      if (progs[0]) await open(progs[0].name);
    } catch (e) { fail(e); }
  };

  const selectedNode = selection.size === 1 ? graph?.nodes.find((n) => selection.has(n.id)) ?? null : null;
  const palette = registry ? paletteItems(registry, name, doc.graphs.map((g) => g.id)) : [];
  const showProblem = (p: Problem) => {
    if (p.graph && p.graph !== gid && doc.graphs.some((g) => g.id === p.graph)) setGid(p.graph);
    if (p.node) {
      setSelection(new Set([p.node]));
      const pos = doc.layout[p.graph ?? gid]?.[p.node];
      if (pos) flow.setCenter(pos.x + 100, pos.y + 50, { zoom: 1.1, duration: 300 });
    }
  };

  if (!registry) return <div className="loading">Loading RoboFlow…{message && <p className="error">{message}</p>}</div>;

  return (
    <div className="app">
      <header>
        <strong className="logo">RoboFlow</strong>
        <select value={name} data-testid="program-select" onChange={(e) => void open(e.target.value)}>
          {!programs.some((p) => p.name === name) && <option value={name}>{name || "—"}</option>}
          {programs.map((p) => <option key={p.name} value={p.name}>{p.name}{p.valid === false ? " (has problems)" : ""}</option>)}
        </select>
        <button data-testid="new" onClick={newProgram}>New</button>
        <button data-testid="save" className={dirty ? "primary" : ""} onClick={() => void save()}>{dirty ? "Save*" : "Save"}</button>
        <button data-testid="rename" onClick={renameProgram}>Rename</button>
        <button data-testid="delete" onClick={deleteProgram}>Delete</button>
        <span className="sep" />
        <button data-testid="undo" disabled={!hist.past.length} onClick={() => setHist(undo)}>Undo</button>
        <button data-testid="redo" disabled={!hist.future.length} onClick={() => setHist(redo)}>Redo</button>
        <button data-testid="layout" onClick={() => edit((x) => autoLayout(x, gid))}>Auto-layout</button>
        <button data-testid="extract" onClick={fromSelection}>Program from selection</button>
        <button data-testid="help-button" onClick={() => setHelp(true)}>?</button>
        <nav className="crumbs" data-testid="breadcrumb">
          {crumbs.map((c, i) => <a key={i} onClick={() => void back(i)}>{c.name}/{c.gid}</a>)}
          <span>{name}/{graph?.id}</span>
          {doc.graphs.length > 1 && (
            <select value={gid} data-testid="graph-select" onChange={(e) => setGid(e.target.value)}>
              {doc.graphs.map((g) => <option key={g.id} value={g.id}>{g.id}</option>)}
            </select>
          )}
        </nav>
        {message && <span className="message" data-testid="message">{message}</span>}
      </header>
      {draftOffer && (
        <div className="banner" data-testid="draft-banner">
          An unsaved draft of {name} from {draftOffer.time} was kept.
          <button data-testid="restore-draft" onClick={() => { edit(() => draftOffer.doc); setDraftOffer(null); }}>Restore it</button>
          <button onClick={() => { localStorage.removeItem(DRAFT(name)); setDraftOffer(null); }}>Discard it</button>
        </div>
      )}
      <main>
        <aside className="left">
          <Palette groups={palette} onAdd={(s) => addAt(s)} />
        </aside>
        <section className="canvas" ref={canvasRef} onPointerDownCapture={moving.onPointerDownCapture} onDrop={onDrop} onDragOver={(e) => { e.preventDefault(); e.dataTransfer.dropEffect = "copy"; }} data-testid="canvas">
          <ReactFlow
            nodes={nodes} edges={edges} nodeTypes={boxTypes}
            onNodesChange={onNodesChange} onEdgesChange={onEdgesChange} onDelete={onDelete} onConnect={onConnect}
            isValidConnection={isValidConnection}
            onNodeDoubleClick={(_, n) => void openCallee(n.id)}
            onNodeContextMenu={(e, n) => { e.preventDefault(); if (n.id !== START) setMenu({ x: e.clientX, y: e.clientY, nid: n.id }); }}
            onPaneClick={() => setMenu(null)} onMoveStart={moving.onMoveStart} onMoveEnd={moving.onMoveEnd}
            deleteKeyCode={["Delete", "Backspace"]} multiSelectionKeyCode={["Shift", "Meta", "Control"]}
            selectionKeyCode="Shift" minZoom={0.05} fitView fitViewOptions={FIT}
          >
            <Background />
            <MiniMap pannable zoomable />
            <FlowControls />
          </ReactFlow>
          {menu && (() => {
            const n = graph?.nodes.find((x) => x.id === menu.nid);
            const outs = n && n.type === "Op" ? outputs(n, outcomesOf) : [];
            return (
              <div className="menu" style={{ left: menu.x, top: menu.y }} data-testid="box-menu">
                {n?.type === "Call" && <button onClick={() => { setMenu(null); void openCallee(menu.nid); }}>Open {n.graph}</button>}
                <button onClick={() => { setMenu(null); void toggleBreakpoint(menu.nid); }}>Toggle breakpoint</button>
                {outs.map((o) => <button key={o} data-testid={`force-${o}`} onClick={() => void force(menu.nid, o)}>Next run: force “{o}”</button>)}
                <button onClick={() => { setSelection(new Set([menu.nid])); copySelection(); setMenu(null); }}>Copy</button>
                <button onClick={() => { setMenu(null); edit((x) => deleteNodes(x, gid, [menu.nid])); }}>Delete</button>
              </div>
            );
          })()}
        </section>
        <aside className="right">
          <details open>
            <summary>Box</summary>
            <Inspector key={selectedNode?.id ?? ""} node={selectedNode} registry={registry} graphs={doc.graphs.map((g) => g.id)}
              onParams={(p) => selectedNode && edit((x) => setParams(x, gid, selectedNode.id, p))}
              onRename={(to) => { if (selectedNode) { edit((x) => renameNode(x, gid, selectedNode.id, to)); setSelection(new Set([to])); } }}
              onCallee={(g) => selectedNode && edit((x) => ({ ...x, graphs: x.graphs.map((gr) => gr.id !== gid ? gr : { ...gr, nodes: gr.nodes.map((n) => n.id === selectedNode.id && n.type === "Call" ? { ...n, graph: g } : n) }) }))} />
          </details>
          <details open>
            <summary>Problems ({problems.length})</summary>
            <ProblemList problems={problems} onShow={showProblem} />
          </details>
          <details open>
            <summary>Debugger</summary>
            <Controls session={session} teaching={teaching} state={sstate} choice={choice} scenes={scenes} onChoice={setChoice}
              onStart={start} onTeach={startTeaching} onCommand={(c) => void command(c)} onStop={stop}
              onRewind={(k) => void command("rewind", { step: k })} />
            <CallStack state={sstate} onOpen={(g) => doc.graphs.some((x) => x.id === g) && setGid(g)} />
            {session && choice.kind === "sim" && (
              <RobotView session={session} version={frame} state={sstate ?? ({ world: teachState ?? {} } as unknown as SessionState)}
                onLook={(u, v) => void teach("look_at_pixel", { u, v }).catch(fail)} />
            )}
            {session && choice.kind === "sim" && (
              <TeachPanel state={teachState} actions={registry.library.actions} call={teach}
                onMakeProgram={(n) => void makeProgram(n)}
                onSaved={(what) => { flash(`Saved ${what}.`); void refreshLists(); }} />
            )}
            {session && !teaching && <Trace records={trace} />}
          </details>
          <details>
            <summary>.rf text</summary>
            <pre className="rf" data-testid="rf-text">{rf}</pre>
          </details>
        </aside>
      </main>
      {help && <Help onClose={() => setHelp(false)} />}
      {conflict && (
        <div className="overlay" data-testid="conflict">
          <div className="dialog">
            <h2>{name} was changed elsewhere</h2>
            <p>Someone saved {name} after you opened it. Your version is kept until you choose.</p>
            <button data-testid="conflict-copy" onClick={() => { const n = window.prompt("Save your version as:", `${name}_mine`); if (n) void save(null, n, true); }}>Save mine under another name</button>
            <button data-testid="conflict-overwrite" onClick={async () => { const theirs = await api.program(name); void save(theirs.etag); }}>Overwrite theirs with mine</button>
            <button data-testid="conflict-reload" onClick={() => { localStorage.removeItem(DRAFT(name)); setConflict(null); void open(name); }}>Discard mine, load theirs</button>
          </div>
        </div>
      )}
    </div>
  );
}

function history_replace(url: URL) {
  window.history.replaceState(null, "", url.toString());
}

export { graphOf };
