/**
 * Fly: the formation of the plan on show, flown from here with the vehicles assigned in the
 * Fleet tab.
 *
 * 1. Preflight (POST /api/flights/preflight): per vehicle its heartbeat, autopilot, GPS, pre-arm,
 *    battery, disarmed and its place against its planned start; beside it what the plan
 *    tolerates (the certificate's start skew, along- and across-track errors).
 * 2. Start formation (after a confirmation; only for a plan certified field-safe and current,
 *    every vehicle ready): POST /api/flights. The server arms every vehicle, each takes off onto
 *    its start and waits, and all leave at one UTC second (a timed wait in each mission); a
 *    refusal names each vehicle and nothing is armed.
 * 3. Live (GET /api/flights/{id}/stream, twice a second): each UAV's mode, GPS, battery, how far
 *    it is off its track and ahead of or behind the timetable, on a picture of the plan with its
 *    trail and where the timetable wants it; alarms (a lost vehicle, a pair too close) in red
 *    with a sound. Hold, RTL and Land for all or one, each confirmed, every vehicle's answer
 *    shown. The control key stays in this browser tab: another one watches (and may take control
 *    after a confirmation); a reload reconnects to the flight.
 * 4. The report once it is over (GET /api/flights/{id}/report and its picture).
 */
import { describe, get, post, request } from './api.js';
import { html, nothing, render, svg } from './dom.js';
import { assignedVehicles, holdLinks, releaseLinks } from './fleet.js';
import { fmt } from './format.js';
import { freshness } from './freshness.js';
import { colorOf } from './palette.js';
import { banner, verdict } from './safety.js';
import { replan } from './runs.js';
import { editScenario, emit, on, state } from './state.js';

let root = null;
let checks = null;
let checking = false;
let flight = null;
let live = null;
let source = null;
let report = null;
let answers = null;
let message = '';
let heardAlarms = 0;
const settings = { lead_s: 20, lost_policy: 'hold', auto_hold: false };
/** The flight followed in this browser (a reload reconnects to it) and its control key (this
 * tab only: another tab watches). */
const FLIGHT_KEY = 'gpso-flight';
const keyOf = (id) => sessionStorage.getItem(`gpso-flight-key:${id}`);
const inProgress = (s) => s === 'starting' || s === 'flying';

async function preflight() {
  checking = true;
  message = '';
  draw();
  await holdLinks(); // the Fleet tab's vehicle checks would share the links
  try {
    checks = await post('/api/flights/preflight', {
      job_id: state.planJobId,
      vehicles: assignedVehicles(),
    });
  } catch (e) {
    message = `preflight: ${describe(e)}`;
    checks = null;
  }
  if (!flight || !inProgress(flight.status)) releaseLinks();
  checking = false;
  draw();
}

async function startFormation() {
  const vehicles = assignedVehicles();
  const words = vehicles.map((v) => v.uav_id).join(', ');
  if (
    !window.confirm(
      `Arm ${vehicles.length} vehicles (${words}) and start the formation?\n\nEach takes off onto its start and waits there; all leave together at one UTC second, about ${settings.lead_s} s after the take-offs begin.`,
    )
  )
    return;
  message = '';
  await holdLinks(); // the vehicles' links are the flight's until it is over
  try {
    const r = await post('/api/flights', {
      job_id: state.planJobId,
      vehicles,
      settings,
      scenario: state.scenario,
    });
    sessionStorage.setItem(`gpso-flight-key:${r.flight.id}`, r.control_key);
    follow(r.flight);
  } catch (e) {
    message = `start refused: ${describe(e)}`;
    releaseLinks();
    draw();
  }
}

/** Follow `f` (a FlightState) live until it is over, then fetch its report; the Fleet tab's
 * checks stay off the links meanwhile. */
