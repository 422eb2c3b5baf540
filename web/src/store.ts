// The editor's one store (zustand, which React Flow itself is built on). It holds
// what more than one part of the editor reads: the program being edited with its
// undo history, the graph that is open and the way there (breadcrumbs), the
// selection, the server's lists, the checks of the document, and the debugging
// session. Edits go through `edit` with a pure function of doc.ts, so the store
// never changes a document in place and every edit is one undo step.

import { create } from "zustand";
import { ApiError } from "./api";
import type { components } from "./api.gen";
import { history, push, redo, undo, type History } from "./doc";
import type { WorldChoice } from "./debugger";
import type { Description, Problem, ProgramFile, Registry, Relation, SessionState, TeachState, TraceRecord } from "./types";

export type Crumb = { name: string; gid: string };
export type Scene = { name: string; description: string; default: boolean };
export type ProgramEntry = { name: string; valid: boolean | null };
/** A breakpoint; with a condition (a bool expression over the graph's variables) it
 *  stops only where that holds. */
export type Breakpoint = { graph: string; node: string; condition?: string | null };
/** A context menu: where it opened (screen and canvas), and on what. */
/** Quick-add: where it opened (screen and canvas), and the wire that asked for it. */
export type QuickAdd = { screen: { x: number; y: number }; at: { x: number; y: number }; from?: { source: string; handle: string | null } };
/** What the robot view outlines besides what it saw: the objects a criterion lets
 *  in (hovered in the inspector, or fitting the Detect being made), and the
 *  relations drawn from each to the object it holds to (Friedrich et al.'s 3D-icons). */
export type Highlight = { objects: string[]; links: { from: string; to: string; relation: string }[] };
/** An object clicked in the head camera image: its description and relations. */
export type Picked = { object: string; description: Description; relations: Witness[] };
/** A relation and the seen object it holds to. */
export type Witness = { relation: Relation; object: string };
/** A counterexample of the Check panel shown on the canvas: its steps in turn. */
export type CheckPath = { graph: string; node: string; outcome: string | null }[];
export type Preview = components["schemas"]["PreviewOut"];
export type Menu = { x: number; y: number; at: { x: number; y: number }; on: "box" | "edge" | "pane"; id: string };

/** Edits of one field in a row (typing a name, dragging a slider) within this
 *  many ms are one undo step. */
export const MERGE_MS = 1500;

type EditorState = {
  // the program file
  name: string;
  etag: string | null;
  saved: ProgramFile | null;
  hist: History;
  lastEdit: { key: string; at: number } | null;
  draftOffer: { doc: ProgramFile; time: string } | null;
  conflict: { mine: ProgramFile } | null;
  // where the user is
  gid: string;
  crumbs: Crumb[];
  selection: Set<string>;
  // what the server knows
  registry: Registry | null;
  programs: ProgramEntry[];
  scenes: Scene[];
  /** the scenes the open program's scenarios run in (listed first in the choice) */
  ownScenes: string[];
  // checks of the document as it is now
  problems: Problem[];
  rf: string;
  // the transient parts of the screen
  message: string | null;
  help: boolean;
  menu: Menu | null;
  /** quick-add, open where the user asked for a box */
  quick: QuickAdd | null;
  // debugging and teaching
  choice: WorldChoice;
  session: string | null;
  teaching: boolean;
  teachState: TeachState | null;
  sstate: SessionState | null;
  /** The variables of the state before this one ("depth:name" -> value, depth
   *  counted from the main frame): what the debugger marks a changed value against
   *  (a frame that was not there is new: all its values are marked); null before
   *  the run's first state. */
  varsBefore: Record<string, unknown> | null;
  trace: TraceRecord[];
  frame: number;
  highlight: Highlight | null;
  /** the next click of the head camera image picks an object (a Detect's) */
  picking: boolean;
  picked: Picked | null;
  /** Breakpoints of the program, kept with the editor: set before a run, given
   *  to the session when it starts, and kept when it stops. */
  breakpoints: Breakpoint[];
  /** The dry world's outcomes of this program: "graph.node" -> the outcomes its
   *  box takes in turn (saved as the program's outcomes file). */
  outcomes: Record<string, string[]>;
  /** The steps of the counterexample chosen in the Check panel, marked on the
   *  canvas (null: none chosen). */
  checkPath: CheckPath | null;
  /** The last preview of the next step (the ghost plays it; its predicted edge is
   *  marked on the canvas until that step has run). */
  preview: Preview | null;
};

type EditorActions = {
  /** Load a saved program: a new history, its main (or the asked) graph open. */
  load: (name: string, etag: string, program: ProgramFile, gid?: string, keepCrumbs?: boolean) => void;
  /** The document was saved as `name`: what is shown becomes the saved state. */
  markSaved: (name: string, etag: string, program: ProgramFile) => void;
  /** Apply one edit. Edits with the same `key` in a row, within MERGE_MS, are one
   *  undo step (a name typed letter by letter is one edit). */
  edit: (f: (d: ProgramFile) => ProgramFile, key?: string) => void;
  undo: () => void;
  redo: () => void;
  select: (ids: Iterable<string>) => void;
  toggleSelected: (id: string, on: boolean) => void;
  /** Open a graph of this program; the selection belongs to the graph left. */
  showGraph: (gid: string) => void;
  /** Go into a graph, remembering where we came from. */
  enter: (gid: string) => void;
  pushCrumb: () => void;
  popCrumbs: (i: number) => Crumb;
  flash: (text: string) => void;
  fail: (e: unknown) => void;
  set: (part: Partial<EditorState>) => void;
  nextFrame: () => void;
};

