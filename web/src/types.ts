// The program file format (programs/NAME.json) and what the server answers.

export type OpNode = {
  id: string;
  type: "Op";
  operation: { type: string; params: Record<string, unknown> };
  next: (string | null)[];
};
export type CallNode = {
  id: string;
  type: "Call";
  graph: string;
  success: string | null;
  failure: string | null;
};
export type TerminalNode = { id: string; type: "Success" | "Failure" };
export type NodeFile = OpNode | CallNode | TerminalNode;
export type GraphFile = { id: string; entry: string | null; nodes: NodeFile[] };
export type Pos = { x: number; y: number };
export type ProgramFile = {
  format_version: number;
  name: string;
  graphs: GraphFile[];
  layout: Record<string, Record<string, Pos>>;
  metadata: Record<string, unknown>;
};

export type Problem = {
  code: string;
  severity: "error" | "warning";
  graph: string | null;
  node: string | null;
  message: string;
};

export type JsonSchema = {
  type?: string;
  properties?: Record<string, JsonSchema & { anyOf?: JsonSchema[] }>;
  anyOf?: JsonSchema[];
  minimum?: number;
  maximum?: number;
  default?: unknown;
  description?: string;
  required?: string[];
  items?: JsonSchema;
  prefixItems?: JsonSchema[];
};

export type OperationType = {
  name: string;
  outcomes: string[];
  description: string;
  params_schema: JsonSchema;
};

export type Registry = {
  operations: OperationType[];
  call_outcomes: string[];
  library: { actions: string[]; locations: string[]; head_poses: string[] };
  programs: string[];
};

export type Frame = { graph: string; on_success: string | null; on_failure: string | null };
export type TraceRecord = {
  step: number;
  graph: string;
  node: string;
  rule: "op" | "call" | "success" | "failure";
  outcome?: string;
  depth: number;
  wall_time?: number;
  sim_time?: number;
  forced?: boolean;
  /** the world's reason for an outcome other than success, and its class */
  detail?: string;
  cause?: string;
};
export type Detection = {
  name: string;
  shape: string;
  role: string;
  bbox?: [number, number, number, number];
  pixels: number;
};
export type SessionState = {
  graph: string | null;
  node: string | null;
  kind: string | null;
  stack: Frame[];
  steps: number;
  running: boolean;
  result: { result: string; steps: number; error?: string; goal?: boolean } | null;
  breakpoints: { graph: string; node: string }[];
  forced: { graph: string; node: string; outcome: string }[];
  world: {
    detections?: Detection[];
    matched?: Record<string, string>;
    sim_time?: number;
    base?: { x: number; y: number; yaw: number };
    holding?: Record<string, string | null>;
    [key: string]: unknown;
  };
  error?: string;
};
