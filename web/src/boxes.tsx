// The boxes on the canvas: procedures with their internal structure (paper Fig. 2:
// pre-condition diamonds, the operation, the post-condition), Calls, terminals and
// the start; from language version 2, a Set (an assignment) and a Test drawn as a
// decision with its true and false outputs. One input on the left, one labelled
// output per outcome on the right.

import { Handle, NodeResizer, Position, type Node, type NodeProps } from "@xyflow/react";
import { memo } from "react";
import { toggleBreakpoint } from "./hooks/useDebugSession";
import { useEditor } from "./store";
import type { Problem } from "./types";

export type BoxData = {
  nid: string;
  kind: "Op" | "Call" | "Set" | "Test" | "Success" | "Failure" | "Start";
  opType?: string;
  label: string;
  detail?: string;
  outputs: string[];
  connected: boolean[];
  problems: Problem[];
  current: boolean; // the run stopped here
  running: boolean; // the run is here, going on (Continue)
  breakpoint: boolean;
  taken: number | null; // the output the last step left by
  forced: string | null; // the outcome the next run of this box is forced to take
  runs: number; // how often the run has been in this box
  lastOutcome: string | null; // the outcome it last took
  onPath: boolean; // a step of the counterexample chosen in the Check panel
};

/** A comment or group on the canvas: frame `index` of the open graph. */
export type FrameData = { index: number; title: string; color: string };
export type FrameNode = Node<FrameData, "frame">;
export type BoxNode = Node<BoxData> | FrameNode;

export const FRAME = "frame:";
export const isFrame = (id: string) => id.startsWith(FRAME);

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
    <div className={`badge ${errors ? "error" : "warning"}`} data-testid="box-problems" role="status" title={problems.map((p) => `${p.code}: ${p.message}`).join("\n")}>
      {errors ? `✖ ${errors} error${errors > 1 ? "s" : ""}` : `⚠ ${problems.length} warning${problems.length > 1 ? "s" : ""}`}
    </div>
  );
}

/** How often the run has been here and what the box last did (Groot2's monitor). */
function RunStatus({ data }: { data: BoxData }) {
  if (!data.runs) return null;
  return (
    <div className={`run-status ${data.lastOutcome ?? ""}`} data-testid={`runs-${data.nid}`} title={`ran ${data.runs} times; last outcome: ${data.lastOutcome ?? "—"}`}>
      ×{data.runs}{data.lastOutcome ? ` · ${data.lastOutcome}` : ""}
    </div>
  );
}

function BreakpointButton({ nid, on }: { nid: string; on: boolean }) {
  const gid = useEditor((s) => s.gid);
  return (
    <button
      className={`bp ${on ? "on" : ""}`}
      data-testid={`bp-${nid}`}
      title={on ? "Remove the breakpoint" : "Stop here (breakpoint)"}
      aria-label={on ? `remove the breakpoint on ${nid}` : `set a breakpoint on ${nid}`}
      aria-pressed={on}
      onClick={(e) => {
        e.stopPropagation();
        void toggleBreakpoint(gid, nid);
      }}
    />
  );
}

function boxClasses(data: BoxData, selected: boolean | undefined, ...more: string[]): string {
  return ["box", ...more, data.current ? "current" : "", data.running ? "running" : "", selected ? "selected" : "",
    data.problems.some((p) => p.severity === "error") ? "invalid" : "", data.lastOutcome ? `last-${data.lastOutcome}` : "",
    data.onPath ? "on-path" : ""].filter(Boolean).join(" ");
}

/** A frame behind the boxes: its title is the comment; dragged, it takes the boxes
 *  in it along; resized by its handles when selected. */
function FrameBoxView({ data, selected }: NodeProps<FrameNode>) {
  return (
    <div className="frame" style={{ borderColor: data.color, background: `${data.color}14` }} data-testid={`frame-${data.index}`}
      role="group" aria-label={data.title ? `group: ${data.title}` : "group"}>
      <NodeResizer isVisible={!!selected} minWidth={80} minHeight={50} color={data.color} />
      <div className="frame-title" style={{ color: data.color }}>{data.title || "(double-click the frame to name it)"}</div>
    </div>
  );
}

