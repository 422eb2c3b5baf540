// The canvas: React Flow drawing the open graph (useCanvasModel), with what a
// user does on it: drop from the palette, wire, let a wire go on empty canvas or
// on a box, double-click for quick-add, right-click for a menu. Its own
// component, so that a drag re-renders the canvas and not the whole editor.

import { Background, Controls as FlowControls, MiniMap, ReactFlow, useReactFlow, type OnConnectEnd } from "@xyflow/react";
import { useCallback, type RefObject } from "react";
import { FRAME, boxTypes, isFrame, type BoxNode } from "../boxes";
import { START, type NewNode } from "../doc";
import { edgeTypes } from "../edges";
import { useAddBox, wire } from "../hooks/useAddBox";
import { useCanvasModel } from "../hooks/useCanvasModel";
import { FIT } from "../hooks/useProgramFile";
import type { PaletteItem } from "../panels";
import { useEditor } from "../store";
import { useMovingLayer } from "../viewport";
import { ContextMenu, type MenuCommands } from "./ContextMenu";
import { QuickAdd } from "./QuickAdd";

export function Canvas({ section, palette, commands }: {
  section: RefObject<HTMLElement | null>;
  palette: { title: string; items: PaletteItem[] }[];
  commands: MenuCommands;
}) {
  const flow = useReactFlow();
  const canvas = useCanvasModel();
  const addAt = useAddBox();
  const moving = useMovingLayer(section);
  const quick = useEditor((s) => s.quick);
  const { set, select } = useEditor.getState();

  const onDrop = useCallback((e: React.DragEvent) => {
    e.preventDefault();
    const raw = e.dataTransfer.getData("application/roboflow");
    if (raw) addAt(JSON.parse(raw) as NewNode, flow.screenToFlowPosition({ x: e.clientX, y: e.clientY }));
  }, [addAt, flow]);

  // a wire let go on empty canvas opens quick-add there, and the new box is wired
  // to it; let go on a box's body, it goes to that box's input
  const onConnectEnd: OnConnectEnd = useCallback((event, state) => {
    if (state.isValid || !state.fromNode || state.fromHandle?.type !== "source") return;
    const p = "changedTouches" in event ? event.changedTouches[0] : event;
    const box = document.elementFromPoint(p.clientX, p.clientY)?.closest<HTMLElement>(".react-flow__node");
    const target = box?.dataset.id;
    if (target && target !== state.fromNode.id && target !== START && !isFrame(target)) {
      wire(state.fromNode.id, state.fromHandle.id ?? null, target);
      return;
    }
    if (target && !isFrame(target)) return;
    set({ quick: { at: flow.screenToFlowPosition({ x: p.clientX, y: p.clientY }), screen: { x: p.clientX, y: p.clientY },
      from: { source: state.fromNode.id, handle: state.fromHandle.id ?? null } } });
  }, [flow, set]);

  // the new box goes where quick-add was asked for, but within the view
  const addFromQuick = useCallback((spec: NewNode, where: NonNullable<typeof quick>) => {
    const view = section.current?.getBoundingClientRect();
    const far = view ? flow.screenToFlowPosition({ x: view.right - 220, y: view.bottom - 170 }) : where.at;
    const made = addAt(spec, { x: Math.min(where.at.x, far.x), y: Math.min(where.at.y, far.y) });
    if (where.from) wire(where.from.source, where.from.handle, made);
  }, [addAt, flow, section]);

  // React Flow hands its event props to every box and wire: they stay the same
  // functions, or each step of a drag re-renders all 500 boxes' wires
  const menuAt = useCallback((e: React.MouseEvent | MouseEvent, on: "box" | "edge" | "pane", id: string) => {
    e.preventDefault();
    set({ menu: { x: e.clientX, y: e.clientY, at: flow.screenToFlowPosition({ x: e.clientX, y: e.clientY }), on, id } });
  }, [flow, set]);
  const onNodeDoubleClick = useCallback((_: React.MouseEvent, n: BoxNode) => {
    if (isFrame(n.id)) select([n.id]); else commands.openCallee(n.id);
  }, [commands, select]);
  const onNodeContextMenu = useCallback((e: React.MouseEvent, n: BoxNode) => {
    if (n.id !== START && !n.id.startsWith(FRAME)) menuAt(e, "box", n.id); else e.preventDefault();
  }, [menuAt]);
  const onEdgeContextMenu = useCallback((e: React.MouseEvent, ed: { id: string }) => menuAt(e, "edge", ed.id), [menuAt]);
  const onPaneContextMenu = useCallback((e: React.MouseEvent | MouseEvent) => menuAt(e, "pane", ""), [menuAt]);
  const onPaneClick = useCallback((e: React.MouseEvent) => {
    set({ menu: null });
    if (e.detail === 2) set({ quick: { at: flow.screenToFlowPosition({ x: e.clientX, y: e.clientY }), screen: { x: e.clientX, y: e.clientY } } });
  }, [flow, set]);

  return (
    <section className="canvas" ref={section} onPointerDownCapture={moving.onPointerDownCapture} onDrop={onDrop}
      onDragOver={(e) => { e.preventDefault(); e.dataTransfer.dropEffect = "copy"; }} data-testid="canvas" aria-label="the program's graph">
      <ReactFlow<BoxNode>
        nodes={canvas.nodes} edges={canvas.edges} nodeTypes={boxTypes} edgeTypes={edgeTypes}
        onNodesChange={canvas.onNodesChange} onEdgesChange={canvas.onEdgesChange} onDelete={canvas.onDelete} onConnect={canvas.onConnect}
        onConnectEnd={onConnectEnd} isValidConnection={canvas.isValidConnection}
        onNodeDoubleClick={onNodeDoubleClick} onNodeContextMenu={onNodeContextMenu} onEdgeContextMenu={onEdgeContextMenu}
        onPaneContextMenu={onPaneContextMenu} onPaneClick={onPaneClick}
        onMoveStart={moving.onMoveStart} onMoveEnd={moving.onMoveEnd}
        deleteKeyCode={["Delete", "Backspace"]} multiSelectionKeyCode={["Shift", "Meta", "Control"]}
        selectionKeyCode="Shift" zoomOnDoubleClick={false} minZoom={0.05} fitView fitViewOptions={FIT}
      >
        <Background />
        <MiniMap pannable zoomable ariaLabel="overview of the graph" />
        <FlowControls />
      </ReactFlow>
      <ContextMenu commands={commands} />
      {quick && <QuickAdd where={quick} groups={palette} onAdd={addFromQuick} onClose={() => set({ quick: null })} />}
    </section>
  );
}
