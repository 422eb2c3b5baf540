// The open graph's variables (language version 2): its parameters, which every Call
// of it gives values, and its locals with their initial values, each with its type
// (bool, an integer range, or a list of names). The main graph has no parameters.

import { useState } from "react";
import { defaultValue, setVariables, typeText } from "../doc";
import { useEditor } from "../store";
import type { LocalFile, ParamFile, VarType } from "../types";

function TypeField({ type, testid, onChange }: { type: VarType; testid: string; onChange: (t: VarType) => void }) {
  return (
    <span className="type-field">
      <select value={type.kind} data-testid={`${testid}-kind`} aria-label="type"
        onChange={(e) => {
          const kind = e.target.value;
          onChange(kind === "bool" ? { kind: "bool" } : kind === "int" ? { kind: "int", lo: 0, hi: 10 } : { kind: "enum", symbols: ["a", "b"] });
        }}>
        <option value="bool">bool</option>
        <option value="int">int</option>
        <option value="enum">enum</option>
      </select>
      {type.kind === "int" && (
        <>
          <input type="number" value={type.lo} data-testid={`${testid}-lo`} aria-label="lowest" className="bound"
            onChange={(e) => onChange({ ...type, lo: Number(e.target.value) })} />
          ..
          <input type="number" value={type.hi} data-testid={`${testid}-hi`} aria-label="highest" className="bound"
            onChange={(e) => onChange({ ...type, hi: Number(e.target.value) })} />
        </>
      )}
      {type.kind === "enum" && <SymbolsField symbols={type.symbols} testid={`${testid}-symbols`} onChange={(symbols) => onChange({ ...type, symbols })} />}
    </span>
  );
}

/** An enum's names, typed with commas between them. The text is kept as typed while
 *  the field has the focus: shown back from the names, "table1, " would lose its
 *  comma at once, and a second name could not be typed. */
function SymbolsField({ symbols, testid, onChange }: { symbols: string[]; testid: string; onChange: (s: string[]) => void }) {
  const [text, setText] = useState<string | null>(null);
  return (
    <input value={text ?? symbols.join(", ")} data-testid={testid} aria-label="the names, separated by commas"
      onChange={(e) => {
        setText(e.target.value);
        onChange(e.target.value.split(",").map((x) => x.trim()).filter(Boolean));
      }}
      onBlur={() => setText(null)} />
  );
}

function InitField({ v, testid, onChange }: { v: LocalFile; testid: string; onChange: (x: LocalFile["init"]) => void }) {
  if (v.type.kind === "bool") {
    return <input type="checkbox" checked={v.init === true} data-testid={testid} aria-label="initially true" onChange={(e) => onChange(e.target.checked)} />;
  }
  if (v.type.kind === "int") {
    return <input type="number" value={typeof v.init === "number" ? v.init : 0} className="bound" data-testid={testid} aria-label="initial value"
      onChange={(e) => onChange(Number(e.target.value))} />;
  }
  return (
    <select value={String(v.init)} data-testid={testid} aria-label="initial value" onChange={(e) => onChange(e.target.value)}>
      {!v.type.symbols.includes(String(v.init)) && <option value={String(v.init)}>{String(v.init)}</option>}
      {v.type.symbols.map((s) => <option key={s} value={s}>{s}</option>)}
    </select>
  );
}

function fitInit(v: LocalFile, type: VarType): LocalFile {
  const same = type.kind === v.type.kind;
  return { ...v, type, init: same && (type.kind !== "enum" || type.symbols.includes(String(v.init))) ? v.init : defaultValue(type) };
}

export function VariablesPanel() {
  const gid = useEditor((s) => s.gid);
  const graph = useEditor((s) => s.hist.present.graphs.find((g) => g.id === s.gid));
  const isMain = useEditor((s) => s.hist.present.graphs[0]?.id === s.gid);
  const { edit } = useEditor.getState();
  if (!graph) return null;
  const params = graph.params ?? [];
  const locals = graph.locals ?? [];
  const save = (p: ParamFile[], l: LocalFile[], key?: string) => edit((d) => setVariables(d, gid, p, l), key);
  const fresh = (base: string) => {
    const used = new Set([...params, ...locals].map((v) => v.name));
    for (let i = 1; ; i++) if (!used.has(`${base}${i}`)) return `${base}${i}`;
  };
  return (
    <div className="variables" data-testid="variables">
      {!isMain && (
        <section>
          <h4>Parameters (each Call gives them values)</h4>
          {params.map((p, i) => (
            <div className="var-row" key={i} data-testid={`param-row-${p.name}`}>
              <input value={p.name} data-testid={`param-name-${i}`} aria-label="parameter name" className="var-name"
                onChange={(e) => save(params.map((x, j) => (j === i ? { ...x, name: e.target.value } : x)), locals, `var:${gid}:p${i}`)} />
              <TypeField type={p.type} testid={`param-type-${i}`} onChange={(t) => save(params.map((x, j) => (j === i ? { ...x, type: t } : x)), locals, `var:${gid}:p${i}:type`)} />
              <button aria-label={`delete ${p.name}`} data-testid={`param-delete-${i}`} onClick={() => save(params.filter((_, j) => j !== i), locals)}>✕</button>
            </div>
          ))}
          <button data-testid="param-add" onClick={() => save([...params, { name: fresh("p"), type: { kind: "int", lo: 0, hi: 10 } }], locals)}>+ parameter</button>
        </section>
      )}
      <section>
        <h4>Variables (fresh at each Call, from their initial values)</h4>
        {locals.map((v, i) => (
          <div className="var-row" key={i} data-testid={`local-row-${v.name}`}>
            <input value={v.name} data-testid={`local-name-${i}`} aria-label="variable name" className="var-name"
              onChange={(e) => save(params, locals.map((x, j) => (j === i ? { ...x, name: e.target.value } : x)), `var:${gid}:l${i}`)} />
            <TypeField type={v.type} testid={`local-type-${i}`} onChange={(t) => save(params, locals.map((x, j) => (j === i ? fitInit(x, t) : x)), `var:${gid}:l${i}:type`)} />
            = <InitField v={v} testid={`local-init-${i}`} onChange={(init) => save(params, locals.map((x, j) => (j === i ? { ...x, init } : x)))} />
            <button aria-label={`delete ${v.name}`} data-testid={`local-delete-${i}`} onClick={() => save(params, locals.filter((_, j) => j !== i))}>✕</button>
          </div>
        ))}
        <button data-testid="local-add" onClick={() => save(params, [...locals, { name: fresh("n"), type: { kind: "int", lo: 0, hi: 10 }, init: 0 }])}>+ variable</button>
      </section>
      {(params.length > 0 || locals.length > 0) && (
        <p className="muted">In .rf: {graph.id}{params.length ? `(${params.map((p) => `${p.name}: ${typeText(p.type)}`).join(", ")})` : ""}
          {locals.map((v) => ` · var ${v.name}: ${typeText(v.type)}`).join("")}</p>
      )}
    </div>
  );
}
