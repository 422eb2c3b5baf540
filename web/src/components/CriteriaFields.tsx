// The inspector's fields for object selection criteria (issue 18): which properties
// of an object matter, each with its own tolerance slider (the paper's similarity
// slider, one per property); where it must be, as relations to other objects
// (a list of alternatives, each a list of relations that must all hold); and
// which of those that fit to take. Hovering a relation, or a landmark's
// criteria, outlines in the robot view what they let in and draws the relations.

import { useEffect, useState } from "react";
import { api } from "../api";
import { clearOutline, outline, type Asked } from "../hooks/outline";
import { useEditor } from "../store";
import type { Criteria, Description, Detection, Properties, Rank, Relation } from "../types";

export const PROPERTY_LABELS: [keyof Omit<Properties, "open_top">, string, number][] = [
  ["height", "height", 0.15],
  ["width", "width (shorter side)", 0.15],
  ["depth", "depth (longer side)", 0.15],
  ["footprint", "footprint", 0.25],
  ["color", "colour", 0.2],
];
const RELATIONS: Relation["relation"][] = ["on", "in", "near", "left_of", "right_of", "aligned"];
const RANKS: Rank[] = ["nearest", "farthest", "leftmost", "rightmost", "tallest", "shortest", "largest", "smallest"];
const SHAPES = ["box", "cylinder", "open_box", "open_cylinder"];

const cm = (m: number) => `${Math.round(m * 100)}`;

/** "cylinder 7×7×10 cm", with its colour as a swatch. */
export function DescriptionText({ d }: { d: Description }) {
  const [r, g, b] = d.color ?? [0.5, 0.5, 0.5];
  return (
    <span className="description" title={`colour ${d.color?.map((c) => c.toFixed(2)).join(", ")}`}>
      <i className="swatch" style={{ background: `rgb(${r * 255}, ${g * 255}, ${b * 255})` }} />
      {d.shape} {d.size.map(cm).join("×")} cm
    </span>
  );
}

/** A seen object as a description of it (what perception measured). */
export function described(d: Detection): Description {
  return { shape: d.shape, size: (d.size ?? [0.05, 0.05, 0.05]) as [number, number, number], color: (d.color ?? [0.5, 0.5, 0.5]) as [number, number, number], similarity: 0.8 };
}

function relationText(r: Relation) {
  const to = typeof r.to === "string" ? r.to : <DescriptionText d={r.to} />;
  return <>{r.negated ? "not " : ""}{r.relation.replace("_", " ")}{r.relation === "near" ? ` (${cm(r.within ?? 0.15)} cm)` : ""} {to}</>;
}

/** The properties that matter, one checkbox and tolerance slider each. None ticked:
 *  the overall similarity decides. */
export function PropertiesField({ value, onChange, testid }: { value: Properties | null | undefined; onChange: (p: Properties | null) => void; testid: string }) {
  const props: Properties = value ?? { open_top: false };
  const put = (next: Properties) => {
    const kept = Object.fromEntries(Object.entries(next).filter(([, v]) => v !== null && v !== undefined && v !== false));
    onChange(Object.keys(kept).length ? (kept as Properties) : null);
  };
  return (
    <fieldset className="properties" data-testid={testid}>
      <legend>properties that matter</legend>
      {PROPERTY_LABELS.map(([k, label, tol]) => {
        const v = props[k];
        const on = typeof v === "number";
        return (
          <div key={k} className="property">
            <label>
              <input type="checkbox" checked={on} data-testid={`${testid}-${k}`}
                onChange={(e) => put({ ...props, [k]: e.target.checked ? tol : null })} /> {label}
            </label>
            {on && (
              <label className="tolerance">
                <input type="range" min={0.05} max={1} step={0.05} value={v} data-testid={`${testid}-${k}-tolerance`}
                  aria-label={`${label} tolerance`} onChange={(e) => put({ ...props, [k]: Number(e.target.value) })} />
                <b>±{Math.round(v * 100)} %</b>
              </label>
            )}
          </div>
        );
      })}
      <label className="property">
        <input type="checkbox" checked={!!props.open_top} data-testid={`${testid}-open_top`}
          onChange={(e) => put({ ...props, open_top: e.target.checked })} /> open-topped as it is, or not
      </label>
      {!Object.values(props).some((v) => v !== null && v !== undefined && v !== false) && <small className="muted">none ticked: the overall similarity decides</small>}
    </fieldset>
  );
}

