// The 3D view's frames as they come on the session's WebSocket (`pose` messages),
// handed to whoever draws them without going through React's state: 30 a second
// would re-render the editor 30 times a second.

import type { PoseFrame } from "./place";

type Listener = (frame: PoseFrame) => void;
const listeners = new Set<Listener>();

export function onPose(listener: Listener): () => void {
  listeners.add(listener);
  return () => { listeners.delete(listener); };
}

export function emitPose(frame: PoseFrame) {
  for (const l of listeners) l(frame);
}
