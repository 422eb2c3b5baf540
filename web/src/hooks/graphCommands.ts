// The graphs of the program: a new one (to call with a Call box, with parameters
// of its own), renaming one (its Calls follow) and deleting one. Plain functions
// over the store, as the debugger's are; each is one undo step.

import { addGraph, callersOf, deleteGraph, graphNameProblem, renameGraph } from "../doc";
import { useEditor } from "../store";

const store = () => useEditor.getState();

/** Ask for a name and add an empty graph by it, then show it. */
export function newGraph() {
  const { hist, edit, showGraph, flash } = store();
  const name = window.prompt("Name of the new graph (letters, digits, _):");
  if (!name) return;
  const problem = graphNameProblem(hist.present, name);
  if (problem) { flash(`No graph made: ${problem}`); return; }
  edit((d) => addGraph(d, name));
  showGraph(name);
}

/** Ask for a new name of the graph shown; its Calls are renamed with it. */
export function renameShownGraph() {
  const { hist, gid, edit, showGraph, flash } = store();
  if (gid === hist.present.graphs[0]?.id) { flash("The main graph keeps its name: a program starts there"); return; }
  const name = window.prompt(`New name of graph ${gid}:`, gid);
  if (!name || name === gid) return;
  const problem = graphNameProblem(hist.present, name, gid);
  if (problem) { flash(`Not renamed: ${problem}`); return; }
  edit((d) => renameGraph(d, gid, name));
  showGraph(name);
}

/** Delete the graph shown, unless it is main or a Call still names it. */
export function deleteShownGraph() {
  const { hist, gid, edit, flash } = store();
  if (gid === hist.present.graphs[0]?.id) { flash("The main graph cannot be deleted: a program starts there"); return; }
  const callers = callersOf(hist.present, gid);
  if (callers.length) { flash(`Not deleted: ${gid} is called from ${callers.join(", ")}; delete or change those Calls first`); return; }
  edit((d) => deleteGraph(d, gid));
  flash(`Deleted graph ${gid} (Undo brings it back)`);
}
