// The live 3D view of a sim session's place (issue 20): the PR2 and the scene's
// bodies, moved by the session's frames; orbit, pan and zoom, or the head camera's,
// the top or a third person's view; what the robot perceived as boxes with their
// labels and matches; a preview's ghost; a click on an object picks it as a click
// on the head camera image does. The drawing is PlaceView's (view3d/place.ts).

import { useEffect, useRef, useState } from "react";
import { api } from "../api";
import { useEditor } from "../store";
import type { SessionState } from "../types";
import { onPose } from "../view3d/frames";
import { PlaceView, type Perceived, type Scene3D, type ViewKind } from "../view3d/place";

declare global {
  interface Window { __roboflow3d?: PlaceView }
}

export function View3D({ session, version, state, onPick }: {
  session: string; version: number; state: SessionState | null;
  onPick?: (u: number, v: number) => void;
}) {
  const canvas = useRef<HTMLCanvasElement>(null);
  const [view, setView] = useState<PlaceView | null>(null);
  const [kind, setKind] = useState<ViewKind>("third");
  const [failed, setFailed] = useState<string | null>(null);
  const [ready, setReady] = useState(false);
  const preview = useEditor((s) => s.preview);
  const highlight = useEditor((s) => s.highlight);
  const picking = useEditor((s) => s.picking);
  const nextFrame = useEditor((s) => s.nextFrame);
  const [moving, setMoving] = useState(false); // dragging objects by hand
  const [moved, setMoved] = useState<string | null>(null);

  useEffect(() => { // one view per canvas, with the robot loaded once
    if (!canvas.current) return;
    let v: PlaceView;
    try {
      v = new PlaceView(canvas.current, api.meshUrl);
    } catch (e) {
      queueMicrotask(() => setFailed(`no 3D view here: ${(e as Error).message}`));
      return;
    }
    window.__roboflow3d = v;
    queueMicrotask(() => setView(v));
    v.loadRobot(api.robotUrl()).then(() => { v.setView("third"); setReady(true); }).catch((e) => setFailed(`the robot's model did not load: ${e}`));
    const off = onPose((f) => v.applyFrame(f));
    return () => { off(); v.dispose(); if (window.__roboflow3d === v) delete window.__roboflow3d; };
  }, []);

  useEffect(() => { // the place, again after each command (objects may have come)
    if (!view || !ready || state?.running) return;
    let live = true;
    api.scene3d(session).then((m) => { if (live) view.setScene(m as Scene3D); }).catch(() => undefined);
    return () => { live = false; };
  }, [view, ready, session, version, state?.running]);

  const world = state?.world;
  // the perceived part of the state, as a key: a state message that changes none of
  // it (most steps of a run) draws nothing again
  const seen = JSON.stringify([world?.detections, world?.matched, world?.similarity, world?.found, highlight]);
  useEffect(() => { // what the robot perceived
    if (!view) return;
    const w = world;
    const byObject = Object.fromEntries(Object.entries(w?.matched ?? {}).map(([lm, obj]) => [obj, lm]));
    const lit = new Set(highlight?.objects ?? []);
    const similarity: Record<string, number> = w?.similarity ?? {};
    const items: Perceived[] = (w?.detections ?? []).filter((d) => d.size && d.position).map((d) => ({
      name: d.name, size: d.size!, position: d.position!, yaw: d.yaw ?? 0, role: d.role, points: d.points ?? [],
      landmark: byObject[d.name], similarity: byObject[d.name] ? similarity[byObject[d.name]] : undefined,
      lit: lit.has(d.name), found: (w?.found ?? []).includes(d.name),
    }));
    view.setPerceived(items);
    view.setRelations(highlight?.links ?? [], items);
  }, [view, seen]); // eslint-disable-line react-hooks/exhaustive-deps -- seen is world's key

  useEffect(() => {
    if (!view) return;
    if (preview) view.playGhost(preview.frames, preview.joints, preview.base_path); else view.hideGhost();
  }, [view, preview]);

  useEffect(() => { view?.setView(kind); }, [view, kind, ready]);

  return (
    <figure className="view3d" data-testid="view3d">
      <div className={`view3d-stage${picking ? " picking" : ""}`}>
        <canvas ref={canvas} data-testid="view3d-canvas" data-ready={ready ? "true" : "false"}
          className={moving ? "moving" : undefined}
          title={picking ? "click an object to describe it" : moving ? "drag an object to put it elsewhere" : "drag to orbit, right-drag to pan, wheel to zoom"}
          onClick={(e) => {
            if (!view || !picking || !onPick) return;
            const hit = view.pick(e.clientX, e.clientY);
            if (hit) onPick(hit.u, hit.v);
          }}
          onPointerDown={(e) => {
            if (!view || !moving || state?.running) return;
            if (view.grab(e.clientX, e.clientY)) e.currentTarget.setPointerCapture(e.pointerId);
          }}
          onPointerMove={(e) => { if (moving) view?.drag(e.clientX, e.clientY); }}
          onPointerUp={() => {
            const put = moving ? view?.drop() : null;
            if (!put) return;
            api.put(session, put.name, [put.x, put.y])
              .then((r) => setMoved(`${r.object} put at (${r.position[0].toFixed(2)}, ${r.position[1].toFixed(2)}): the robot sees it when it looks again`))
              .catch((err) => setMoved(`${put.name} stays where it was: ${(err as Error).message}`))
              .finally(nextFrame); // the place and the head camera again, as the simulator has them
          }} />
        <img className="inset" src={api.cameraUrl(session, "head", version)} alt="head camera" data-testid="view3d-inset" />
      </div>
      <figcaption>
        {(["third", "top", "head"] as ViewKind[]).map((k) => (
          <button key={k} className={kind === k ? "on" : ""} data-testid={`view3d-${k}`} onClick={() => setKind(k)}>
            {k === "third" ? "third person" : k === "top" ? "top" : "head camera"}
          </button>
        ))}
        <button className={moving ? "on" : ""} data-testid="view3d-move" disabled={!!state?.running}
          title="drag objects in the 3D view to put them elsewhere by hand, as a person would: the program meets a changed place"
          onClick={() => setMoving(!moving)}>move objects</button>
        {moved && <span className="muted" data-testid="view3d-moved"> · {moved}</span>}
        {preview && <span className="muted" data-testid="view3d-ghost"> · ghost: {preview.node} → {preview.outcome}</span>}
        {failed && <span className="error" data-testid="view3d-error"> {failed}</span>}
      </figcaption>
    </figure>
  );
}
