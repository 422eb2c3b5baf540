// The toolbar: which program, its file commands, undo and redo, layout, the way
// into the graph shown (breadcrumbs), its graphs (new, rename, delete) and the
// last message.

import type { ProgramFileCommands } from "../hooks/useProgramFile";
import { deleteShownGraph, newGraph, renameShownGraph } from "../hooks/graphCommands";
import { isDirty, useEditor } from "../store";

export function Toolbar({ files, onBack, onLayout, onExtract, onExport, onImport }: {
  files: ProgramFileCommands;
  onBack: (i: number) => void;
  onLayout: () => void;
  onExtract: () => void;
  onExport: (format: "svg" | "png" | "json") => void;
  onImport: () => void;
}) {
  const name = useEditor((s) => s.name);
  const programs = useEditor((s) => s.programs);
  const dirty = useEditor(isDirty);
  const canUndo = useEditor((s) => s.hist.past.length > 0);
  const canRedo = useEditor((s) => s.hist.future.length > 0);
  const crumbs = useEditor((s) => s.crumbs);
  const gid = useEditor((s) => s.gid);
  const graphs = useEditor((s) => s.hist.present.graphs);
  const message = useEditor((s) => s.message);
  const { undo, redo, showGraph, set } = useEditor.getState();
  return (
    <header>
      <strong className="logo">RoboFlow</strong>
      <select value={name} data-testid="program-select" aria-label="program" onChange={(e) => void files.open(e.target.value)}>
        {!programs.some((p) => p.name === name) && <option value={name}>{name || "—"}</option>}
        {programs.map((p) => <option key={p.name} value={p.name}>{p.name}{p.valid === false ? " (has problems)" : ""}</option>)}
      </select>
      <button data-testid="new" onClick={() => void files.newProgram()}>New</button>
      <button data-testid="save" className={dirty ? "primary" : ""} onClick={() => void files.save()} aria-label={dirty ? "save (unsaved changes)" : "save"}>{dirty ? "Save*" : "Save"}</button>
      <button data-testid="rename" onClick={() => void files.renameProgram()}>Rename</button>
      <button data-testid="delete" onClick={() => void files.deleteProgram()}>Delete</button>
      <span className="sep" />
      <button data-testid="undo" disabled={!canUndo} onClick={undo}>Undo</button>
      <button data-testid="redo" disabled={!canRedo} onClick={redo}>Redo</button>
      <button data-testid="layout" onClick={onLayout}>Auto-layout</button>
      <button data-testid="extract" onClick={onExtract}>Program from selection</button>
      <button data-testid="import-button" onClick={onImport}>Import…</button>
      <select data-testid="export" aria-label="export" value="" onChange={(e) => { if (e.target.value) onExport(e.target.value as "svg" | "png" | "json"); }}>
        <option value="">Export…</option>
        <option value="svg">graph as SVG</option>
        <option value="png">graph as PNG</option>
        <option value="json">program as JSON</option>
      </select>
      <button data-testid="help-button" aria-label="keyboard shortcuts" onClick={() => set({ help: true })}>?</button>
      <nav className="crumbs" data-testid="breadcrumb" aria-label="where this graph is">
        {crumbs.map((c, i) => <a key={i} href="#" onClick={(e) => { e.preventDefault(); onBack(i); }}>{c.name}/{c.gid}</a>)}
        <span>{name}/{gid}</span>
        {graphs.length > 1 && (
          <select value={gid} data-testid="graph-select" aria-label="graph" onChange={(e) => showGraph(e.target.value)}>
            {graphs.map((g) => <option key={g.id} value={g.id}>{g.id}</option>)}
          </select>
        )}
        <button data-testid="new-graph" title="a new graph of this program, to call from a Call box" onClick={newGraph}>+ graph</button>
        {gid !== graphs[0]?.id && (
          <>
            <button data-testid="rename-graph" title={`rename graph ${gid}; its Calls follow`} onClick={renameShownGraph}>Rename graph</button>
            <button data-testid="delete-graph" title={`delete graph ${gid}`} onClick={deleteShownGraph}>Delete graph</button>
          </>
        )}
      </nav>
      {message && <span className="message" data-testid="message" role="status">{message}</span>}
    </header>
  );
}
