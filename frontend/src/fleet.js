/**
 * Fleet: assign each UAV of the plan on show to a vehicle (MAVLink connection string and system
 * id, remembered per scenario in this browser), export the missions (.plan, WPL, zip), and upload
 * them all at once after a confirmation, with per-drone progress and the readback result.
 *
 * While the tab is open, every assigned vehicle is probed live (POST /api/vehicles/probe, one
 * round after another): heartbeat from the right system id's autopilot, armed, GPS, home,
 * battery, and the flight parameters the certificate's flown check uses; each vehicle shows when
 * it was last checked and last heard. One owner starts the rounds (`restartProbing`): opening the
 * tab, another plan on show, a vehicle's link edited, the altitude frame changed, an upload
 * ended; a newer start ends the older rounds. Each mission is laid out for the autopilot its
 * vehicle reports (the Autopilot choice is for the exported files). The upload is enabled once
 * every vehicle is ready; otherwise only with a second override that names what is not ready, and
 * for an armed vehicle a third that says it may be flying (the server takes armed_override 2 and
 * refuses otherwise). No probe runs during an upload (it would share the links). A disabled
 * upload says why, next to it.
 *
 * Only a plan certified field-safe and still for the working scenario goes without more ado.
 * For any other (paper mode, a failing margin, no certificate; out of date) exports and the
 * upload are blocked until the operator ticks the override, which names what is accepted; the
 * confirmation repeats it and the server is told (accept_risk, accept_outdated with the working
 * scenario), and refuses otherwise.
 *
 * A UAV without a vehicle is named in red (the formation is incomplete — do not launch); the
 * upload then goes to the assigned vehicles only, after a confirmation that names the missing
 * UAVs (incomplete_ok). A drone that failed can be retried alone, and any drone's mission
 * cleared; the outcome over the whole plan stands at the top, red unless every UAV verified.
 *
 * The panel is one lit-html template rendered again whenever anything in it changes (a probe
 * answer, a keystroke, the upload's progress): the field being typed in stays as it is.
 */
import { describe, get, post } from './api.js';
import { html, nothing, progressBar, render } from './dom.js';
import { freshness, outdatedText } from './freshness.js';
import { duration } from './format.js';
import { banner, verdict } from './safety.js';
import { on, state } from './state.js';

let root = null;
let dialog = null;
const options = { autopilot: 'ardupilot', altitude_frame: 'relative' };
/** The operator's overrides for a plan that is not field-safe, and for one that is out of date
 * (reset for every plan shown). */
const accepted = { risk: false, outdated: false };
/** The upload running or last run, and each UAV's latest outcome over the uploads, retries and
 * clears of this plan (uav id → DroneProgress, or {status: 'cleared'}). */
let upload = null;
let outcomes = new Map();
let message = '';
/** The latest probe per UAV id (gpso.vehicle.probe.VehicleState), and the override for
 * vehicles that are not ready. */
let probes = new Map();
let probeError = '';
let acceptNotReady = false;
let acceptArmed = false;
let fleetOpen = false;
/** The probe rounds' owner: each start bumps the generation, and a round of an older one ends;
 * the probe request in flight (a new round and an upload wait for it: they would share the
 * links, which the server gives one user at a time). */
let generation = 0;
let inflight = null;
/** When each vehicle was last checked and last heard (uav id → {key, at}: the link it was on). */
const lastChecked = new Map();
const lastHeard = new Map();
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
  if (accepted.risk) q.set('accept_risk', 'true');
  if (accepted.outdated) q.set('accept_outdated', 'true');
  return `/api/jobs/${state.planJobId}/mission?${q}`;
}

/** The latest probe of vehicle `v` as it is assigned now (null if none, or of an older link). */
export function probeOf(probes, v) {
  const p = probes.get(v.uav_id);
  return p && p.connection === v.connection && p.system_id === v.system_id ? p : null;
}

/** The vehicles assigned on screen now (those with a connection), for the Fly tab. */
export const assignedVehicles = () => current.filter((v) => v.connection).map((v) => ({ ...v }));

