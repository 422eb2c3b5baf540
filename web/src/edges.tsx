// The wires on the canvas. A forward wire is a curve; a wire back to a box at or
// left of where it starts (a loop, as Fig. 8(a)'s retry) and a wire from a box
// to itself are routed around the boxes, below both, as Node-RED and Groot2
// draw them: drawn as curves they ran behind the boxes and looked like a second
// forward wire, or a stub.

import { BaseEdge, getBezierPath, useInternalNode, type EdgeProps } from "@xyflow/react";
import { memo } from "react";

const CLEAR = 28; // px a loop keeps from the boxes it goes around
const BEND = 10; // corner radius

type Box = { x: number; y: number; width: number; height: number };

function boxOf(node: ReturnType<typeof useInternalNode>): Box | null {
  if (!node) return null;
  const { x, y } = node.internals.positionAbsolute;
  return { x, y, width: node.measured.width ?? 0, height: node.measured.height ?? 0 };
}

/** A path of straight runs with rounded corners through `points`. */
function rounded(points: [number, number][]): string {
  let d = `M ${points[0][0]},${points[0][1]}`;
  for (let i = 1; i < points.length - 1; i++) {
    const [px, py] = points[i - 1];
    const [x, y] = points[i];
    const [nx, ny] = points[i + 1];
    const r = Math.min(BEND, Math.hypot(x - px, y - py) / 2, Math.hypot(nx - x, ny - y) / 2);
    const a = [x - Math.sign(x - px) * r, y - Math.sign(y - py) * r];
    const b = [x + Math.sign(nx - x) * r, y + Math.sign(ny - y) * r];
    d += ` L ${a[0]},${a[1]} Q ${x},${y} ${b[0]},${b[1]}`;
  }
  const [lx, ly] = points[points.length - 1];
  return `${d} L ${lx},${ly}`;
}

/** The route of a loop: out to the right, down below both boxes, back left of
 *  the target, and into its input. Exported for its test. */
export function loopRoute(sx: number, sy: number, tx: number, ty: number, source: Box, target: Box): [number, number][] {
  const below = Math.max(source.y + source.height, target.y + target.height) + CLEAR;
  return [[sx, sy], [sx + CLEAR, sy], [sx + CLEAR, below], [tx - CLEAR, below], [tx - CLEAR, ty], [tx, ty]];
}

function FlowEdge(props: EdgeProps) {
  const { source, target, sourceX, sourceY, targetX, targetY, sourcePosition, targetPosition, markerEnd, style, label, interactionWidth } = props;
  const from = boxOf(useInternalNode(source));
  const to = boxOf(useInternalNode(target));
  const back = source === target || targetX <= sourceX + CLEAR;
  if (back && from && to) {
    const points = loopRoute(sourceX, sourceY, targetX, targetY, from, to);
    const [, , , [lx, ly]] = points;
    return <BaseEdge path={rounded(points)} markerEnd={markerEnd} style={style} label={label} labelX={(points[2][0] + lx) / 2} labelY={ly}
      interactionWidth={interactionWidth} className="loop" />;
  }
  const [path, labelX, labelY] = getBezierPath({ sourceX, sourceY, sourcePosition, targetX, targetY, targetPosition });
  return <BaseEdge path={path} markerEnd={markerEnd} style={style} label={label} labelX={labelX} labelY={labelY} interactionWidth={interactionWidth} />;
}

export const edgeTypes = { flow: memo(FlowEdge) };
