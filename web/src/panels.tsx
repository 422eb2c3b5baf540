// Side panels of the editor: the palette, the parameter inspector, the problem
// list, the .rf text view and the keyboard help.

import { useState, type ReactNode } from "react";
import { CriteriaField, DescriptionField, RankField, WhereField } from "./components/CriteriaFields";
import { BindField, BoxProblems, BreakWhen, CallArgs, SetFields, TestFields } from "./components/StateFields";
import { targets as nodeTargets, type NewNode } from "./doc";
import type { Criteria, Description, JsonSchema, NodeFile, Problem, Rank, Registry, Relation } from "./types";

export type PaletteItem = { label: string; hint: string; spec: NewNode; testid: string };

export function paletteItems(reg: Registry, programName: string, graphIds: string[]): { title: string; items: PaletteItem[] }[] {
  const outcomes = (t: string) => reg.operations.find((o) => o.name === t)?.outcomes.length ?? 1;
  const op = (opType: string, params: Record<string, unknown>, base: string, label: string, hint: string, testid: string): PaletteItem => ({
    label, hint, testid, spec: { type: "Op", opType, params, outcomes: outcomes(opType), base },
  });
  return [
    {
      title: "Procedures",
      items: [
        op("Manipulate", { action: reg.library.actions[0] ?? "action" }, "manipulate", "Manipulate", "a demonstrated action", "palette-Manipulate"),
        op("Navigate", { location: reg.library.locations[0] ?? "place" }, "navigate", "Navigate", "drive the base", "palette-Navigate"),
        op("LookAt", { pan: 0.0, tilt: 0.6 }, "look", "LookAt", "point the head", "palette-LookAt"),
        ...(reg.operations.some((o) => o.name === "Detect")
          ? [op("Detect", { object: { shape: "cylinder", size: [0.07, 0.07, 0.1], color: [0.5, 0.5, 0.5] } }, "detect", "Detect",
              "is such an object in view? (Teach → Pick an object makes one from the camera image)", "palette-Detect")]
          : []),
      ],
    },
    {
      title: "Library",
      items: [
        ...reg.library.actions.map((a) => op("Manipulate", { action: a }, a, a.replace(/_/g, " "), "action", `palette-action-${a}`)),
        ...reg.library.locations.map((l) => op("Navigate", { location: l }, `go_${l}`, `go to ${l.replace(/_/g, " ")}`, "location", `palette-location-${l}`)),
        ...reg.library.head_poses.map((h) => op("LookAt", { pose: h }, `look_${h}`, `look at the ${h.replace(/_/g, " ")}`, "head pose", `palette-pose-${h}`)),
      ],
    },
    {
      title: "Programs and graphs",
      items: [
        ...graphIds.filter((g) => g !== "main").map((g) => ({ label: g, hint: "graph", testid: `palette-graph-${g}`, spec: { type: "Call", graph: g } as NewNode })),
        ...reg.programs.filter((p) => p !== programName).map((p) => ({ label: p, hint: "program", testid: `palette-program-${p}`, spec: { type: "Call", graph: p } as NewNode })),
      ],
    },
    {
      title: "State",
      items: [
        { label: "Set", hint: "store a value in a variable", testid: "palette-Set", spec: { type: "Set" } },
        { label: "Test", hint: "go on as a condition says (true or false)", testid: "palette-Test", spec: { type: "Test" } },
      ],
    },
    {
      title: "Terminals",
      items: [
        { label: "Success", hint: "the goal is reached", testid: "palette-Success", spec: { type: "Success" } },
        { label: "Failure", hint: "give up", testid: "palette-Failure", spec: { type: "Failure" } },
      ],
    },
  ];
}

/** The palette's items whose label or hint has every word of `query`. */
export function filterPalette(groups: { title: string; items: PaletteItem[] }[], query: string) {
  const words = query.toLowerCase().split(/\s+/).filter(Boolean);
  if (!words.length) return groups;
  const hit = (item: PaletteItem) => {
    const text = `${item.label} ${item.hint} ${item.spec.type === "Op" ? item.spec.opType : item.spec.type}`.toLowerCase().replace(/_/g, " ");
    return words.every((w) => text.includes(w.replace(/_/g, " ")));
  };
  return groups.map((g) => ({ ...g, items: g.items.filter(hit) })).filter((g) => g.items.length);
}

