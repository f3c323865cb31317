/**
 * The operator's web client: mounts the editor, map, runs, results, 3-D view and fleet panels
 * and the tabs, and wires the top bar: the scenario store (load, save, import, export), undo and
 * redo, live validation, the banner of a job's scenario on show, and the token prompt.
 * Everything is served by the backend from frontend/dist; nothing comes from the network.
 */
import './styles.css';
import { describe, get, post, put, setTokenPrompt } from './api.js';
import * as basemap from './basemap.js';
import { download, html, nothing, render, say } from './dom.js';
import * as editor from './editor.js';
import * as fleet from './fleet.js';
import * as fly from './fly.js';
import * as freshness from './freshness.js';
import * as map from './map.js';
import * as results from './results.js';
import * as runs from './runs.js';
import * as safety from './safety.js';
import {
  backToMine,
  canRedo,
  canUndo,
  discardOk,
  emit,
  keptWork,
  markSaved,
  myScenario,
  on,
  redo,
  setScenario,
  state,
  undo,
  unsaved,
} from './state.js';
import * as tabs from './tabs.js';
import * as view3d from './view3d.js';

const $ = (id) => document.getElementById(id);

// ----------------------------------------------------------------- the sidebar's width
/** The operator widens or narrows the sidebar by its corner (CSS resize); the width is kept. */
function keepSidebarWidth(sidebar) {
  const key = 'gpso-sidebar-width';
  const kept = Number(localStorage.getItem(key));
  if (kept >= 300) sidebar.style.width = `${kept}px`;
  new ResizeObserver(() => {
    localStorage.setItem(key, String(Math.round(sidebar.getBoundingClientRect().width)));
    map.resize();
  }).observe(sidebar);
}

// ----------------------------------------------------------------- token prompt
function askToken() {
  return new Promise((resolve) => {
    const dialog = $('token-dialog');
    $('token-input').value = '';
    dialog.showModal();
    dialog.addEventListener(
      'close',
      () => resolve(dialog.returnValue === 'ok' ? $('token-input').value : null),
      { once: true },
    );
  });
}

// ----------------------------------------------------------------- validation as the operator edits
let validateTimer = null;
let validateSeq = 0;
function validateSoon() {
  clearTimeout(validateTimer);
  validateTimer = setTimeout(async () => {
    const seq = ++validateSeq;
    try {
      const report = await post('/api/scenarios/validate', state.scenario);
      if (seq !== validateSeq) return; // an older answer
      state.problems = report.problems;
      state.fingerprint = report.fingerprint ?? null;
    } catch (e) {
      state.problems = e.errors?.length ? e.errors : [{ loc: '', message: describe(e) }];
      state.fingerprint = null;
    }
    const n = state.problems.length;
    $('validity').textContent = n ? `${n} problem${n > 1 ? 's' : ''}` : 'valid';
    $('validity').className = `badge ${n ? 'bad' : 'good'}`;
    emit('problems');
  }, 250);
}

// ----------------------------------------------------------------- scenario store
let storedItems = [];

/** The stored scenarios in the selector; the one being edited says its UAVs as they are now
 * (and that it is edited), not as stored. */
function drawScenarioOptions(selected = $('scenario-select').value) {
  const uavs = (n) => `${n} UAV${n > 1 ? 's' : ''}`;
  render(
    storedItems.map((s) => {
      const editing = s.id === state.storedId && !state.viewing && state.scenario;
      const n = editing ? state.scenario.uavs.length : s.uavs;
      const note = editing && unsaved() ? ', edited' : '';
      return html`<option value=${s.id} .selected=${s.id === selected}>${s.name} (${uavs(n)}${note})</option>`;
    }),
    $('scenario-select'),
  );
}

async function listScenarios(selected) {
  storedItems = await get('/api/scenarios');
  drawScenarioOptions(selected);
  return storedItems;
}

async function load(id) {
  try {
    const stored = await get(`/api/scenarios/${encodeURIComponent(id)}`);
    setScenario(stored.scenario, stored.id);
    say(`loaded ${stored.id}`);
  } catch (e) {
    say(`cannot load: ${describe(e)}`);
  }
}

async function save() {
  if (!state.storedId) {
    await saveAsNew();
    return;
  }
  try {
    await put(`/api/scenarios/${encodeURIComponent(state.storedId)}`, state.scenario);
    markSaved();
    say(`saved ${state.storedId}`);
    await listScenarios(state.storedId);
  } catch (e) {
    say(`not saved: ${describe(e)}`);
  }
}

/** A new stored scenario gets a name the operator chooses, and never one already taken. */
async function saveAsNew() {
  const name = window.prompt('Name of the new scenario', state.scenario.name)?.trim();
  if (!name) {
    say('not saved: no name given');
    return;
  }
  try {
    const taken = (await get('/api/scenarios')).some((s) => s.name === name);
    if (taken) {
      say(`not saved: a scenario named “${name}” exists; choose another name`);
      return;
    }
    state.scenario = { ...state.scenario, name };
    const stored = await post('/api/scenarios', state.scenario);
    state.storedId = stored.id;
    markSaved();
    emit('scenario', { structure: true });
    await listScenarios(stored.id);
    say(`stored as ${stored.id}`);
  } catch (e) {
    say(`not saved: ${describe(e)}`);
  }
}

