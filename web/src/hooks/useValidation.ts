// Validation and the .rf text as you draw: the document is checked 150 ms after
// the last edit, against the server's procedure library and the scene chosen in
// the debugger, so a misspelt action is a problem in the list before Run, not a
// refusal after it (an error for the simulated PR2, a warning for the dry world,
// which needs no library). Answers to older documents are dropped.

import { useEffect, useRef } from "react";
import { ApiError, api } from "../api";
import { useEditor } from "../store";

export const CHECK_DELAY_MS = 150;

export function useValidation() {
  const doc = useEditor((s) => s.hist.present);
  const scene = useEditor((s) => s.choice.scene);
  // a dry run needs no library: what it lacks is then a warning of what a robot run would refuse
  const severity = useEditor((s) => (s.choice.kind === "sim" ? "error" : "warning"));
  const ticket = useRef(0);
  useEffect(() => {
    const t = window.setTimeout(async () => {
      const mine = ++ticket.current;
      const { set } = useEditor.getState();
      try {
        const [v, c] = await Promise.all([api.validate(doc, { scene, severity }), api.convert(doc)]);
        if (mine === ticket.current) set({ problems: v.problems, rf: c.rf });
      } catch (e) {
        if (e instanceof ApiError && mine === ticket.current) set({ problems: e.problems });
      }
    }, CHECK_DELAY_MS);
    return () => window.clearTimeout(t);
  }, [doc, scene, severity]);
}
