/**
 * The scenario editor's side panel: map window, altitude band, terrain (with DEM upload),
 * obstacles, UAVs, formation (presets and the edge/weight table), budget, and the run buttons.
 * Every input is bound to the scenario (dom.bound); validation problems show next to the input
 * whose loc they name (or the row/section that holds it), as the operator edits.
 */
import { describe, get, post } from './api.js';
import { clear, field, h, bound, progressBar, uploadWithBar } from './dom.js';
import { applyPreset, defaultWeights, MAX_UAVS, PRESETS, presetCount } from './formation.js';
import { colorOf } from './palette.js';
import { editScenario, emit, on, state } from './state.js';
import { owner, placeName } from './validation.js';

const root = document.getElementById('editor');
/** The run budget: "quick" and "paper" are the server's presets, "custom" the fields below. */
export const budget = { preset: 'quick' };
let dems = [];
let uploadState = null;

const section = (title, ...content) => h('details.section', { open: true },
  h('summary', {}, title), ...content);

function generalSection(s) {
  return section('Scenario',
    field('Name', ['name'], { type: 'text' }),
    h('div.row', {},
      field('x min', ['window', 'x_min_m'], { unit: 'm' }), field('x max', ['window', 'x_max_m'], { unit: 'm' })),
    h('div.row', {},
      field('y min', ['window', 'y_min_m'], { unit: 'm' }), field('y max', ['window', 'y_max_m'], { unit: 'm' })),
    h('span.err', { dataset: { for: 'window' } }),
    h('div.row', {},
      field('h min', ['altitude', 'h_min_m'], { unit: 'm AGL', min: 0 }),
      field('h max', ['altitude', 'h_max_m'], { unit: 'm AGL', min: 0 })),
    h('span.err', { dataset: { for: 'altitude' } }),
    h('div.row', {},
      field('Safety clearance dₛ', ['safety_clearance_m'], { unit: 'm', min: 0 }),
      field('Waypoints K', ['waypoints'], { step: 1, min: 1, max: 50 })),
    field('Safety model', ['safety', 'mode'], { options: [
      ['field', 'field: margins along the whole flight (flies)'],
      ['paper', 'paper: waypoint checks, soft dₛ (reproduction only)']] }),
    field('Reference speed ν_ref', ['nu_ref_mps'], { unit: 'm/s', min: 0 }),
    originRow(s));
}

/** The last derived origin shown: {key: the DEM and window it is of, text}. */
let derivedOrigin = { key: null, text: '' };

/** The geographic origin: editable for a flat map (it places the tangent plane); for a DEM in
 * its CRS it follows from the DEM's projection, so it is shown read-only, as the exports and the
 * drones will use it (POST /api/scenarios/where at the local origin). */
function originRow(s) {
  if (s.terrain.kind === 'geotiff' && s.terrain.units === 'crs') {
    const key = JSON.stringify([s.terrain, s.window]);
    const el = h('p.hint', { id: 'derived-origin' }, derivedOrigin.key === key ? derivedOrigin.text : 'Origin: from the DEM’s projection…');
    if (derivedOrigin.key !== key) {  // asked once per DEM and window, not at every render
      post('/api/scenarios/where', { terrain: s.terrain, window: s.window, points: [[0, 0]] })
        .then(([p]) => {
          derivedOrigin = { key, text: `Origin (0, 0): ${p.lat_deg.toFixed(6)}°, ${p.lon_deg.toFixed(6)}°, from the DEM’s projection (read-only)` };
          el.textContent = derivedOrigin.text;
        })
        .catch(() => { el.textContent = 'Origin: from the DEM’s projection (the DEM is not readable yet)'; });
    }
    return el;
  }
  if (!s.geo_origin || s.terrain.kind === 'geotiff') return null;  // DEM pixels: no geography
  return h('div.row', {},
    field('Origin lat', ['geo_origin', 'lat_deg'], { unit: '°', width: '10em' }),
    field('Origin lon', ['geo_origin', 'lon_deg'], { unit: '°', width: '10em' }));
}

