// The program's versions, kept by the server at every save: list them, show what
// a version differs from the document as it is now (a line diff of the .rf
// text, by jsdiff), and restore one (a new version; nothing is lost).

import { diffLines } from "diff";
import { useState } from "react";
import { api } from "../api";
import type { ProgramFileCommands } from "../hooks/useProgramFile";
import { isDirty, useEditor } from "../store";

type Version = { version: number; etag: string; current: boolean };

export function HistoryPanel({ files }: { files: ProgramFileCommands }) {
  const name = useEditor((s) => s.name);
  const rf = useEditor((s) => s.rf);
  const [versions, setVersions] = useState<Version[] | null>(null);
  const [shown, setShown] = useState<{ version: number; rf: string } | null>(null);
  const { fail, flash } = useEditor.getState();
  const list = async () => {
    try { setVersions((await api.history(name)).reverse()); setShown(null); } catch (e) { fail(e); }
  };
  const show = async (v: number) => {
    try {
      const saved = await api.version(name, v);
      setShown({ version: v, rf: (await api.convert(saved.program)).rf });
    } catch (e) { fail(e); }
  };
  const restore = async (v: number) => {
    const s = useEditor.getState();
    if (isDirty(s) && !window.confirm("Your unsaved changes stay in the draft, and the editor opens the restored version. Go on?")) return;
    try {
      await api.restore(name, v, s.etag);
      await files.open(name, s.gid, true);
      flash(`Restored version ${v} of ${name}, as a new version.`);
      await list();
    } catch (e) { fail(e); }
  };
  return (
    <div className="history" data-testid="history">
      <button data-testid="history-list" onClick={() => void list()}>{versions ? "Refresh" : "Show versions"}</button>
      {versions && (
        <ul>
          {versions.map((v) => (
            <li key={v.version}>
              <button className="link" data-testid={`version-${v.version}`} onClick={() => void show(v.version)}>
                version {v.version}{v.current ? " (saved now)" : ""}
              </button>
              {!v.current && <button data-testid={`restore-${v.version}`} onClick={() => void restore(v.version)}>Restore</button>}
            </li>
          ))}
        </ul>
      )}
      {shown && (
        <figure>
          <figcaption>version {shown.version} against the program as it is now (− in it, + now)</figcaption>
          <pre className="diff" data-testid="history-diff">
            {diffLines(shown.rf, rf).map((part, i) => (
              <span key={i} className={part.added ? "added" : part.removed ? "removed" : ""}>
                {part.value.split("\n").filter((l, j, all) => l || j < all.length - 1).map((l) => `${part.added ? "+" : part.removed ? "−" : " "} ${l}\n`).join("")}
              </span>
            ))}
          </pre>
        </figure>
      )}
    </div>
  );
}
