// The inspector's fields for program state (language version 2): a Set's variable
// and expression, a Test's expression, a Call's arguments, an operation parameter
// given a variable ($x), and a breakpoint's condition. Each expression is checked
// as it is typed, by the server's validator (useValidation re-checks the document
// on every edit): the problems of the box are shown under its fields. Typing in
// one field is one undo step.

import { useState } from "react";
import { bindParam, setNodeFields, typeText, variablesFor, variablesOf } from "../doc";
import { setBreakpointCondition, toggleBreakpoint } from "../hooks/useDebugSession";
import { useEditor } from "../store";
import type { CallNode, GraphFile, JsonSchema, OpNode, SetNode, TestNode } from "../types";

function useGraph(): [string, GraphFile | undefined] {
  const gid = useEditor((s) => s.gid);
  const graph = useEditor((s) => s.hist.present.graphs.find((g) => g.id === s.gid));
  return [gid, graph];
}

/** The problems the server's validator found in one box, under its fields. */
export function BoxProblems({ nid }: { nid: string }) {
  const gid = useEditor((s) => s.gid);
  const problems = useEditor((s) => s.problems);
  const mine = problems.filter((p) => p.graph === gid && p.node === nid);
  if (!mine.length) return null;
  return (
    <ul className="field-problems" data-testid="box-field-problems" role="alert">
      {mine.map((p, i) => <li key={i} className={p.severity}><b>{p.code}</b> {p.message}</li>)}
    </ul>
  );
}

function ExprField({ label, value, testid, onChange, hint }: {
  label: string; value: string; testid: string; onChange: (v: string) => void; hint?: string;
}) {
  return (
    <label className="field">
      <span>{label}</span>
      <input className="expr" value={value} data-testid={testid} spellCheck={false} placeholder={hint}
        onChange={(e) => onChange(e.target.value)} />
    </label>
  );
}

function Scope({ graph }: { graph: GraphFile | undefined }) {
  const vars = graph ? variablesOf(graph) : [];
  if (!vars.length) return <p className="muted">This graph has no variables yet: add them under Variables.</p>;
  return <p className="muted">Variables: {vars.map((v) => `${v.name}: ${typeText(v.type)}`).join(", ")}</p>;
}

export function SetFields({ node }: { node: SetNode }) {
  const [gid, graph] = useGraph();
  const { edit } = useEditor.getState();
  const vars = graph ? variablesOf(graph) : [];
  return (
    <>
      <label className="field">
        <span>variable</span>
        <select value={node.var} data-testid="set-var" onChange={(e) => edit((d) => setNodeFields(d, gid, node.id, { var: e.target.value }))}>
          {!vars.some((v) => v.name === node.var) && <option value={node.var}>{node.var || "(choose)"}</option>}
          {vars.map((v) => <option key={v.name} value={v.name}>{v.name}: {typeText(v.type)}</option>)}
        </select>
      </label>
      <ExprField label="becomes" value={node.expr} testid="set-expr" hint="e.g. thrown + 1"
        onChange={(v) => edit((d) => setNodeFields(d, gid, node.id, { expr: v }), `expr:${gid}:${node.id}`)} />
      <Scope graph={graph} />
    </>
  );
}

export function TestFields({ node }: { node: TestNode }) {
  const [gid, graph] = useGraph();
  const { edit } = useEditor.getState();
  return (
    <>
      <ExprField label="condition (true or false)" value={node.expr} testid="test-expr" hint="e.g. thrown >= 3"
        onChange={(v) => edit((d) => setNodeFields(d, gid, node.id, { expr: v }), `expr:${gid}:${node.id}`)} />
      <Scope graph={graph} />
    </>
  );
}

/** One field per parameter of the graph a Call calls. */
export function CallArgs({ node }: { node: CallNode }) {
  const [gid, graph] = useGraph();
  const callee = useEditor((s) => s.hist.present.graphs.find((g) => g.id === node.graph));
  const { edit } = useEditor.getState();
  const params = callee?.params ?? [];
  if (!params.length && !node.args?.length) return null;
  const args = node.args ?? [];
  return (
    <fieldset className="args" data-testid="call-args">
      <legend>arguments</legend>
      {params.map((p, i) => (
        <ExprField key={p.name} label={`${p.name}: ${typeText(p.type)}`} value={args[i] ?? ""} testid={`arg-${p.name}`}
          onChange={(v) => edit((d) => {
            const next = params.map((_, j) => (j === i ? v : args[j] ?? ""));
            return setNodeFields(d, gid, node.id, { args: next });
          }, `args:${gid}:${node.id}:${i}`)} />
      ))}
      <Scope graph={graph} />
    </fieldset>
  );
}

/** For an operation's parameter: its own value, or a variable of the graph ($x). */
export function BindField({ node, param, schema }: { node: OpNode; param: string; schema: JsonSchema | undefined }) {
  const [gid, graph] = useGraph();
  const { edit } = useEditor.getState();
  const options = graph ? variablesFor(graph, schema) : [];
  const bound = node.operation.bind?.[param] ?? null;
  if (!options.length && !bound) return null;
  return (
    <label className="field row-field bind">
      <span>{param} from</span>
      <select value={bound ?? ""} data-testid={`bind-${param}`} aria-label={`${param}: a value, or a variable`}
        onChange={(e) => edit((d) => bindParam(d, gid, node.id, param, e.target.value || null))}>
        <option value="">the value above</option>
        {[...new Set([...(bound ? [bound] : []), ...options])].map((v) => <option key={v} value={v}>${v}</option>)}
      </select>
    </label>
  );
}

/** The box's breakpoint, with the condition under which it stops. */
export function BreakWhen({ nid }: { nid: string }) {
  const gid = useEditor((s) => s.gid);
  const bp = useEditor((s) => s.breakpoints.find((b) => b.graph === s.gid && b.node === nid));
  const [text, setText] = useState<string | null>(null);
  const shown = text ?? bp?.condition ?? "";
  const commit = () => {
    if (text === null) return;
    void setBreakpointCondition(gid, nid, text);
    setText(null);
  };
  return (
    <fieldset className="break-when" data-testid="break-when">
      <legend>breakpoint</legend>
      <label className="field row-field">
        <input type="checkbox" checked={!!bp} data-testid="bp-on" onChange={() => void toggleBreakpoint(gid, nid)} />
        <span>stop here{bp?.condition ? " when" : ""}</span>
      </label>
      <ExprField label="only when (a condition over the variables; empty: always)" value={shown} testid="bp-condition"
        hint="e.g. thrown >= 2" onChange={setText} />
      {text !== null && <button data-testid="bp-condition-set" onClick={commit}>Stop only when this holds</button>}
    </fieldset>
  );
}
