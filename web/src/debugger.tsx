// The debugger panel: world and scene, the stepping controls, the rewind slider,
// the call stack, the trace and a timeline, and the live robot view.

import { lazy, Suspense, useMemo, useState } from "react";
import { useEditor, type Highlight } from "./store";
import { api } from "./api";
import type { Detection, SessionState, TraceRecord } from "./types";
// three.js is half the editor's code: loaded when a sim session first shows its place
const View3D = lazy(() => import("./components/View3D").then((m) => ({ default: m.View3D })));

/** ``speed``: at most that many simulated seconds a second (1: the real PR2's
 *  pace, to watch it); null: as fast as the simulator can */
export type WorldChoice = { kind: "dry" | "sim"; scene: string; seed: number; speed?: number | null };

const sceneOption = (s: { name: string; description: string }) => <option key={s.name} value={s.name} title={s.description}>{s.name}</option>;

const SPEEDS: [string, number | null][] = [["fastest", null], ["real time", 1], ["2×", 2], ["½×", 0.5]];

export function Controls({ session, teaching, state, choice, scenes, ownScenes = [], onChoice, onStart, onTeach, onCommand, onStop, onRewind, onPreview }: {
  session: string | null;
  teaching: boolean;
  onTeach: () => void;
  state: SessionState | null;
  choice: WorldChoice;
  scenes: { name: string; description: string }[];
  /** the open program's scenes (its scenarios'), listed first */
  ownScenes?: string[];
  onChoice: (c: WorldChoice) => void;
  onStart: () => void;
  onCommand: (cmd: string) => void;
  onStop: () => void;
  onRewind: (step: number) => void;
  /** preview the next operation on the simulated robot (absent: the dry world) */
  onPreview?: (scope: "op" | "call") => void;
}) {
  const [rewindTo, setRewindTo] = useState<number | null>(null);
  const running = state?.running ?? false;
  const ended = !!state?.result;
  const steps = state?.steps ?? 0;
  return (
    <div className="controls" data-testid="debugger">
      <div className="row">
        <select value={choice.kind} data-testid="world" disabled={!!session}
          onChange={(e) => onChoice({ ...choice, kind: e.target.value as "dry" | "sim" })}>
          <option value="dry">dry world</option>
          <option value="sim">simulated PR2</option>
        </select>
        {choice.kind === "sim" && (
          <>
            <select value={choice.scene} data-testid="scene" disabled={!!session}
              onChange={(e) => onChoice({ ...choice, scene: e.target.value })}>
              {ownScenes.length ? (
                <>
                  <optgroup label="this program's scenes">{ownScenes.flatMap((n) => scenes.filter((s) => s.name === n)).map(sceneOption)}</optgroup>
                  <optgroup label="other scenes">{scenes.filter((s) => !ownScenes.includes(s.name)).map(sceneOption)}</optgroup>
                </>
              ) : scenes.map(sceneOption)}
            </select>
            <input type="number" className="seed" value={choice.seed} data-testid="seed" disabled={!!session}
              title="seed" onChange={(e) => onChoice({ ...choice, seed: Number(e.target.value) })} />
            <select value={String(choice.speed ?? "")} data-testid="speed" disabled={!!session}
              title="how fast the simulated robot moves: as fast as the simulator can, or at the real PR2's pace to watch it (previews always run fastest)"
              onChange={(e) => onChoice({ ...choice, speed: e.target.value ? Number(e.target.value) : null })}>
              {SPEEDS.map(([label, v]) => <option key={label} value={String(v ?? "")}>{label}</option>)}
            </select>
          </>
        )}
        {!session ? (
          <>
            <button className="primary" data-testid="run" onClick={onStart}>Run</button>
            {choice.kind === "sim" && <button data-testid="teach" onClick={onTeach} title="drive, look and demonstrate actions on the robot">Teach</button>}
          </>
        ) : (
          <button data-testid="stop" onClick={onStop}>{teaching ? "Stop teaching" : "Stop"}</button>
        )}
      </div>
      {session && !teaching && (
        <>
          <div className="row buttons">
            <button data-testid="step" disabled={running || ended} onClick={() => onCommand("step")} title="F10">Step</button>
            <button data-testid="step-over" disabled={running || ended} onClick={() => onCommand("step_over")} title="F11">Over</button>
            <button data-testid="step-out" disabled={running || ended} onClick={() => onCommand("step_out")} title="Shift+F11">Out</button>
            <button data-testid="continue" disabled={running || ended} onClick={() => onCommand("continue")} title="F8">Continue</button>
            <button data-testid="pause" disabled={!running} onClick={() => onCommand("pause")}>Pause</button>
            <button data-testid="restart" disabled={running} onClick={() => onCommand("restart")}>Restart</button>
            {onPreview && (
              <button data-testid="preview" disabled={running || ended || !["Op", "Call"].includes(state?.kind ?? "")}
                onClick={() => onPreview(state?.kind === "Call" ? "call" : "op")}
                title="try the next operation (a Call: to its return) on a copy of the world, and show it as a ghost">Preview</button>
            )}
          </div>
          <div className="row">
            <input type="range" className="rewind" data-testid="rewind" min={0} max={steps} value={rewindTo ?? steps} disabled={running}
              onChange={(e) => setRewindTo(Number(e.target.value))}
              onMouseUp={() => { if (rewindTo !== null && rewindTo !== steps) onRewind(rewindTo); setRewindTo(null); }}
              onKeyUp={() => { if (rewindTo !== null && rewindTo !== steps) onRewind(rewindTo); setRewindTo(null); }} />
            <span className="muted">{rewindTo !== null ? `rewind to ${rewindTo}` : `step ${steps}`}</span>
          </div>
          <div className="status" data-testid="status">
            {state?.error ? <span className="error">{state.error}</span>
              : running ? "running…"
              : state?.result ? <span className={state.result.result}>
                  {state.result.result} after {state.result.steps} steps
                  {state.result.goal !== undefined && ` · goal ${state.result.goal ? "reached" : "not reached"}`}
                  {state.result.error && ` · ${state.result.error}`}
                </span>
              : state?.node ? <>at <code>{state.graph}.{state.node}</code></> : null}
          </div>
        </>
      )}
    </div>
  );
}

