// What the robot view outlines for a criterion (issue 18): the objects of the last
// look a criterion lets in, and the relations from each to what it holds to,
// asked of the simulated robot's perception ("which": nothing moves, nothing is
// looked at again). Plain functions over the store, as the debugger's are.

import { api } from "../api";
import { useEditor, type Highlight, type Witness } from "../store";
import type { Criteria, Description } from "../types";

const store = () => useEditor.getState();

/** A Manipulate landmark's criteria, or a Detect's object and criteria. */
export type Asked = { action: string; landmark: string; criteria: Criteria } | { object: Description; criteria: Criteria };

/** The robot does one thing at a time: while one question is asked, only the
 *  newest of those that come meanwhile is asked next (a hover that ended asks
 *  nothing: `null`). */
let inFlight = false;
let next: Asked | null | undefined; // undefined: nothing waits

/** The objects and relations to draw for what fits, from the robot's answers. */
export function highlightOf(found: { object: string; relations: Witness[] }[]): Highlight {
  return {
    objects: found.map((f) => f.object),
    links: found.flatMap((f) => f.relations.map((w) => ({ from: f.object, to: w.object, relation: w.relation.relation }))),
  };
}

async function ask(asked: Asked) {
  const { session, set } = store();
  if (!session) return;
  inFlight = true;
  try {
    const out = await api.teach(session, "which", asked as unknown as Record<string, unknown>);
    if (next === undefined) set({ highlight: highlightOf((out.result ?? []) as { object: string; relations: Witness[] }[]) });
  } catch {
    if (next === undefined) set({ highlight: null }); // a session that ended, a criterion half typed
  } finally {
    inFlight = false;
  }
  const then = next;
  next = undefined;
  if (then) await ask(then);
  else if (then === null) set({ highlight: null });
}

/** Outline what `asked` lets in, on a simulated robot's session (else nothing). */
export async function outline(asked: Asked) {
  const { session, choice } = store();
  if (!session || choice.kind !== "sim") return;
  if (inFlight) { next = asked; return; }
  await ask(asked);
}

export function clearOutline() {
  if (inFlight) next = null;
  else store().set({ highlight: null });
}
