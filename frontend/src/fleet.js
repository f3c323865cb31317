/**
 * Fleet: assign each UAV of the plan on show to a vehicle (MAVLink connection string and system
 * id, remembered per scenario in this browser), export the missions (.plan, WPL, zip), and upload
 * them all at once after a confirmation, with per-drone progress and the readback result.
 *
 * While the tab is open, every assigned vehicle is probed live (POST /api/vehicles/probe, one
 * round after another): heartbeat from the right system id, autopilot, armed, GPS, home, battery.
 * The upload is enabled once every vehicle is ready; otherwise only with a second override that
 * names what is not ready. No probe runs during an upload (it would share the links).
 *
 * Only a plan certified field-safe goes without more ado. For any other (paper mode, a failing
 * margin, no certificate) exports and the upload are blocked until the operator ticks the
 * override, which names what is accepted; the confirmation repeats it and the server is told
 * (accept_risk), and refuses otherwise.
 */
import { describe, get, post } from './api.js';
import { clear, h, progressBar } from './dom.js';
import { banner, verdict } from './safety.js';
import { on, state } from './state.js';

const root = document.getElementById('fleet');
const dialog = document.getElementById('upload-dialog');
const options = { autopilot: 'ardupilot', altitude_frame: 'relative' };
/** The operator's override for a plan that is not field-safe (reset for every plan shown). */
let acceptRisk = false;
let upload = null;
let message = '';
/** The latest probe per UAV id (gpso.probe.VehicleState), and the override for vehicles that
 * are not ready. */
let probes = new Map();
let probeError = '';
let acceptNotReady = false;
let fleetOpen = false;
let probing = null;
/** Set while an upload is confirmed or running: the probe rounds stop so as not to share links. */
let holdProbes = false;
/** How long each probe round listens to the links, and the pause between rounds (s). */
const LISTEN_S = 2;
const PAUSE_MS = 1500;

const storeKey = () => `gpso-fleet:${state.plan?.scenario.name ?? ''}`;

/** The server's rule for a connection string (gpso.mavlink.CONNECTION_PATTERN), read once from
 * its JSON Schema so that the field is checked as it is typed by the very rule the upload obeys. */
let connectionRule = null;
async function loadConnectionRule() {
  if (connectionRule) return;
  try {
    const spec = await get('/openapi.json');
    connectionRule = new RegExp(spec.components.schemas.VehicleSpec.properties.connection.pattern);
  } catch { connectionRule = null; }
}

/** Why a connection string is refused (empty if it is not), as the server says it. */
function connectionProblem(text) {
  if (!text) return 'no vehicle connection';
  if (!connectionRule || connectionRule.test(text)) return '';
  const number = text.split(':').pop();
  if (text.startsWith('/dev/tty') && /^\d+$/.test(number)) return `baud rate ${number} is not a serial rate the server accepts`;
  if (/^(udpin|udpout|udp|tcp):[A-Za-z0-9.-]+:\d+$/.test(text)) return `port ${number} is outside 1..65535`;
  return 'expected udpin:/udpout:/tcp:HOST:PORT or /dev/ttyXXX[:BAUD]';
}

function assignments() {
  let saved = {};
  try { saved = JSON.parse(localStorage.getItem(storeKey()) ?? '{}'); } catch { saved = {}; }
  return state.plan.uavs.map((u, n) => ({ uav_id: u.id, connection: saved[u.id]?.connection ?? '',
    system_id: saved[u.id]?.system_id ?? n + 1 }));
}

function remember(list) {
  localStorage.setItem(storeKey(), JSON.stringify(Object.fromEntries(list.map((v) => [v.uav_id, v]))));
}

function missionUrl(format, uav) {
  const q = new URLSearchParams({ format, autopilot: options.autopilot, altitude_frame: options.altitude_frame });
  if (uav) q.set('uav', uav);
  if (acceptRisk) q.set('accept_risk', 'true');
  return `/api/jobs/${state.planJobId}/mission?${q}`;
}

/** The latest probe of vehicle ``v`` as it is assigned now (null if none, or of an older link). */
function probeOf(v) {
  const p = probes.get(v.uav_id);
  return p && p.connection === v.connection && p.system_id === v.system_id ? p : null;
}

