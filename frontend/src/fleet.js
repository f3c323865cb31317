/**
 * Fleet: assign each UAV of the plan on show to a vehicle (MAVLink connection string and system
 * id, remembered per scenario in this browser), export the missions (.plan, WPL, zip), and upload
 * them all at once after a confirmation, with per-drone progress and the readback result.
 *
 * While the tab is open, every assigned vehicle is probed live (POST /api/vehicles/probe, one
 * round after another): heartbeat from the right system id's autopilot, armed, GPS, home,
 * battery, and the flight parameters the certificate's flown check uses. Each mission is laid out
 * for the autopilot its vehicle reports (the Autopilot choice is for the exported files). The
 * upload is enabled once every vehicle is ready; otherwise only with a second override that names
 * what is not ready, and for an armed vehicle a third that says it may be flying (the server
 * takes armed_override 2 and refuses otherwise). No probe runs during an upload (it would share
 * the links).
 *
 * Only a plan certified field-safe goes without more ado. For any other (paper mode, a failing
 * margin, no certificate) exports and the upload are blocked until the operator ticks the
 * override, which names what is accepted; the confirmation repeats it and the server is told
 * (accept_risk), and refuses otherwise.
 *
 * The panel is one lit-html template rendered again whenever anything in it changes (a probe
 * answer, a keystroke, the upload's progress): the field being typed in stays as it is.
 */
import { describe, get, post } from './api.js';
import { html, nothing, progressBar, render } from './dom.js';
import { banner, verdict } from './safety.js';
import { on, state } from './state.js';

let root = null;
let dialog = null;
const options = { autopilot: 'ardupilot', altitude_frame: 'relative' };
/** The operator's override for a plan that is not field-safe (reset for every plan shown). */
let acceptRisk = false;
let upload = null;
let message = '';
/** The latest probe per UAV id (gpso.vehicle.probe.VehicleState), and the override for
 * vehicles that are not ready. */
let probes = new Map();
let probeError = '';
let acceptNotReady = false;
let acceptArmed = false;
let fleetOpen = false;
let probing = null;
/** Set while an upload is confirmed or running: the probe rounds stop so as not to share links. */
let holdProbes = false;
/** How long each probe round listens to the links (as `gpso vehicles`: a lossy radio link needs
 * the re-asks of a few seconds), and the pause between rounds (s). */
const LISTEN_S = 3;
const PAUSE_MS = 1500;
/** The vehicles as assigned on screen (the inputs edit them; kept in the browser per scenario). */
let current = [];

const storeKey = () => `gpso-fleet:${state.plan?.scenario.name ?? ''}`;

/** The server's rule for a connection string (gpso.vehicle.link.CONNECTION_PATTERN), read once
 * from its JSON Schema so that the field is checked as it is typed by the very rule the upload
 * obeys. */
let connectionRule = null;
async function loadConnectionRule() {
  if (connectionRule) return;
  try {
    const spec = await get('/openapi.json');
    connectionRule = new RegExp(spec.components.schemas.VehicleSpec.properties.connection.pattern);
  } catch {
    connectionRule = null;
  }
}

/** Why a connection string is refused (empty if it is not), as the server says it; `rule` is
 * the server's pattern (null: not known yet, only the shape is checked). */
export function connectionProblem(text, rule = connectionRule) {
  if (!text) return 'no vehicle connection';
  if (!rule || rule.test(text)) return '';
  const number = text.split(':').pop();
  if (text.startsWith('/dev/tty') && /^\d+$/.test(number))
    return `baud rate ${number} is not a serial rate the server accepts`;
  if (/^(udpin|udpout|udp|tcp):[A-Za-z0-9.-]+:\d+$/.test(text))
    return `port ${number} is outside 1..65535`;
  return 'expected udpin:/udpout:/tcp:HOST:PORT or /dev/ttyXXX[:BAUD]';
}

/** Each UAV's vehicle: as kept in `saved` ({uav: {connection, system_id}}), else none and the
 * UAV's position as its system id. */
export function assignments(uavs, saved) {
  return uavs.map((u, n) => ({
    uav_id: u.id,
    connection: saved[u.id]?.connection ?? '',
    system_id: saved[u.id]?.system_id ?? n + 1,
  }));
}

