/**
 * The views' tabs (Map, Runs, Results, 3-D, Fleet, Fly): one on show, arrow keys move between them.
 * `showTab` is the one way to change the view; the "tab" event tells the views.
 */
import { emit } from './state.js';

let tabs = [];
/** The view on show is kept in this browser: a reload comes back to it. */
const TAB_KEY = 'gpso-tab';

/** The view on show before the reload ('map' the first time). */
export const keptTab = () => localStorage.getItem(TAB_KEY) ?? 'map';

/** Show the view `name` ("map", "runs", "results", "3d", "fleet", "fly"). */
export function showTab(name) {
  if (!tabs.some((t) => t.id === `tab-${name}`)) return;
  localStorage.setItem(TAB_KEY, name);
  for (const t of tabs) {
    const on = t.id === `tab-${name}`;
    t.setAttribute('aria-selected', String(on));
    t.tabIndex = on ? 0 : -1;
    document.getElementById(t.getAttribute('aria-controls')).hidden = !on;
  }
  emit('tab', { tab: name });
}

/** Wire the tabs of `tablist` (clicks and arrow keys). */
export function mount(tablist) {
  tabs = [...tablist.querySelectorAll('[role="tab"]')];
  tabs.forEach((t, i) => {
    t.addEventListener('click', () => showTab(t.id.slice(4)));
    t.addEventListener('keydown', (e) => {
      const step = { ArrowRight: 1, ArrowLeft: -1 }[e.key];
      if (!step) return;
      const next = tabs[(i + step + tabs.length) % tabs.length];
      next.focus();
      showTab(next.id.slice(4));
    });
  });
}
