// The program file format (programs/NAME.json), written out here as the spec
// gives it (the server takes it as a JSON document), and what the server answers,
// generated from its OpenAPI document.

import type { components } from "./api.gen";

type S = components["schemas"];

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
/** A comment or a group: a titled, coloured frame behind boxes (layout only). */
export type FrameBox = { title: string; color: string; x: number; y: number; width: number; height: number };
export type ProgramFile = {
  format_version: number;
  name: string;
  graphs: GraphFile[];
  layout: Record<string, Record<string, Pos>>;
  /** graph id -> its comments and groups */
  frames?: Record<string, FrameBox[]>;
  metadata: Record<string, unknown>;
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

/** The operation registry and the palette's lists, with each operation's
 *  parameter schema as the inspector reads it. */
export type Registry = Omit<S["RegistryOut"], "operations" | "library"> & {
  operations: OperationType[];
  library: { actions: string[]; locations: string[]; head_poses: string[] };
};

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
// What the server answers, from its OpenAPI document (api.gen.ts, made by
// scripts/api_types.py and checked by make test to be current).
export type Problem = S["ProblemModel"];
export type SessionState = S["SessionState"];
export type Frame = S["StackFrame"];
export type Detection = S["DetectionOut"];
export type TeachState = S["TeachReport"];
export type Saved = S["ProgramOut"];