async function importFile(e) {
  const file = e.target.files[0];
  if (!file) return;
  try {
    const data = JSON.parse(await file.text());
    if (typeof data !== 'object' || !Array.isArray(data.uavs))
      throw new Error('not a scenario: it has no "uavs" list');
    if (!discardOk(`Import ${file.name}`)) return;
    setScenario(data, null, { saved: null });
    say(`imported ${file.name} (not stored yet: Save as new)`);
  } catch (err) {
    say(`cannot import ${file.name}: ${err.message}`);
  }
  e.target.value = '';
}

function wireStore() {
  $('load-scenario').addEventListener('click', () => {
    if (discardOk('Load another scenario')) load($('scenario-select').value);
  });
  $('save-scenario').addEventListener('click', save);
  $('save-as-scenario').addEventListener('click', saveAsNew);
  $('export-scenario').addEventListener('click', () => {
    download(`${state.scenario.name}.json`, `${JSON.stringify(state.scenario, null, 2)}\n`);
  });
  $('import-scenario').addEventListener('click', () => $('import-file').click());
  $('import-file').addEventListener('change', importFile);
  on('scenario', (d) => {
    if (d.loaded) $('scenario-select').value = state.storedId ?? ''; // blank: not stored
  });
}

// ----------------------------------------------------------------- viewing a job's scenario
/** A job shown from the Runs tab with a scenario other than the one being edited puts that
 * scenario on show read-only, named in a banner, with the two ways out. */
function showViewing() {
  const v = state.viewing;
  const el = $('viewing');
  el.hidden = !v;
  $('save-scenario').disabled = Boolean(v);
  render(
    v
      ? html`<span><strong>Viewing job ${v.jobId.slice(0, 8)}</strong> (${v.algorithm}) of “${state.scenario.name}”, read-only. Your scenario “${myScenario().name}” is kept.</span><button
            type="button" id="edit-copy" @click=${runs.editCopy}>Edit a copy</button><button type="button"
            id="back-to-mine" @click=${backToMine}>Back to my scenario</button>`
      : nothing,
    el,
  );
}

// ----------------------------------------------------------------- undo, redo, unsaved changes
function wireHistory() {
  $('undo').addEventListener('click', () => undo());
  $('redo').addEventListener('click', () => redo());
  on('history', () => {
    drawScenarioOptions();
    $('undo').disabled = !canUndo();
    $('redo').disabled = !canRedo();
    $('unsaved').hidden = !unsaved() || Boolean(state.viewing); // the banner speaks for it then
  });
  // Leaving (closing the tab, going elsewhere, reloading) with unsaved changes asks first. The
  // browser keeps the working scenario anyway (a reload restores it), but a closed tab on
  // another machine would not find it there.
  window.addEventListener('beforeunload', (e) => {
    if (unsaved()) e.preventDefault();
  });
  document.addEventListener('keydown', (e) => {
    if (!(e.ctrlKey || e.metaKey) || e.key.toLowerCase() !== 'z') return;
    // In a text field the browser's own undo edits the text (and each change is an edit here).
    if (e.target.matches?.('input[type=text], input[type=number], textarea')) return;
    e.preventDefault();
    if (e.shiftKey) redo();
    else undo();
  });
}

// ----------------------------------------------------------------- server health
async function health() {
  try {
    const h0 = await get('/api/health');
    $('status').dataset.server = `${h0.running} running, ${h0.queued} queued`;
  } catch (e) {
    say(describe(e));
  }
}

async function boot() {
  setTokenPrompt(askToken);
  const tab = tabs.keptTab(); // the view on show before a reload (showTab keeps the new one)
  freshness.watch();
  tabs.mount(document.querySelector('[role="tablist"]'));
  map.mount($('map'), $('map-problems'), $('cursor-readout'));
  safety.mount($('map-safety'));
  runs.mount($('panel-runs'));
  results.mount($('panel-results'));
  view3d.mount($('viz-frame'), $('viz-status'));
  fleet.mount($('fleet'), $('upload-dialog'));
  fly.mount($('fly'));
  keepSidebarWidth($('editor'));
  wireStore();
  wireHistory();
  on('scenario', validateSoon);
  on('viewing', showViewing);
  tabs.showTab('map');
  await Promise.all([editor.refreshDems(), basemap.mount($('basemap-tools'))]);
  const items = await listScenarios();
  const first = items.find((s) => s.id === 'demo-terrain') ?? items[0];
  const kept = keptWork();
  if (kept?.scenario) {
    // what the operator was working on, as it was (saved or not)
    setScenario(kept.scenario, kept.storedId, { saved: kept.savedJson });
    $('scenario-select').value = kept.storedId ?? '';
    say(
      unsaved()
        ? 'restored your working scenario, with its unsaved changes'
        : `restored ${kept.storedId ?? kept.scenario.name}`,
    );
  } else if (first) {
    $('scenario-select').value = first.id;
    await load(first.id);
  } else {
    say('no stored scenario: import one');
  }
  editor.mount($('editor'));
  await runs.refreshJobs();
  // What was on show before a reload: the plan and its comparison, then the view.
  await runs.restoreOnShow();
  tabs.showTab(tab);
  setInterval(runs.refreshJobs, 3000);
  setInterval(health, 5000);
  document.body.dataset.ready = 'true'; // for scripts and tests: the first scenario is loaded
}

boot().catch((e) => say(`start-up failed: ${describe(e)}`));
