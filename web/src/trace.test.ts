import { describe, expect, it } from "vitest";
import { appendSteps } from "./trace";
import type { TraceRecord } from "./types";

const rec = (step: number): TraceRecord => ({ step, graph: "main", node: `n${step}`, rule: "op", depth: 0 });

describe("appendSteps", () => {
  it("adds the records of an event", () => {
    expect(appendSteps([rec(0), rec(1)], [rec(2), rec(3)]).map((r) => r.step)).toEqual([0, 1, 2, 3]);
  });
  it("drops what the trace already holds: an event delivered after the whole trace was fetched", () => {
    const fetched = [rec(0), rec(1), rec(2), rec(3)];
    expect(appendSteps(fetched, [rec(2), rec(3)])).toBe(fetched);
    expect(appendSteps(fetched, [rec(3), rec(4)]).map((r) => r.step)).toEqual([0, 1, 2, 3, 4]);
  });
});
