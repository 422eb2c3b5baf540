// The editor's keyboard shortcuts (listed in panels.tsx SHORTCUTS, shown by ?).
// Keys typed into a field belong to the field, except Ctrl+S.

import { useReactFlow } from "@xyflow/react";
import { useEffect } from "react";
import { autoLayout } from "../doc";
import { useEditor } from "../store";
import { command } from "./useDebugSession";
import { FIT } from "./useProgramFile";

/** The context menu of the selected box, by its box (Shift+F10 or the menu key):
 *  forcing an outcome or a breakpoint without a mouse. */
function openMenuOfSelected() {
  const s = useEditor.getState();
  const ids = [...s.selection].filter((id) => !id.includes(":"));
  if (ids.length !== 1) return;
  const box = document.querySelector(`.react-flow__node[data-id="${CSS.escape(ids[0])}"]`)?.getBoundingClientRect();
  if (!box) return;
  s.set({ menu: { x: box.right - 20, y: box.top + 20, at: { x: 0, y: 0 }, on: "box", id: ids[0] } });
}

export function useShortcuts({ save, copySelection, pasteClip, quickAdd, group }: {
  save: () => void; copySelection: () => void; pasteClip: () => void; quickAdd: () => void; group: () => void;
}) {
  const flow = useReactFlow();
  useEffect(() => {
    const key = (e: KeyboardEvent) => {
      const t = e.target as HTMLElement | null;
      const typing = t instanceof HTMLInputElement || t instanceof HTMLTextAreaElement || t instanceof HTMLSelectElement || !!t?.isContentEditable;
      const mod = e.ctrlKey || e.metaKey;
      const k = e.key.toLowerCase();
      const s = useEditor.getState();
      if (mod && k === "s") { e.preventDefault(); save(); return; }
      if (typing) return;
      if (mod && k === "z") { e.preventDefault(); if (e.shiftKey) s.redo(); else s.undo(); }
      else if (mod && k === "y") { e.preventDefault(); s.redo(); }
      else if (mod && k === "c") copySelection();
      else if (mod && k === "v") pasteClip();
      else if (mod && k === "g") { e.preventDefault(); group(); }
      else if (mod && k === "a") {
        e.preventDefault();
        s.select(s.hist.present.graphs.find((g) => g.id === s.gid)?.nodes.map((n) => n.id) ?? []);
      }
      else if (mod || e.altKey) return;
      else if (e.key === "ContextMenu" || (e.shiftKey && e.key === "F10")) { e.preventDefault(); openMenuOfSelected(); }
      else if (e.key === "?") s.set({ help: !s.help });
      else if (k === "l") s.edit((x) => autoLayout(x, s.gid));
      else if (k === "f") void flow.fitView(FIT);
      else if (e.key === "/") { e.preventDefault(); quickAdd(); }
      else if (e.key === "F10") { e.preventDefault(); void command("step"); }
      else if (e.key === "F11") { e.preventDefault(); void command(e.shiftKey ? "step_out" : "step_over"); }
      else if (e.key === "F8") { e.preventDefault(); void command("continue"); }
      else if (e.key === "Escape") s.set({ menu: null, help: false });
    };
    window.addEventListener("keydown", key);
    return () => window.removeEventListener("keydown", key);
  }, [save, copySelection, pasteClip, quickAdd, group, flow]);
}