/** The readiness cell of one vehicle: what its link shows, or why it is not ready. */
function readyCell(v) {
  const p = probeOf(v);
  const bad = connectionProblem(v.connection);
  if (bad) return h('td.ready', { dataset: { uav: v.uav_id, ready: 'no' } }, h('span.hint', {}, 'not checked: fix the connection'));
  if (!p) return h('td.ready', { dataset: { uav: v.uav_id, ready: 'checking' } }, h('span.hint', {}, 'checking…'));
  const fix = p.gps_fix == null ? null : p.gps_fix >= 3 ? 'GPS 3-D fix' : p.gps_fix === 2 ? 'GPS 2-D fix' : 'no GPS fix';
  const facts = [p.autopilot, p.vehicle_type, fix && `${fix}, ${p.satellites ?? '?'} sats`,
    p.home_set ? 'home set' : null, p.battery_percent != null ? `battery ${p.battery_percent} %` : null]
    .filter(Boolean).join(' · ');
  return h('td.ready', { dataset: { uav: v.uav_id, ready: p.ready ? 'yes' : 'no' } },
    h('span', { class: p.ready ? 'badge good' : 'badge bad' }, p.ready ? 'ready' : 'not ready'),
    facts ? h('p.detail', {}, facts) : null,
    p.problems.length ? h('p.err', {}, p.problems.join('; ')) : null);
}

/** The vehicles that are not ready, each with its reasons (empty when all are). */
function notReady(list) {
  return list.flatMap((v) => {
    const p = probeOf(v);
    const bad = connectionProblem(v.connection);
    if (bad) return [`${v.uav_id}: ${bad}`];
    if (!p) return [`${v.uav_id}: not checked yet`];
    return p.ready ? [] : [`${v.uav_id}: ${p.problems.join('; ')}`];
  });
}

/** Probe rounds while the tab is open and no upload runs; one round at a time. */
async function probeLoop() {
  while (fleetOpen && state.planJobId && !holdProbes) {
    const list = assignments().filter((v) => !connectionProblem(v.connection));
    if (list.length) {
      try {
        const states = await post('/api/vehicles/probe', { vehicles: list, listen_s: LISTEN_S });
        probes = new Map(states.map((st) => [st.uav_id, st]));
        probeError = '';
      } catch (e) {
        probeError = `vehicle check refused: ${describe(e)}`;
      }
      if (fleetOpen) renderLive();
    }
    await new Promise((r) => { setTimeout(r, PAUSE_MS); });
  }
  probing = null;
}

function startProbing() {
  if (!probing) probing = probeLoop();
}

function droneCell(uavId) {
  const d = upload?.drones.find((x) => x.uav_id === uavId);
  if (!d) return h('td', {}, '—');
  const text = d.status === 'pending' ? 'waiting for heartbeat' : `${d.status}: ${d.sent} / ${d.total} items`;
  const detail = d.status === 'verified' ? `verified: all ${d.total} items read back and equal`
    : d.message ? `${d.status}: ${d.message}` : '';
  return h('td', { class: `drone ${d.status}`, dataset: { uav: uavId, status: d.status } },
    progressBar(d.total ? d.sent / d.total : 0, text, `upload of ${uavId}`),
    detail ? h('p.detail', {}, detail) : null,
    d.warnings?.length ? h('p.hint', {}, d.warnings.join('; ')) : null,
    d.status === 'failed' || d.status === 'unknown' ? h('p.err', { role: 'alert' }, advice(d)) : null);
}

/** What to do about a failed upload, from the kind of failure. */
function advice(d) {
  const m = d.message.toLowerCase();
  if (m.includes('heartbeat')) return 'No heartbeat: is the vehicle on, the link up, and the connection string and system id right?';
  if (m.includes('reject') || m.includes('nack')) return 'The vehicle rejected an item: check the mission settings (autopilot, altitude frame) and the vehicle’s limits.';
  if (d.status === 'unknown') return 'The link dropped during the upload: the vehicle’s mission is unknown; upload again.';
  return 'Upload again once the vehicle is reachable.';
}

