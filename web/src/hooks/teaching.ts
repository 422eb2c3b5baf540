// Teaching the simulated robot (programming by demonstration): a teaching
// session, its commands, and the program made from a demonstrated run. Plain
// functions over the store, as the debugger's are.

import { api, ApiError } from "../api";
import { useEditor, type Picked } from "../store";
import type { TeachState } from "../types";
import { refreshLists } from "./useProgramFile";

const store = () => useEditor.getState();

export async function startTeaching() {
  const { choice, set, fail, nextFrame } = store();
  try {
    const s = await api.startTeaching(choice.scene, choice.seed, choice.speed ?? null);
    set({ session: s.id, teaching: true, teachState: { ...s.state.world, ...(s.state.teach ?? {}) } as TeachState, sstate: null, trace: [] });
    nextFrame();
  } catch (e) { fail(e); }
}

/** The teaching commands sent so far, in turn: a click on the camera while the robot
 *  still turns its head for the last one waits for it, as a user expects, rather
 *  than being refused because the session is busy. */
let queue: Promise<unknown> = Promise.resolve();
const BUSY_WAIT_MS = 500;
const BUSY_TRIES = 120; // a minute: a command the server answered "still busy" goes on

export function teach(command: string, body: Record<string, unknown> = {}) {
  const next = queue.then(() => send(command, body), () => send(command, body));
  queue = next.catch(() => undefined);
  return next;
}

async function send(command: string, body: Record<string, unknown>) {
  const { session } = store();
  if (!session) return null;
  for (let tried = 1; ; tried++) {
    try {
      const out = await api.teach(session, command, body);
      const { sstate, set, nextFrame } = store();
      if (out.state) set({ teachState: out.state });
      if (out.state && sstate) set({ sstate: { ...sstate, world: { ...sstate.world, ...(out.state as object) } } });
      nextFrame();
      return out;
    } catch (e) {
      // the command before this one is still going on (the server answered it
      // "still busy"): wait for it, then send this one
      const busy = e instanceof ApiError && (e.status === 409 && e.detail.includes("is running"));
      if (!busy || tried >= BUSY_TRIES || store().session !== session) throw e;
      await new Promise((r) => window.setTimeout(r, BUSY_WAIT_MS));
    }
  }
}

/** Make a program of the run demonstrated so far, and open it. */
export async function makeProgram(name: string, open: (name: string) => Promise<void>) {
  const { session, flash, fail } = store();
  if (!session) return;
  try {
    await api.teachProgram(session, name);
    await refreshLists();
    await open(name);
    flash(`Made ${name} from the demonstrated run: add loops and branches to it.`);
  } catch (e) { fail(e); }
}

/** Describe the object at pixel (u, v) of the head camera image (a Detect's object,
 *  picked by clicking it): it becomes the Detect being made, outlined. */
export async function pickAt(u: number, v: number) {
  const { set, fail } = store();
  try {
    const out = await teach("describe_at_pixel", { u, v });
    if (out?.result) set({ picked: out.result as Picked, picking: false });
  } catch (e) { fail(e); }
}
