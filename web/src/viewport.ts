import { useCallback, type PointerEvent, type RefObject } from "react";

/**
 * Panning a canvas of hundreds of boxes is smooth only if the browser moves one
 * composited layer instead of repainting every box at every frame; but while
 * boxes are edited, such a layer is slower (each change redraws much more of
 * it), and it keeps the resolution it was drawn at, so a zoom leaves it blurred.
 * So the viewport is a layer (`will-change: transform`) only while it moves, and
 * is redrawn sharp when the move ends. While it moves, the canvas has the class
 * `moving`, which spares the browser from testing the pointer against every
 * box and curve at each mouse move; and a drag that starts on the empty canvas
 * captures the pointer, so the browser need not find what is under it at every
 * move. Returns the handlers to give React Flow's `onMoveStart` and
 * `onMoveEnd`, and the canvas element's `onPointerDownCapture`.
 */
export function useMovingLayer(canvas: RefObject<HTMLElement | null>) {
  const set = useCallback((moving: boolean) => {
    const layer = canvas.current?.querySelector<HTMLElement>(".react-flow__viewport");
    if (layer) layer.style.willChange = moving ? "transform" : "";
    canvas.current?.classList.toggle("moving", moving);
  }, [canvas]);
  const onMoveStart = useCallback(() => set(true), [set]);
  const onMoveEnd = useCallback(() => set(false), [set]);
  const onPointerDownCapture = useCallback((e: PointerEvent<HTMLElement>) => {
    const target = e.target as HTMLElement;
    if (e.button === 0 && target.classList.contains("react-flow__pane")) {
      target.setPointerCapture(e.pointerId);
    }
  }, []);
  return { onMoveStart, onMoveEnd, onPointerDownCapture };
}
