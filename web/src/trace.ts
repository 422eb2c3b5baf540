import type { TraceRecord } from "./types";

/** The trace with the records of a "steps" event added: only those after its last
 * step. The trace reaches the editor two ways, the session's event stream and a
 * fetch of the whole trace once a run stops; an event sent before that fetch and
 * delivered after it added its records a second time (two rows of step 2 in a
 * clean-clone run of the browser tests). */
export function appendSteps(trace: TraceRecord[], records: TraceRecord[]): TraceRecord[] {
  const last = trace.length ? trace[trace.length - 1].step : -Infinity;
  const fresh = records.filter((r) => r.step > last);
  return fresh.length ? [...trace, ...fresh] : trace;
}