function terrainSection(s) {
  const t = s.terrain;
  const kind = h('select', { 'aria-label': 'Terrain kind', dataset: { loc: 'terrain' },
    onchange: (e) => editScenario((sc) => {
      sc.terrain = e.target.value === 'flat' ? { kind: 'flat', elevation_m: 0 }
        : { kind: 'geotiff', path: dems[0]?.file_name ?? '', origin: dems[0] ? [dems[0].bounds[0], dems[0].bounds[1]] : [0, 0], units: 'crs' };
    }, { structure: true }) },
  h('option', { value: 'flat', selected: t.kind === 'flat' }, 'Flat ground'),
  h('option', { value: 'geotiff', selected: t.kind === 'geotiff' }, 'DEM (GeoTIFF)'));
  const body = [h('label.field', {}, h('span.name', {}, 'Terrain'), kind, h('span.err', { dataset: { for: 'terrain' } }))];
  if (t.kind === 'flat') {
    body.push(field('Ground elevation', ['terrain', 'elevation_m'], { unit: 'm AMSL' }));
  } else {
    const names = new Map(dems.map((d) => [d.file_name, `${d.original_name} (${d.size[0]}×${d.size[1]}, ${d.resolution_m[0]} m)`]));
    if (t.path && !names.has(t.path)) names.set(t.path, t.path);
    body.push(
      field('DEM file', ['terrain', 'path'], { options: [...names.entries()] }),
      h('button', { type: 'button', id: 'fit-window', title: 'Make the map window the whole DEM (the origin moves to its corner)',
        onclick: fitWindowToDem }, 'Fit window to DEM'),
      h('div.row', {},
        field('Origin E', ['terrain', 'origin', 0], { unit: t.units === 'pixels' ? 'px' : 'm', width: '9em' }),
        field('Origin N', ['terrain', 'origin', 1], { unit: t.units === 'pixels' ? 'px' : 'm', width: '9em' })),
      h('span.err', { dataset: { for: 'terrain.origin' } }),
      field('Units', ['terrain', 'units'], { options: [['crs', 'DEM CRS metres'], ['pixels', 'pixels (authors’ code)']] }),
    );
  }
  const file = h('input', { type: 'file', accept: '.tif,.tiff,image/tiff', 'aria-label': 'Upload a DEM (GeoTIFF)', id: 'dem-file',
    onchange: (e) => e.target.files[0] && uploadDem(e.target.files[0]) });
  body.push(h('label.field', {}, h('span.name', {}, 'Upload DEM'), file));
  if (uploadState) {
    body.push(uploadState.error ? h('p.err', { role: 'alert' }, uploadState.error)
      : progressBar(uploadState.fraction, uploadState.text, 'DEM upload'),
    uploadState.detail ? h('p.hint', { id: 'dem-upload-detail', role: 'status' }, uploadState.detail) : null);
  }
  return section('Terrain', ...body);
}

async function uploadDem(file) {
  try {
    const sending = uploadWithBar('/api/dems', file, root, 'DEM upload', (st) => { uploadState = st; });
    render();
    const info = await sending;
    uploadState = { fraction: 1, text: `${file.name}: stored`,
      detail: `${file.name}: ${info.size[0]} × ${info.size[1]} cells of ${info.resolution_m[0]} m, ground ${info.min_m.toFixed(0)}–${info.max_m.toFixed(0)} m. `
        + 'The map window stays as it was, centred on the DEM; “Fit window to DEM” uses all of it.' };
    dems = await get('/api/dems');
    const [left, bottom, right, top] = info.bounds;
    // The window (and everything placed in it) keeps its size and place in the local frame; the
    // origin puts it over the middle of the DEM.
    editScenario((s) => {
      const w = s.window;
      const origin = [(left + right) / 2 - (w.x_min_m + w.x_max_m) / 2, (bottom + top) / 2 - (w.y_min_m + w.y_max_m) / 2];
      s.terrain = { kind: 'geotiff', path: info.file_name, origin: origin.map((v) => Math.round(v * 100) / 100), units: 'crs' };
    }, { structure: true });
  } catch (e) {
    uploadState = { error: `DEM refused: ${describe(e)}` };
    render();
  }
}

