// The server's HTTP API. Errors are problem documents: ApiError carries them.

import type { components } from "./api.gen";
import type { Problem, ProgramFile, Registry, Saved, TeachState, TraceRecord } from "./types";

export class ApiError extends Error {
  constructor(public status: number, public detail: string, public problems: Problem[] = []) {
    super(detail);
  }
}

const token = typeof location === "undefined" ? null : new URLSearchParams(location.search).get("token");
const authHeaders = (): Record<string, string> => (token ? { Authorization: `Bearer ${token}` } : {});

async function call<T>(method: string, path: string, body?: unknown, headers: Record<string, string> = {}): Promise<{ data: T; response: Response }> {
  const response = await fetch(path, {
    method,
    headers: { ...authHeaders(), ...(body !== undefined ? { "Content-Type": "application/json" } : {}), ...headers },
    body: body !== undefined ? JSON.stringify(body) : undefined,
  });
  if (!response.ok) {
    let detail = response.statusText;
    let problems: Problem[] = [];
    try {
      const p = await response.json();
      detail = p.detail ?? detail;
      problems = p.problems ?? [];
    } catch {
      /* not a problem document */
    }
    throw new ApiError(response.status, detail, problems);
  }
  const type = response.headers.get("content-type") ?? "";
  const data = (type.includes("json") ? await response.json() : await response.text()) as T;
  return { data, response };
}

type SavedProgram = Omit<Saved, "program"> & { program: ProgramFile };
export type SessionOut = components["schemas"]["SessionOut"];
export type WorldSpec = { kind: "dry"; outcomes?: Record<string, string[]> } | { kind: "sim"; scene?: string; seed?: number; outcomes?: Record<string, string[]> };
export type VerifyOut = components["schemas"]["VerifyOut"];
export type Violation = components["schemas"]["ViolationOut"];