function follow(f) {
  holdLinks();
  flight = f;
  report = null;
  answers = null;
  localStorage.setItem(FLIGHT_KEY, f.id);
  source?.close();
  source = new EventSource(`/api/flights/${f.id}/stream`);
  source.addEventListener('live', (e) => {
    live = JSON.parse(e.data);
    state.flight = live; // the map draws the vehicles too
    emit('flight');
    alarmSound(live.alarms.length);
    draw();
  });
  source.addEventListener('ended', async (e) => {
    flight = JSON.parse(e.data);
    source.close();
    source = null;
    releaseLinks();
    await loadReport();
    draw();
  });
  source.onerror = () => {
    // the server restarted or the stream ended: EventSource retries by itself
  };
  draw();
}

async function loadReport() {
  if (!flight?.start_at_utc_s) return;
  try {
    report = await get(`/api/flights/${flight.id}/report`);
  } catch (e) {
    message = `report: ${describe(e)}`;
  }
}

async function command(action, uavs = null) {
  const who = uavs ? uavs.join(', ') : 'every vehicle';
  const what = { hold: 'Hold (stop where it is)', rtl: 'Return to launch', land: 'Land now' }[
    action
  ];
  if (!window.confirm(`${what}: ${who}?`)) return;
  try {
    answers = {
      action,
      results: await request('POST', `/api/flights/${flight.id}/command`, {
        body: { action, uavs },
        headers: { 'X-Flight-Key': keyOf(flight.id) ?? '' },
      }),
    };
    message = '';
  } catch (e) {
    message = `${action}: ${describe(e)}`;
  }
  draw();
}

async function takeControl() {
  if (!window.confirm('Take control of this flight from the operator who has it?')) return;
  try {
    const r = await post(`/api/flights/${flight.id}/control`, { confirm: true });
    sessionStorage.setItem(`gpso-flight-key:${flight.id}`, r.control_key);
    message = 'you control this flight now';
  } catch (e) {
    message = describe(e);
  }
  draw();
}

/** A short tone for each new alarm (the operator may be looking at the sky). */
function alarmSound(count) {
  if (count <= heardAlarms) return;
  heardAlarms = count;
  try {
    const audio = new AudioContext();
    const tone = audio.createOscillator();
    tone.frequency.value = 880;
    tone.connect(audio.destination);
    tone.start();
    tone.stop(audio.currentTime + 0.4);
  } catch {
    /* no audio here: the red line says it */
  }
}

/**
 * The scenario with each UAV's start moved to where its vehicle is (the preflight's position
 * items; the start's height kept): what a replan from the vehicles plans for. Null when a
 * position is missing.
 */
export function startsFromVehicles(scenario, checks) {
  const where = new Map(
    checks.filter((c) => c.item === 'position' && c.x_m != null).map((c) => [c.uav, c]),
  );
  if (scenario.uavs.some((u) => !where.has(u.id))) return null;
  const copy = structuredClone(scenario);
  for (const u of copy.uavs) {
    const c = where.get(u.id);
    u.start = [Number(c.x_m.toFixed(2)), Number(c.y_m.toFixed(2)), u.start[2]];
  }
  return copy;
}

async function replanFromVehicles() {
  if (state.viewing) {
    message = 'viewing a job read-only: “Edit a copy” first, then replan from the vehicles';
    draw();
    return;
  }
  const moved = startsFromVehicles(state.scenario, checks.checks);
  if (!moved) return;
  editScenario((s) => {
    for (const [n, u] of moved.uavs.entries()) s.uavs[n].start = u.start;
  });
  checks = null;
  message = 'replanning from where the vehicles are (warm-started from the plan on show)';
  draw();
  await replan();
}

// ----------------------------------------------------------------- views
function tolerances(plan) {
  const r = plan.certificate?.robustness;
  if (!r)
    return html`<p class="err" id="fly-tolerances">This plan carries no start-skew tolerance: plan it again before flying it.</p>`;
  return html`<p id="fly-tolerances">The plan tolerates a start skew of <strong>${r.start_skew_capped ? 'at least ' : ''}${fmt(
    r.start_skew_s,
    's',
    2,
  )}</strong> (the synchronized start achieves 0.10 s), <strong>${fmt(r.along_track_m, 'm', 1)}</strong> along the track and <strong>${fmt(
    r.across_track_m,
    'm',
    1,
  )}</strong> across it.</p>`;
}

