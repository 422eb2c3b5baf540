// The boxes on the canvas: procedures with their internal structure (paper Fig. 2:
// pre-condition diamonds, the operation, the post-condition), Calls, terminals and
// the start. One input on the left, one labelled output per outcome on the right.

import { Handle, Position, type Node, type NodeProps } from "@xyflow/react";
import { memo } from "react";
import type { Problem } from "./types";

export type BoxData = {
  nid: string;
  kind: "Op" | "Call" | "Success" | "Failure" | "Start";
  opType?: string;
  label: string;
  detail?: string;
  outputs: string[];
  connected: boolean[];
  problems: Problem[];
  current: boolean;
  breakpoint: boolean;
  taken: number | null; // the output the last step left by
  onBreakpoint?: (nid: string) => void;
};

export type BoxNode = Node<BoxData>;

const STYLE: Record<string, { icon: string; color: string; pre: string[]; post: string | null }> = {
  Manipulate: { icon: "☛", color: "#e8892b", pre: ["landmarks seen", "poses reachable"], post: "effect achieved" },
  Navigate: { icon: "➤", color: "#3c9a5f", pre: [], post: "base arrived" },
  LookAt: { icon: "◉", color: "#3a78c8", pre: [], post: null },
  Call: { icon: "▣", color: "#8756c4", pre: [], post: null },
};

function Problems({ problems }: { problems: Problem[] }) {
  if (!problems.length) return null;
  const errors = problems.filter((p) => p.severity === "error").length;
  return (
    <div className={`badge ${errors ? "error" : "warning"}`} data-testid="box-problems" title={problems.map((p) => `${p.code}: ${p.message}`).join("\n")}>
      {errors ? `${errors} error${errors > 1 ? "s" : ""}` : `${problems.length} warning${problems.length > 1 ? "s" : ""}`}
    </div>
  );
}

function ProcedureBox({ data, selected }: NodeProps<BoxNode>) {
  const style = STYLE[data.opType ?? data.kind] ?? STYLE.Call;
  const classes = ["box", "procedure", data.current ? "current" : "", selected ? "selected" : "", data.problems.some((p) => p.severity === "error") ? "invalid" : ""];
  return (
    <div className={classes.join(" ")} style={{ borderColor: style.color }} data-testid={`box-${data.nid}`} data-current={data.current ? "true" : "false"}>
      <Handle type="target" position={Position.Left} id="in" data-testid={`in-${data.nid}`} />
      <div className="box-head" style={{ background: style.color }}>
        <span className="icon">{style.icon}</span>
        <span className="type">{data.kind === "Call" ? "Call" : data.opType}</span>
        <button
          className={`bp ${data.breakpoint ? "on" : ""}`}
          data-testid={`bp-${data.nid}`}
          title="Toggle breakpoint"
          onClick={(e) => {
            e.stopPropagation();
            data.onBreakpoint?.(data.nid);
          }}
        />
      </div>
      <div className="box-body">
        <div className="name">{data.label}</div>
        {data.detail && <div className="detail">{data.detail}</div>}
        <div className="structure">
          {style.pre.map((p) => (
            <span key={p} className="diamond" title={`pre-condition: ${p}`}>◇</span>
          ))}
          <span className="op" title="operation">▭</span>
          {style.post && <span className="diamond" title={`post-condition: ${style.post}`}>◇</span>}
        </div>
      </div>
      <div className="outputs">
        {data.outputs.map((o, i) => (
          <div key={o} className={`output ${data.connected[i] ? "" : "open"} ${data.taken === i ? "taken" : ""}`}>
            <span>{o}</span>
            <Handle type="source" position={Position.Right} id={o} data-testid={`out-${data.nid}-${o}`} />
          </div>
        ))}
      </div>
      <Problems problems={data.problems} />
    </div>
  );
}

function TerminalBox({ data, selected }: NodeProps<BoxNode>) {
  return (
    <div className={`box terminal ${data.kind.toLowerCase()} ${data.current ? "current" : ""} ${selected ? "selected" : ""}`} data-testid={`box-${data.nid}`} data-current={data.current ? "true" : "false"}>
      <Handle type="target" position={Position.Left} id="in" data-testid={`in-${data.nid}`} />
      <span className="icon">{data.kind === "Success" ? "✔" : "✖"}</span>
      <span className="name">{data.label}</span>
      <Problems problems={data.problems} />
    </div>
  );
}

function StartBox({ data }: NodeProps<BoxNode>) {
  return (
    <div className="box start" data-testid="box-start">
      <span>Start</span>
      <Handle type="source" position={Position.Right} id="start" data-testid="out-start" />
      <Problems problems={data.problems} />
    </div>
  );
}

export const boxTypes = {
  procedure: memo(ProcedureBox),
  terminal: memo(TerminalBox),
  start: memo(StartBox),
};