export const api = {
  registry: async () => (await call<Registry>("GET", "/api/registry")).data,
  scenes: async () => (await call<{ name: string; description: string; default: boolean }[]>("GET", "/api/scenes")).data,
  programs: async () => (await call<{ name: string; valid: boolean | null; description: string }[]>("GET", "/api/programs")).data,
  program: async (name: string) => (await call<SavedProgram>("GET", `/api/programs/${encodeURIComponent(name)}`)).data,
  save: async (name: string, program: ProgramFile, etag: string | null, create = false) => {
    const headers: Record<string, string> = {};
    if (etag) headers["If-Match"] = etag;
    if (create) headers["If-None-Match"] = "*";
    return (await call<SavedProgram>("PUT", `/api/programs/${encodeURIComponent(name)}`, program, headers)).data;
  },
  outcomes: async (name: string) => (await call<Record<string, string[]>>("GET", `/api/outcomes/${encodeURIComponent(name)}`)).data,
  saveOutcomes: async (name: string, script: Record<string, string[]>) =>
    (await call<Record<string, string[]>>("PUT", `/api/outcomes/${encodeURIComponent(name)}`, script)).data,
  history: async (name: string) => (await call<{ version: number; etag: string; current: boolean }[]>("GET", `/api/history/${encodeURIComponent(name)}`)).data,
  version: async (name: string, version: number) => (await call<SavedProgram>("GET", `/api/history/${encodeURIComponent(name)}/${version}`)).data,
  restore: async (name: string, version: number, etag: string | null) =>
    (await call<SavedProgram>("POST", `/api/history/${encodeURIComponent(name)}/${version}/restore`, undefined, etag ? { "If-Match": etag } : {})).data,
  remove: async (name: string) => call<string>("DELETE", `/api/programs/${encodeURIComponent(name)}`),
  /** Every problem of a program; with `library`, also the actions, places and
   *  poses it names that the server's library (and `scene`'s places) lacks. */
  validate: async (program: ProgramFile, { scene = null, library = true, severity = "error" }: { scene?: string | null; library?: boolean; severity?: "error" | "warning" } = {}) =>
    (await call<{ valid: boolean; problems: Problem[] }>("POST", "/api/validate", { program, library, scene, library_severity: severity })).data,
  /** A program document from .rf text (the server's parser: problems come back as an ApiError). */
  fromRf: async (rf: string, name: string) => (await call<{ program: ProgramFile }>("POST", "/api/convert", { rf, name })).data.program,
  convert: async (program: ProgramFile) => (await call<{ rf: string; complete: boolean }>("POST", "/api/convert", { program })).data,
  /** Check a program over every outcome: the built-in checks and `properties`
   *  (none given: those its metadata keeps); each violation with its counterexample. */
  verify: async (program: ProgramFile, properties?: string[]) =>
    (await call<VerifyOut>("POST", "/api/verify", { inline: program, properties })).data,
  startSession: async (program: ProgramFile, world: WorldSpec, breakpoints: { graph: string; node: string; condition?: string | null }[]) =>
    (await call<SessionOut>("POST", "/api/sessions", { inline: program, world, breakpoints, max_steps: 100000 })).data,
  startTeaching: async (scene: string, seed: number, speed: number | null = null) =>
    (await call<SessionOut>("POST", "/api/sessions", { world: { kind: "sim", scene, seed, ...(speed ? { speed } : {}) } })).data,
  /** One library entry (an action's landmarks, for its criteria). */
  libraryEntry: async <T>(kind: "actions" | "locations" | "head_poses", name: string) =>
    (await call<T>("GET", `/api/library/${kind}/${encodeURIComponent(name)}`)).data,
  teach: async (id: string, command: string, body: Record<string, unknown> = {}) =>
    (await call<{ result?: unknown; state?: TeachState }>("POST", `/api/sessions/${id}/teach/${command}`, body)).data,
  teachProgram: async (id: string, name: string) =>
    (await call<{ name: string }>("POST", `/api/sessions/${id}/teach_program`, { name })).data,
  session: async (id: string) => (await call<SessionOut>("GET", `/api/sessions/${id}`)).data,
  command: async (id: string, cmd: string, body?: unknown) => (await call<SessionOut>("POST", `/api/sessions/${id}/${cmd}`, body)).data,
  breakpoint: async (id: string, graph: string, node: string, on: boolean, condition: string | null = null) =>
    (await call<SessionOut>(on ? "PUT" : "DELETE", `/api/sessions/${id}/breakpoints/${graph}/${node}`, on && condition ? { condition } : undefined)).data,
  force: async (id: string, graph: string, node: string, outcome: string | null) =>
    (await call<SessionOut>("POST", `/api/sessions/${id}/force`, { graph, node, outcome })).data,
  trace: async (id: string) => (await call<{ total: number; records: TraceRecord[] }>("GET", `/api/sessions/${id}/trace?limit=10000`)).data,
  closeSession: async (id: string) => call<string>("DELETE", `/api/sessions/${id}`),
  preview: async (id: string, scope: "op" | "call") =>
    (await call<components["schemas"]["PreviewOut"]>("POST", `/api/sessions/${id}/preview`, { scope })).data,
  /** Move an object of a sim session's place by hand; where it came to rest */
  put: async (id: string, object: string, position: number[]) =>
    (await call<components["schemas"]["PutOut"]>("POST", `/api/sessions/${id}/put`, { object, position })).data,
  scene3d: async (id: string) => (await call<components["schemas"]["Scene3DOut"]>("GET", `/api/sessions/${id}/scene3d`)).data,
  /** The robot's URDF and a mesh of it (the token in the query: loaders fetch them) */
  robotUrl: () => `/api/robot/pr2.urdf${token ? `?token=${encodeURIComponent(token)}` : ""}`,
  meshUrl: (path: string) => `${path.startsWith("/") ? path : `/api/robot/${path}`}${token ? `?token=${encodeURIComponent(token)}` : ""}`,
  cameraUrl: (id: string, view: "head" | "overview", version: number) =>
    `/api/sessions/${id}/camera/${view}.png?v=${version}${token ? `&token=${encodeURIComponent(token)}` : ""}`,
  eventsUrl: (id: string) => {
    const proto = location.protocol === "https:" ? "wss" : "ws";
    return `${proto}://${location.host}/api/sessions/${id}/events${token ? `?token=${encodeURIComponent(token)}` : ""}`;
  },
};
