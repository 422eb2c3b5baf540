// The Check panel (issue 19): the properties the program keeps (its metadata), a
// check of the program over every outcome of its procedures (the server's
// verify), the verdict of each built-in check and property, and each violation's
// counterexample: marked on the canvas, opened in the debugger with its outcomes
// (the dry world answers them), or tried on the simulated robot (each Op is
// performed, then takes them), so the user sees where the robot would be.

import { useState } from "react";
import { api, type VerifyOut, type Violation } from "../api";
import { startRun, stopSession } from "../hooks/useDebugSession";
import { useEditor } from "../store";
import type { ProgramFile } from "../types";

const CHECK_NAMES: Record<string, string> = {
  reachable: "every box is reached by some run",
  success: "some run ends in success",
  livelock: "no loop runs for ever without an Op",
  error: "no run ends in an error",
};

/** The property texts a document keeps (metadata.properties), texts only. */
export function keptProperties(doc: ProgramFile): string[] {
  const kept = doc.metadata?.properties;
  return Array.isArray(kept) ? kept.filter((t): t is string => typeof t === "string") : [];
}

function withProperties(doc: ProgramFile, properties: string[]): ProgramFile {
  const metadata = { ...doc.metadata };
  if (properties.length) metadata.properties = properties;
  else delete metadata.properties;
  return { ...doc, metadata };
}

export function CheckPanel() {
  const doc = useEditor((s) => s.hist.present);
  const name = useEditor((s) => s.name);
  const chosen = useEditor((s) => s.checkPath);
  const { edit, set, fail, flash, showGraph } = useEditor.getState();
  const [text, setText] = useState("");
  const [busy, setBusy] = useState(false);
  const [report, setReport] = useState<{ of: ProgramFile; out: VerifyOut } | null>(null);
  const properties = keptProperties(doc);

  const check = async () => {
    setBusy(true);
    try {
      const out = await api.verify({ ...doc, name: name || "untitled" });
      setReport({ of: doc, out });
      set({ checkPath: null });
    } catch (e) { fail(e); } finally { setBusy(false); }
  };
  const add = () => {
    const t = text.trim();
    if (!t) return;
    if (properties.includes(t)) { flash("The program keeps that property already."); return; }
    edit((d) => withProperties(d, [...keptProperties(d), t]));
    setText("");
  };
  const show = (v: Violation) => {
    set({ checkPath: v.path });
    const first = v.path[0];
    if (first && first.graph !== useEditor.getState().gid && doc.graphs.some((g) => g.id === first.graph)) showGraph(first.graph);
  };
  const open = async (v: Violation, kind: "dry" | "sim") => {
    show(v);
    if (useEditor.getState().session) await stopSession();
    set({ choice: { ...useEditor.getState().choice, kind } });
    await startRun(v.outcomes);
    set({ checkPath: v.path });
  };

  const stale = report !== null && report.of !== doc;
  const out = report?.out;
  return (
    <div className="check-panel" data-testid="check-panel">
      <ul className="properties">
        {properties.map((p, i) => (
          <li key={p} data-testid={`property-${i}`}>
            <code>{p}</code>
            <button className="icon" title="remove this property" aria-label={`remove property ${p}`} data-testid={`remove-property-${i}`}
              onClick={() => edit((d) => withProperties(d, keptProperties(d).filter((x) => x !== p)))}>×</button>
          </li>
        ))}
        {!properties.length && <li className="muted">No properties kept: the check runs the built-in checks only.</li>}
      </ul>
      <form className="row" onSubmit={(e) => { e.preventDefault(); add(); }}>
        <input value={text} data-testid="new-property" aria-label="a property to keep"
          placeholder="e.g. after Manipulate(open_drawer)=success eventually Manipulate(close_drawer)"
          onChange={(e) => setText(e.target.value)} />
        <button type="submit" data-testid="add-property" disabled={!text.trim()}>Add</button>
      </form>
      <div className="row">
        <button className="primary" data-testid="check" disabled={busy} onClick={() => void check()}
          title="explore every run the outcomes of the procedures allow">{busy ? "Checking…" : "Check"}</button>
        {stale && <span className="muted" data-testid="check-stale">the program changed: check again</span>}
      </div>
      {out && (
        <>
          <p className={out.holds ? "success" : "failure"} data-testid="check-summary">
            {out.holds ? "Everything holds" : `${out.violations.length} problem${out.violations.length === 1 ? "" : "s"}`}
            {" "}over {out.states.toLocaleString()} states ({out.seconds < 1 ? `${Math.round(out.seconds * 1000)} ms` : `${out.seconds.toFixed(1)} s`})
            {!out.complete && " — not all of them: the program has more states than a check explores here"}
          </p>
          <ul className="verdicts">
            {out.verdicts.map((v, i) => (
              <li key={i} data-testid={`verdict-${i}`} className={v.holds ? "holds" : "broken"}>
                <span aria-hidden>{v.holds ? "✓" : "✗"}</span> {v.property ? <code>{v.property}</code> : CHECK_NAMES[v.check] ?? v.check}
              </li>
            ))}
          </ul>
          <ol className="violations">
            {out.violations.map((v, i) => (
              <li key={i} data-testid={`violation-${i}`} className={chosen === v.path ? "chosen" : ""}>
                <div>{v.message}</div>
                {v.path.length > 0 && (
                  <>
                    <div className="muted path" data-testid={`violation-path-${i}`}>
                      {v.path.map((s) => `${s.node}${s.outcome ? ` → ${s.outcome}` : ""}`).join(", ")}
                    </div>
                    <div className="row buttons">
                      <button data-testid={`show-path-${i}`} onClick={() => show(v)} title="mark its boxes and wires on the canvas">Show</button>
                      <button data-testid={`debug-path-${i}`} onClick={() => void open(v, "dry")} title="step through it in the dry world, its outcomes forced">Debug</button>
                      <button data-testid={`try-path-${i}`} onClick={() => void open(v, "sim")} title="run it on the simulated robot: each Op is performed, then takes the counterexample's outcome">Try on robot</button>
                    </div>
                  </>
                )}
              </li>
            ))}
          </ol>
        </>
      )}
    </div>
  );
}