/** The operator's explicit choice: the map window becomes the DEM's whole extent. */
function fitWindowToDem() {
  const dem = dems.find((d) => d.file_name === state.scenario.terrain.path);
  if (!dem) return;
  const [left, bottom, right, top] = dem.bounds;
  editScenario((s) => {
    s.terrain = { ...s.terrain, origin: [left, bottom], units: 'crs' };
    s.window = { x_min_m: 0, y_min_m: 0, x_max_m: Math.min(right - left, 100000), y_max_m: Math.min(top - bottom, 100000) };
  }, { structure: true });
}

function obstacleSection(s) {
  const rows = s.obstacles.flatMap((o, k) => [
    h('tr', { dataset: { loc: `obstacles[${k}]` } },
      h('td', {}, bound(['obstacles', k, 'name'], { type: 'text', label: `obstacle ${k + 1} name`, width: '5em' })),
      h('td', {}, bound(['obstacles', k, 'x'], { label: `${o.name} x (m)` })),
      h('td', {}, bound(['obstacles', k, 'y'], { label: `${o.name} y (m)` })),
      h('td', {}, bound(['obstacles', k, 'radius_m'], { label: `${o.name} radius (m)`, min: 0 })),
      h('td', {}, h('button.icon', { type: 'button', 'aria-label': `delete obstacle ${o.name}`,
        onclick: () => editScenario((sc) => sc.obstacles.splice(k, 1), { structure: true }) }, '✕'))),
    h('tr.err-row', {}, h('td', { colspan: 5 }, h('span.err', { dataset: { for: `obstacles[${k}]` } }))),
  ]);
  const add = () => editScenario((sc) => {
    const w = sc.window;
    let n = sc.obstacles.length + 1;
    while (sc.obstacles.some((o) => o.name === `c${n}`)) n += 1;
    const r = Math.max((w.x_max_m - w.x_min_m) / 25, 1);
    sc.obstacles.push({ name: `c${n}`, x: (w.x_min_m + w.x_max_m) / 2, y: (w.y_min_m + w.y_max_m) / 2, radius_m: Math.round(r * 10) / 10 });
  }, { structure: true });
  return section(`Obstacles (${s.obstacles.length})`,
    h('table.grid.compact', {}, h('thead', {}, h('tr', {}, h('th', {}, 'Name'), h('th', {}, 'x (m)'),
      h('th', {}, 'y (m)'), h('th', {}, 'radius (m)'), h('th', {}, ''))), h('tbody', {}, rows)),
    h('button', { type: 'button', onclick: add }, '+ Add obstacle'));
}