function ProcedureBox({ data, selected }: NodeProps<Node<BoxData>>) {
  const style = STYLE[data.opType ?? data.kind] ?? STYLE.Call;
  return (
    <div className={boxClasses(data, selected, "procedure")} style={{ borderColor: style.color }} data-testid={`box-${data.nid}`}
      data-current={data.current ? "true" : "false"} data-running={data.running ? "true" : "false"}>
      <Handle type="target" position={Position.Left} id="in" data-testid={`in-${data.nid}`} />
      <div className="box-head" style={{ background: style.color }}>
        <span className="icon">{style.icon}</span>
        <span className="type">{data.kind === "Call" ? "Call" : data.opType}</span>
        <BreakpointButton nid={data.nid} on={data.breakpoint} />
      </div>
      <div className="box-body">
        <div className="name" title={data.label}>{data.label}</div>
        {data.detail && <div className="detail">{data.detail}</div>}
        <div className="structure">
          {style.pre.map((p) => (
            <span key={p} className="diamond" title={`pre-condition: ${p}`}>◇</span>
          ))}
          <span className="op" title="operation">▭</span>
          {style.post && <span className="diamond" title={`post-condition: ${style.post}`}>◇</span>}
        </div>
      </div>
      <Outputs data={data} />
      <Problems problems={data.problems} />
      <RunStatus data={data} />
    </div>
  );
}

function Outputs({ data }: { data: BoxData }) {
  return (
    <div className="outputs">
      {data.outputs.map((o, i) => (
        <div key={o} className={`output ${data.connected[i] ? "" : "open"} ${data.taken === i ? "taken" : ""} ${data.forced === o ? "forced" : ""}`}>
          <span>{data.forced === o && <b className="forced-mark" data-testid={`forced-${data.nid}`} title="the next run of this box takes this outcome">⚑ forced </b>}{o}</span>
          <Handle type="source" position={Position.Right} id={o} data-testid={`out-${data.nid}-${o}`} />
        </div>
      ))}
    </div>
  );
}

/** A Set (≔: stores a value in one of the graph's variables, then goes on) or a
 *  Test (◆: a decision on a bool expression, with its true and false outputs). */
function StateBox({ data, selected }: NodeProps<Node<BoxData>>) {
  const test = data.kind === "Test";
  return (
    <div className={boxClasses(data, selected, test ? "decision" : "assign")} data-testid={`box-${data.nid}`}
      data-current={data.current ? "true" : "false"} data-running={data.running ? "true" : "false"}>
      <Handle type="target" position={Position.Left} id="in" data-testid={`in-${data.nid}`} />
      <div className="box-head">
        <span className="icon">{test ? "◆" : "≔"}</span>
        <span className="type">{data.kind}</span>
        <BreakpointButton nid={data.nid} on={data.breakpoint} />
      </div>
      <div className="box-body">
        <div className="name" title={data.label}>{data.label}</div>
        {test && <div className="diamond-shape" aria-hidden><span>?</span></div>}
        {data.detail && <div className="detail expr" data-testid={`detail-${data.nid}`}>{data.detail}</div>}
      </div>
      <Outputs data={data} />
      <Problems problems={data.problems} />
      <RunStatus data={data} />
    </div>
  );
}

function TerminalBox({ data, selected }: NodeProps<Node<BoxData>>) {
  return (
    <div className={boxClasses(data, selected, "terminal", data.kind.toLowerCase())} data-testid={`box-${data.nid}`}
      data-current={data.current ? "true" : "false"} data-running={data.running ? "true" : "false"}>
      <Handle type="target" position={Position.Left} id="in" data-testid={`in-${data.nid}`} />
      <span className="icon" aria-hidden>{data.kind === "Success" ? "✔" : "✖"}</span>
      <span className="name" title={data.label}>{data.label}</span>
      <Problems problems={data.problems} />
    </div>
  );
}

function StartBox({ data }: NodeProps<Node<BoxData>>) {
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
  assign: memo(StateBox),
  decision: memo(StateBox),
  start: memo(StartBox),
  frame: memo(FrameBoxView),
};