function savedAssignments() {
  try {
    return JSON.parse(localStorage.getItem(storeKey()) ?? '{}');
  } catch {
    return {};
  }
}

function remember() {
  localStorage.setItem(
    storeKey(),
    JSON.stringify(Object.fromEntries(current.map((v) => [v.uav_id, v]))),
  );
}

function missionUrl(format, uav) {
  const q = new URLSearchParams({
    format,
    autopilot: options.autopilot,
    altitude_frame: options.altitude_frame,
  });
  if (uav) q.set('uav', uav);
  if (acceptRisk) q.set('accept_risk', 'true');
  return `/api/jobs/${state.planJobId}/mission?${q}`;
}

/** The latest probe of vehicle `v` as it is assigned now (null if none, or of an older link). */
export function probeOf(probes, v) {
  const p = probes.get(v.uav_id);
  return p && p.connection === v.connection && p.system_id === v.system_id ? p : null;
}

/** The vehicles that are not ready, each with its reasons (empty when all are). */
export function notReady(list, probes, problem = connectionProblem) {
  return list.flatMap((v) => {
    const p = probeOf(probes, v);
    const bad = problem(v.connection);
    if (bad) return [`${v.uav_id}: ${bad}`];
    if (!p) return [`${v.uav_id}: not checked yet`];
    return p.ready ? [] : [`${v.uav_id}: ${p.problems.join('; ')}`];
  });
}

/** The UAVs whose vehicles report they are armed. */
export function armedOnes(list, probes) {
  return list.filter((v) => probeOf(probes, v)?.armed).map((v) => v.uav_id);
}

/** What a probe says of a vehicle, one short line: autopilot, type, GPS, home, battery, and
 * how it will fly (its speed, acceleration, waypoint radius, return altitude). */
export function vehicleFacts(p) {
  const fix =
    p.gps_fix == null
      ? null
      : p.gps_fix >= 3
        ? 'GPS 3-D fix'
        : p.gps_fix === 2
          ? 'GPS 2-D fix'
          : 'no GPS fix';
  const lim = p.limits;
  const num = (v, unit) => (v == null ? null : `${Number(v.toFixed(2))} ${unit}`);
  const flight = lim
    ? [
        num(lim.cruise_mps, 'm/s'),
        num(lim.acceleration_mps2, 'm/s²'),
        lim.waypoint_radius_m == null ? null : `radius ${num(lim.waypoint_radius_m, 'm')}`,
        lim.rtl_altitude_m == null ? null : `RTL ${num(lim.rtl_altitude_m, 'm')}`,
      ]
        .filter(Boolean)
        .join(', ')
    : null;
  return [
    p.autopilot,
    p.vehicle_type,
    fix && `${fix}, ${p.satellites ?? '?'} sats`,
    p.home_set ? 'home set' : null,
    p.battery_percent != null ? `battery ${p.battery_percent} %` : null,
    p.mission_items == null
      ? null
      : p.mission_items === 0
        ? 'no mission'
        : `holds ${p.mission_items} items, at ${p.mission_item}`,
    flight && `flies ${flight}`,
    p.terrain ?? null,
  ]
    .filter(Boolean)
    .join(' · ');
}

/** "2 of 3 drones verified — f2 not." */
export function summary(u) {
  const ok = u.drones.filter((d) => d.status === 'verified').length;
  const not = u.drones.filter((d) => d.status !== 'verified').map((d) => d.uav_id);
  return `${ok} of ${u.drones.length} drones verified${not.length ? ` — ${not.join(', ')} not` : ''}.`;
}

/** What to do about a failed upload, from the kind of failure. */
export function advice(d) {
  const m = d.message.toLowerCase();
  if (m.includes('heartbeat'))
    return 'No heartbeat: is the vehicle on, the link up, and the connection string and system id right?';
  if (m.includes('reject') || m.includes('nack'))
    return 'The vehicle rejected an item: check the mission settings (autopilot, altitude frame) and the vehicle’s limits.';
  if (d.status === 'unknown')
    return 'The link dropped during the upload: the vehicle’s mission is unknown; upload again.';
  return 'Upload again once the vehicle is reachable.';
}