function checksTable() {
  if (!checks) return nothing;
  const items = [...new Set(checks.checks.map((c) => c.item))];
  const uavs = [...new Set(checks.checks.map((c) => c.uav))];
  return html`<table class="grid" id="preflight-table"><thead><tr><th>UAV</th>${items.map(
    (i) => html`<th scope="col">${i}</th>`,
  )}</tr></thead><tbody>${uavs.map(
    (u) =>
      html`<tr data-uav=${u}><th scope="row">${u}</th>${items.map((i) => {
        const c = checks.checks.find((x) => x.uav === u && x.item === i);
        return c
          ? html`<td class=${c.ok ? 'good' : 'bad'} title=${c.detail}>${c.ok ? '✓' : '✗'} ${c.detail}</td>`
          : html`<td>—</td>`;
      })}</tr>`,
  )}</tbody></table><p id="preflight-verdict" class=${checks.ready ? 'good' : 'err'}>${
    checks.ready ? 'Every vehicle is ready.' : 'Not ready: fix what is marked ✗, then check again.'
  }</p>${
    checks.checks.some((c) => c.item === 'position' && !c.ok) &&
    startsFromVehicles(state.scenario, checks.checks)
      ? html`<p><button type="button" id="replan-from-vehicles" @click=${replanFromVehicles}>Replan from where the vehicles are</button>
          <span class="hint">moves each UAV's start to its vehicle and plans again, warm-started from this plan</span></p>`
      : nothing
  }`;
}

function startSection(plan) {
  const safe = verdict(plan).safe && freshness(plan) === 'current';
  const why = [];
  if (!safe) why.push('the plan is not certified field-safe for the working scenario');
  if (!checks?.ready) why.push('run the preflight until every vehicle is ready');
  if (!plan.certificate?.robustness) why.push('the plan has no start-skew tolerance');
  return html`<div class="row">
      <label>Take-off lead <input type="number" min="2" max="600" step="1" .value=${String(settings.lead_s)}
        @change=${(e) => {
          settings.lead_s = Number(e.target.value);
        }} aria-label="take-off lead (s)"> s</label>
      <label>If a vehicle is lost <select aria-label="if a vehicle is lost" @change=${(e) => {
        settings.lost_policy = e.target.value;
      }}><option value="hold" ?selected=${settings.lost_policy === 'hold'}>the others hold</option>
        <option value="continue" ?selected=${settings.lost_policy === 'continue'}>the others go on</option></select></label>
      <label><input type="checkbox" .checked=${settings.auto_hold} @change=${(e) => {
        settings.auto_hold = e.target.checked;
      }}> hold everyone when a pair gets too close</label>
    </div>
    <div class="row actions"><button type="button" id="run-preflight" ?disabled=${checking} @click=${preflight}>${
      checking ? 'Checking…' : 'Run preflight'
    }</button><button type="button" class="primary" id="start-formation" ?disabled=${why.length > 0} @click=${startFormation}>Start formation</button>
    <span class="hint" id="start-why">${why.length ? `Start is off: ${why.join('; ')}.` : ''}</span></div>`;
}

/** The plan's paths (dashed), each vehicle's trail, where it is (dot) and where the
 * timetable wants it (ring), over the map window. */
function picture(plan) {
  const w = plan.scenario.window;
  const width = w.x_max_m - w.x_min_m;
  const height = w.y_max_m - w.y_min_m;
  const y = (v) => w.y_max_m - v;
  const sx = (v) => v - w.x_min_m;
  const r = Math.max(width, height) / 120;
  const paths = plan.uavs.map(
    (u, n) =>
      svg`<polyline class="planned" points=${u.waypoints.map((p) => `${sx(p[0])},${y(p[1])}`).join(' ')}
        stroke=${colorOf(n)} fill="none" stroke-dasharray=${`${r * 2} ${r}`} stroke-width=${r / 2}></polyline>`,
  );
  const obstacles = plan.scenario.obstacles.map(
    (o) => svg`<circle cx=${sx(o.x)} cy=${y(o.y)} r=${o.radius_m} class="obstacle"></circle>`,
  );
  const flown = (live?.uavs ?? []).map((u) => {
    const n = plan.uavs.findIndex((p) => p.id === u.uav);
    const c = colorOf(Math.max(n, 0));
    return svg`<g data-uav=${u.uav}>${
      u.trail.length
        ? svg`<polyline points=${u.trail.map(([a, b]) => `${sx(a)},${y(b)}`).join(' ')} stroke=${c}
            fill="none" stroke-width=${r}></polyline>`
        : nothing
    }${
      u.planned_x_m == null
        ? nothing
        : svg`<circle class="timed" cx=${sx(u.planned_x_m)} cy=${y(u.planned_y_m)} r=${r * 1.6} stroke=${c} fill="none" stroke-width=${r / 3}></circle>`
    }${
      u.x_m == null
        ? nothing
        : svg`<circle class="vehicle" cx=${sx(u.x_m)} cy=${y(u.y_m)} r=${r * 1.2} fill=${u.lost ? '#888' : c}></circle>`
    }</g>`;
  });
  return html`<svg id="fly-picture" class="fly-picture" viewBox=${`0 0 ${width} ${height}`} role="img"
    aria-label="The formation now: planned paths dashed, trails solid, rings where the timetable wants each UAV">${obstacles}${paths}${flown}</svg>`;
}

function liveTable() {
  const controlled = Boolean(keyOf(flight.id));
  const rows = (live?.uavs ?? []).map(
    (u) => html`<tr data-uav=${u.uav} class=${u.lost ? 'lost' : u.margins.length ? 'eating' : ''}
      title=${u.margins.join('; ')}><th scope="row">${u.uav}</th>
      <td>${u.lost ? html`<span class="bad">LOST</span>` : (u.mode ?? '—')}</td><td>${u.armed ? 'armed' : 'disarmed'}</td>
      <td>${u.satellites}</td><td>${u.battery_pct == null ? '—' : `${u.battery_pct} %`}</td>
      <td>${fmt(u.cross_m, 'm', 2)}</td><td>${u.ahead_s == null ? '—' : `${u.ahead_s >= 0 ? '+' : ''}${u.ahead_s.toFixed(2)} s`}</td>
      <td class="texts" title=${u.texts.join('\n')}>${u.texts.at(-1) ?? ''}</td>
      <td>${
        controlled && inProgress(live?.status)
          ? html`<button type="button" @click=${() => command('hold', [u.uav])}>Hold</button><button type="button" @click=${() =>
              command('rtl', [
                u.uav,
              ])}>RTL</button><button type="button" @click=${() => command('land', [u.uav])}>Land</button>`
          : nothing
      }</td></tr>`,
  );
  return html`<table class="grid" id="live-table"><thead><tr><th>UAV</th><th>Mode</th><th>Armed</th><th>Sats</th>
    <th>Battery</th><th>Off track</th><th>Ahead</th><th>Said</th><th></th></tr></thead><tbody>${rows}</tbody></table>`;
}

function liveSection(plan) {
  const t = live?.mission_time_s;
  const status = live?.status ?? flight.status;
  const when =
    t == null
      ? ''
      : t < 0
        ? `leaves its starts in ${Math.ceil(-t)} s`
        : `mission time ${t.toFixed(1)} s of ${plan.segment_times.reduce((a, b) => a + b, 0).toFixed(0)} s`;
  const controlled = Boolean(keyOf(flight.id));
  const alarms = live?.alarms ?? flight.events.filter((e) => e.kind === 'alarm');
  return html`<h3>Flight ${flight.id.slice(0, 8)}: <span id="flight-status">${status}</span> <span class="hint">${when}</span></h3>
    ${
      flight.problems?.length
        ? html`<ul class="err" id="flight-problems">${flight.problems.map((p) => html`<li>${p}</li>`)}</ul>`
        : nothing
    }${
      alarms.length
        ? html`<ul class="alarms" id="flight-alarms" role="alert">${alarms.map((a) => html`<li>${a.text}</li>`)}</ul>`
        : nothing
    }
    <div class="fly-live">${picture(plan)}<div>${liveTable()}${
      inProgress(status)
        ? controlled
          ? html`<div class="row actions"><button type="button" class="danger" id="hold-all" @click=${() => command('hold')}>Hold all</button>
              <button type="button" id="rtl-all" @click=${() => command('rtl')}>RTL all</button>
              <button type="button" id="land-all" @click=${() => command('land')}>Land all</button></div>`
          : html`<p class="hint">Another operator controls this flight; you watch it. <button type="button" @click=${takeControl}>Take control…</button></p>`
        : nothing
    }${
      answers
        ? html`<p id="command-answers">${answers.action}: ${Object.entries(answers.results).map(
            ([u, r]) => html`<span class=${r === 'ACCEPTED' ? 'good' : 'bad'}>${u} ${r}</span> `,
          )}</p>`
        : nothing
    }</div></div>`;
}

function reportSection() {
  if (!report) return nothing;
  const rows = report.uavs.map(
    (
      u,
    ) => html`<tr data-uav=${u.uav}><th scope="row">${u.uav}</th><td>${fmt(u.rms_error_m, 'm', 2)}</td>
      <td>${fmt(u.max_error_m, 'm', 2)}</td><td>${fmt(u.max_cross_m, 'm', 2)}</td><td>${fmt(u.departure_s, 's', 2)}</td>
      <td>${fmt(u.min_obstacle_clearance_m, 'm', 2)}</td><td>${fmt(u.min_agl_m, 'm', 1)}</td></tr>`,
  );
  return html`<h3>Flight report</h3>
    <p id="report-summary">Start skew <strong>${fmt(report.start_skew_s, 's', 3)}</strong> · smallest separation ${fmt(
      report.min_separation_m,
      'm',
      2,
    )} (margin ${fmt(report.min_separation_margin_m, 'm', 2)}${
      report.min_separation_pair ? `, ${report.min_separation_pair.join(' & ')}` : ''
    })</p>
    <table class="grid" id="report-table"><thead><tr><th>UAV</th><th>RMS error</th><th>Max error</th><th>Off track</th>
      <th>Left start</th><th>Obstacle clearance</th><th>Lowest AGL</th></tr></thead><tbody>${rows}</tbody></table>
    <img id="report-picture" class="report-picture" alt="Flown tracks, tracking error, speeds and arrival spread"
      src=${`/api/flights/${flight.id}/report.png`}>`;
}

function draw() {
  if (!root) return;
  const plan = state.plan;
  if (!plan || !state.planJobId) {
    render(
      html`<p class="hint">Show a finished plan and assign its vehicles in the Fleet tab: the formation is flown from here.</p>`,
      root,
    );
    return;
  }
  const vehicles = assignedVehicles();
  render(
    html`<h2>Fly plan ${state.planJobId.slice(0, 8)} (${plan.algorithm}, ${plan.scenario.name})</h2>
      ${banner(plan, 'fly-verdict')}${tolerances(plan)}
      ${
        vehicles.length
          ? html`<p class="hint">Vehicles (Fleet tab): ${vehicles.map((v) => `${v.uav_id} → ${v.connection}`).join(', ')}</p>`
          : html`<p class="err">No vehicle is assigned: assign them in the Fleet tab.</p>`
      }
      ${message ? html`<p role="alert" class="err" id="fly-message">${message}</p>` : nothing}
      ${flight ? liveSection(plan) : nothing}${reportSection()}
      ${
        flight && inProgress(flight.status)
          ? nothing
          : html`${flight ? html`<h3>Another flight</h3>` : nothing}${startSection(plan)}${checksTable()}`
      }`,
    root,
  );
}

/** The Fly tab in `el`; a flight this browser followed is followed again after a reload. */
export function mount(el) {
  root = el;
  on('plan', () => {
    checks = null;
    draw();
  });
  on('freshness', draw);
  on('tab', ({ tab }) => {
    if (tab === 'fly') draw();
  });
  const kept = localStorage.getItem(FLIGHT_KEY);
  if (kept) {
    get(`/api/flights/${kept}`)
      .then(async (f) => {
        if (inProgress(f.status)) follow(f);
        else {
          flight = f;
          await loadReport();
          draw();
        }
      })
      .catch(() => localStorage.removeItem(FLIGHT_KEY));
  }
  draw();
}
