// The program file format (programs/NAME.json), written out here as the spec
// gives it (the server takes it as a JSON document), and what the server answers,
// generated from its OpenAPI document.

import type { components } from "./api.gen";

type S = components["schemas"];

export type OpNode = {
  id: string;
  type: "Op";
  /** bind (language version 2): parameters whose value is a variable ($x) */
  operation: { type: string; params: Record<string, unknown>; bind?: Record<string, string> };
  next: (string | null)[];
};
export type CallNode = {
  id: string;
  type: "Call";
  graph: string;
  /** (version 2) one expression per parameter of the callee */
  args?: string[];
  success: string | null;
  failure: string | null;
};
/** (version 2) store the expression's value in the variable, go on at next */
export type SetNode = { id: string; type: "Set"; var: string; expr: string; next: string | null };
/** (version 2) go on at true or false as the bool expression says */
export type TestNode = { id: string; type: "Test"; expr: string; true: string | null; false: string | null };
export type TerminalNode = { id: string; type: "Success" | "Failure" };
export type NodeFile = OpNode | CallNode | SetNode | TestNode | TerminalNode;
/** A variable's type, as the file format writes it. */
export type VarType = { kind: "bool" } | { kind: "int"; lo: number; hi: number } | { kind: "enum"; symbols: string[] };
export type ParamFile = { name: string; type: VarType };
export type LocalFile = { name: string; type: VarType; init: boolean | number | string };
export type GraphFile = {
  id: string;
  entry: string | null;
  /** (version 2) parameters, bound by each Call, and local variables */
  params?: ParamFile[];
  locals?: LocalFile[];
  nodes: NodeFile[];
};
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
  pattern?: string;
  minLength?: number;
  maxLength?: number;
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
  rule: "op" | "call" | "success" | "failure" | "set" | "test";
  outcome?: string;
  /** a Set's variable and the value it stored */
  var?: string;
  value?: boolean | number | string;
  /** an Op's parameters with its $x replaced by their values */
  params?: Record<string, unknown>;
  depth: number;
  wall_time?: number;
  sim_time?: number;
  forced?: boolean;
  /** the outcome of a script the run follows (a counterexample), not the world's */
  followed?: boolean;
  /** where the robot's own outcome differed from the one followed: the robot's */
  actual?: string;
  /** what a preview of this step predicted (an op's outcome, a Call's return) */
  predicted?: string;
  /** the world's reason for an outcome other than success, and its class */
  detail?: string;
  cause?: string;
};
// What the server answers, from its OpenAPI document (api.gen.ts, made by
// scripts/api_types.py and checked by make test to be current).
export type Problem = S["ProblemModel"];
export type SessionState = S["SessionState"];
export type Frame = S["StackFrame"];
export type Variable = S["VariableOut"];
export type Detection = S["DetectionOut"];
export type TeachState = S["TeachReport"];
export type Saved = S["ProgramOut"];
/** Object selection criteria (issue 18): what a Detect looks for, a relation of an
 *  object to another, the properties that matter, a Manipulate landmark's criteria. */
export type Description = S["Description"];
export type Relation = S["Relation"];
export type Properties = S["Properties"];
export type Criteria = S["Criteria"];
export type Rank = NonNullable<Criteria["rank"]>;
