// The debugging session: starting a run in the chosen world, the stepping
// commands, breakpoints and forced outcomes, and following the run as it goes
// (the session's WebSocket, and a poll while it runs in case an event came
// before the answer). The commands are plain functions over the store, so a box
// on the canvas can call them without being handed them.

import { useEffect, useRef } from "react";
import { api } from "../api";
import { outputs, targets, outcomesIn } from "../doc";
import { isDirty, useEditor, type Breakpoint } from "../store";
import { appendSteps } from "../trace";
import type { ProgramFile, Registry, SessionState, TraceRecord } from "../types";
import { emitPose } from "../view3d/frames";

const store = () => useEditor.getState();
let socket: WebSocket | null = null;
let lastFrame = 0;

/** Take a state the session reported; a run that stopped in another graph of the
 *  program opens it. */
/** Each frame's variables, keyed "depth:name" with the main frame at depth 1. */
export function frameValues(s: SessionState | null): Record<string, unknown> {
  const out: Record<string, unknown> = {};
  const stack = s?.stack ?? [];
  stack.forEach((f, i) => f.variables.forEach((v) => { out[`${stack.length - i}:${v.name}`] = v.value; }));
  return out;
}

/** The last whole state of the run (its step and each frame's variables): the one
 *  the next state's values are compared with. Steps coming over the WebSocket move
 *  the shown state's step on, but not its variables, so they cannot serve. */
let lastWhole: { session: string | null; steps: number; values: Record<string, unknown> } | null = null;

function applyState(s: SessionState) {
  const { hist, gid, showGraph, set, session } = store();
  let varsBefore = store().varsBefore;
  if (!lastWhole || lastWhole.session !== session) varsBefore = null; // the run's first state
  else if (lastWhole.steps !== s.steps) varsBefore = lastWhole.values;
  lastWhole = { session, steps: s.steps, values: frameValues(s) };
  const preview = store().preview;
  if (preview && s.steps >= preview.step) store().set({ preview: null });
  set(Array.isArray(s.breakpoints) ? { sstate: s, breakpoints: s.breakpoints, varsBefore } : { sstate: s, varsBefore });
  if (s.graph && !s.running && s.graph !== gid && hist.present.graphs.some((g) => g.id === s.graph)) showGraph(s.graph);
}

/** Where the run is after its last step, read from the program: the box an op
 *  left by its outcome, the entry of a called graph. While a Continue runs, the
 *  session reports steps, not states, and this is the box the robot is in. */
export function whereAfter(doc: ProgramFile, registry: Registry | null, r: TraceRecord): { graph: string; node: string } | null {
  const g = doc.graphs.find((x) => x.id === r.graph);
  const n = g?.nodes.find((x) => x.id === r.node);
  if (!n) return null;
  if ((r.rule === "op" || r.rule === "test") && r.outcome) {
    const outs = outputs(n, outcomesIn(registry));
    const to = targets(n)[outs.indexOf(r.outcome)];
    return to ? { graph: r.graph, node: to } : null;
  }
  if (r.rule === "set" && n.type === "Set") return n.next ? { graph: r.graph, node: n.next } : null;
  if (r.rule === "call" && n.type === "Call") {
    const callee = doc.graphs.find((x) => x.id === n.graph);
    return callee?.entry ? { graph: callee.id, node: callee.entry } : null;
  }
  return null;
}

function onSteps(records: TraceRecord[]) {
  const { trace, sstate, hist, registry, set } = store();
  const next = appendSteps(trace, records);
  const last = next[next.length - 1];
  if (!sstate || !last || !sstate.running) { set({ trace: next }); return; }
  const at = whereAfter(hist.present, registry, last);
  set({ trace: next, sstate: { ...sstate, steps: last.step, ...(at ?? { graph: last.graph, node: last.node }) } });
}

function follow(id: string) {
  socket?.close();
  const ws = new WebSocket(api.eventsUrl(id));
  ws.onmessage = (m) => {
    const msg = JSON.parse(m.data);
    const { sstate, set, nextFrame } = store();
    if (msg.type === "state" && msg.data && "graph" in msg.data) applyState(msg.data);
    else if (msg.type === "state") set({ sstate: sstate ? { ...sstate, ...msg.data } : sstate });
    else if (msg.type === "steps") onSteps(msg.records);
    else if (msg.type === "error") set({ sstate: sstate ? { ...sstate, error: msg.data.error, running: false } : sstate });
    else if (msg.type === "pose") emitPose(msg.data);
    if (msg.type === "progress" || msg.type === "steps" || (msg.type === "state" && msg.data?.running === false)) {
      const now = Date.now();
      if (now - lastFrame > 400 || msg.type === "state") { lastFrame = now; nextFrame(); }
    }
  };
  socket = ws;
}

/** Breakpoints that name boxes of the document (a deleted box's goes with it). */
function live(doc: ProgramFile, bps: Breakpoint[]): Breakpoint[] {
  return bps.filter((b) => doc.graphs.some((g) => g.id === b.graph && g.nodes.some((n) => n.id === b.node)));
}

/** The dry-world outcomes of boxes the document still has. */
function scripted(doc: ProgramFile, outcomes: Record<string, string[]>): Record<string, string[]> {
  return Object.fromEntries(Object.entries(outcomes).filter(([key, names]) => {
    const [graph, node] = key.split(".");
    return names.length && doc.graphs.some((g) => g.id === graph && g.nodes.some((n) => n.id === node && n.type === "Op"));
  }));
}