/** Which of the fitting objects to take. */
export function RankField({ value, onChange, testid }: { value: Rank | null | undefined; onChange: (r: Rank | null) => void; testid: string }) {
  return (
    <label className="field">
      <span>of those that fit, take the</span>
      <select value={value ?? ""} data-testid={testid} onChange={(e) => onChange((e.target.value || null) as Rank | null)}>
        <option value="">most alike, then nearest</option>
        {RANKS.map((r) => <option key={r} value={r}>{r}</option>)}
      </select>
    </label>
  );
}

/** The objects the last look saw, to name as the other object of a relation. */
const NONE: Detection[] = []; // one empty list: a selector's new [] would re-render forever

function useSeen(): Detection[] {
  return useEditor((s) => (s.sstate?.world.detections ?? s.teachState?.detections ?? NONE) as Detection[]);
}

/** One relation: which, to what (a landmark, or a seen object described), how near, negated. */
function RelationRow({ r, landmarks, onChange, onRemove, onHover, testid }: {
  r: Relation; landmarks: string[]; onChange: (r: Relation) => void; onRemove: () => void; onHover: (on: boolean) => void; testid: string;
}) {
  const seen = useSeen();
  const toKey = typeof r.to === "string" ? `lm:${r.to}` : "described";
  return (
    <div className="relation" data-testid={testid} onMouseEnter={() => onHover(true)} onMouseLeave={() => onHover(false)}>
      <label title="it must not hold"><input type="checkbox" checked={!!r.negated} data-testid={`${testid}-not`}
        onChange={(e) => onChange({ ...r, negated: e.target.checked })} />not</label>
      <select value={r.relation} data-testid={`${testid}-relation`} aria-label="relation" onChange={(e) => onChange({ ...r, relation: e.target.value as Relation["relation"] })}>
        {RELATIONS.map((x) => <option key={x} value={x}>{x.replace("_", " ")}</option>)}
      </select>
      <select value={toKey} data-testid={`${testid}-to`} aria-label="the other object"
        onChange={(e) => {
          const v = e.target.value;
          if (v.startsWith("lm:")) onChange({ ...r, to: v.slice(3) });
          else if (v.startsWith("seen:")) {
            const d = seen.find((x) => x.name === v.slice(5));
            if (d) onChange({ ...r, to: described(d) });
          }
        }}>
        {landmarks.map((l) => <option key={l} value={`lm:${l}`}>landmark {l}</option>)}
        {typeof r.to !== "string" && <option value="described">{`${r.to.shape} ${r.to.size.map(cm).join("×")} cm`}</option>}
        {seen.map((d) => <option key={d.name} value={`seen:${d.name}`}>like {d.name} (seen)</option>)}
      </select>
      {r.relation === "near" && (
        <label className="within">within <input type="number" min={0.01} max={5} step={0.01} value={r.within ?? 0.15} data-testid={`${testid}-within`}
          onChange={(e) => onChange({ ...r, within: Number(e.target.value) })} /> m</label>
      )}
      <button className="small" title="remove" data-testid={`${testid}-remove`} onClick={onRemove}>×</button>
    </div>
  );
}

