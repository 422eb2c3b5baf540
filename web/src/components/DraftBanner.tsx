// Offers the unsaved draft of this program that the browser kept (after a reload
// or a crash), until the user restores or discards it.

import type { ProgramFileCommands } from "../hooks/useProgramFile";
import { useEditor } from "../store";

export function DraftBanner({ files }: { files: ProgramFileCommands }) {
  const offer = useEditor((s) => s.draftOffer);
  const name = useEditor((s) => s.name);
  if (!offer) return null;
  return (
    <div className="banner" data-testid="draft-banner" role="status">
      An unsaved draft of {name} from {offer.time} was kept.
      <button data-testid="restore-draft" onClick={files.restoreDraft}>Restore it</button>
      <button data-testid="discard-draft" onClick={files.discardDraft}>Discard it</button>
    </div>
  );
}