export function Palette({ groups, onAdd }: { groups: { title: string; items: PaletteItem[] }[]; onAdd: (spec: NewNode) => void }) {
  const [query, setQuery] = useState("");
  const shown = filterPalette(groups, query);
  return (
    <div className="palette" data-testid="palette">
      <input className="palette-search" type="search" placeholder="search (action, place, pose…)" value={query}
        aria-label="search the palette" data-testid="palette-search" onChange={(e) => setQuery(e.target.value)} />
      {query && !shown.length && <div className="muted">nothing matches “{query}”</div>}
      {shown.map((g) => (
        <section key={g.title}>
          <h3>{g.title}</h3>
          {g.items.length === 0 && <div className="muted">none yet</div>}
          {g.items.map((item) => (
            <div
              key={item.testid}
              className={`palette-item ${item.spec.type === "Op" ? item.spec.opType : item.spec.type}`}
              draggable
              tabIndex={0}
              role="button"
              aria-label={`add ${item.label} (${item.hint})`}
              onKeyDown={(e) => { if (e.key === "Enter" || e.key === " ") { e.preventDefault(); onAdd(item.spec); } }}
              data-testid={item.testid}
              title={`${item.hint}: drag onto the canvas, or click to add`}
              onDragStart={(e) => {
                e.dataTransfer.setData("application/roboflow", JSON.stringify(item.spec));
                e.dataTransfer.effectAllowed = "copy";
              }}
              onClick={() => onAdd(item.spec)}
            >
              <span>{item.label}</span>
              <small>{item.hint}</small>
            </div>
          ))}
        </section>
      ))}
    </div>
  );
}

function variants(schema: JsonSchema): JsonSchema[] {
  return schema.anyOf ? schema.anyOf.filter((s) => s.type !== "null") : [schema];
}

function ParamField({ name, schema, value, options, onChange }: {
  name: string; schema: JsonSchema; value: unknown; options: string[]; onChange: (v: unknown) => void;
}) {
  const kind = variants(schema)[0] ?? {};
  const testid = `param-${name}`;
  if (kind.type === "number" || kind.type === "integer") {
    const min = kind.minimum;
    const max = kind.maximum;
    if (name === "similarity") {
      const v = typeof value === "number" ? value : (schema.default as number) ?? 0.8;
      return (
        <label className="field">
          <span>{name} <b>{v.toFixed(2)}</b></span>
          <input type="range" min={min ?? 0} max={max ?? 1} step={0.05} value={v} data-testid={testid} onChange={(e) => onChange(Number(e.target.value))} />
        </label>
      );
    }
    return (
      <label className="field">
        <span>{name}{min !== undefined && max !== undefined ? ` (${min} to ${max})` : ""}</span>
        <input type="number" step="any" min={min} max={max} value={typeof value === "number" ? value : ""} data-testid={testid}
          onChange={(e) => onChange(e.target.value === "" ? undefined : Number(e.target.value))} />
      </label>
    );
  }
  if (kind.type === "array") {
    const arr = Array.isArray(value) ? (value as number[]) : [];
    return (
      <label className="field">
        <span>{name} [x, y, z]</span>
        <div className="triple">
          {[0, 1, 2].map((i) => (
            <input key={i} type="number" step="any" value={arr[i] ?? ""} data-testid={`${testid}-${i}`}
              onChange={(e) => {
                const next = [arr[0] ?? 0, arr[1] ?? 0, arr[2] ?? 0];
                next[i] = Number(e.target.value);
                onChange(next);
              }} />
          ))}
        </div>
      </label>
    );
  }
  return (
    <label className="field">
      <span>{name}</span>
      <input list={`options-${name}`} value={typeof value === "string" ? value : ""} data-testid={testid}
        onChange={(e) => onChange(e.target.value === "" ? undefined : e.target.value)} />
      <datalist id={`options-${name}`}>
        {options.map((o) => <option key={o} value={o} />)}
      </datalist>
    </label>
  );
}

/** The fields of the selection criteria's parameters (a Manipulate's criteria, a
 *  Detect's object, where and rank), else the plain field of the parameter. */
function StructuredField({ opType, name, params, onChange, otherwise }: {
  opType: string; name: string; params: Record<string, unknown>; onChange: (v: unknown) => void;
  otherwise: (onChange: (v: unknown) => void) => ReactNode;
}) {
  if (opType === "Manipulate" && name === "criteria") {
    return <CriteriaField action={typeof params.action === "string" ? params.action : undefined}
      value={params.criteria as Record<string, Criteria> | undefined} onChange={onChange} />;
  }
  if (opType === "Detect") {
    const object = params.object as Description | undefined;
    if (name === "object") return <DescriptionField value={object} onChange={onChange} />;
    if (name === "where") {
      return <WhereField value={(params.where as Relation[][] | undefined) ?? []} landmarks={[]} testid="detect-where"
        ask={(where) => (object ? { object, criteria: { where, properties: object.properties ?? null } } : null)}
        onChange={(w) => onChange(w.length ? w : undefined)} />;
    }
    if (name === "rank") return <RankField value={params.rank as Rank | undefined} testid="param-rank" onChange={onChange} />;
  }
  return <>{otherwise(onChange)}</>;
}

