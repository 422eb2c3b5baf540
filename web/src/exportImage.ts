// Export of the open graph as SVG or PNG (for papers and docs) and of the
// program as its JSON file. The image is the whole graph at 1:1, whatever the
// view shows, drawn by html-to-image as React Flow's own example does.

import { getNodesBounds, getViewportForBounds, type Node } from "@xyflow/react";
import { toPng, toSvg } from "html-to-image";
import type { ProgramFile } from "./types";

function download(href: string, file: string) {
  const a = document.createElement("a");
  a.href = href;
  a.download = file;
  a.click();
}

export async function exportGraph(format: "svg" | "png", nodes: Node[], file: string) {
  const layer = document.querySelector<HTMLElement>(".react-flow__viewport");
  if (!layer || !nodes.length) throw new Error("nothing to export: the graph has no boxes");
  const bounds = getNodesBounds(nodes);
  const width = Math.ceil(bounds.width + 80);
  const height = Math.ceil(bounds.height + 80);
  const view = getViewportForBounds(bounds, width, height, 0.1, 2, 40);
  const options = {
    backgroundColor: "#ffffff", width, height,
    style: { width: `${width}px`, height: `${height}px`, transform: `translate(${view.x}px, ${view.y}px) scale(${view.zoom})` },
  };
  download(format === "svg" ? await toSvg(layer, options) : await toPng(layer, options), `${file}.${format}`);
}

export function exportProgram(doc: ProgramFile) {
  const url = URL.createObjectURL(new Blob([JSON.stringify(doc, null, 2) + "\n"], { type: "application/json" }));
  download(url, `${doc.name}.json`);
  window.setTimeout(() => URL.revokeObjectURL(url), 1000);
}
