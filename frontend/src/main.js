/**
 * The operator's web client: wires the editor, map, runs, results, 3-D view and fleet panels,
 * the tabs, the scenario store (load, save, import, export), live validation and the token
 * prompt. Everything is served by the backend from frontend/dist; nothing comes from the network.
 */
import './styles.css';
import { describe, get, post, put, setTokenPrompt } from './api.js';
import { initBasemaps } from './basemap.js';
import { clear, download, h } from './dom.js';
import { refreshDems, render as renderEditor } from './editor.js';
import { resize as resizeMap } from './map.js';
import { refreshJobs } from './runs.js';
import './results.js';
import './safety.js';
import './view3d.js';
import './fleet.js';
import { backToMine, canRedo, canUndo, discardOk, emit, keptWork, markSaved, myScenario, on, redo, setScenario, state, undo, unsaved } from './state.js';

const $ = (id) => document.getElementById(id);
const status = (text) => { $('status').textContent = text; };

// ----------------------------------------------------------------- tabs (arrow keys move)
const tabs = [...document.querySelectorAll('[role="tab"]')];
function showTab(name) {
  for (const t of tabs) {
    const on = t.id === `tab-${name}`;
    t.setAttribute('aria-selected', String(on));
    t.tabIndex = on ? 0 : -1;
    $(t.getAttribute('aria-controls')).hidden = !on;
  }
  if (name === 'map') resizeMap();
  emit('tab', { tab: name });
}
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
on('show-tab', ({ tab }) => showTab(tab));

// ----------------------------------------------------------------- the sidebar's width
// The operator widens or narrows the sidebar by its corner (CSS resize); the width is kept.
const SIDEBAR_KEY = 'gpso-sidebar-width';
const sidebar = $('editor');
const keptWidth = Number(localStorage.getItem(SIDEBAR_KEY));
if (keptWidth >= 300) sidebar.style.width = `${keptWidth}px`;
new ResizeObserver(() => {
  localStorage.setItem(SIDEBAR_KEY, String(Math.round(sidebar.getBoundingClientRect().width)));
  resizeMap();
}).observe(sidebar);

// ----------------------------------------------------------------- token prompt
setTokenPrompt(() => new Promise((resolve) => {
  const dialog = $('token-dialog');
  $('token-input').value = '';
  dialog.showModal();
  dialog.addEventListener('close', () => resolve(dialog.returnValue === 'ok' ? $('token-input').value : null), { once: true });
}));

// ----------------------------------------------------------------- validation as the operator edits
let validateTimer = null;
let validateSeq = 0;
on('scenario', () => {
  clearTimeout(validateTimer);
  validateTimer = setTimeout(async () => {
    const seq = ++validateSeq;
    try {
      const report = await post('/api/scenarios/validate', state.scenario);
      if (seq !== validateSeq) return; // an older answer
      state.problems = report.problems;
    } catch (e) {
      state.problems = e.errors?.length ? e.errors : [{ loc: '', message: describe(e) }];
    }
    const n = state.problems.length;
    $('validity').textContent = n ? `${n} problem${n > 1 ? 's' : ''}` : 'valid';
    $('validity').className = `badge ${n ? 'bad' : 'good'}`;
    emit('problems');
  }, 250);
});

// ----------------------------------------------------------------- scenario store
async function listScenarios(selected) {
  const items = await get('/api/scenarios');
  const sel = $('scenario-select');
  sel.replaceChildren(...items.map((s) => h('option', { value: s.id, selected: s.id === selected },
    `${s.name} (${s.uavs} UAV${s.uavs > 1 ? 's' : ''})`)));
  return items;
}

async function load(id) {
  try {
    const stored = await get(`/api/scenarios/${encodeURIComponent(id)}`);
    setScenario(stored.scenario, stored.id);
    status(`loaded ${stored.id}`);
  } catch (e) { status(`cannot load: ${describe(e)}`); }
}