/** Set the outcomes one box takes in the dry world, and save them with the program. */
export async function setOutcomes(graph: string, node: string, names: string[]) {
  const { name, outcomes, set, flash, fail } = store();
  if (isDirty(store())) { flash("Save the program first: its dry-world outcomes are checked against the saved program."); return; }
  const next = { ...outcomes, [`${graph}.${node}`]: names };
  if (!names.length) delete next[`${graph}.${node}`];
  try {
    set({ outcomes: await api.saveOutcomes(name, next) });
    flash(names.length ? `In the dry world ${node} takes ${names.join(", ")}, then its first outcome.` : `In the dry world ${node} takes its first outcome.`);
  } catch (e) { fail(e); }
}

/** Start a run of the document in the chosen world. With `script` (a counterexample's
 *  outcomes), the run takes those outcomes: the dry world answers them; on the
 *  simulated robot each Op is performed, then takes them. */
export async function startRun(script?: Record<string, string[]>) {
  const { hist, choice, name, breakpoints, set, flash, fail, nextFrame } = store();
  const doc = hist.present;
  try {
    const checked = await api.validate(doc, { scene: choice.scene, severity: choice.kind === "sim" ? "error" : "warning" }); // the document as it is now
    set({ problems: checked.problems });
    const errors = checked.problems.filter((p) => p.severity === "error");
    if (errors.length) { flash(`Fix ${errors.length} problem${errors.length > 1 ? "s" : ""} before running.`); return; }
    const world = choice.kind === "dry" ? { kind: "dry" as const, outcomes: script ?? scripted(doc, store().outcomes) }
      : { kind: "sim" as const, scene: choice.scene, seed: choice.seed, ...(choice.speed ? { speed: choice.speed } : {}), ...(script ? { outcomes: script } : {}) };
    const bps = live(doc, breakpoints);
    const s = await api.startSession({ ...doc, name: name || "untitled" }, world, bps);
    set({ session: s.id, teaching: false, trace: [], breakpoints: bps });
    applyState(s.state);
    follow(s.id);
    nextFrame();
  } catch (e) { fail(e); }
}

export async function command(cmd: string, body?: unknown) {
  const { session, set, fail, nextFrame, flash } = store();
  if (!session) return;
  try {
    const s = await api.command(session, cmd, body);
    applyState(s.state);
    if (cmd === "restart" || cmd === "rewind") {
      set({ trace: (await api.trace(session)).records });
      if (cmd === "rewind") flash(`Rewound to step ${s.state.steps}: the robot and the world are as they were then.`);
    }
    nextFrame();
  } catch (e) { fail(e); }
}

/** Preview the next operation (or Call, to its return): the ghost plays it and its
 *  predicted outcome's wire is marked until the step runs. */
export async function previewNext(scope: "op" | "call" = "op") {
  const { session, set, flash, fail } = store();
  if (!session) return;
  try {
    const p = await api.preview(session, scope);
    set({ preview: p });
    flash(`Preview: ${p.node} would answer ${p.outcome}${p.detail ? ` (${p.detail})` : ""} in ${p.sim_seconds.toFixed(1)} s.`);
  } catch (e) { fail(e); }
}

export async function stopSession() {
  const { session, set } = store();
  if (session) await api.closeSession(session).catch(() => undefined);
  socket?.close();
  socket = null;
  set({ session: null, sstate: null, trace: [], teaching: false, teachState: null, picking: false, picked: null, highlight: null, preview: null });
}

/** Set or clear a breakpoint: kept by the editor, and given to the run if one goes on. */
export async function toggleBreakpoint(graph: string, node: string) {
  const { session, teaching, breakpoints, set, fail } = store();
  const on = !breakpoints.some((b) => b.graph === graph && b.node === node);
  const local = on ? [...breakpoints, { graph, node }] : breakpoints.filter((b) => b.graph !== graph || b.node !== node);
  if (!session || teaching) { set({ breakpoints: local }); return; }
  try {
    const s = await api.breakpoint(session, graph, node, on);
    applyState(s.state);
  } catch (e) { fail(e); }
}

/** Set a breakpoint on `graph.node` that stops only where `condition` holds (empty:
 *  always), or change the condition of the one there. */
export async function setBreakpointCondition(graph: string, node: string, condition: string) {
  const { session, teaching, breakpoints, set, fail } = store();
  const cond = condition.trim() || null;
  const local = [...breakpoints.filter((b) => b.graph !== graph || b.node !== node), { graph, node, condition: cond }];
  if (!session || teaching) { set({ breakpoints: local }); return; }
  try {
    const s = await api.breakpoint(session, graph, node, true, cond);
    applyState(s.state);
  } catch (e) { fail(e); }
}

export async function forceOutcome(graph: string, node: string, outcome: string) {
  const { session, set, flash, fail } = store();
  set({ menu: null });
  if (!session) { flash("Forcing an outcome belongs to a run: press Run first."); return; }
  try {
    const s = await api.force(session, graph, node, outcome);
    applyState(s.state);
    flash(`The next time ${node} runs it takes '${outcome}'.`);
  } catch (e) { fail(e); }
}

/** While a run goes on, ask for its state too (an event may have come before the answer). */
export function useDebugSession() {
  const session = useEditor((s) => s.session);
  const running = useEditor((s) => s.sstate?.running ?? false);
  const polling = useRef(false);
  useEffect(() => {
    if (!session || !running) return;
    const t = window.setInterval(async () => {
      if (polling.current) return;
      polling.current = true;
      try {
        const s = await api.session(session);
        if (!s.state.running) { applyState(s.state); store().set({ trace: (await api.trace(session)).records }); }
      } catch { /* the next event or poll will tell */ } finally { polling.current = false; }
    }, 400);
    return () => window.clearInterval(t);
  }, [session, running]);
}