/** The outcomes a box takes in turn in the dry world, typed as a list ("success,
 *  success, not_found"); then its first outcome. */
function DryOutcomes({ outcomes, names, onChange }: { outcomes: string[]; names: string[]; onChange: (names: string[]) => void }) {
  const [text, setText] = useState<string | null>(null);
  const shown = text ?? outcomes.join(", ");
  const parsed = shown.split(/[\s,]+/).filter(Boolean);
  const wrong = parsed.filter((o) => !names.includes(o));
  const commit = () => {
    if (text === null || wrong.length) return;
    if (parsed.join(",") !== outcomes.join(",")) onChange(parsed);
    setText(null);
  };
  return (
    <label className="field">
      <span>dry-world outcomes, in turn (then {names[0]})</span>
      <input value={shown} placeholder={`e.g. ${names[0]}, ${names[names.length - 1]}`} data-testid="dry-outcomes" aria-invalid={wrong.length > 0}
        onChange={(e) => setText(e.target.value)} onBlur={commit} onKeyDown={(e) => { if (e.key === "Enter") commit(); if (e.key === "Escape") setText(null); }} />
      {wrong.length > 0 && <small className="field-error" role="alert">not an outcome of this box: {wrong.join(", ")} (it has {names.join(", ")})</small>}
    </label>
  );
}

/** Where each output of a box goes, chosen from a list: wiring without a mouse. */
function Wires({ node, outputs, boxes, onWire }: { node: NodeFile; outputs: string[]; boxes: string[]; onWire: (index: number, target: string | null) => void }) {
  const targets = nodeTargets(node);
  if (!outputs.length) return null;
  return (
    <fieldset className="wires" data-testid="wires">
      <legend>wires</legend>
      {outputs.map((o, i) => (
        <label key={o} className="field row-field">
          <span>{o} →</span>
          <select value={targets[i] ?? ""} data-testid={`wire-${o}`} aria-label={`where ${o} goes`} onChange={(e) => onWire(i, e.target.value || null)}>
            <option value="">(not connected)</option>
            {boxes.map((b) => <option key={b} value={b}>{b}</option>)}
          </select>
        </label>
      ))}
    </fieldset>
  );
}