/** Probe rounds while the tab is open and no upload runs; one round at a time. */
async function probeLoop() {
  while (fleetOpen && state.planJobId && !holdProbes) {
    const list = current.filter((v) => !connectionProblem(v.connection));
    if (list.length) {
      try {
        // With a terrain-frame mission the server serves each ArduPilot vehicle the plan's
        // terrain while it looks, and says how much of its waypoints' terrain it has.
        const states = await post('/api/vehicles/probe', {
          vehicles: list,
          listen_s: LISTEN_S,
          job_id: state.planJobId,
          altitude_frame: options.altitude_frame,
        });
        probes = new Map(states.map((st) => [st.uav_id, st]));
        probeError = '';
      } catch (e) {
        probeError = `vehicle check refused: ${describe(e)}`;
      }
      draw();
    }
    await new Promise((r) => {
      setTimeout(r, PAUSE_MS);
    });
  }
  probing = null;
}

function startProbing() {
  if (!probing) probing = probeLoop();
}

/** The readiness cell of one vehicle: what its link shows, or why it is not ready. */
function readyCell(v) {
  const p = probeOf(probes, v);
  if (connectionProblem(v.connection)) {
    return html`<td class="ready" data-uav=${v.uav_id} data-ready="no"><span class="hint">not checked: fix the connection</span></td>`;
  }
  if (!p) {
    return html`<td class="ready" data-uav=${v.uav_id} data-ready="checking"><span class="hint">checking…</span></td>`;
  }
  const facts = vehicleFacts(p);
  return html`<td class="ready" data-uav=${v.uav_id} data-ready=${p.ready ? 'yes' : 'no'}>
    <span class=${p.ready ? 'badge good' : 'badge bad'}>${p.ready ? 'ready' : 'not ready'}</span>${
      facts ? html`<p class="detail">${facts}</p>` : nothing
    }${p.problems.length ? html`<p class="err">${p.problems.join('; ')}</p>` : nothing}</td>`;
}

function droneCell(uavId) {
  const d = upload?.drones.find((x) => x.uav_id === uavId);
  if (!d) return html`<td>—</td>`;
  const text =
    d.status === 'pending' ? 'waiting for heartbeat' : `${d.status}: ${d.sent} / ${d.total} items`;
  const detail =
    d.status === 'verified'
      ? `verified: all ${d.total} items read back and equal`
      : d.message
        ? `${d.status}: ${d.message}`
        : '';
  return html`<td class=${`drone ${d.status}`} data-uav=${uavId} data-status=${d.status}>${progressBar(
    d.total ? d.sent / d.total : 0,
    text,
    `upload of ${uavId}`,
  )}${detail ? html`<p class="detail">${detail}</p>` : nothing}${
    d.warnings?.length ? html`<p class="hint">${d.warnings.join('; ')}</p>` : nothing
  }${
    d.status === 'failed' || d.status === 'unknown'
      ? html`<p class="err" role="alert">${advice(d)}</p>`
      : nothing
  }</td>`;
}

/** The connection field of vehicle `n`, checked as it is typed (its message under it). */
function connectionCell(n) {
  const v = current[n];
  const id = `conn-err-${v.uav_id}`;
  const problem = v.connection ? connectionProblem(v.connection) : '';
  const typed = (e) => {
    current[n].connection = e.target.value.trim();
    remember();
    draw();
  };
  return html`<td><input type="text" .value=${v.connection} placeholder="udpout:127.0.0.1:14550"
    aria-label=${`${v.uav_id} connection`} aria-describedby=${id} aria-invalid=${problem ? 'true' : 'false'}
    size="26" @input=${typed}><span class="err" id=${id} role="alert">${problem}</span></td>`;
}

function systemIdCell(n) {
  const v = current[n];
  const typed = (e) => {
    current[n].system_id = Number(e.target.value);
    remember();
    draw();
  };
  return html`<td><input type="number" .value=${String(v.system_id)} min="1" max="255" step="1"
    aria-label=${`${v.uav_id} system id`} style="width:5em" @input=${typed}></td>`;
}

function exportCell(uav, blocked) {
  if (blocked) return html`<span class="hint">blocked</span>`;
  return html`<a href=${missionUrl('plan', uav)} download=${`${uav}.plan`}>.plan</a> · <a
    href=${missionUrl('wpl', uav)} download=${`${uav}.waypoints`}>WPL</a>`;
}

