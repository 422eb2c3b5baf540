// The RoboFlow editor: box-and-line programming with validation as you draw,
// and a debugger with a live robot view. The document being edited (in the
// store, store.ts) is the one source of truth; the canvas is drawn from it. This
// component only lays the parts out: each concern is a hook (hooks/) or a
// component (components/, panels.tsx, debugger.tsx, teach.tsx).

import { useReactFlow } from "@xyflow/react";
import { useCallback, useMemo, useRef, useState } from "react";
import { api } from "./api";
import { FRAME, isFrame } from "./boxes";
import { Canvas } from "./components/Canvas";
import { CheckPanel } from "./components/CheckPanel";
import { ConflictDialog } from "./components/ConflictDialog";
import type { MenuCommands } from "./components/ContextMenu";
import { DraftBanner } from "./components/DraftBanner";
import { FrameInspector } from "./components/FrameInspector";
import { HistoryPanel } from "./components/HistoryPanel";
import { ImportDialog } from "./components/ImportDialog";
import { Toolbar } from "./components/Toolbar";
import { VariablesPanel } from "./components/VariablesPanel";
import { CallStack, Controls, RobotView, Trace, Variables } from "./debugger";
import { START, addFrame, autoLayout, connect, copy, extractProgram, frameAround, paste, renameNode, renameProblem, setParams, type Clip } from "./doc";
import { exportGraph, exportProgram } from "./exportImage";
import { useAddBox } from "./hooks/useAddBox";
import { command, previewNext, setOutcomes, startRun, stopSession, useDebugSession } from "./hooks/useDebugSession";
import { FIT, refreshLists, useProgramFile } from "./hooks/useProgramFile";
import { useShortcuts } from "./hooks/useShortcuts";
import { useValidation } from "./hooks/useValidation";
import { makeProgram, pickAt, startTeaching, teach } from "./hooks/teaching";
import { Help, Inspector, Palette, ProblemList, paletteItems } from "./panels";
import { isDirty, useEditor } from "./store";
import { TeachPanel } from "./teach";
import type { Problem, SessionState } from "./types";

const CLIP = "roboflow:clipboard";

