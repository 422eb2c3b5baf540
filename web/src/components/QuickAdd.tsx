// Quick-add: a search box over the palette that opens where the user
// double-clicks the canvas, drops a wire on empty canvas, or presses "/". Enter
// (or a click) adds the chosen box there; opened from a wire, the new box is
// connected to it.

import { useMemo, useState } from "react";
import { filterPalette, type PaletteItem } from "../panels";
import type { NewNode } from "../doc";
import type { QuickAdd as QuickAddAt } from "../store";

export function QuickAdd({ where, groups, onAdd, onClose }: {
  where: QuickAddAt;
  groups: { title: string; items: PaletteItem[] }[];
  onAdd: (spec: NewNode, where: QuickAddAt) => void;
  onClose: () => void;
}) {
  const [query, setQuery] = useState("");
  const [active, setActive] = useState(0);
  const items = useMemo(() => filterPalette(groups, query).flatMap((g) => g.items), [groups, query]);
  const choose = (item: PaletteItem | undefined) => { if (item) onAdd(item.spec, where); onClose(); };
  return (
    <div className="quick-add" style={{ left: where.screen.x, top: where.screen.y }} data-testid="quick-add" role="dialog" aria-label="add a box">
      <input autoFocus value={query} placeholder="add a box: type to search" data-testid="quick-add-search" aria-label="search boxes to add"
        onChange={(e) => { setQuery(e.target.value); setActive(0); }}
        onKeyDown={(e) => {
          if (e.key === "Enter") choose(items[active]);
          else if (e.key === "Escape") onClose();
          else if (e.key === "ArrowDown") { e.preventDefault(); setActive((i) => Math.min(i + 1, items.length - 1)); }
          else if (e.key === "ArrowUp") { e.preventDefault(); setActive((i) => Math.max(i - 1, 0)); }
        }}
        onBlur={() => window.setTimeout(onClose, 150)} />
      <ul role="listbox">
        {items.slice(0, 12).map((item, i) => (
          <li key={item.testid} role="option" aria-selected={i === active} className={i === active ? "active" : ""}
            data-testid={`quick-${item.testid}`} onMouseDown={(e) => { e.preventDefault(); choose(item); }}>
            {item.label} <small>{item.hint}</small>
          </li>
        ))}
        {!items.length && <li className="muted">nothing matches “{query}”</li>}
      </ul>
    </div>
  );
}
