// The program file: opening, saving (with the server's ETag, so two editors never
// overwrite each other unseen), the draft kept in the browser across reloads, and
// new, rename and delete. Nothing the user typed is lost: an unsaved document is a
// draft until it is saved, discarded, or undone back to what was saved.

import { useReactFlow } from "@xyflow/react";
import { useCallback, useEffect, useRef } from "react";
import { ApiError, api } from "../api";
import { emptyProgram } from "../doc";
import { isDirty, useEditor } from "../store";
import type { ProgramFile } from "../types";

export const DRAFT = (name: string) => `roboflow:draft:${name}`;
export const FIT = { padding: 0.2, maxZoom: 1 };

/** The program named in the address bar, so a reload or a shared link opens it. */
function showInUrl(name: string) {
  const url = new URL(location.href);
  url.searchParams.set("program", name);
  window.history.replaceState(null, "", url.toString());
}

export async function refreshLists() {
  const [registry, programs] = await Promise.all([api.registry(), api.programs()]);
  useEditor.getState().set({ registry, programs });
  return programs;
}

export function useProgramFile() {
  // React Flow hands out a new instance once its viewport is ready; `open` reads it
  // through a ref so that it stays one function and the first load runs once.
  const flow = useReactFlow();
  const flowRef = useRef(flow);
  useEffect(() => { flowRef.current = flow; }, [flow]);

  const open = useCallback(async (n: string, graphId = "main", keepCrumbs = false) => {
    const store = useEditor.getState();
    try {
      const s = await api.program(n);
      store.load(n, s.etag, s.program, graphId, keepCrumbs);
      // a program made for other scenes than the one chosen is run in its own first
      // (stack_cups on blocks sees no cup); not while a session shows its scene, nor
      // for a called program opened from its caller
      const { choice, session } = useEditor.getState();
      if (!keepCrumbs) store.set({ ownScenes: s.scenes ?? [] });
      if (!session && !keepCrumbs && s.scenes?.length && !s.scenes.includes(choice.scene)) store.set({ choice: { ...choice, scene: s.scenes[0] } });
      showInUrl(n);
      api.outcomes(n).then((outcomes) => { if (useEditor.getState().name === n) store.set({ outcomes }); }, () => undefined);
      const raw = localStorage.getItem(DRAFT(n));
      const draft = raw ? (JSON.parse(raw) as { doc: ProgramFile; time: string }) : null;
      if (draft && JSON.stringify(draft.doc) !== JSON.stringify(s.program)) store.set({ draftOffer: { doc: draft.doc, time: draft.time } });
      else {
        if (draft) localStorage.removeItem(DRAFT(n));
        store.set({ draftOffer: null });
      }
      window.setTimeout(() => {
        if (s.program.graphs.some((g) => g.nodes.length)) void flowRef.current.fitView(FIT);
        else void flowRef.current.setViewport({ x: 80, y: 60, zoom: 1 });
      }, 50);
    } catch (e) {
      store.fail(e);
    }
  }, []);

  const save = useCallback(async (over?: string | null, as?: string, create = false) => {
    const store = useEditor.getState();
    const name = as ?? store.name;
    const doc = store.hist.present;
    try {
      const s = await api.save(name, { ...doc, name }, create ? null : over === undefined ? store.etag : over, create);
      if (name !== store.name) localStorage.removeItem(DRAFT(store.name));
      store.markSaved(name, s.etag, s.program);
      showInUrl(name);
      localStorage.removeItem(DRAFT(name));
      await refreshLists();
      store.flash(s.valid ? `Saved ${name}.` : `Saved ${name}, with problems to fix before it can run.`);
    } catch (e) {
      if (e instanceof ApiError && e.status === 412) store.set({ conflict: { mine: doc } });
      else store.fail(e);
    }
  }, []);

  // the first load: the lists, the scenes, and the program the address names
  useEffect(() => {
    (async () => {
      const progs = await refreshLists();
      const scenes = await api.scenes();
      const store = useEditor.getState();
      store.set({ scenes, choice: { ...store.choice, scene: scenes.find((s) => s.default)?.name ?? "blocks" } });
      const first = new URLSearchParams(location.search).get("program") ?? progs[0]?.name;
      if (first) await open(first);
    })().catch((e) => useEditor.getState().fail(e));
  }, [open]);

  // a draft is kept across reloads while the document differs from the saved one,
  // and dropped when it no longer does (undone back to what was saved)
  const name = useEditor((s) => s.name);
  const doc = useEditor((s) => s.hist.present);
  const dirty = useEditor(isDirty);
  useEffect(() => {
    if (!name) return;
    if (dirty) localStorage.setItem(DRAFT(name), JSON.stringify({ doc, time: new Date().toLocaleString() }));
    else if (!useEditor.getState().draftOffer) localStorage.removeItem(DRAFT(name));
  }, [doc, name, dirty]);
  // leaving with unsaved changes asks first
  useEffect(() => {
    const warn = (e: BeforeUnloadEvent) => { if (dirty) { e.preventDefault(); e.returnValue = ""; } };
    window.addEventListener("beforeunload", warn);
    return () => window.removeEventListener("beforeunload", warn);
  }, [dirty]);

  const newProgram = useCallback(async () => {
    const n = window.prompt("Name of the new program (letters, digits, _):");
    if (!n) return;
    try {
      await api.save(n, emptyProgram(n), null, true);
      await refreshLists();
      await open(n);
    } catch (e) { useEditor.getState().fail(e); }
  }, [open]);

  const renameProgram = useCallback(async () => {
    const { name: old, hist, fail } = useEditor.getState();
    const n = window.prompt("New name:", old);
    if (!n || n === old) return;
    try {
      await api.save(n, { ...hist.present, name: n }, null, true);
      await api.remove(old);
      localStorage.removeItem(DRAFT(old));
      await refreshLists();
      await open(n);
    } catch (e) { fail(e); }
  }, [open]);

  const deleteProgram = useCallback(async () => {
    const { name: old, fail } = useEditor.getState();
    if (!window.confirm(`Delete program ${old}? (Its versions stay in the history on the server.)`)) return;
    try {
      await api.remove(old);
      localStorage.removeItem(DRAFT(old));
      const progs = await refreshLists();
      if (progs[0]) await open(progs[0].name);
    } catch (e) { fail(e); }
  }, [open]);

  const restoreDraft = useCallback(() => {
    const { draftOffer, edit, set } = useEditor.getState();
    if (draftOffer) edit(() => draftOffer.doc);
    set({ draftOffer: null });
  }, []);
  const discardDraft = useCallback(() => {
    const { name: n, set } = useEditor.getState();
    localStorage.removeItem(DRAFT(n));
    set({ draftOffer: null });
  }, []);

  return { open, save, newProgram, renameProgram, deleteProgram, restoreDraft, discardDraft };
}

export type ProgramFileCommands = ReturnType<typeof useProgramFile>;
