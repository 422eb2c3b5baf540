// Teaching the simulated robot from the editor (programming by demonstration):
// look where you click in the camera image, drive the base, jog the gripper,
// save head poses, locations, key poses and actions, and record a whole run to
// make its default program.

import { useState } from "react";
import { ApiError } from "./api";
import type { TeachState } from "./types";


type Call = (command: string, body?: Record<string, unknown>) => Promise<{ result?: unknown; state?: TeachState } | null>;

/** How many landmarks a saved action has (the library entry the server answers). */
function landmarksOf(action: unknown): number {
  const marks = (action as { landmarks?: unknown[] } | undefined)?.landmarks;
  return Array.isArray(marks) ? marks.length : 0;
}

const STEP = 0.02; // m per gripper jog
const TURN = 0.1; // rad per gripper jog

export function TeachPanel({ state, actions, call, onMakeProgram, onSaved }: {
  state: TeachState | null;
  actions: string[];
  call: Call;
  onMakeProgram: (name: string) => void;
  onSaved: (what: string) => void;
}) {
  const [side, setSide] = useState("r");
  const [replay, setReplay] = useState("");
  const [note, setNote] = useState<string | null>(null);
  const [busy, setBusy] = useState(false); // one command at a time: the robot does one thing
  const run = async (command: string, body: Record<string, unknown> = {}, saved?: string) => {
    setBusy(true);
    try {
      const out = await call(command, body);
      if (command === "jog_arm" || command === "move_gripper_to") setNote(out?.result ? null : "out of reach, or the arm would run into something there: it stays where it is");
      else if (command === "replay") setNote(`replay: ${String(out?.result)}`);
      else if (command === "start_action" && Array.isArray(out?.result) && !out.result.length) {
        setNote("The head sees nothing to relate the poses to, so they will be relative to the robot's base. To demonstrate on things, point the head at them first (click the camera image, or Look), then start again.");
      } else if (command === "save_action" && !landmarksOf(out?.result)) {
        setNote(`⚠ ${String(body.name)} was saved with no landmarks: its poses are relative to the robot's base, so it does the same motion wherever the things are. Demonstrate it again with them in view to have it find them.`);
      } else setNote(null);
      if (saved) onSaved(saved);
    } catch (e) {
      setNote(e instanceof ApiError ? e.detail : String(e));
    } finally {
      setBusy(false);
    }
  };
  const named = (command: string, what: string) => {
    const name = window.prompt(`Name of the ${what} (letters, digits, _):`);
    if (name) void run(command, { name }, `${what} ${name}`);
  };
  const demo = state?.demonstrating;
  return (
    <fieldset className="teach" data-testid="teach-panel" disabled={busy} aria-busy={busy}>
      <p className="muted">Click the camera image to look there.</p>
      <div className="row">
        <b>Look</b>
        <button data-testid="save-head-pose" onClick={() => named("save_head_pose", "head pose")}>Save head pose…</button>
      </div>
      <div className="row">
        <b>Drive</b>
        <button data-testid="drive-forward" title="forward" onClick={() => void run("drive", { forward: 1 })}>▲</button>
        <button data-testid="drive-back" title="back" onClick={() => void run("drive", { forward: -1 })}>▼</button>
        <button data-testid="drive-left" title="strafe left" onClick={() => void run("drive", { left: 1 })}>◀</button>
        <button data-testid="drive-right" title="strafe right" onClick={() => void run("drive", { left: -1 })}>▶</button>
        <button data-testid="turn-left" title="turn left" onClick={() => void run("drive", { turn: 1 })}>⟲</button>
        <button data-testid="turn-right" title="turn right" onClick={() => void run("drive", { turn: -1 })}>⟳</button>
        <button data-testid="save-location" onClick={() => named("save_location", "location")}>Save location…</button>
      </div>
      {state?.base && <div className="muted" data-testid="base-pose">base at x {state.base.x.toFixed(2)}, y {state.base.y.toFixed(2)}, yaw {state.base.yaw.toFixed(2)}</div>}
      <div className="row">
        <b>Manipulate</b>
        <select value={side} onChange={(e) => setSide(e.target.value)} disabled={!!demo}>
          <option value="r">right arm</option>
          <option value="l">left arm</option>
        </select>
        {!demo
          ? <button data-testid="start-action" onClick={() => void run("start_action", { side })}>Start demonstrating</button>
          : <span className="muted">{demo.poses} pose{demo.poses === 1 ? "" : "s"} saved</span>}
      </div>
      {demo && (
        <>
          <div className="jog">
            {(["x", "y", "z"] as const).map((axis) => (
              <span key={axis}>
                <button data-testid={`jog-${axis}-`} onClick={() => void run("jog_arm", { [`d${axis}`]: -STEP })}>{axis}−</button>
                <button data-testid={`jog-${axis}+`} onClick={() => void run("jog_arm", { [`d${axis}`]: STEP })}>{axis}+</button>
              </span>
            ))}
            {(["roll", "pitch", "yaw"] as const).map((axis) => (
              <span key={axis}>
                <button data-testid={`jog-${axis}-`} onClick={() => void run("jog_arm", { [`d${axis}`]: -TURN })}>{axis}−</button>
                <button data-testid={`jog-${axis}+`} onClick={() => void run("jog_arm", { [`d${axis}`]: TURN })}>{axis}+</button>
              </span>
            ))}
          </div>
          <div className="row">
            <button data-testid="gripper-open" onClick={() => void run("gripper", { open: true })}>Open</button>
            <button data-testid="gripper-close" onClick={() => void run("gripper", { open: false })}>Close</button>
            <button data-testid="save-pose" onClick={() => void run("save_pose")}>Save pose</button>
            <button data-testid="save-action" onClick={() => named("save_action", "action")}>Save action…</button>
          </div>
        </>
      )}
      <div className="row">
        <select value={replay} onChange={(e) => setReplay(e.target.value)} data-testid="replay-action">
          <option value="">action to replay…</option>
          {actions.map((a) => <option key={a} value={a}>{a}</option>)}
        </select>
        <button data-testid="replay" disabled={!replay} onClick={() => void run("replay", { name: replay })}>Replay</button>
      </div>
      <div className="row">
        <label><input type="checkbox" data-testid="record" checked={!!state?.recording}
          onChange={(e) => void run("set_recording", { on: e.target.checked })} /> record a run</label>
        <button data-testid="make-program" disabled={!state?.run?.length}
          onClick={() => { const n = window.prompt("Name of the program to make from the run:"); if (n) onMakeProgram(n); }}>Make program…</button>
      </div>
      {!!state?.run?.length && (
        <ol className="run" data-testid="run">
          {state.run.map((op, i) => <li key={i}>{op.type}({Object.entries(op.params).map(([k, v]) => `${k}=${JSON.stringify(v)}`).join(", ")})</li>)}
        </ol>
      )}
      {note && <div className="note" data-testid="teach-note">{note}</div>}
    </fieldset>
  );
}
