// Teaching the simulated robot from the editor (programming by demonstration):
// look where you click in the camera image, drive the base, jog the gripper,
// save head poses, locations, key poses and actions, and record a whole run to
// make its default program.

import { useState } from "react";
import { ApiError } from "./api";
import { DescriptionText, PropertiesField } from "./components/CriteriaFields";
import type { NewNode } from "./doc";
import { highlightOf } from "./hooks/outline";
import { useEditor, type Picked, type Witness } from "./store";
import type { Criteria, Properties, Relation, TeachState } from "./types";


type Call = (command: string, body?: Record<string, unknown>) => Promise<{ result?: unknown; state?: TeachState } | null>;

/** How many landmarks a saved action has (the library entry the server answers). */
function landmarksOf(action: unknown): number {
  const marks = (action as { landmarks?: unknown[] } | undefined)?.landmarks;
  return Array.isArray(marks) ? marks.length : 0;
}

const STEP = 0.02; // m per gripper jog
const TURN = 0.1; // rad per gripper jog

const text = (r: Relation) => `${r.negated ? "not " : ""}${r.relation.replace("_", " ")}${r.relation === "near" ? ` (within ${Math.round((r.within ?? 0.15) * 100)} cm)` : ""}`;

/** A Detect being made from an object clicked in the camera image: the properties
 *  that matter and the relations that held, ticked by the user; what fits now is
 *  outlined in the camera view at each change; then it becomes a Detect box. */
function DetectDraft({ picked, call, onAddBox, onClose }: {
  picked: Picked; call: Call; onAddBox: (spec: NewNode) => void; onClose: () => void;
}) {
  const [props, setProps] = useState<Properties | null>(null);
  const [kept, setKept] = useState<boolean[]>(() => picked.relations.map(() => false));
  const [found, setFound] = useState<string[] | null>(null);
  const params = (p: Properties | null, k: boolean[]) => {
    const object = { ...picked.description, ...(p ? { properties: p } : {}) };
    const where = picked.relations.filter((_, i) => k[i]).map((w) => w.relation);
    return { object, ...(where.length ? { where: [where] } : {}) };
  };
  const check = async (p: Properties | null, k: boolean[]) => {
    const out = await call("detect", params(p, k));
    const got = (out?.result as { found?: string[] } | undefined)?.found ?? [];
    setFound(got);
    const lit: Witness[] = picked.relations.filter((_, i) => k[i]);
    useEditor.getState().set({ highlight: highlightOf(got.filter((o) => o === picked.object).map((o) => ({ object: o, relations: lit }))) });
  };
  return (
    <div className="detect-draft" data-testid="detect-draft">
      <div><b>{picked.object}</b> <DescriptionText d={picked.description} /></div>
      <PropertiesField value={props} testid="pick-properties" onChange={(p) => { setProps(p); void check(p, kept); }} />
      {picked.relations.length > 0 && (
        <fieldset className="where" data-testid="pick-relations">
          <legend>where it is now (tick what must hold)</legend>
          {picked.relations.map((w, i) => (
            <label key={i} className="property">
              <input type="checkbox" checked={kept[i]} data-testid={`pick-relation-${w.relation.relation}-${w.object}`}
                onChange={(e) => { const k = kept.map((x, j) => (j === i ? e.target.checked : x)); setKept(k); void check(props, k); }} />
              {text(w.relation)} {w.object} {typeof w.relation.to !== "string" && <DescriptionText d={w.relation.to} />}
            </label>
          ))}
        </fieldset>
      )}
      {found !== null && <div className="muted" data-testid="pick-found">{found.length ? `fits now: ${found.join(", ")}` : "nothing fits now"}</div>}
      <div className="row">
        <button data-testid="add-detect" onClick={() => { onAddBox({ type: "Op", opType: "Detect", params: params(props, kept), outcomes: 2 }); onClose(); }}>Add Detect box</button>
        <button onClick={onClose}>Cancel</button>
      </div>
    </div>
  );
}

/** The relations that held of each landmark when the demonstration began, proposed
 *  at save: on and in ticked, near not; the kept ones are saved with the action. */