function uavSection(s) {
  const ids = s.uavs.map((u) => u.id);
  const rows = s.uavs.flatMap((u, n) => {
    const leaderOptions = [['', '— (top)'], ...ids.filter((id) => id !== u.id).map((id) => [id, id])];
    const setLeader = (e) => editScenario((sc) => {
      const v = e.target.value || null;
      sc.uavs[n].leader = v;
      sc.uavs[n].role = v ? 'follower' : 'leader';
    }, { structure: true });
    return [
      h('tr', { dataset: { loc: `uavs[${n}]` } },
        h('td', {}, h('span.swatch', { style: `background:${colorOf(n)}` }),
          bound(['uavs', n, 'id'], { type: 'text', label: `UAV ${n + 1} id`, width: '4.5em' })),
        h('td', {}, h('select', { 'aria-label': `${u.id} leader`, dataset: { loc: `uavs[${n}].leader` }, onchange: setLeader },
          leaderOptions.map(([v, t]) => h('option', { value: v, selected: (u.leader ?? '') === v }, t)))),
        h('td', {}, ...['start', 'target'].map((end) => h('div.point', {},
          h('span', { title: end, 'aria-hidden': 'true' }, end === 'start' ? '●' : '■'),
          ...[0, 1, 2].map((i) => bound(['uavs', n, end, i], { label: `${u.id} ${end} ${'xyz'[i]} (m)` }))))),
        h('td', {}, h('button.icon', { type: 'button', 'aria-label': `delete UAV ${u.id}`, disabled: s.uavs.length === 1,
          onclick: () => editScenario((sc) => removeUav(sc, n), { structure: true }) }, '✕'))),
      h('tr.err-row', {}, h('td', { colspan: 4 }, h('span.err', { dataset: { for: `uavs[${n}]` } }))),
    ];
  });
  const add = () => editScenario((sc) => {
    const lead = sc.uavs.find((u) => !u.leader) ?? sc.uavs[0];
    let k = sc.uavs.length;
    while (sc.uavs.some((u) => u.id === `f${k}`)) k += 1;
    const shift = Math.max((sc.window.x_max_m - sc.window.x_min_m) / 40, 1);
    sc.uavs.push({ ...structuredClone(lead), id: `f${k}`, role: 'follower', leader: lead.id, weights: null,
      start: [lead.start[0] + shift, lead.start[1] - shift, lead.start[2]],
      target: [lead.target[0] + shift, lead.target[1] - shift, lead.target[2]],
      edge_weights: sc.formation.edges.map(() => 0) });
  }, { structure: true });
  return section(`UAVs (${s.uavs.length})`,
    h('p.hint', {}, 'Start ● and target ■ in local metres; z is the height above ground (AGL).'),
    h('div.scroll', {}, h('table.grid.compact', {}, h('thead', {}, h('tr', {}, h('th', {}, 'Id'), h('th', {}, 'Follows'),
      h('th', {}, 'Start ● / target ■: x, y, z (m)'), h('th', {}, ''))), h('tbody', {}, rows))),
    h('span.err', { dataset: { for: 'uavs' } }),
    h('button', { type: 'button', onclick: add }, '+ Add UAV'));
}

function removeUav(sc, n) {
  const [gone] = sc.uavs.splice(n, 1);
  const keep = sc.formation.edges.map(([a, b]) => a !== gone.id && b !== gone.id);
  sc.formation.edges = sc.formation.edges.filter((_, j) => keep[j]);
  for (const u of sc.uavs) {
    u.edge_weights = u.edge_weights.filter((_, j) => keep[j]);
    if (u.leader === gone.id) { u.leader = gone.leader ?? null; u.role = u.leader ? 'follower' : 'leader'; }
  }
  if (sc.formation.reference) delete sc.formation.reference[gone.id];
}

