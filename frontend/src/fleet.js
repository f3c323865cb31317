/**
 * Fleet: assign each UAV of the plan on show to a vehicle (MAVLink connection string and system
 * id, remembered per scenario in this browser), export the missions (.plan, WPL, zip), and upload
 * them all at once after a confirmation, with per-drone progress and the readback result.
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

const storeKey = () => `gpso-fleet:${state.plan?.scenario.name ?? ''}`;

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

function render() {
  clear(root);
  if (!state.plan || !state.planJobId) {
    root.append(h('p.hint', {}, 'Show a finished plan first (Runs → Show, or run GPSO): its missions are uploaded from here.'));
    return;
  }
  const list = assignments();
  const safety = verdict(state.plan);
  const blocked = !safety.safe && !acceptRisk;
  const exportCell = (uav) => (blocked ? h('span.hint', {}, 'blocked')
    : [h('a', { href: missionUrl('plan', uav), download: `${uav}.plan` }, '.plan'), ' · ',
      h('a', { href: missionUrl('wpl', uav), download: `${uav}.waypoints` }, 'WPL')]);
  const rows = list.map((v, n) => h('tr', { dataset: { uav: v.uav_id } },
    h('th', { scope: 'row' }, v.uav_id),
    h('td', {}, h('input', { type: 'text', value: v.connection, placeholder: 'udpout:127.0.0.1:14550', 'aria-label': `${v.uav_id} connection`,
      size: 26, oninput: (e) => { list[n].connection = e.target.value.trim(); remember(list); } })),
    h('td', {}, h('input', { type: 'number', value: v.system_id, min: 1, max: 255, step: 1, 'aria-label': `${v.uav_id} system id`,
      style: 'width:5em', oninput: (e) => { list[n].system_id = Number(e.target.value); remember(list); } })),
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
      h('th', {}, 'System id'), h('th', {}, 'Export'), h('th', {}, 'Upload'))), h('tbody', {}, rows)),
    h('div.row.actions', {}, h('button.primary', { type: 'button', id: 'upload-fleet', disabled: blocked || Boolean(upload && !upload.done),
      onclick: () => confirmUpload(list) }, 'Upload to fleet')),
    upload?.warnings?.length ? h('p.warn', {}, upload.warnings.join('; ')) : null,
    message ? h('p', { role: 'alert', class: 'err' }, message) : null,
    upload?.done ? h('p', { role: 'status', id: 'upload-result' }, summary(upload)) : null,
  ].filter(Boolean));
}

function summary(u) {
  const ok = u.drones.filter((d) => d.status === 'verified').length;
  return `${ok} of ${u.drones.length} drones verified${ok < u.drones.length ? ` — ${u.drones.filter((d) => d.status !== 'verified').map((d) => d.uav_id).join(', ')} not` : ''}.`;
}

function confirmUpload(list) {
  // The server checks the connection strings and system ids (its 422 names the field); here
  // only that none is left empty, before the confirmation.
  const bad = list.filter((v) => !v.connection).map((v) => `${v.uav_id}: no vehicle connection`);
  message = bad.join('; ');
  if (bad.length) { render(); return; }
  const items = clear(document.getElementById('upload-summary'));
  items.append(...list.map((v) => h('li', {}, `${v.uav_id} → ${v.connection} (system ${v.system_id})`)));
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
  try {
    upload = await post(`/api/jobs/${state.planJobId}/fleet-upload`, { vehicles: list, ...options, accept_risk: acceptRisk });
  } catch (e) {
    message = `upload refused: ${describe(e)}`;
    upload = null;
    render();
    return;
  }
  render();
  const id = upload.id;
  while (upload && upload.id === id && !upload.done) {
    await new Promise((r) => { setTimeout(r, 250); });
    try { upload = await get(`/api/uploads/${id}`); } catch (e) { message = e.message; break; }
    render();
  }
}

let shownJob = null;
on('plan', () => {
  if (state.planJobId !== shownJob) { shownJob = state.planJobId; upload = null; message = ''; acceptRisk = false; }
  render();
});
on('tab', ({ tab }) => { if (tab === 'fleet') render(); });