/** The connection field of vehicle ``n``, checked as it is typed (its message under it). */
function connectionCell(list, n) {
  const v = list[n];
  const id = `conn-err-${v.uav_id}`;
  const problem = v.connection ? connectionProblem(v.connection) : '';
  const err = h('span.err', { id, role: 'alert' }, problem);
  const input = h('input', { type: 'text', value: v.connection, placeholder: 'udpout:127.0.0.1:14550',
    'aria-label': `${v.uav_id} connection`, 'aria-describedby': id, 'aria-invalid': problem ? 'true' : 'false', size: 26,
    oninput: (e) => {
      list[n].connection = e.target.value.trim();
      remember(list);
      const now = list[n].connection ? connectionProblem(list[n].connection) : '';
      err.textContent = now;
      e.target.setAttribute('aria-invalid', now ? 'true' : 'false');
      renderLive();
    } });
  return h('td', {}, input, err);
}

/** The vehicle list on screen (render builds it; the live parts and the inputs share it). */
let current = [];

function render() {
  clear(root);
  if (!state.plan || !state.planJobId) {
    root.append(h('p.hint', {}, 'Show a finished plan first (Runs → Show, or run GPSO): its missions are uploaded from here.'));
    return;
  }
  const list = assignments();
  current = list;
  const safety = verdict(state.plan);
  const blocked = !safety.safe && !acceptRisk;
  const exportCell = (uav) => (blocked ? h('span.hint', {}, 'blocked')
    : [h('a', { href: missionUrl('plan', uav), download: `${uav}.plan` }, '.plan'), ' · ',
      h('a', { href: missionUrl('wpl', uav), download: `${uav}.waypoints` }, 'WPL')]);
  const rows = list.map((v, n) => h('tr', { dataset: { uav: v.uav_id } },
    h('th', { scope: 'row' }, v.uav_id),
    connectionCell(list, n),
    h('td', {}, h('input', { type: 'number', value: v.system_id, min: 1, max: 255, step: 1, 'aria-label': `${v.uav_id} system id`,
      style: 'width:5em', oninput: (e) => { list[n].system_id = Number(e.target.value); remember(list); renderLive(); } })),
    readyCell(v),
    h('td', {}, exportCell(v.uav_id)),
    droneCell(v.uav_id)));
  const select = (key, choices, label) => h('label.inline', {}, `${label} `, h('select', { 'aria-label': label,
    onchange: (e) => { options[key] = e.target.value; render(); } },
  choices.map(([v, t]) => h('option', { value: v, selected: options[key] === v }, t))));
  const override = safety.safe ? null : h('div.override', {},
    h('p', { role: 'alert', class: 'err', id: 'fleet-blocked' }, blocked
      ? 'Blocked: this plan is not certified field-safe, so nothing is exported or uploaded.'
      : 'Override on: the missions go although the plan is not field-safe.'),
    h('label', {}, h('input', { type: 'checkbox', id: 'accept-risk', checked: acceptRisk,
      onchange: (e) => { acceptRisk = e.target.checked; render(); } }),
    ` I accept the risk of flying it: ${safety.reasons.join('; ')}`));
  root.append(...[
    h('h2', {}, `Missions of plan ${state.planJobId.slice(0, 8)} (${state.plan.algorithm}, ${state.plan.scenario.name})`),
    banner(state.plan, 'fleet-verdict'),
    override,
    h('div.row', {}, select('autopilot', [['ardupilot', 'ArduPilot'], ['px4', 'PX4']], 'Autopilot'),
      select('altitude_frame', [['relative', 'relative to home'], ['terrain', 'above terrain'], ['amsl', 'AMSL']], 'Altitude frame'),
      blocked ? null : h('a.button', { href: missionUrl('zip'), download: `${state.planJobId}.zip` }, 'Download all (zip)')),
    h('table.grid', { id: 'fleet-table' }, h('thead', {}, h('tr', {}, h('th', {}, 'UAV'), h('th', {}, 'Vehicle connection'),
      h('th', {}, 'System id'), h('th', {}, 'Vehicle state'), h('th', {}, 'Export'), h('th', {}, 'Upload'))), h('tbody', {}, rows)),
    h('div', { id: 'fleet-live' }),
  ].filter(Boolean));
  renderLive();
}

/** What changes without the operator: each vehicle's state, what is not ready, the upload
 * button, messages and the result. Redrawn alone, it never takes a field from under the cursor. */