function formationSection(s) {
  const presetSel = h('select', { 'aria-label': 'Formation preset', id: 'formation-preset' },
    Object.entries(PRESETS).map(([k, p]) => h('option', { value: k }, p.label)));
  const spacing = h('input', { type: 'number', value: 10, min: 0, step: 'any', 'aria-label': 'Formation spacing (m)', id: 'formation-spacing' });
  const orient = h('select', { 'aria-label': 'Formation orientation' },
    h('option', { value: 'north' }, 'north-up (as the paper)'), h('option', { value: 'track' }, 'along the leader’s track'));
  const count = h('input', { type: 'number', value: s.uavs.length, min: 2, max: MAX_UAVS, step: 1, 'aria-label': 'Formation UAVs', id: 'formation-count', style: 'width:4em' });
  const syncCount = () => {
    const fixed = PRESETS[presetSel.value].count;
    count.disabled = Boolean(fixed) || presetSel.value === 'starts';
    if (count.disabled) count.value = presetCount(presetSel.value, state.scenario.uavs.length);
  };
  presetSel.addEventListener('change', syncCount);
  syncCount();
  const apply = () => {
    // A preset that adds or removes UAVs says which, and asks first.
    const before = state.scenario.uavs.map((u) => u.id);
    const next = applyPreset(state.scenario, presetSel.value, { spacing: Number(spacing.value), orientation: orient.value, count: Number(count.value) });
    const after = next.uavs.map((u) => u.id);
    const added = after.slice(before.length);
    const removed = before.filter((id) => !after.includes(id));
    const change = [added.length ? `add ${added.length} UAV${added.length > 1 ? 's' : ''} (${added.join(', ')})` : '',
      removed.length ? `remove ${removed.length} UAV${removed.length > 1 ? 's' : ''} (${removed.join(', ')})` : ''].filter(Boolean).join(' and ');
    if (change && !window.confirm(`${PRESETS[presetSel.value].label}: this will ${change}. Go ahead?`)) return;
    editScenario((sc) => { Object.assign(sc, next); }, { structure: true });
  };
  const ids = s.uavs.map((u) => u.id);
  const idOptions = (value) => ids.map((id) => h('option', { value: id, selected: id === value }, id));
  const setEnd = (j, end) => (e) => editScenario((sc) => { sc.formation.edges[j][end] = e.target.value; });
  const rows = s.formation.edges.flatMap(([a, b], j) => [
    h('tr', { dataset: { loc: `formation.edges[${j}]` } },
      h('td', {}, h('select', { 'aria-label': `edge ${j + 1} head`, onchange: setEnd(j, 0) }, idOptions(a))),
      h('td', {}, h('select', { 'aria-label': `edge ${j + 1} tail`, onchange: setEnd(j, 1) }, idOptions(b))),
      ...s.uavs.map((u, n) => h('td', {}, bound(['uavs', n, 'edge_weights', j], { label: `μ of ${u.id} on edge ${a}–${b}`, min: 0, width: '4.6em' }))),
      h('td', {}, h('button.icon', { type: 'button', 'aria-label': `delete edge ${a}–${b}`, onclick: () => editScenario((sc) => {
        sc.formation.edges.splice(j, 1);
        for (const u of sc.uavs) u.edge_weights.splice(j, 1);
      }, { structure: true }) }, '✕'))),
    h('tr.err-row', {}, h('td', { colspan: 3 + s.uavs.length }, h('span.err', { dataset: { for: `formation.edges[${j}]` } }))),
  ]);
  const addEdge = () => editScenario((sc) => {
    sc.formation.edges.push([sc.uavs[0].id, sc.uavs[Math.min(1, sc.uavs.length - 1)].id]);
    for (const u of sc.uavs) u.edge_weights.push(0);
  }, { structure: true });
  const resetWeights = () => editScenario((sc) => {
    defaultWeights(sc.uavs, sc.formation.edges).forEach((w, n) => { sc.uavs[n].edge_weights = w; });
  }, { structure: true });
  return section('Formation',
    h('div.row', {}, presetSel, h('label.inline', {}, 'UAVs ', count), h('label.inline', {}, 'spacing ', spacing, ' m'), orient,
      h('button', { type: 'button', onclick: apply, id: 'apply-formation' }, 'Apply')),
    h('p.hint', {}, 'Edges of the formation graph and each UAV’s weight vector μ⁽ⁿ⁾ (one column per UAV).'),
    h('div.scroll', {}, h('table.grid.compact', {}, h('thead', {}, h('tr', {}, h('th', {}, 'From'), h('th', {}, 'To'),
      ...s.uavs.map((u) => h('th', {}, `μ ${u.id}`)), h('th', {}, ''))), h('tbody', {}, rows))),
    h('span.err', { dataset: { for: 'formation' } }),
    h('div.row', {}, h('button', { type: 'button', onclick: addEdge }, '+ Add edge'),
      h('button', { type: 'button', onclick: resetWeights }, 'Default weights')));
}