/** Where the object must be: alternatives (or), each a list of relations (and). */
export function WhereField({ value, landmarks, ask, onChange, testid }: {
  value: Relation[][]; landmarks: string[]; ask: (where: Relation[][]) => Asked | null; onChange: (w: Relation[][]) => void; testid: string;
}) {
  const seen = useSeen();
  const fresh = (): Relation | null => {
    if (landmarks.length) return { relation: "near", to: landmarks[0], within: 0.15, negated: false };
    return seen.length ? { relation: "on", to: described(seen[0]), within: 0.15, negated: false } : null;
  };
  const hover = (where: Relation[][] | null) => {
    const asked = where ? ask(where) : null;
    if (asked) void outline(asked); else clearOutline();
  };
  const put = (w: Relation[][]) => onChange(w.filter((c) => c.length));
  const add = fresh();
  return (
    <fieldset className="where" data-testid={testid}>
      <legend>where it must be</legend>
      {!value.length && <small className="muted">anywhere</small>}
      {value.map((conj, i) => (
        <div key={i} className="alternative" data-testid={`${testid}-${i}`} onMouseEnter={() => hover([conj])} onMouseLeave={() => hover(null)}>
          {i > 0 && <div className="or">or</div>}
          {conj.map((r, j) => (
            <RelationRow key={j} r={r} landmarks={landmarks} testid={`${testid}-${i}-${j}`}
              onHover={(on) => hover(on ? [[r]] : [conj])}
              onChange={(next) => put(value.map((c, a) => (a !== i ? c : c.map((x, b) => (b === j ? next : x)))))}
              onRemove={() => put(value.map((c, a) => (a !== i ? c : c.filter((_, b) => b !== j))))} />
          ))}
          {add && <button className="small" data-testid={`${testid}-${i}-and`} onClick={() => put(value.map((c, a) => (a === i ? [...c, add] : c)))}>+ and</button>}
        </div>
      ))}
      {add ? <button className="small" data-testid={`${testid}-or`} onClick={() => put([...value, [add]])}>{value.length ? "+ or" : "+ relation"}</button>
        : <small className="muted">look at the other objects first to relate this one to them</small>}
      {value.length > 0 && <ul className="where-text" data-testid={`${testid}-text`}>{value.map((c, i) => <li key={i}>{c.map((r, j) => <span key={j}>{j > 0 && " and "}{relationText(r)}</span>)}</li>)}</ul>}
    </fieldset>
  );
}

type Landmark = { name: string; shape: string; size: number[]; color: number[] };
const landmarkCache = new Map<string, Landmark[]>();

/** The landmarks of an action of the server's library ([] while it is asked, or if
 *  it has none). */
export function useLandmarks(action: string | undefined): Landmark[] {
  const [got, setGot] = useState<{ action: string; landmarks: Landmark[] } | null>(null);
  useEffect(() => {
    if (!action || landmarkCache.has(action)) return;
    let live = true;
    api.libraryEntry<{ landmarks?: Landmark[] }>("actions", action)
      .then((a) => { landmarkCache.set(action, a.landmarks ?? []); if (live) setGot({ action, landmarks: a.landmarks ?? [] }); })
      .catch(() => { if (live) setGot({ action, landmarks: [] }); });
    return () => { live = false; };
  }, [action]);
  if (!action) return [];
  return landmarkCache.get(action) ?? (got?.action === action ? got.landmarks : []);
}

/** A Manipulate's criteria: for each landmark of its action, which properties
 *  matter, where its object must be, and which to take. */