function select(key, choices, label) {
  const choose = (e) => {
    options[key] = e.target.value;
    draw();
  };
  return html`<label class="inline">${label} <select aria-label=${label} @change=${choose}>
    ${choices.map(([v, t]) => html`<option value=${v} .selected=${options[key] === v}>${t}</option>`)}
  </select></label>`;
}

function override(safety, blocked) {
  if (safety.safe) return nothing;
  const tick = (e) => {
    acceptRisk = e.target.checked;
    draw();
  };
  return html`<div class="override">
    <p role="alert" class="err" id="fleet-blocked">${
      blocked
        ? 'Blocked: this plan is not certified field-safe, so nothing is exported or uploaded.'
        : 'Override on: the missions go although the plan is not field-safe.'
    }</p>
    <label><input type="checkbox" id="accept-risk" .checked=${acceptRisk}
      @change=${tick}> I accept the risk of flying it: ${safety.reasons.join('; ')}</label>
  </div>`;
}

/** What is not ready, the second override that uploads anyway, and for armed vehicles the
 * third (the server replaces an armed vehicle's mission only when told armed_override 2). */
function unready(waiting, armed) {
  if (!waiting.length) return nothing;
  const tick = (e) => {
    acceptNotReady = e.target.checked;
    draw();
  };
  const tickArmed = (e) => {
    acceptArmed = e.target.checked;
    draw();
  };
  return html`<div class="override" id="fleet-not-ready">
    <p role="status" class="warn">Not every vehicle is ready: ${waiting.join(' · ')}</p>
    <label><input type="checkbox" id="accept-not-ready" .checked=${acceptNotReady}
      @change=${tick}> Upload anyway to the vehicles as they are</label>${
        armed.length && acceptNotReady
          ? html`<label class="err"><input type="checkbox" id="accept-armed" .checked=${acceptArmed}
      @change=${tickArmed}> ${armed.join(', ')} armed, possibly flying: replace the mission anyway</label>`
          : nothing
      }
  </div>`;
}

function draw() {
  if (!root) return;
  if (!state.plan || !state.planJobId) {
    render(
      html`<p class="hint">Show a finished plan first (Runs → Show, or run GPSO): its missions are uploaded from here.</p>`,
      root,
    );
    return;
  }
  const safety = verdict(state.plan);
  const blocked = !safety.safe && !acceptRisk;
  const waiting = notReady(current, probes);
  const armed = armedOnes(current, probes);
  const running = Boolean(upload && !upload.done);
  const uploadOff =
    blocked ||
    running ||
    current.some((v) => connectionProblem(v.connection)) ||
    (waiting.length > 0 && !acceptNotReady) ||
    (armed.length > 0 && !acceptArmed);
  const rows = current.map(
    (v, n) =>
      html`<tr data-uav=${v.uav_id}><th scope="row">${v.uav_id}</th>${connectionCell(n)}${systemIdCell(n)}${readyCell(v)}<td>${exportCell(
        v.uav_id,
        blocked,
      )}</td>${droneCell(v.uav_id)}</tr>`,
  );
  const plan = state.plan;
  render(
    html`<h2>Missions of plan ${state.planJobId.slice(0, 8)} (${plan.algorithm}, ${plan.scenario.name})</h2>
      ${banner(plan, 'fleet-verdict')}${override(safety, blocked)}
      <div class="row">${select(
        'autopilot',
        [
          ['ardupilot', 'ArduPilot'],
          ['px4', 'PX4'],
        ],
        'Autopilot (files)',
      )}${select(
        'altitude_frame',
        [
          ['relative', 'relative to home'],
          ['terrain', 'above terrain'],
          ['amsl', 'AMSL'],
        ],
        'Altitude frame',
      )}${
        blocked
          ? nothing
          : html`<a class="button" href=${missionUrl('zip')} download=${`${state.planJobId}.zip`}>Download all (zip)</a>`
      }</div>
      <table class="grid" id="fleet-table"><thead><tr><th>UAV</th><th>Vehicle connection</th><th>System id</th>
        <th>Vehicle state</th><th>Export</th><th>Upload</th></tr></thead><tbody>${rows}</tbody></table>
      <div id="fleet-live">${
        probeError ? html`<p role="alert" class="err" id="probe-error">${probeError}</p>` : nothing
      }${unready(waiting, armed)}<div class="row actions"><button class="primary" type="button" id="upload-fleet"
        ?disabled=${uploadOff} @click=${confirmUpload}>Upload to fleet</button></div>${
          upload?.warnings?.length
            ? html`<p class="warn" id="upload-warnings">${upload.warnings.join('; ')}</p>`
            : nothing
        }${message ? html`<p role="alert" class="err">${message}</p>` : nothing}${
          upload?.done ? html`<p role="status" id="upload-result">${summary(upload)}</p>` : nothing
        }</div>`,
    root,
  );
}