function renderLive() {
  const live = document.getElementById('fleet-live');
  if (!live) return;
  const list = current;
  for (const v of list) root.querySelector(`td.ready[data-uav="${v.uav_id}"]`)?.replaceWith(readyCell(v));
  const blocked = !verdict(state.plan).safe && !acceptRisk;
  const waiting = notReady(list);
  const running = Boolean(upload && !upload.done);
  const unready = waiting.length ? h('div.override', { id: 'fleet-not-ready' },
    h('p', { role: 'status', class: 'warn' }, `Not every vehicle is ready: ${waiting.join(' · ')}`),
    h('label', {}, h('input', { type: 'checkbox', id: 'accept-not-ready', checked: acceptNotReady,
      onchange: (e) => { acceptNotReady = e.target.checked; renderLive(); } }),
    ' Upload anyway to the vehicles as they are')) : null;
  clear(live).append(...[
    probeError ? h('p', { role: 'alert', class: 'err', id: 'probe-error' }, probeError) : null,
    unready,
    h('div.row.actions', {}, h('button.primary', { type: 'button', id: 'upload-fleet',
      disabled: blocked || running || list.some((v) => connectionProblem(v.connection))
        || (waiting.length > 0 && !acceptNotReady),
      onclick: () => confirmUpload(list) }, 'Upload to fleet')),
    upload?.warnings?.length ? h('p.warn', { id: 'upload-warnings' }, upload.warnings.join('; ')) : null,
    message ? h('p', { role: 'alert', class: 'err' }, message) : null,
    upload?.done ? h('p', { role: 'status', id: 'upload-result' }, summary(upload)) : null,
  ].filter(Boolean));
}

function summary(u) {
  const ok = u.drones.filter((d) => d.status === 'verified').length;
  return `${ok} of ${u.drones.length} drones verified${ok < u.drones.length ? ` — ${u.drones.filter((d) => d.status !== 'verified').map((d) => d.uav_id).join(', ')} not` : ''}.`;
}

function confirmUpload(list) {
  // The connection strings are checked as typed, by the server's rule; none that breaks it
  // reaches the confirmation (the override covers vehicles that are not ready, not this).
  const bad = list.map((v) => [v.uav_id, connectionProblem(v.connection)]).filter(([, p]) => p)
    .map(([uav, p]) => `${uav}: ${p}`);
  message = bad.join('; ');
  if (bad.length) { render(); return; }
  const items = clear(document.getElementById('upload-summary'));
  items.append(...list.map((v) => {
    const p = probeOf(v);
    const how = p?.ready ? 'ready' : `NOT READY: ${p ? p.problems.join('; ') : 'not checked'}`;
    return h('li', {}, `${v.uav_id} → ${v.connection} (system ${v.system_id}): ${how}`);
  }));
  const plan = state.plan;
  const safety = verdict(plan);
  const about = clear(document.getElementById('upload-plan'));
  about.append(h('p', {}, `Plan ${state.planJobId.slice(0, 8)}: ${plan.algorithm} on ${plan.scenario.name}, `
    + `${options.autopilot}, altitudes ${options.altitude_frame}.`),
  safety.safe ? h('p.good', {}, 'Field-safe: every margin holds along the whole flight.')
    : h('p.err', { id: 'upload-risk' }, `You accept the risk: ${safety.reasons.join('; ')}`));
  dialog.returnValue = '';
  dialog.showModal();
  dialog.addEventListener('close', () => { if (dialog.returnValue === 'ok') start(list); }, { once: true });
}

async function start(list) {
  message = '';
  holdProbes = true;
  if (probing) await probing;
  try {
    upload = await post(`/api/jobs/${state.planJobId}/fleet-upload`, { vehicles: list, ...options, accept_risk: acceptRisk });
  } catch (e) {
    message = `upload refused: ${describe(e)}`;
    upload = null;
    holdProbes = false;
    render();
    if (fleetOpen) startProbing();
    return;
  }
  render();
  const id = upload.id;
  while (upload && upload.id === id && !upload.done) {
    await new Promise((r) => { setTimeout(r, 250); });
    try { upload = await get(`/api/uploads/${id}`); } catch (e) { message = e.message; break; }
    render();
  }
  holdProbes = false;
  if (fleetOpen) startProbing();
}

let shownJob = null;
on('plan', () => {
  if (state.planJobId !== shownJob) {
    shownJob = state.planJobId; upload = null; message = ''; acceptRisk = false; acceptNotReady = false;
  }
  render();
  if (fleetOpen) startProbing();
});
on('tab', async ({ tab }) => {
  fleetOpen = tab === 'fleet';
  if (!fleetOpen) return;
  await loadConnectionRule();
  render();
  startProbing();
});