export default function App() {
  const flow = useReactFlow();
  const files = useProgramFile();
  useValidation();
  useDebugSession();
  const addAt = useAddBox();
  const graph = useEditor((s) => s.hist.present.graphs.find((g) => g.id === s.gid) ?? s.hist.present.graphs[0]);

  const registry = useEditor((s) => s.registry);
  const doc = useEditor((s) => s.hist.present);
  const name = useEditor((s) => s.name);
  const gid = useEditor((s) => s.gid);
  const selection = useEditor((s) => s.selection);
  const problems = useEditor((s) => s.problems);
  const rf = useEditor((s) => s.rf);
  const help = useEditor((s) => s.help);
  const message = useEditor((s) => s.message);
  const choice = useEditor((s) => s.choice);
  const scenes = useEditor((s) => s.scenes);
  const ownScenes = useEditor((s) => s.ownScenes);
  const session = useEditor((s) => s.session);
  const teaching = useEditor((s) => s.teaching);
  const teachState = useEditor((s) => s.teachState);
  const sstate = useEditor((s) => s.sstate);
  const trace = useEditor((s) => s.trace);
  const frame = useEditor((s) => s.frame);
  const outcomes = useEditor((s) => s.outcomes);
  const { edit, select, set, flash, fail, enter, showGraph, pushCrumb, popCrumbs } = useEditor.getState();
  const [importing, setImporting] = useState(false);

  // -- boxes, calls, clipboard -------------------------------------------------------

  const openCallee = useCallback(async (nid: string) => {
    const n = graph?.nodes.find((x) => x.id === nid);
    if (!n || n.type !== "Call") return;
    const s = useEditor.getState();
    if (s.hist.present.graphs.some((g) => g.id === n.graph)) {
      enter(n.graph);
      window.setTimeout(() => void flow.fitView(FIT), 50);
    } else if (s.programs.some((p) => p.name === n.graph)) {
      if (isDirty(s) && !window.confirm("This program has unsaved changes (kept as a draft). Open the callee?")) return;
      pushCrumb();
      await files.open(n.graph, "main", true);
    } else flash(`'${n.graph}' is neither a graph of this program nor a saved program.`);
  }, [graph, enter, pushCrumb, files, flash, flow]);

  const back = useCallback(async (i: number) => {
    const target = popCrumbs(i);
    if (target.name === useEditor.getState().name) showGraph(target.gid);
    else await files.open(target.name, target.gid, true);
  }, [popCrumbs, showGraph, files]);

  const copySelection = useCallback(() => {
    const s = useEditor.getState();
    const ids = [...s.selection].filter((x) => !x.includes(":") && x !== START);
    if (!ids.length) return;
    localStorage.setItem(CLIP, JSON.stringify(copy(s.hist.present, s.gid, ids)));
    flash(`Copied ${ids.length} box${ids.length > 1 ? "es" : ""}.`);
  }, [flash]);

  const pasteClip = useCallback(() => {
    const raw = localStorage.getItem(CLIP);
    if (!raw) return;
    let made: string[] = [];
    edit((x) => { const [d, ids] = paste(x, useEditor.getState().gid, JSON.parse(raw) as Clip); made = ids; return d; });
    select(made);
  }, [edit, select]);

  const fromSelection = useCallback(async () => {
    const s = useEditor.getState();
    const ids = [...s.selection].filter((x) => !x.includes(":") && x !== START);
    if (!ids.length) { flash("Select the boxes to make a program of first."); return; }
    const n = window.prompt("Name of the new program (letters, digits, _):");
    if (!n) return;
    try {
      await api.save(n, extractProgram(s.hist.present, s.gid, ids, n), null, true);
      await refreshLists();
      const pos = s.hist.present.layout[s.gid]?.[ids[0]] ?? { x: 0, y: 0 };
      addAt({ type: "Call", graph: n }, { x: pos.x, y: pos.y + 220 });
      flash(`Made program ${n}; a Call to it was added.`);
    } catch (e) { fail(e); }
  }, [addAt, flash, fail]);

  const layout = useCallback(() => edit((x) => autoLayout(x, useEditor.getState().gid)), [edit]);
  /** A comment frame around the selected boxes, or at `at` when none is selected. */
  const group = useCallback((at?: { x: number; y: number }) => {
    const s = useEditor.getState();
    const ids = [...s.selection].filter((x) => !x.includes(":") && x !== START);
    let index = 0;
    edit((d) => { const [out, i] = addFrame(d, s.gid, frameAround(d, s.gid, ids, "", at)); index = i; return out; });
    select([`${FRAME}${index}`]);
  }, [edit, select]);
  const onExport = useCallback(async (format: "svg" | "png" | "json") => {
    try {
      if (format === "json") exportProgram({ ...useEditor.getState().hist.present, name: name || "untitled" });
      else await exportGraph(format, flow.getNodes(), `${name || "untitled"}-${gid}`);
    } catch (e) { fail(e); }
  }, [flow, name, gid, fail]);

  // -- quick-add -----------------------------------------------------------------------

  const palette = useMemo(() => (registry ? paletteItems(registry, name, doc.graphs.map((g) => g.id)) : []), [registry, name, doc.graphs]);
  const canvasRef = useRef<HTMLElement | null>(null);
  const quickAddHere = useCallback(() => {
    const r = canvasRef.current?.getBoundingClientRect();
    const screen = r ? { x: r.left + r.width / 2 - 120, y: r.top + 80 } : { x: 300, y: 200 };
    set({ quick: { screen, at: flow.screenToFlowPosition({ x: screen.x, y: screen.y + 40 }) } });
  }, [flow, set]);

  const menuCommands: MenuCommands = useMemo(() => ({
    openCallee: (nid) => void openCallee(nid), copySelection, pasteClip, quickAddAt: (at, screen) => set({ quick: { at, screen } }),
    layout, fit: () => void flow.fitView(FIT), group,
  }), [openCallee, copySelection, pasteClip, set, layout, flow, group]);

  useShortcuts({ save: () => void files.save(), copySelection, pasteClip, quickAdd: quickAddHere, group: () => group() });

  // -- the side panels -----------------------------------------------------------------

  const selectedNode = selection.size === 1 ? graph?.nodes.find((n) => selection.has(n.id)) ?? null : null;
  const only = selection.size === 1 ? [...selection][0] : "";
  const selectedFrame = isFrame(only) ? Number(only.slice(FRAME.length)) : null;
  const showProblem = (p: Problem) => {
    const s = useEditor.getState();
    if (p.graph && p.graph !== s.gid && s.hist.present.graphs.some((g) => g.id === p.graph)) showGraph(p.graph);
    if (p.node) {
      select([p.node]);
      const pos = s.hist.present.layout[p.graph ?? s.gid]?.[p.node];
      if (pos) void flow.setCenter(pos.x + 100, pos.y + 50, { zoom: 1.1, duration: 300 });
    }
  };

  if (!registry) return <div className="loading">Loading RoboFlow…{message && <p className="error">{message}</p>}</div>;

  return (
    <div className="app">
      <Toolbar files={files} onBack={(i) => void back(i)} onLayout={layout} onExtract={() => void fromSelection()} onExport={(f) => void onExport(f)} onImport={() => setImporting(true)} />
      <DraftBanner files={files} />
      <main>
        <aside className="left" aria-label="palette">
          <Palette groups={palette} onAdd={(s) => addAt(s)} />
        </aside>
        <Canvas section={canvasRef} palette={palette} commands={menuCommands} />
        <aside className="right" aria-label="inspector, problems and debugger">
          <details open>
            <summary>Box</summary>
            {selectedFrame !== null ? <FrameInspector index={selectedFrame} /> : <Inspector key={selectedNode?.id ?? ""} node={selectedNode} registry={registry} graphs={doc.graphs.map((g) => g.id)}
              onParams={(p, field) => selectedNode && edit((x) => setParams(x, gid, selectedNode.id, p), `params:${gid}:${selectedNode.id}:${field}`)}
              checkName={(to) => (selectedNode ? renameProblem(doc, gid, selectedNode.id, to) : null)}
              onRename={(to) => { if (selectedNode) { edit((x) => renameNode(x, gid, selectedNode.id, to)); select([to]); } }}
              outcomes={selectedNode ? outcomes[`${gid}.${selectedNode.id}`] ?? [] : []}
              onOutcomes={(names) => selectedNode && void setOutcomes(gid, selectedNode.id, names)}
              boxes={graph?.nodes.map((n) => n.id) ?? []}
              onWire={(i, target) => selectedNode && edit((x) => connect(x, gid, selectedNode.id, i, target))}
              onCallee={(g) => selectedNode && edit((x) => ({ ...x, graphs: x.graphs.map((gr) => gr.id !== gid ? gr : { ...gr, nodes: gr.nodes.map((n) => n.id === selectedNode.id && n.type === "Call" ? { ...n, graph: g } : n) }) }))} />}
          </details>
          <details>
            <summary>Variables of {gid}</summary>
            <VariablesPanel />
          </details>
          <details open>
            <summary>Problems ({problems.length})</summary>
            <ProblemList problems={problems} onShow={showProblem} />
          </details>
          <details>
            <summary data-testid="check-summary-toggle">Check</summary>
            <CheckPanel />
          </details>
          <details open>
            <summary>Debugger</summary>
            <Controls session={session} teaching={teaching} state={sstate} choice={choice} scenes={scenes} ownScenes={ownScenes} onChoice={(c) => set({ choice: c })}
              onStart={() => void startRun()} onTeach={() => void startTeaching()} onCommand={(c) => void command(c)} onStop={() => void stopSession()}
              onRewind={(k) => void command("rewind", { step: k })}
              onPreview={choice.kind === "sim" ? (scope) => void previewNext(scope) : undefined} />
            <CallStack state={sstate} onOpen={(g) => doc.graphs.some((x) => x.id === g) && showGraph(g)} />
            <Variables state={sstate} />
            {session && choice.kind === "sim" && (
              <RobotView session={session} version={frame} state={sstate ?? ({ world: teachState ?? {} } as unknown as SessionState)}
                onLook={(u, v) => void teach("look_at_pixel", { u, v }).catch(fail)}
                onPick={(u, v) => void pickAt(u, v)} />
            )}
            {session && choice.kind === "sim" && (
              <TeachPanel state={teachState} actions={registry.library.actions} headPoses={registry.library.head_poses} call={teach}
                onAddBox={(spec) => addAt(spec)}
                onMakeProgram={(n) => void makeProgram(n, (p) => files.open(p))}
                onSaved={(what) => { flash(`Saved ${what}.`); void refreshLists(); }} />
            )}
            {session && !teaching && <Trace records={trace} />}
          </details>
          <details>
            <summary>Versions</summary>
            <HistoryPanel files={files} />
          </details>
          <details>
            <summary>.rf text</summary>
            <pre className="rf" data-testid="rf-text">{rf}</pre>
          </details>
        </aside>
      </main>
      {help && <Help onClose={() => set({ help: false })} />}
      <ConflictDialog files={files} />
      {importing && <ImportDialog onClose={() => setImporting(false)} />}
    </div>
  );
}