function SaveActionDialog({ proposed, onSave, onCancel }: {
  proposed: Record<string, Witness[]>; onSave: (name: string, criteria: Record<string, Criteria>) => void; onCancel: () => void;
}) {
  const [name, setName] = useState("");
  const [kept, setKept] = useState<Record<string, boolean[]>>(() =>
    Object.fromEntries(Object.entries(proposed).map(([lm, ws]) => [lm, ws.map((w) => w.relation.relation !== "near")])));
  const criteria = (): Record<string, Criteria> => Object.fromEntries(Object.entries(proposed).flatMap(([lm, ws]) => {
    const where = ws.filter((_, i) => kept[lm][i]).map((w) => w.relation);
    return where.length ? [[lm, { where: [where] } as Criteria]] : [];
  }));
  const any = Object.values(proposed).some((ws) => ws.length);
  return (
    <div className="detect-draft" data-testid="save-action-dialog">
      <label className="field"><span>action name (letters, digits, _)</span>
        <input value={name} data-testid="action-name" onChange={(e) => setName(e.target.value)} autoFocus /></label>
      {any ? Object.entries(proposed).map(([lm, ws]) => ws.length > 0 && (
        <fieldset key={lm} className="where" data-testid={`proposed-${lm}`}>
          <legend>{lm} was… (keep what must hold when it is replayed)</legend>
          {ws.map((w, i) => (
            <label key={i} className="property">
              <input type="checkbox" checked={kept[lm][i]} data-testid={`keep-${lm}-${w.relation.relation}-${w.object}`}
                onChange={(e) => setKept({ ...kept, [lm]: kept[lm].map((x, j) => (j === i ? e.target.checked : x)) })} />
              {text(w.relation)} {typeof w.relation.to === "string" ? `landmark ${w.relation.to}` : <DescriptionText d={w.relation.to} />} ({w.object})
            </label>
          ))}
        </fieldset>
      )) : <p className="muted">No relation held between the landmarks and other objects seen.</p>}
      <div className="row">
        <button className="primary" data-testid="save-action-confirm" disabled={!name} onClick={() => onSave(name, criteria())}>Save action</button>
        <button onClick={onCancel}>Cancel</button>
      </div>
    </div>
  );
}

export function TeachPanel({ state, actions, headPoses, call, onMakeProgram, onSaved, onAddBox }: {
  state: TeachState | null;
  actions: string[];
  headPoses: string[];
  call: Call;
  onMakeProgram: (name: string) => void;
  onSaved: (what: string) => void;
  onAddBox: (spec: NewNode) => void;
}) {
  const picked = useEditor((s) => s.picked);
  const picking = useEditor((s) => s.picking);
  const set = useEditor((s) => s.set);
  const [pose, setPose] = useState("");
  const [proposed, setProposed] = useState<Record<string, Witness[]> | null>(null);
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
        <select value={pose} data-testid="head-pose" aria-label="head pose" onChange={(e) => setPose(e.target.value)}>
          <option value="">head pose…</option>
          {headPoses.map((h) => <option key={h} value={h}>{h}</option>)}
        </select>
        <button data-testid="look-at-pose" disabled={!pose} onClick={() => void run("look_at_pose", { name: pose })}>Look</button>
        <button data-testid="save-head-pose" onClick={() => named("save_head_pose", "head pose")}>Save head pose…</button>
      </div>
      <div className="row">
        <b>Detect</b>
        <button data-testid="pick-object" aria-pressed={picking} onClick={() => set({ picking: !picking, picked: null, highlight: null })}>
          {picking ? "Click an object in the camera image…" : "Pick an object"}
        </button>
      </div>
      {picked && <DetectDraft key={`${picked.object}:${picked.description.size.join()}`} picked={picked} call={call} onAddBox={onAddBox}
        onClose={() => set({ picked: null, highlight: null })} />}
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
            <button data-testid="save-action" onClick={() => void (async () => {
              try {
                const out = await call("propose_relations");
                setProposed((out?.result ?? {}) as Record<string, Witness[]>);
              } catch (e) { setNote(e instanceof ApiError ? e.detail : String(e)); }
            })()}>Save action…</button>
          </div>
          {proposed && <SaveActionDialog proposed={proposed} onCancel={() => setProposed(null)}
            onSave={(name, criteria) => { setProposed(null); void run("save_action", { name, criteria }, `action ${name}`); }} />}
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