export function CallStack({ state, onOpen }: { state: SessionState | null; onOpen: (graph: string) => void }) {
  if (!state?.stack.length) return null;
  return (
    <ol className="stack" data-testid="call-stack">
      {state.stack.map((f, i) => (
        <li key={i} onClick={() => onOpen(f.graph)} data-testid={`frame-${i}`}>
          <code>{f.graph}</code>
          {f.on_success && <span className="muted"> → {f.on_success} / {f.on_failure}</span>}
        </li>
      ))}
    </ol>
  );
}

const OUTCOME_COLOR: Record<string, string> = { success: "#3c9a5f", not_found: "#c9a227", unreachable: "#e8892b", failed: "#c0392b", failure: "#c0392b" };

export function Trace({ records }: { records: TraceRecord[] }) {
  const [filter, setFilter] = useState("");
  const shown = useMemo(() => {
    const f = filter.trim();
    const list = f ? records.filter((r) => `${r.graph}.${r.node} ${r.rule} ${r.outcome ?? ""} ${r.cause ?? ""} ${r.detail ?? ""}`.includes(f)) : records;
    return list.slice(-300);
  }, [records, filter]);
  const ops = records.filter((r) => r.rule === "op");
  return (
    <div className="trace">
      <div className="timeline" data-testid="timeline" title="operations in order, coloured by outcome">
        {ops.slice(-200).map((r) => (
          <span key={r.step} style={{ background: OUTCOME_COLOR[r.outcome ?? ""] ?? "#888" }} title={`${r.step}: ${r.node} → ${r.outcome}${r.detail ? ` (${r.detail})` : ""}`} />
        ))}
      </div>
      <input placeholder="filter the trace (node, rule, outcome, reason)" value={filter} data-testid="trace-filter" onChange={(e) => setFilter(e.target.value)} />
      <table data-testid="trace">
        <thead><tr><th>step</th><th>node</th><th>rule</th><th>outcome</th><th>sim s</th></tr></thead>
        <tbody>
          {shown.map((r) => (
            <tr key={r.step} data-testid={`trace-${r.step}`}>
              <td>{r.step}</td><td><code>{r.graph}.{r.node}</code></td><td>{r.rule}</td>
              <td style={{ color: OUTCOME_COLOR[r.outcome ?? ""] }}>
                {r.outcome ?? ""}{r.forced ? " (forced)" : ""}{r.actual ? ` (followed; the robot's: ${r.actual})` : ""}
                {r.predicted && r.predicted !== (r.outcome ?? r.rule) && (
                  <span className="adapted" data-testid={`adapted-${r.step}`} title="the place changed after the preview, and the program went the way the robot found">
                    {" "}(preview said {r.predicted}: adapted)</span>)}
                {r.detail && <div className="reason" data-testid={`reason-${r.step}`}>{r.cause ? `${r.cause}: ` : ""}{r.detail}</div>}
              </td>
              <td>{r.sim_time !== undefined ? r.sim_time.toFixed(1) : ""}</td>
            </tr>
          ))}
        </tbody>
      </table>
    </div>
  );
}

/** The detections of the last look, outlined on the head image: yellow what an
 *  action's landmark was matched to, green what fits the last Detect (or the
 *  object clicked), white what a hovered criterion lets in, with its relations
 *  drawn to the objects they hold to: an arrow for on and in, a line for near,
 *  dashed for the others (Friedrich et al.'s 3D-icons, on the robot's view). */