export function Inspector({ node, registry, graphs, onParams, onRename, checkName, onCallee, outcomes, onOutcomes, boxes, onWire }: {
  node: NodeFile | null;
  registry: Registry;
  graphs: string[];
  /** the new parameters, and the one that changed (edits of one field in a row are one undo step) */
  onParams: (params: Record<string, unknown>, field: string) => void;
  onRename: (to: string) => void;
  /** why a name cannot be taken, or null */
  checkName: (to: string) => string | null;
  onCallee: (graph: string) => void;
  /** the outcomes this box takes in the dry world */
  outcomes: string[];
  onOutcomes: (names: string[]) => void;
  /** the boxes of the graph, which an output may go to */
  boxes: string[];
  onWire: (index: number, target: string | null) => void;
}) {
  const [name, setName] = useState<string | null>(null);
  if (!node) return <div className="inspector muted">Select a box to edit it.</div>;
  const shownName = name ?? node.id;
  const problem = name !== null && name !== node.id ? checkName(name) : null;
  // a name that cannot be taken stays in the field, with why, until it is fixed or Escape
  const header = (
    <label className="field">
      <span>name</span>
      <input value={shownName} data-testid="node-name" aria-invalid={!!problem} aria-describedby={problem ? "name-problem" : undefined}
        onChange={(e) => setName(e.target.value)}
        onBlur={() => { if (name !== null && name !== node.id && !problem) onRename(name); if (!problem) setName(null); }}
        onKeyDown={(e) => {
          if (e.key === "Enter" && !problem) (e.target as HTMLInputElement).blur();
          if (e.key === "Escape") { setName(null); (e.target as HTMLInputElement).blur(); }
        }} />
      {problem && <small className="field-error" id="name-problem" data-testid="name-problem" role="alert">{problem}: Escape keeps {node.id}</small>}
    </label>
  );
  if (node.type === "Op") {
    const op = registry.operations.find((o) => o.name === node.operation.type);
    const props = op?.params_schema.properties ?? {};
    const params = node.operation.params;
    const options: Record<string, string[]> = {
      action: registry.library.actions, location: registry.library.locations, pose: registry.library.head_poses,
    };
    return (
      <div className="inspector" data-testid="inspector">
        <h3>{node.operation.type}</h3>
        {header}
        {op && <p className="muted">{op.description}</p>}
        {Object.entries(props).map(([k, schema]) => (
          <div key={k}>
            {node.operation.bind?.[k]
              ? <p className="field bound-param" data-testid={`bound-${k}`}>{k} = <code>${node.operation.bind[k]}</code></p>
              : <StructuredField opType={node.operation.type} name={k} params={params}
                  onChange={(v) => {
                    const next = { ...params };
                    if (v === undefined || v === null) delete next[k];
                    else next[k] = v;
                    onParams(next, k);
                  }}
                  otherwise={(onChange) => <ParamField name={k} schema={schema} value={params[k]} options={options[k] ?? []} onChange={onChange} />} />}
            <BindField node={node} param={k} schema={variants(schema)[0]} />
          </div>
        ))}
        <BoxProblems nid={node.id} />
        <p className="muted">Outcomes: {op?.outcomes.join(", ")}</p>
        {op && <DryOutcomes outcomes={outcomes} names={op.outcomes} onChange={onOutcomes} />}
        <Wires node={node} outputs={op?.outcomes ?? []} boxes={boxes} onWire={onWire} />
        <BreakWhen nid={node.id} />
      </div>
    );
  }
  if (node.type === "Set" || node.type === "Test") {
    return (
      <div className="inspector" data-testid="inspector">
        <h3>{node.type}</h3>
        {header}
        {node.type === "Set" ? <SetFields node={node} /> : <TestFields node={node} />}
        <BoxProblems nid={node.id} />
        <Wires node={node} outputs={node.type === "Set" ? ["next"] : ["true", "false"]} boxes={boxes} onWire={onWire} />
        <BreakWhen nid={node.id} />
      </div>
    );
  }
  if (node.type === "Call") {
    return (
      <div className="inspector" data-testid="inspector">
        <h3>Call</h3>
        {header}
        <label className="field">
          <span>graph or program</span>
          <select value={node.graph} data-testid="callee" onChange={(e) => onCallee(e.target.value)}>
            {[...new Set([node.graph, ...graphs, ...registry.programs])].map((g) => <option key={g} value={g}>{g}</option>)}
          </select>
        </label>
        <CallArgs node={node} />
        <BoxProblems nid={node.id} />
        <p className="muted">Double-click the box to open what it calls.</p>
        <Wires node={node} outputs={registry.call_outcomes} boxes={boxes} onWire={onWire} />
        <BreakWhen nid={node.id} />
      </div>
    );
  }
  return <div className="inspector" data-testid="inspector"><h3>{node.type}</h3>{header}</div>;
}

export function ProblemList({ problems, onShow }: { problems: Problem[]; onShow: (p: Problem) => void }) {
  if (!problems.length) return <div className="problems ok" data-testid="problems">No problems.</div>;
  return (
    <ul className="problems" data-testid="problems">
      {problems.map((p, i) => (
        <li key={i} className={p.severity} data-testid={`problem-${p.code}`} onClick={() => onShow(p)}>
          <b>{p.code}</b> {p.graph && <code>{p.node ? `${p.graph}.${p.node}` : p.graph}</code>} {p.message}
        </li>
      ))}
    </ul>
  );
}

export const SHORTCUTS: [string, string][] = [
  ["Ctrl+Z / Ctrl+Shift+Z", "undo / redo"],
  ["Ctrl+C / Ctrl+V", "copy / paste boxes (also between programs)"],
  ["Delete", "delete the selected boxes and edges"],
  ["Ctrl+A", "select every box"],
  ["Ctrl+G", "a comment frame around the selected boxes"],
  ["/ or double-click", "add a box by searching"],
  ["arrows", "move the selected boxes"],
  ["Shift+F10 or the menu key", "the selected box's menu (breakpoint, force an outcome, ...)"],
  ["Shift+drag", "select with a rectangle"],
  ["Ctrl+S", "save"],
  ["L", "auto-layout"],
  ["F", "zoom to fit"],
  ["F10 / F11 / Shift+F11", "step / step over / step out"],
  ["F8", "continue"],
  ["?", "this help"],
];

export function Help({ onClose }: { onClose: () => void }) {
  return (
    <div className="overlay" data-testid="help" onClick={onClose}>
      <div className="dialog" onClick={(e) => e.stopPropagation()}>
        <h2>Keyboard shortcuts</h2>
        <table>
          <tbody>
            {SHORTCUTS.map(([k, v]) => <tr key={k}><td><kbd>{k}</kbd></td><td>{v}</td></tr>)}
          </tbody>
        </table>
        <button onClick={onClose}>Close</button>
      </div>
    </div>
  );
}
