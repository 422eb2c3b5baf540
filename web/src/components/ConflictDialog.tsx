// Shown when a save finds the program changed elsewhere since it was opened
// (HTTP 412): the user's version is kept until they choose what becomes of it.

import { api } from "../api";
import { DRAFT, type ProgramFileCommands } from "../hooks/useProgramFile";
import { useEditor } from "../store";

export function ConflictDialog({ files }: { files: ProgramFileCommands }) {
  const conflict = useEditor((s) => s.conflict);
  const name = useEditor((s) => s.name);
  if (!conflict) return null;
  const saveAs = () => {
    const n = window.prompt("Save your version as:", `${name}_mine`);
    if (n) void files.save(null, n, true);
  };
  const overwrite = async () => {
    try { void files.save((await api.program(name)).etag); } catch (e) { useEditor.getState().fail(e); }
  };
  const reload = () => {
    localStorage.removeItem(DRAFT(name));
    useEditor.getState().set({ conflict: null });
    void files.open(name);
  };
  return (
    <div className="overlay" data-testid="conflict" role="dialog" aria-modal="true" aria-labelledby="conflict-title">
      <div className="dialog">
        <h2 id="conflict-title">{name} was changed elsewhere</h2>
        <p>Someone saved {name} after you opened it. Your version is kept until you choose.</p>
        <button data-testid="conflict-copy" onClick={saveAs}>Save mine under another name</button>
        <button data-testid="conflict-overwrite" onClick={() => void overwrite()}>Overwrite theirs with mine</button>
        <button data-testid="conflict-reload" onClick={reload}>Discard mine, load theirs</button>
      </div>
    </div>
  );
}