export function CriteriaField({ action, value, onChange }: { action: string | undefined; value: Record<string, Criteria> | undefined; onChange: (c: Record<string, Criteria> | undefined) => void }) {
  const landmarks = useLandmarks(action);
  const crits = value ?? {};
  if (!action) return null;
  if (!landmarks.length) return <p className="muted field">criteria: {action} has no landmarks to choose objects for</p>;
  const put = (lm: string, c: Criteria) => {
    const next = { ...crits, [lm]: c };
    const empty = !c.properties && !c.where?.length && !c.rank;
    if (empty) delete next[lm];
    onChange(Object.keys(next).length ? next : undefined);
  };
  const names = landmarks.map((l) => l.name);
  return (
    <div className="criteria" data-testid="criteria">
      {landmarks.map((lm) => {
        const c: Criteria = crits[lm.name] ?? { where: [] };
        const asked = (part: Partial<Criteria>): Asked => ({ action, landmark: lm.name, criteria: { ...c, ...part } });
        return (
          <fieldset key={lm.name} className="landmark-criteria" data-testid={`criteria-${lm.name}`}
            onMouseEnter={() => void outline(asked({}))} onMouseLeave={clearOutline}>
            <legend>which {lm.name} <DescriptionText d={{ shape: lm.shape, size: lm.size as [number, number, number], color: lm.color as [number, number, number], similarity: 0.8 }} /></legend>
            <PropertiesField value={c.properties} testid={`criteria-${lm.name}-properties`} onChange={(p) => put(lm.name, { ...c, properties: p })} />
            <WhereField value={c.where ?? []} landmarks={names.filter((n) => n !== lm.name)} testid={`criteria-${lm.name}-where`}
              ask={(where) => asked({ where })} onChange={(where) => put(lm.name, { ...c, where })} />
            <RankField value={c.rank} testid={`criteria-${lm.name}-rank`} onChange={(rank) => put(lm.name, { ...c, rank })} />
          </fieldset>
        );
      })}
    </div>
  );
}

/** A Detect's object: what it looks like (filled in by clicking it in the camera
 *  view), the properties that matter, or else how alike it must be overall. */
export function DescriptionField({ value, onChange }: { value: Description | undefined; onChange: (d: Description) => void }) {
  const d: Description = value ?? { shape: "cylinder", size: [0.07, 0.07, 0.1], color: [0.5, 0.5, 0.5], similarity: 0.8 };
  const chosen = !!d.properties && Object.values(d.properties).some((v) => v !== null && v !== undefined && v !== false);
  const triple = (key: "size" | "color", i: number, v: number) => {
    const next = [...d[key]] as [number, number, number];
    next[i] = v;
    onChange({ ...d, [key]: next });
  };
  return (
    <fieldset className="description-field" data-testid="param-object">
      <legend>object <DescriptionText d={d} /></legend>
      <small className="muted">Teach → Pick an object fills this in from the camera image.</small>
      <label className="field"><span>shape</span>
        <select value={d.shape} data-testid="object-shape" onChange={(e) => onChange({ ...d, shape: e.target.value })}>
          {SHAPES.map((s) => <option key={s} value={s}>{s}</option>)}
        </select>
      </label>
      <label className="field"><span>size, m [along, across, up]</span>
        <div className="triple">{[0, 1, 2].map((i) => <input key={i} type="number" step={0.005} min={0.001} max={5} value={d.size[i]} data-testid={`object-size-${i}`} onChange={(e) => triple("size", i, Number(e.target.value))} />)}</div>
      </label>
      <label className="field"><span>colour [r, g, b]</span>
        <div className="triple">{[0, 1, 2].map((i) => <input key={i} type="number" step={0.05} min={0} max={1} value={d.color[i]} data-testid={`object-color-${i}`} onChange={(e) => triple("color", i, Number(e.target.value))} />)}</div>
      </label>
      {!chosen && (
        <label className="field">
          <span>similarity <b>{(d.similarity ?? 0.8).toFixed(2)}</b></span>
          <input type="range" min={0} max={1} step={0.05} value={d.similarity ?? 0.8} data-testid="object-similarity" onChange={(e) => onChange({ ...d, similarity: Number(e.target.value) })} />
        </label>
      )}
      <PropertiesField value={d.properties} testid="object-properties" onChange={(p) => { const next = { ...d }; if (p) next.properties = p; else delete next.properties; onChange(next); }} />
    </fieldset>
  );
}