export type Store = EditorState & EditorActions;

const empty: ProgramFile = { format_version: 1, name: "untitled", graphs: [{ id: "main", entry: null, nodes: [] }], layout: {}, metadata: {} };

/** The history `hist`, and the graph shown: the one shown before while the document
 *  still has it, else its main graph (an undone new graph, a deleted one). */
function shown(s: EditorState, hist: History): Pick<EditorState, "hist" | "gid" | "selection" | "menu"> | Pick<EditorState, "hist"> {
  const doc = hist.present;
  if (doc.graphs.some((g) => g.id === s.gid)) return { hist };
  return { hist, gid: doc.graphs[0]?.id ?? "main", selection: new Set(), menu: null };
}

export const useEditor = create<Store>()((set, get) => ({
  name: "",
  etag: null,
  saved: null,
  hist: history(empty),
  lastEdit: null,
  draftOffer: null,
  conflict: null,
  gid: "main",
  crumbs: [],
  selection: new Set(),
  registry: null,
  programs: [],
  scenes: [],
  ownScenes: [],
  problems: [],
  rf: "",
  message: null,
  help: false,
  menu: null,
  quick: null,
  choice: { kind: "dry", scene: "blocks", seed: 0 },
  session: null,
  teaching: false,
  teachState: null,
  sstate: null,
  varsBefore: null,
  trace: [],
  frame: 0,
  highlight: null,
  picking: false,
  picked: null,
  breakpoints: [],
  outcomes: {},
  checkPath: null,
  preview: null,

  load: (name, etag, program, gid = "main", keepCrumbs = false) => set((s) => ({
    name, etag, saved: program, hist: history(program), lastEdit: null,
    gid: program.graphs.some((g) => g.id === gid) ? gid : program.graphs[0]?.id ?? "main",
    selection: new Set(), crumbs: keepCrumbs ? s.crumbs : [], menu: null,
    breakpoints: s.name === name ? s.breakpoints : [],
    outcomes: s.name === name ? s.outcomes : {},
    checkPath: s.name === name ? s.checkPath : null,
  })),
  markSaved: (name, etag, program) => set((s) => ({
    name, etag, saved: program, hist: { ...s.hist, present: program }, conflict: null, lastEdit: null,
  })),
  edit: (f, key) => set((s) => {
    const next = f(s.hist.present);
    if (next === s.hist.present) return {};
    const now = Date.now();
    const merge = key !== undefined && s.lastEdit?.key === key && now - s.lastEdit.at < MERGE_MS && s.hist.past.length > 0;
    const hist = merge ? { ...s.hist, present: next, future: [] } : push(s.hist, next);
    return { ...shown(s, hist), lastEdit: key === undefined ? null : { key, at: now } };
  }),
  undo: () => set((s) => ({ ...shown(s, undo(s.hist)), lastEdit: null })),
  redo: () => set((s) => ({ ...shown(s, redo(s.hist)), lastEdit: null })),
  select: (ids) => set({ selection: new Set(ids) }),
  toggleSelected: (id, on) => set((s) => {
    if (s.selection.has(id) === on) return {};
    const selection = new Set(s.selection);
    if (on) selection.add(id); else selection.delete(id);
    return { selection };
  }),
  showGraph: (gid) => set((s) => (s.gid === gid ? {} : { gid, selection: new Set(), menu: null })),
  enter: (gid) => set((s) => ({ crumbs: [...s.crumbs, { name: s.name, gid: s.gid }], gid, selection: new Set(), menu: null })),
  pushCrumb: () => set((s) => ({ crumbs: [...s.crumbs, { name: s.name, gid: s.gid }] })),
  popCrumbs: (i) => {
    const target = get().crumbs[i];
    set((s) => ({ crumbs: s.crumbs.slice(0, i) }));
    return target;
  },
  flash: (text) => {
    set({ message: text });
    window.setTimeout(() => { if (get().message === text) set({ message: null }); }, 4000);
  },
  fail: (e) => get().flash(e instanceof ApiError ? e.detail : String(e)),
  set: (part) => set(part),
  nextFrame: () => set((s) => ({ frame: s.frame + 1 })),
}));

/** The document being edited. */
export const useDoc = () => useEditor((s) => s.hist.present);

let dirtyOf: { present: ProgramFile; saved: ProgramFile | null; dirty: boolean } | null = null;

/** Whether the document differs from what was last saved or loaded (compared as
 *  JSON once per pair of documents: selectors run at every render). */
export function isDirty(s: Pick<EditorState, "saved" | "hist">): boolean {
  if (dirtyOf?.present !== s.hist.present || dirtyOf.saved !== s.saved) {
    dirtyOf = { present: s.hist.present, saved: s.saved, dirty: s.saved !== null && JSON.stringify(s.hist.present) !== JSON.stringify(s.saved) };
  }
  return dirtyOf.dirty;
}
