// Teaching the simulated robot (programming by demonstration): a teaching
// session, its commands, and the program made from a demonstrated run. Plain
// functions over the store, as the debugger's are.

import { api } from "../api";
import { useEditor, type Picked } from "../store";
import type { TeachState } from "../types";
import { refreshLists } from "./useProgramFile";

const store = () => useEditor.getState();

export async function startTeaching() {
  const { choice, set, fail, nextFrame } = store();
  try {
    const s = await api.startTeaching(choice.scene, choice.seed);
    set({ session: s.id, teaching: true, teachState: { ...s.state.world, ...(s.state.teach ?? {}) } as TeachState, sstate: null, trace: [] });
    nextFrame();
  } catch (e) { fail(e); }
}

export async function teach(command: string, body: Record<string, unknown> = {}) {
  const { session, sstate, set, nextFrame } = store();
  if (!session) return null;
  const out = await api.teach(session, command, body);
  if (out.state) set({ teachState: out.state });
  if (out.state && sstate) set({ sstate: { ...sstate, world: { ...sstate.world, ...(out.state as object) } } });
  nextFrame();
  return out;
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