function confirmUpload() {
  // The connection strings are checked as typed, by the server's rule; none that breaks it
  // reaches the confirmation (the override covers vehicles that are not ready, not this).
  const list = current.map((v) => ({ ...v }));
  const bad = list
    .map((v) => [v.uav_id, connectionProblem(v.connection)])
    .filter(([, p]) => p)
    .map(([uav, p]) => `${uav}: ${p}`);
  message = bad.join('; ');
  if (bad.length) {
    draw();
    return;
  }
  const plan = state.plan;
  const safety = verdict(plan);
  render(
    list.map((v) => {
      const p = probeOf(probes, v);
      const how = p?.ready ? 'ready' : `NOT READY: ${p ? p.problems.join('; ') : 'not checked'}`;
      const layout = p?.autopilot ? `, ${p.autopilot} mission` : '';
      return html`<li>${v.uav_id} → ${v.connection} (system ${v.system_id}${layout}): ${how}</li>`;
    }),
    dialog.querySelector('#upload-summary'),
  );
  render(
    html`<p>Plan ${state.planJobId.slice(0, 8)}: ${plan.algorithm} on ${plan.scenario.name}, each mission laid out for the autopilot its vehicle reports, altitudes ${options.altitude_frame}.</p>${
      safety.safe
        ? html`<p class="good">Field-safe: every margin holds along the whole flight.</p>`
        : html`<p class="err" id="upload-risk">You accept the risk: ${safety.reasons.join('; ')}</p>`
    }`,
    dialog.querySelector('#upload-plan'),
  );
  dialog.returnValue = '';
  dialog.showModal();
  dialog.addEventListener(
    'close',
    () => {
      if (dialog.returnValue === 'ok') start(list);
    },
    { once: true },
  );
}

async function start(list) {
  message = '';
  holdProbes = true;
  if (probing) await probing;
  try {
    upload = await post(`/api/jobs/${state.planJobId}/fleet-upload`, {
      vehicles: list,
      altitude_frame: options.altitude_frame,
      accept_risk: acceptRisk,
      // the two overrides the operator ticked for armed vehicles (not ready, and armed)
      armed_override: acceptArmed && acceptNotReady ? 2 : 0,
    });
  } catch (e) {
    message = `upload refused: ${describe(e)}`;
    upload = null;
    holdProbes = false;
    draw();
    if (fleetOpen) startProbing();
    return;
  }
  draw();
  const id = upload.id;
  while (upload && upload.id === id && !upload.done) {
    await new Promise((r) => {
      setTimeout(r, 250);
    });
    try {
      upload = await get(`/api/uploads/${id}`);
    } catch (e) {
      message = e.message;
      break;
    }
    draw();
  }
  holdProbes = false;
  if (fleetOpen) startProbing();
}

/** The Fleet tab in `el`, its confirmation in the dialog `confirm`. */
export function mount(el, confirm) {
  root = el;
  dialog = confirm;
  let shownJob = null;
  on('plan', () => {
    if (state.planJobId !== shownJob) {
      shownJob = state.planJobId;
      upload = null;
      message = '';
      acceptRisk = false;
      acceptNotReady = false;
      acceptArmed = false;
      current = state.plan ? assignments(state.plan.uavs, savedAssignments()) : [];
    }
    draw();
    if (fleetOpen) startProbing();
  });
  on('tab', async ({ tab }) => {
    fleetOpen = tab === 'fleet';
    if (!fleetOpen) return;
    await loadConnectionRule();
    draw();
    startProbing();
  });
  draw();
}
