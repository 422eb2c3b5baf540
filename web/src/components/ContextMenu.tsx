// The context menus: on a box (open what it calls, breakpoint, force an outcome,
// copy, delete), on a wire (delete it) and on the empty canvas (add a box there,
// paste, lay out, fit).

import { useEffect, useRef } from "react";
import { connect, deleteNodes, outputs, START, outcomesIn } from "../doc";
import { forceOutcome, toggleBreakpoint } from "../hooks/useDebugSession";
import { useEditor } from "../store";

export type MenuCommands = {
  openCallee: (nid: string) => void;
  copySelection: () => void;
  pasteClip: () => void;
  quickAddAt: (at: { x: number; y: number }, screen: { x: number; y: number }) => void;
  layout: () => void;
  fit: () => void;
  /** a comment frame around the selected boxes, or at a point of the canvas */
  group: (at?: { x: number; y: number }) => void;
};

export function ContextMenu({ commands }: { commands: MenuCommands }) {
  const menu = useEditor((s) => s.menu);
  const doc = useEditor((s) => s.hist.present);
  const gid = useEditor((s) => s.gid);
  const registry = useEditor((s) => s.registry);
  const sstate = useEditor((s) => s.sstate);
  const box = useRef<HTMLDivElement>(null);
  // the first item takes the focus, so the keyboard can go on from it (Tab, Enter)
  useEffect(() => { box.current?.querySelector("button")?.focus(); }, [menu]);
  if (!menu) return null;
  const { set, edit, select } = useEditor.getState();
  const close = () => set({ menu: null });
  const graph = doc.graphs.find((g) => g.id === gid);
  const item = (label: string, run: () => void, testid?: string) => (
    <button role="menuitem" data-testid={testid} onClick={() => { close(); run(); }}>{label}</button>
  );
  let items: React.ReactNode;
  if (menu.on === "box") {
    const n = graph?.nodes.find((x) => x.id === menu.id);
    const outs = n && (n.type === "Op" || n.type === "Test") ? outputs(n, outcomesIn(registry)) : [];
    const forced = sstate?.forced.find((f) => f.graph === gid && f.node === menu.id)?.outcome;
    items = (
      <>
        {n?.type === "Call" && item(`Open ${n.graph}`, () => commands.openCallee(menu.id))}
        {item("Toggle breakpoint", () => void toggleBreakpoint(gid, menu.id), "menu-breakpoint")}
        {outs.map((o) => (
          <button key={o} role="menuitem" data-testid={`force-${o}`} onClick={() => void forceOutcome(gid, menu.id, o)}>
            Next run: force “{o}”{forced === o ? " ✓" : ""}
          </button>
        ))}
        {item("Copy", () => { select([menu.id]); commands.copySelection(); })}
        {item("Group the selected boxes", () => { if (!useEditor.getState().selection.has(menu.id)) select([menu.id]); commands.group(); }, "menu-group")}
        {item("Delete", () => edit((x) => deleteNodes(x, gid, [menu.id])), "menu-delete")}
      </>
    );
  } else if (menu.on === "edge") {
    const [source, index] = menu.id.split(":");
    items = source === START ? item("The start wire goes to the graph's entry", () => undefined)
      : item("Delete wire", () => edit((x) => connect(x, gid, source, Number(index), null)), "menu-delete-wire");
  } else {
    items = (
      <>
        {item("Add a box here…", () => commands.quickAddAt(menu.at, { x: menu.x, y: menu.y }), "menu-add")}
        {item("Add a comment here", () => commands.group(menu.at), "menu-comment")}
        {item("Paste", commands.pasteClip, "menu-paste")}
        {item("Auto-layout", commands.layout)}
        {item("Zoom to fit", commands.fit)}
      </>
    );
  }
  return <div className="menu" role="menu" ref={box} style={{ left: menu.x, top: menu.y }} data-testid={`${menu.on}-menu`}>{items}</div>;
}