function Boxes({ detections, matched, found, highlight }: {
  detections: Detection[]; matched: Record<string, string>; found: string[]; highlight: Highlight | null;
}) {
  const byObject = Object.fromEntries(Object.entries(matched).map(([lm, obj]) => [obj, lm]));
  const boxOf = Object.fromEntries(detections.filter((d) => d.bbox).map((d) => [d.name, d.bbox!]));
  const centre = (name: string) => {
    const b = boxOf[name];
    return b ? [(b[0] + b[2]) / 2, (b[1] + b[3]) / 2] : null;
  };
  const lit = new Set(highlight?.objects ?? []);
  return (
    <>
      {detections.filter((d) => d.bbox).map((d) => {
        const [u0, v0, u1, v1] = d.bbox!;
        const lm = byObject[d.name];
        const cls = ["detection", lm ? "matched" : "", found.includes(d.name) ? "found" : "", lit.has(d.name) ? "lit" : ""].filter(Boolean).join(" ");
        return (
          <div key={d.name} className={cls} data-testid={`detection-${d.name}`}
            style={{ left: `${(u0 / 320) * 100}%`, top: `${(v0 / 240) * 100}%`, width: `${((u1 - u0) / 320) * 100}%`, height: `${((v1 - v0) / 240) * 100}%` }}>
            <span>{d.name}{lm ? ` = ${lm}` : ""}{found[0] === d.name && !lm ? " found" : ""}</span>
          </div>
        );
      })}
      {!!highlight?.links.length && (
        <svg className="relations" viewBox="0 0 320 240" preserveAspectRatio="none" data-testid="relation-icons">
          <defs>
            <marker id="arrow" viewBox="0 0 10 10" refX="9" refY="5" markerWidth="5" markerHeight="5" orient="auto-start-reverse">
              <path d="M 0 0 L 10 5 L 0 10 z" fill="white" />
            </marker>
          </defs>
          {highlight.links.map((l, i) => {
            const a = centre(l.from);
            const b = centre(l.to);
            if (!a || !b) return null;
            const arrow = l.relation === "on" || l.relation === "in";
            return (
              <line key={i} x1={a[0]} y1={a[1]} x2={b[0]} y2={b[1]} data-testid={`relation-${l.relation}-${l.from}-${l.to}`}
                className={`relation-icon ${l.relation}`} strokeDasharray={arrow || l.relation === "near" ? undefined : "4 3"}
                markerEnd={arrow ? "url(#arrow)" : undefined}>
                <title>{`${l.from} ${l.relation.replace("_", " ")} ${l.to}`}</title>
              </line>
            );
          })}
        </svg>
      )}
    </>
  );
}

export function RobotView({ session, version, state, onLook, onPick }: {
  session: string; version: number; state: SessionState | null; onLook?: (u: number, v: number) => void;
  /** while picking, a click picks the object there instead of looking */
  onPick?: (u: number, v: number) => void;
}) {
  const highlight = useEditor((s) => s.highlight);
  const picking = useEditor((s) => s.picking);
  return (
    <div className="robot-view" data-testid="robot-view">
      <Suspense fallback={<p className="muted">loading the 3D view…</p>}>
        <View3D session={session} version={version} state={state} onPick={picking ? onPick : undefined} />
      </Suspense>
      <figure>
        <div className={`camera${picking ? " picking" : ""}`} data-testid="camera-head-view">
          <img src={api.cameraUrl(session, "head", version)} alt="head camera" data-testid="camera-head"
            title={picking ? "click an object to describe it" : "click to look there"}
            onClick={(e) => {
              const r = e.currentTarget.getBoundingClientRect();
              const u = ((e.clientX - r.left) / r.width) * 320;
              const v = ((e.clientY - r.top) / r.height) * 240;
              if (picking && onPick) onPick(u, v); else onLook?.(u, v);
            }} />
          <Boxes detections={state?.world.detections ?? []} matched={state?.world.matched ?? {}}
            found={state?.world.found ?? []} highlight={highlight} />
        </div>
        <figcaption>head camera{picking ? ": click an object" : ""}</figcaption>
      </figure>
      {state?.world.holding && (
        <p className="muted" data-testid="holding">holding: {Object.values(state.world.holding).filter(Boolean).join(", ") || "nothing"}</p>
      )}
    </div>
  );
}

/** The running frame's variables (and its callers'), each value marked where it
 *  differs from the state before (a Set, a Call's arguments). */
export function Variables({ state }: { state: SessionState | null }) {
  const before = useEditor((s) => s.varsBefore);
  const frames = state?.stack ?? [];
  if (!frames.some((f) => f.variables.length)) return null;
  return (
    <div className="frame-variables" data-testid="frame-variables">
      {frames.map((f, i) => f.variables.length > 0 && (
        <table key={i} className={i === 0 ? "head" : ""}>
          <caption>{f.graph}{i === 0 ? " (running)" : ""}</caption>
          <tbody>
            {f.variables.map((v) => {
              const key = `${frames.length - i}:${v.name}`;
              const changed = before !== null && (!(key in before) || before[key] !== v.value);
              return (
                <tr key={v.name} className={changed ? "changed" : ""} data-testid={`var-${f.graph}-${v.name}`} data-changed={changed ? "true" : "false"}>
                  <th title={v.type}>{v.name}</th>
                  <td data-testid={`value-${f.graph}-${v.name}`}>{JSON.stringify(v.value)}</td>
                  <td className="muted">{v.type}</td>
                </tr>
              );
            })}
          </tbody>
        </table>
      ))}
    </div>
  );
}