$('load-scenario').addEventListener('click', () => {
  if (discardOk('Load another scenario')) load($('scenario-select').value);
});
$('save-scenario').addEventListener('click', async () => {
  if (!state.storedId) { $('save-as-scenario').click(); return; }
  try {
    await put(`/api/scenarios/${encodeURIComponent(state.storedId)}`, state.scenario);
    markSaved();
    status(`saved ${state.storedId}`);
    await listScenarios(state.storedId);
  } catch (e) { status(`not saved: ${describe(e)}`); }
});
$('save-as-scenario').addEventListener('click', async () => {
  // A new stored scenario gets a name the operator chooses, and never one already taken.
  const name = window.prompt('Name of the new scenario', state.scenario.name)?.trim();
  if (!name) { status('not saved: no name given'); return; }
  try {
    const taken = (await get('/api/scenarios')).some((s) => s.name === name);
    if (taken) { status(`not saved: a scenario named “${name}” exists; choose another name`); return; }
    state.scenario = { ...state.scenario, name };
    const stored = await post('/api/scenarios', state.scenario);
    state.storedId = stored.id;
    markSaved();
    emit('scenario', { structure: true });
    await listScenarios(stored.id);
    status(`stored as ${stored.id}`);
  } catch (e) { status(`not saved: ${describe(e)}`); }
});
$('export-scenario').addEventListener('click', () => {
  download(`${state.scenario.name}.json`, `${JSON.stringify(state.scenario, null, 2)}\n`);
});
$('import-scenario').addEventListener('click', () => $('import-file').click());
$('import-file').addEventListener('change', async (e) => {
  const file = e.target.files[0];
  if (!file) return;
  try {
    const data = JSON.parse(await file.text());
    if (typeof data !== 'object' || !Array.isArray(data.uavs)) throw new Error('not a scenario: it has no "uavs" list');
    if (!discardOk(`Import ${file.name}`)) return;
    setScenario(data, null, { saved: null });
    status(`imported ${file.name} (not stored yet: Save as new)`);
  } catch (err) { status(`cannot import ${file.name}: ${err.message}`); }
  e.target.value = '';
});

on('scenario', (d) => {
  if (d.loaded) $('scenario-select').value = state.storedId ?? ''; // blank: not stored
});

// ----------------------------------------------------------------- viewing a job's scenario
// A job shown from the Runs tab with a scenario other than the one being edited puts that
// scenario on show read-only, named in a banner, with the two ways out.
on('viewing', () => {
  const v = state.viewing;
  const el = clear($('viewing'));
  el.hidden = !v;
  $('save-scenario').disabled = Boolean(v);
  if (!v) return;
  el.append(h('span', {}, h('strong', {}, `Viewing job ${v.jobId.slice(0, 8)}`),
    ` (${v.algorithm}) of “${state.scenario.name}”, read-only. Your scenario “${myScenario().name}” is kept.`),
  h('button', { type: 'button', id: 'edit-copy', onclick: () => emit('edit-copy') }, 'Edit a copy'),
  h('button', { type: 'button', id: 'back-to-mine', onclick: backToMine }, 'Back to my scenario'));
});

// ----------------------------------------------------------------- undo, redo, unsaved changes
$('undo').addEventListener('click', () => undo());
$('redo').addEventListener('click', () => redo());
on('history', () => {
  $('undo').disabled = !canUndo();
  $('redo').disabled = !canRedo();
  $('unsaved').hidden = !unsaved() || Boolean(state.viewing); // the banner speaks for it then
});
// Leaving (closing the tab, going elsewhere, reloading) with unsaved changes asks first. The
// browser keeps the working scenario anyway (a reload restores it), but a closed tab on another
// machine would not find it there.
window.addEventListener('beforeunload', (e) => {
  if (unsaved()) e.preventDefault();
});
document.addEventListener('keydown', (e) => {
  if (!(e.ctrlKey || e.metaKey) || e.key.toLowerCase() !== 'z') return;
  // In a text field the browser's own undo edits the text (and each change is an edit here).
  if (e.target.matches?.('input[type=text], input[type=number], textarea')) return;
  e.preventDefault();
  if (e.shiftKey) redo(); else undo();
});

// ----------------------------------------------------------------- server health
async function health() {
  try {
    const h0 = await get('/api/health');
    $('status').dataset.server = `${h0.running} running, ${h0.queued} queued`;
  } catch (e) { status(describe(e)); }
}

async function boot() {
  showTab('map');
  await Promise.all([refreshDems(), initBasemaps()]);
  const items = await listScenarios();
  const first = items.find((s) => s.id === 'demo-terrain') ?? items[0];
  const kept = keptWork();
  if (kept?.scenario) {  // what the operator was working on, as it was (saved or not)
    setScenario(kept.scenario, kept.storedId, { saved: kept.savedJson });
    $('scenario-select').value = kept.storedId ?? '';
    status(unsaved() ? 'restored your working scenario, with its unsaved changes' : `restored ${kept.storedId ?? kept.scenario.name}`);
  } else if (first) {
    $('scenario-select').value = first.id;
    await load(first.id);
  } else {
    status('no stored scenario: import one');
  }
  renderEditor();
  await refreshJobs();
  setInterval(refreshJobs, 3000);
  setInterval(health, 5000);
  document.body.dataset.ready = 'true'; // for scripts and tests: the first scenario is loaded
}

boot().catch((e) => status(`start-up failed: ${describe(e)}`));
