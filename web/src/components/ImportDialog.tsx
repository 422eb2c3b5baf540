// Import: paste, or open a file of, a program as .rf text or as its JSON file.
// It replaces the open program's graphs as one edit (one undo brings the old
// ones back); nothing is saved until Save.

import { useState } from "react";
import { ApiError, api } from "../api";
import { useEditor } from "../store";
import type { ProgramFile } from "../types";

/** The program a text holds: JSON (a program file) or .rf text. */
async function programOf(text: string, name: string): Promise<ProgramFile> {
  const t = text.trim();
  if (t.startsWith("{")) {
    let data: unknown;
    try { data = JSON.parse(t); } catch (e) { throw new Error(`this is not JSON: ${(e as Error).message}`, { cause: e }); }
    const doc = data as ProgramFile;
    if (!doc || !Array.isArray(doc.graphs)) throw new Error("this JSON is not a program file: it has no graphs list");
    const unreadable = (await api.validate(doc, { library: false })).problems.filter((p) => p.code === "E000");
    if (unreadable.length) throw new Error(unreadable.map((p) => p.message).join("\n"));
    return { format_version: doc.format_version ?? 1, name, graphs: doc.graphs, layout: doc.layout ?? {}, metadata: doc.metadata ?? {} };
  }
  return { ...(await api.fromRf(t, name)), name };
}

export function ImportDialog({ onClose }: { onClose: () => void }) {
  const [text, setText] = useState("");
  const [error, setError] = useState<string | null>(null);
  const run = async () => {
    const { name, edit, showGraph, flash } = useEditor.getState();
    try {
      const doc = await programOf(text, name);
      edit((d) => ({ ...doc, metadata: { ...d.metadata, ...doc.metadata } }));
      showGraph(doc.graphs[0].id);
      flash(`Imported ${doc.graphs.length} graph${doc.graphs.length > 1 ? "s" : ""} into ${name}: Save to keep them, Undo to go back.`);
      onClose();
    } catch (e) {
      const problems = e instanceof ApiError ? e.problems.map((p) => `${p.code}: ${p.message}`) : [];
      setError([e instanceof Error ? e.message : String(e), ...problems].join("\n"));
    }
  };
  return (
    <div className="overlay" data-testid="import" role="dialog" aria-modal="true" aria-labelledby="import-title">
      <div className="dialog">
        <h2 id="import-title">Import a program</h2>
        <p>Paste .rf text or a program's JSON file, or open one. It replaces this program's graphs (Undo brings them back).</p>
        <textarea rows={10} cols={60} value={text} data-testid="import-text" aria-label="program text" onChange={(e) => setText(e.target.value)}
          placeholder={"main {\n  look -> Op(LookAt(pan=0.0, tilt=0.6), [done])\n  done -> Success\n}"} />
        <input type="file" accept=".rf,.json,text/plain,application/json" data-testid="import-file" aria-label="open a file"
          onChange={async (e) => { const f = e.target.files?.[0]; if (f) setText(await f.text()); }} />
        {error && <p className="error" data-testid="import-error" role="alert">{error}</p>}
        <div className="row">
          <button className="primary" data-testid="import-go" disabled={!text.trim()} onClick={() => void run()}>Import</button>
          <button onClick={onClose}>Cancel</button>
        </div>
      </div>
    </div>
  );
}
