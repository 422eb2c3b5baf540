// The inspector of a comment or group (a frame): its text, its colour, and
// Delete. Typing the text is one undo step.

import { deleteFrames, framesOf, setFrame } from "../doc";
import { useEditor } from "../store";

export const FRAME_COLORS: [string, string][] = [
  ["#8756c4", "purple"], ["#3a78c8", "blue"], ["#3c9a5f", "green"], ["#c9a227", "yellow"], ["#e8892b", "orange"], ["#c0392b", "red"], ["#667085", "grey"],
];

export function FrameInspector({ index }: { index: number }) {
  const gid = useEditor((s) => s.gid);
  const frame = useEditor((s) => framesOf(s.hist.present, s.gid)[index]);
  const { edit, select } = useEditor.getState();
  if (!frame) return null;
  return (
    <div className="inspector" data-testid="frame-inspector">
      <h3>Comment / group</h3>
      <label className="field">
        <span>text</span>
        <textarea rows={3} value={frame.title} data-testid="frame-title" autoFocus
          onChange={(e) => edit((d) => setFrame(d, gid, index, { title: e.target.value }), `frame:${gid}:${index}:title`)} />
      </label>
      <label className="field">
        <span>colour</span>
        <select value={frame.color} data-testid="frame-color" onChange={(e) => edit((d) => setFrame(d, gid, index, { color: e.target.value }))}>
          {FRAME_COLORS.map(([c, n]) => <option key={c} value={c}>{n}</option>)}
        </select>
      </label>
      <p className="muted">Dragged, a group takes the boxes in it along. Its place and size are layout: they do not change what the program does.</p>
      <button data-testid="frame-delete" onClick={() => { edit((d) => deleteFrames(d, gid, [index])); select([]); }}>Delete the frame (not its boxes)</button>
    </div>
  );
}