function budgetSection() {
  const choose = (e) => {
    budget.preset = e.target.value;
    if (budget.preset === 'paper') {
      editScenario((sc) => {
        for (const loop of ['outer', 'inner']) Object.assign(sc.pso[loop], { particles: 150, iterations: 100 });
      }, { structure: true });
    } else {
      render();
    }
  };
  const custom = budget.preset !== 'quick';
  const loop = (who, key) => h('div.row', {},
    field(`${who} particles`, ['pso', key, 'particles'], { step: 1, min: 2 }),
    field(`${who} iterations`, ['pso', key, 'iterations'], { step: 1, min: 1 }),
    field(`${who} patience`, ['pso', key, 'patience'], { step: 1, min: 0, unit: 'iterations' }),
    field(`${who} tolerance`, ['pso', key, 'tolerance'], { step: 0.0001, min: 0, max: 1 }));
  return section('Budget and runs',
    h('label.field', {}, h('span.name', {}, 'Budget'), h('select', { id: 'budget-preset', 'aria-label': 'Budget preset', onchange: choose },
      h('option', { value: 'quick', selected: budget.preset === 'quick' }, 'Quick (warm-started, patience; ~3 % of the paper’s work)'),
      h('option', { value: 'paper', selected: budget.preset === 'paper' }, 'Paper: outer 150×100, inner 150×100'),
      h('option', { value: 'custom', selected: budget.preset === 'custom' }, 'Custom (below)'))),
    custom ? [loop('Leader (outer loop)', 'outer'), loop('Followers (inner loop)', 'inner')] : null,
    h('div.row', {}, field('Seed', ['seed'], { step: 1, min: 0 }), field('Trials', ['trials'], { step: 1, min: 1 })));
}

/** A replan can start from the plan on show: a GPSO plan, the scenario editable and valid. */
export const replanOk = () => Boolean(state.plan && state.planJobId && state.plan.algorithm === 'gpso'
  && !state.viewing && state.problems.length === 0);

const AUTO_KEY = 'gpso-auto-replan';
/** "auto": replan on every committed drag (kept in this browser). */
export const autoReplan = () => localStorage.getItem(AUTO_KEY) === 'on';

/** A running single-trial GPSO job can stop early and keep its best plan so far. */
export const finishable = (j) => j.status === 'running' && j.algorithm === 'gpso' && (j.trials ?? 1) === 1;

/** The live jobs (queued or running), newest first. */
const liveJobs = () => [...state.jobs.values()].filter((j) => ['queued', 'running'].includes(j.status))
  .sort((a, b) => (a.created_at < b.created_at ? 1 : -1));

/** The actions, always in view at the foot of the panel: Run and Compare (off while the scenario
 * has problems, with the reason beside them), Cancel for the newest live job and, for a running
 * GPSO job, Finish now (keep its best plan so far). */
function runBar() {
  const bar = h('div.runbar', { id: 'run-bar', role: 'group', 'aria-label': 'Run' },
    h('button.primary', { type: 'button', id: 'run-gpso', onclick: () => emit('run', { algorithms: ['gpso'] }) }, 'Run GPSO'),
    h('button', { type: 'button', id: 'run-compare', onclick: () => emit('run', { algorithms: ['gpso', 'rigid', 'independent'] }) },
      'Compare GPSO · rigid · independent'),
    h('button', { type: 'button', id: 'run-cancel', onclick: () => { const j = liveJobs()[0]; if (j) emit('cancel', { jobId: j.id }); } }, 'Cancel'),
    h('button', { type: 'button', id: 'run-finish', title: 'Stop now and keep the best plan so far',
      onclick: () => { const j = liveJobs()[0]; if (j) emit('finish', { jobId: j.id }); } }, 'Finish now'),
    h('button', { type: 'button', id: 'run-replan', title: 'Plan the edited scenario again, seeded with the plan on show',
      onclick: () => emit('replan') }, 'Replan'),
    h('label.inline', { title: 'Replan on every dropped drag of an obstacle, start or target' },
      h('input', { type: 'checkbox', id: 'auto-replan', checked: autoReplan(),
        onchange: (e) => localStorage.setItem(AUTO_KEY, e.target.checked ? 'on' : 'off') }), ' auto'),
    h('p.hint', { id: 'run-why', 'aria-live': 'polite' }));
  return bar;
}

