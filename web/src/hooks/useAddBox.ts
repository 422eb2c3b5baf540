// Adding a box: where the user asked (a drop, a click of the canvas) or, from the
// palette, near the middle of the canvas where no box is; the new box is selected.
// And wiring an output to a box's input, as connecting two handles does.

import { useReactFlow } from "@xyflow/react";
import { useCallback } from "react";
import { START, addNode, connect, freeSpot, outputs, type NewNode, outcomesIn } from "../doc";
import { useEditor } from "../store";
import type { Pos } from "../types";

/** The index of output `handle` of box `source` (Start's one output is 0), or -1. */
export function outputIndex(source: string, handle: string | null): number {
  if (source === START) return 0;
  const { hist, gid, registry } = useEditor.getState();
  const n = hist.present.graphs.find((g) => g.id === gid)?.nodes.find((x) => x.id === source);
  return n ? outputs(n, outcomesIn(registry)).indexOf(handle ?? "") : -1;
}

/** Wire the output `handle` of `source` to `target`'s input (one edit). */
export function wire(source: string, handle: string | null, target: string) {
  const i = outputIndex(source, handle);
  const { edit, gid } = useEditor.getState();
  if (i >= 0) edit((x) => connect(x, gid, source, i, target));
}

export function useAddBox() {
  const flow = useReactFlow();
  return useCallback((spec: NewNode, pos?: Pos) => {
    const { hist, gid, edit, select } = useEditor.getState();
    const view = document.querySelector(".react-flow")?.getBoundingClientRect();
    const middle = view ? { x: view.left + view.width / 2 - 80, y: view.top + view.height / 2 - 60 } : { x: window.innerWidth / 2, y: window.innerHeight / 2 };
    const at = pos ?? freeSpot(flow.screenToFlowPosition(middle), Object.values(hist.present.layout[gid] ?? {}));
    let made = "";
    edit((x) => { const [d, id] = addNode(x, gid, spec, at); made = id; return d; });
    select([made]);
    return made;
  }, [flow]);
}