/** The UAVs without a vehicle (no connection given). */
export const unassigned = (list) => list.filter((v) => !v.connection).map((v) => v.uav_id);

/** The assigned vehicles that are not ready, each with its reasons (empty when all are). */
export function notReady(list, probes, problem = connectionProblem) {
  return list.flatMap((v) => {
    if (!v.connection) return [];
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

/** The outcome over every UAV of the plan: {complete, text}, e.g. "3 of 4 drones verified —
 * f3 not: the formation is incomplete — do not launch". */
export function summary(uavIds, outcomes) {
  const ok = uavIds.filter((u) => outcomes.get(u)?.status === 'verified');
  const not = uavIds.filter((u) => !ok.includes(u));
  if (!not.length) return { complete: true, text: `All ${uavIds.length} drones verified.` };
  return {
    complete: false,
    text: `${ok.length} of ${uavIds.length} drones verified — ${not.join(', ')} not: the formation is incomplete — do not launch.`,
  };
}

/** Why the upload button is off (empty: it is on), each reason in the operator's words. */
export function uploadBlockers(s) {
  return [
    s.outdated &&
      !s.acceptOutdated &&
      'the plan is out of date: replan, or tick the override above',
    s.unsafe && !s.acceptRisk && 'the plan is not certified field-safe (see the override above)',
    s.running && 'an upload is running',
    s.assigned === 0 && 'no UAV has a vehicle: give each a connection',
    ...s.badConnections.map((b) => `fix ${b}`),
    s.waiting && !s.acceptNotReady && 'not every vehicle is ready (see above)',
    s.armed.length && !s.acceptArmed && `${s.armed.join(', ')} armed (see above)`,
  ].filter(Boolean);
}

/** The reserve a mission leaves of what the battery has: 20 % (a common field rule). */
const RESERVE = 0.2;

/** Whether a mission of `flight_s` fits a vehicle of `endurance_min` minutes at
 * `battery_percent` (null: full) with the reserve: {fits, available_s}. */
export function endurance(flight_s, endurance_min, battery_percent) {
  const charge = battery_percent == null ? 1 : Math.max(0, battery_percent) / 100;
  const available_s = endurance_min * 60 * charge;
  return { fits: flight_s <= available_s * (1 - RESERVE), available_s };
}

/** How long the plan flies: the timetable's, or as flown (accelerations, turns) if longer. */
const flightSeconds = (plan) =>
  Math.max(
    plan.segment_times.reduce((a, b) => a + b, 0),
    plan.certificate?.flown?.duration_s ?? 0,
  );

/** Each UAV's endurance setting (minutes, kept in this browser; 20 by default). */
const ENDURANCE_KEY = 'gpso-endurance';
function endurances() {
  try {
    return JSON.parse(localStorage.getItem(ENDURANCE_KEY) ?? '{}');
  } catch {
    return {};
  }
}

/** The endurance cell of vehicle `v`: the mission's flight time against what the vehicle can
 * fly with the battery it reports, and a warning when the mission outlasts it. */
function enduranceCell(v, plan) {
  const minutes = Number(endurances()[v.uav_id] ?? 20);
  const battery = probeOf(probes, v)?.battery_percent ?? null;
  const flight = flightSeconds(plan);
  const e = endurance(flight, minutes, battery);
  const typed = (ev) => {
    const all = endurances();
    all[v.uav_id] = Number(ev.target.value);
    localStorage.setItem(ENDURANCE_KEY, JSON.stringify(all));
    draw();
  };
  const of = battery == null ? 'a full battery' : `${battery} % battery`;
  return html`<td class="endurance" data-uav=${v.uav_id}>flies ${duration(flight)} of
    <input type="number" min="1" max="600" step="1" .value=${String(minutes)} style="width:4.5em"
      aria-label=${`${v.uav_id} endurance (min)`} @input=${typed}> min${
        e.fits
          ? nothing
          : html`<p class="err" role="alert">The mission (${duration(flight)}) outlasts ${of} with a
            ${RESERVE * 100} % reserve (${duration(e.available_s * (1 - RESERVE))}).</p>`
      }</td>`;
}

/** "4 s ago" (seconds, then minutes). */
export function ago(at, now = Date.now()) {
  const s = Math.max(0, Math.round((now - at) / 1000));
  return s < 120 ? `${s} s ago` : `${Math.round(s / 60)} min ago`;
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

const linkKey = (v) => `${v.connection}#${v.system_id}`;

/** Probe rounds of generation `gen`, while it is the newest; one round at a time. */
async function probeLoop(gen) {
  while (gen === generation) {
    if (inflight) await inflight.catch(() => null); // an older round's request still listens
    if (gen !== generation) return;
    const list = current.filter((v) => v.connection && !connectionProblem(v.connection));
    if (list.length) {
      // With a terrain-frame mission the server serves each ArduPilot vehicle the plan's
      // terrain while it looks, and says how much of its waypoints' terrain it has.
      inflight = post('/api/vehicles/probe', {
        vehicles: list,
        listen_s: LISTEN_S,
        job_id: state.planJobId,
        altitude_frame: options.altitude_frame,
      });
      try {
        const states = await inflight;
        if (gen !== generation) return;
        probes = new Map(states.map((st) => [st.uav_id, st]));
        const at = Date.now();
        for (const st of states) {
          const key = linkKey(st);
          lastChecked.set(st.uav_id, { key, at });
          if (st.heartbeat) lastHeard.set(st.uav_id, { key, at });
        }
        probeError = '';
      } catch (e) {
        if (gen !== generation) return;
        probeError = `vehicle check refused: ${describe(e)}`;
      }
      draw();
    }
    await new Promise((r) => {
      setTimeout(r, PAUSE_MS);
    });
  }
}

/** The one start of the probe rounds (see the module's docstring): ends the older rounds and,
 * while the tab is open with a plan and no upload holds the links, starts new ones at once. */
function restartProbing() {
  generation += 1;
  if (fleetOpen && state.planJobId && !holdProbes) probeLoop(generation);
}

/** When vehicle `v` (on its link as assigned now) was last checked and last heard. */
function heardLine(v) {
  const key = linkKey(v);
  const checked = lastChecked.get(v.uav_id);
  const heard = lastHeard.get(v.uav_id);
  const now = Date.now();
  return [
    checked?.key === key ? `checked ${ago(checked.at, now)}` : 'not checked yet',
    heard?.key === key ? `heard ${ago(heard.at, now)}` : 'never heard on this link',
  ].join(' · ');
}

/** The readiness cell of one vehicle: what its link shows, or why it is not ready. */
function readyCell(v) {
  const p = probeOf(probes, v);
  if (!v.connection) {
    return html`<td class="ready" data-uav=${v.uav_id} data-ready="none"><span class="err">no vehicle</span></td>`;
  }
  if (connectionProblem(v.connection)) {
    return html`<td class="ready" data-uav=${v.uav_id} data-ready="no"><span class="hint">not checked: fix the connection</span></td>`;
  }
  if (!p) {
    return html`<td class="ready" data-uav=${v.uav_id} data-ready="checking"><span class="hint">checking…</span><p class="detail heard">${heardLine(v)}</p></td>`;
  }
  const facts = vehicleFacts(p);
  return html`<td class="ready" data-uav=${v.uav_id} data-ready=${p.ready ? 'yes' : 'no'}>
    <span class=${p.ready ? 'badge good' : 'badge bad'}>${p.ready ? 'ready' : 'not ready'}</span>${
      facts ? html`<p class="detail">${facts}</p>` : nothing
    }${p.problems.length ? html`<p class="err">${p.problems.join('; ')}</p>` : nothing}<p class="detail heard">${heardLine(v)}</p></td>`;
}

function droneCell(v) {
  const uavId = v.uav_id;
  const live = upload && !upload.done ? upload.drones.find((x) => x.uav_id === uavId) : null;
  const d = live ?? outcomes.get(uavId);
  const clear = v.connection
    ? html`<button type="button" class="small" data-clear=${uavId} ?disabled=${Boolean(live) || holdProbes}
        @click=${() => clearOne(v)}>Clear mission</button>`
    : nothing;
  if (!d) return html`<td data-uav=${uavId}>—${v.connection ? html` ${clear}` : nothing}</td>`;
  if (d.status === 'cleared' || d.status === 'not cleared') {
    const cls = d.status === 'cleared' ? 'hint' : 'err';
    return html`<td class=${`drone ${d.status.replace(' ', '-')}`} data-uav=${uavId} data-status=${d.status}>
      <p class=${cls}>${d.message}</p>${clear}</td>`;
  }
  const text =
    d.status === 'pending' ? 'waiting for heartbeat' : `${d.status}: ${d.sent} / ${d.total} items`;
  const detail =
    d.status === 'verified'
      ? `verified: all ${d.total} items read back and equal`
      : d.message
        ? `${d.status}: ${d.message}`
        : '';
  const failed = ['failed', 'unknown', 'interrupted'].includes(d.status);
  return html`<td class=${`drone ${d.status}`} data-uav=${uavId} data-status=${d.status}>${progressBar(
    d.total ? d.sent / d.total : 0,
    text,
    `upload of ${uavId}`,
  )}${detail ? html`<p class="detail">${detail}</p>` : nothing}${
    d.warnings?.length ? html`<p class="hint">${d.warnings.join('; ')}</p>` : nothing
  }${failed ? html`<p class="err" role="alert">${advice(d)}</p>` : nothing}${
    failed && !live
      ? html`<button type="button" class="small" data-retry=${uavId} ?disabled=${holdProbes}
          @click=${() => start([{ ...v }], true)}>Retry ${uavId}</button> `
      : nothing
  }${live ? nothing : clear}</td>`;
}

/** The connection field of vehicle `n`, checked as it is typed (its message under it); a
 * changed link is probed at once. */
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
    size="26" @input=${typed} @change=${restartProbing}><span class="err" id=${id} role="alert">${problem}</span></td>`;
}

function systemIdCell(n) {
  const v = current[n];
  const typed = (e) => {
    current[n].system_id = Number(e.target.value);
    remember();
    draw();
  };
  return html`<td><input type="number" .value=${String(v.system_id)} min="1" max="255" step="1"
    aria-label=${`${v.uav_id} system id`} style="width:5em" @input=${typed} @change=${restartProbing}></td>`;
}

function exportCell(uav, blocked) {
  if (blocked) return html`<span class="hint">blocked (see above)</span>`;
  return html`<a href=${missionUrl('plan', uav)} download=${`${uav}.plan`}>.plan</a> · <a
    href=${missionUrl('wpl', uav)} download=${`${uav}.waypoints`}>WPL</a>`;
}

function select(key, choices, label) {
  const choose = (e) => {
    options[key] = e.target.value;
    draw();
    if (key === 'altitude_frame') restartProbing(); // the terrain asked of the vehicles
  };
  return html`<label class="inline">${label} <select aria-label=${label} @change=${choose}>
    ${choices.map(([v, t]) => html`<option value=${v} .selected=${options[key] === v}>${t}</option>`)}
  </select></label>`;
}

/** The two overrides the Fleet tab offers, by the flag it sets in `accepted`: its ids, and
 * what it says blocked, overridden and accepted (`why`: the plan's reasons). */
const OVERRIDES = {
  risk: {
    id: 'fleet-blocked',
    box: 'accept-risk',
    blocked: 'Blocked: this plan is not certified field-safe, so nothing is exported or uploaded.',
    overridden: 'Override on: the missions go although the plan is not field-safe.',
    accepts: (why) => `I accept the risk of flying it: ${why}`,
  },
  outdated: {
    id: 'fleet-outdated',
    box: 'accept-outdated',
    blocked: 'Blocked: the plan is OUT OF DATE — replan. Nothing is exported or uploaded.',
    overridden: 'Override on: the missions of a plan for an earlier scenario go.',
    accepts: (why) => `Send it anyway, knowing that ${why}`,
  },
};

/** An override box (`kind` of OVERRIDES): what is blocked, or that the override is on, and the
 * tick box that names what the operator accepts. */
function overrideBox(kind, why) {
  const o = OVERRIDES[kind];
  const on = accepted[kind];
  const tick = (e) => {
    accepted[kind] = e.target.checked;
    draw();
  };
  return html`<div class="override">
    <p role="alert" class="err" id=${o.id}>${on ? o.overridden : o.blocked}</p>
    <label><input type="checkbox" id=${o.box} .checked=${on} @change=${tick}> ${o.accepts(why)}</label>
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

/** The UAVs without a vehicle, in red above the upload button. */
function incomplete(missing) {
  if (!missing.length) return nothing;
  if (missing.length === current.length)
    return html`<p class="hint" id="fleet-incomplete">No UAV has a vehicle yet: give each its vehicle's connection.</p>`;
  return html`<div role="alert"><ul class="err" id="fleet-incomplete">${missing.map(
    (u) => html`<li>${u} has no vehicle: the formation is incomplete — do not launch</li>`,
  )}</ul></div>`;
}

function outcomeLine(plan) {
  if (!outcomes.size) return nothing;
  const s = summary(
    plan.uavs.map((u) => u.id),
    outcomes,
  );
  return html`<p id="upload-result" class=${`outcome ${s.complete ? 'good' : 'err'}`}
    role=${s.complete ? 'status' : 'alert'}>${s.text}</p>`;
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
  const plan = state.plan;
  const safety = verdict(plan);
  const outdated = freshness(plan) !== 'current';
  const blocked = (!safety.safe && !accepted.risk) || (outdated && !accepted.outdated);
  const waiting = notReady(current, probes);
  const armed = armedOnes(current, probes);
  const missing = unassigned(current);
  const assigned = current.filter((v) => v.connection);
  const why = uploadBlockers({
    outdated,
    acceptOutdated: accepted.outdated,
    unsafe: !safety.safe,
    acceptRisk: accepted.risk,
    running: Boolean(upload && !upload.done),
    assigned: assigned.length,
    badConnections: assigned
      .filter((v) => connectionProblem(v.connection))
      .map((v) => `${v.uav_id}'s connection`),
    waiting: waiting.length > 0,
    acceptNotReady,
    armed,
    acceptArmed,
  });
  const rows = current.map(
    (v, n) =>
      html`<tr data-uav=${v.uav_id}><th scope="row">${v.uav_id}</th>${connectionCell(n)}${systemIdCell(n)}${readyCell(v)}${enduranceCell(
        v,
        plan,
      )}<td>${exportCell(v.uav_id, blocked)}</td>${droneCell(v)}</tr>`,
  );
  render(
    html`<h2>Missions of plan ${state.planJobId.slice(0, 8)} (${plan.algorithm}, ${plan.scenario.name})</h2>
      ${outcomeLine(plan)}${banner(plan, 'fleet-verdict')}${outdated ? overrideBox('outdated', outdatedText()) : nothing}${
        safety.safe ? nothing : overrideBox('risk', safety.reasons.join('; '))
      }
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
        <th>Vehicle state</th><th>Flight time</th><th>Export</th><th>Upload</th></tr></thead><tbody>${rows}</tbody></table>
      <div id="fleet-live">${
        probeError ? html`<p role="alert" class="err" id="probe-error">${probeError}</p>` : nothing
      }${unready(waiting, armed)}${incomplete(missing)}<div class="row actions"><button class="primary" type="button" id="upload-fleet"
        aria-describedby="upload-why" ?disabled=${why.length > 0} @click=${confirmUpload}>${
          missing.length ? 'Upload to the assigned vehicles only…' : 'Upload to fleet'
        }</button><span class="hint" id="upload-why">${
          why.length ? `Upload is off: ${why.join('; ')}.` : ''
        }</span></div>${
          upload?.warnings?.length
            ? html`<p class="warn" id="upload-warnings">${upload.warnings.join('; ')}</p>`
            : nothing
        }${message ? html`<p role="alert" class="err">${message}</p>` : nothing}</div>`,
    root,
  );
}

function confirmUpload() {
  const list = current.filter((v) => v.connection).map((v) => ({ ...v }));
  const missing = unassigned(current);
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
      missing.length
        ? html`<p class="err" id="upload-incomplete">Only the assigned vehicles get a mission: ${missing.join(
            ', ',
          )} ${missing.length > 1 ? 'get' : 'gets'} none — the formation is incomplete: do not launch it as planned.</p>`
        : nothing
    }${
      freshness(plan) !== 'current'
        ? html`<p class="err" id="upload-outdated">OUT OF DATE: ${outdatedText()}.</p>`
        : nothing
    }${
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
      if (dialog.returnValue === 'ok') start(list, missing.length > 0);
    },
    { once: true },
  );
}

/** Hold the probe rounds and wait for the one in flight: an upload, a clear, a flight's
 * preflight or the flight itself (the Fly tab) owns the links. */
export async function holdLinks() {
  holdProbes = true;
  generation += 1;
  if (inflight) await inflight.catch(() => null);
}

export function releaseLinks() {
  holdProbes = false;
  restartProbing();
}

/** Upload the missions of `list`'s vehicles (`partial`: not every UAV of the plan, as the
 * operator confirmed, or one drone retried); each drone's outcome kept over the uploads. */
async function start(list, partial) {
  message = '';
  await holdLinks();
  draw();
  try {
    upload = await post(`/api/jobs/${state.planJobId}/fleet-upload`, {
      vehicles: list,
      altitude_frame: options.altitude_frame,
      accept_risk: accepted.risk,
      // the two overrides the operator ticked for armed vehicles (not ready, and armed)
      armed_override: acceptArmed && acceptNotReady ? 2 : 0,
      incomplete_ok: partial,
      scenario: state.scenario,
      accept_outdated: accepted.outdated,
    });
  } catch (e) {
    message = `upload refused: ${describe(e)}`;
    upload = null;
    releaseLinks();
    draw();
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
  if (upload?.id === id && upload.done) {
    for (const d of upload.drones) outcomes.set(d.uav_id, d);
  }
  releaseLinks();
  draw();
}

/** Clear one drone's mission (a drone that failed, or is not wanted in this flight). */
async function clearOne(v) {
  if (!window.confirm(`Clear the mission on ${v.uav_id} (${v.connection}, system ${v.system_id})?`))
    return;
  await holdLinks();
  draw();
  try {
    const r = await post('/api/vehicles/clear-mission', { vehicle: { ...v } });
    outcomes.set(v.uav_id, {
      uav_id: v.uav_id,
      status: r.cleared ? 'cleared' : 'not cleared',
      message: r.cleared ? 'mission cleared: it holds none' : `not cleared: ${r.message}`,
    });
  } catch (e) {
    outcomes.set(v.uav_id, {
      uav_id: v.uav_id,
      status: 'not cleared',
      message: `not cleared: ${describe(e)}`,
    });
  }
  releaseLinks();
  draw();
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
      outcomes = new Map();
      message = '';
      accepted.risk = false;
      accepted.outdated = false;
      acceptNotReady = false;
      acceptArmed = false;
      current = state.plan ? assignments(state.plan.uavs, savedAssignments()) : [];
      restartProbing();
    }
    draw();
  });
  on('freshness', draw);
  on('tab', async ({ tab }) => {
    fleetOpen = tab === 'fleet';
    if (!fleetOpen) {
      generation += 1; // the rounds end with the tab
      return;
    }
    await loadConnectionRule();
    draw();
    restartProbing();
  });
  draw();
}