/** Run is off while the scenario has problems, and says why; Cancel only while a job runs. */
function updateRunBar() {
  const n = state.problems.length;
  const why = root.querySelector('#run-why');
  if (!why) return;
  for (const id of ['#run-gpso', '#run-compare']) root.querySelector(id).disabled = n > 0 || Boolean(state.viewing);
  why.textContent = state.viewing ? 'Viewing a job’s scenario: “Edit a copy” to change or plan it.'
    : n ? `Fix ${n === 1 ? 'the problem' : `the ${n} problems`} first: ${state.problems[0].message}${n > 1 ? ' …' : ''}` : '';
  const live = liveJobs();
  const cancel = root.querySelector('#run-cancel');
  cancel.hidden = live.length === 0;
  cancel.textContent = live.length ? `Cancel ${live[0].algorithm} ${live[0].id.slice(0, 8)}` : 'Cancel';
  root.querySelector('#run-finish').hidden = !(live.length && finishable(live[0]));
  root.querySelector('#run-replan').disabled = !replanOk();
}

/** Re-render the whole panel (after structural changes, loads and drags elsewhere). */
export function render() {
  const s = state.scenario;
  if (!s) return;
  const focused = document.activeElement?.getAttribute('aria-label');
  clear(root).append(
    h('ul.problems', { id: 'editor-problems', 'aria-live': 'polite' }),
    generalSection(s), terrainSection(s), obstacleSection(s), uavSection(s), formationSection(s),
    budgetSection(), runBar());
  if (state.viewing) readOnly();
  if (focused) root.querySelector(`[aria-label="${CSS.escape(focused)}"]`)?.focus();
  showProblems();
  updateRunBar();
}

/** A job's scenario on show: every control but Cancel off, said at the top (the values stay
 * readable and focusable for screen readers through their labels). */
function readOnly() {
  for (const el of root.querySelectorAll('input, select, button, textarea')) {
    if (el.id !== 'run-cancel' && el.id !== 'run-finish') el.disabled = true;
  }
  // A wide table scrolls: with its fields off, the region itself takes the keyboard's focus.
  for (const el of root.querySelectorAll('.scroll')) el.tabIndex = 0;
  root.prepend(h('p.hint.read-only', { id: 'read-only-note' },
    'Read-only: the scenario the job on show was planned with. “Edit a copy” (above the map) to change it.'));
}

/** Mark each problem at its input (or the nearest row/section holding it); the rest in a list. */
function showProblems() {
  for (const el of root.querySelectorAll('[aria-invalid]')) el.removeAttribute('aria-invalid');
  for (const el of root.querySelectorAll('.err')) el.textContent = '';
  const slots = new Map([...root.querySelectorAll('.err[data-for]')].map((el) => [el.dataset.for, el]));
  const inputs = [...root.querySelectorAll('[data-loc]')];
  const summary = root.querySelector('#editor-problems');
  if (summary) clear(summary);
  for (const p of state.problems) {
    for (const el of inputs.filter((i) => i.dataset.loc === p.loc)) el.setAttribute('aria-invalid', 'true');
    const slot = owner(p.loc, [...slots.keys()]);
    if (slot !== null) {
      const el = slots.get(slot);
      const said = `${placeName(p.loc, state.scenario)}: ${p.message}`;
      el.textContent = el.textContent ? `${el.textContent}; ${p.message}` : said;
      el.title = p.loc;  // the field path, as REST clients see it
    } else if (summary) {
      summary.append(h('li', { title: p.loc }, `${placeName(p.loc, state.scenario)}: ${p.message}`));
    }
  }
}

export async function refreshDems() {
  try { dems = await get('/api/dems'); } catch { dems = []; }
}

on('scenario', (d) => { if (d.source !== 'form' || d.structure) render(); });
on('viewing', render);
on('problems', showProblems);
on('problems', updateRunBar);
on('jobs', updateRunBar);
on('plan', updateRunBar);
