/**
 * Field safety of the plan on show: its verdict ("field-safe", or which constraint fails, where
 * and when), the certificate's checks, and the altitude profile of each UAV under the map
 * (terrain, path and altitude band along the path, as Mission Planner's elevation graph).
 * The other views use `verdict` and `failures` to say the same thing everywhere.
 */
import { describe, get } from './api.js';
import { html, nothing, render } from './dom.js';
import { fmt } from './format.js';
import { colorOf } from './palette.js';
import { chart } from './plots.js';
import { freshness, outdatedText } from './freshness.js';
import { on, state } from './state.js';

/** The certificate's checks that fail ([] when field-safe or when there is no certificate). */
export function failures(plan) {
  return plan?.certificate?.checks.filter((c) => !c.passed) ?? [];
}

/**
 * What the plan is safe for: {safe, text, reasons}. `safe` only for a plan certified field-safe
 * in field mode; paper-mode and uncertified plans never are (the server refuses their missions
 * without an explicit override).
 */
export function verdict(plan) {
  const cert = plan?.certificate;
  if (!cert)
    return {
      safe: false,
      text: 'Not certified (planned before safety certificates): plan it again',
      reasons: ['no safety certificate'],
    };
  const reasons = failures(plan).map((c) => c.message);
  if (cert.mode !== 'field')
    reasons.unshift(
      'planned in paper mode (waypoint-only checks, soft dₛ): for reproduction, not for flight',
    );
  if (cert.field_safe && cert.mode === 'field')
    return {
      safe: true,
      text: 'Field-safe: every margin holds along the whole planned and flown trajectories',
      reasons,
    };
  return { safe: false, text: `NOT field-safe — ${reasons.join('; ')}`, reasons };
}

const NAMES = {
  obstacle_clearance: 'Obstacle clearance (body to cylinder)',
  separation: 'Separation (centres, timed motion)',
  terrain_clearance: 'Height above terrain',
  altitude_band: 'Ceiling: height above terrain, whole flight',
  flown_separation: 'Separation as flown',
  flown_obstacle_clearance: 'Obstacle contact as flown',
  flown_terrain_clearance: 'Terrain contact as flown',
};

/** The certificate as a table: value, limit, margin, where and when, pass or fail. */
export function checksTable(plan) {
  const cert = plan?.certificate;
  if (!cert) return html`<p class="hint">This plan carries no safety certificate.</p>`;
  const where = (w) =>
    w
      ? `${w.uavs.join(' & ')}${w.obstacle ? ` at ${w.obstacle}` : ''}, leg ${w.segment}, t = ${fmt(w.time_s, 's', 1)}`
      : '—';
  const head = ['Constraint', 'Smallest', 'Limit', 'Margin', 'Where', ''];
  return html`<table class="grid checks" id="safety-checks">
    <thead><tr>${head.map((t) => html`<th scope="col">${t}</th>`)}</tr></thead>
    <tbody>${cert.checks.map(
      (c) => html`<tr class=${c.passed ? 'pass' : 'fail'} data-constraint=${c.constraint}>
        <th scope="row">${NAMES[c.constraint] ?? c.constraint}</th>
        <td>${fmt(c.value_m, 'm', 2)}</td><td>${fmt(c.limit_m, 'm', 2)}</td>
        <td>${fmt(c.margin_m, 'm', 2)}</td><td>${where(c.where)}</td>
        <td class=${c.passed ? 'good' : 'bad'}>${c.passed ? 'holds' : 'FAILS'}</td>
      </tr>`,
    )}</tbody>
  </table>${tolerances(cert)}${highestTable(cert, where)}`;
}

const CONSTRAINT_WORDS = {
  obstacle_clearance: 'an obstacle',
  separation: 'another UAV',
  terrain_clearance: 'the ground',
  altitude_band: 'the ceiling',
};

/** How far the flight may stray from the timed plan (the certificate's robustness). */
function tolerances(cert) {
  const r = cert.robustness;
  if (!r) return nothing;
  const pair = r.start_skew_pair ? ` (${r.start_skew_pair.join(' & ')})` : '';
  const across =
    r.across_track_m === null
      ? nothing
      : html`<li>off the track by up to <strong>${fmt(r.across_track_m, 'm', 1)}</strong> before touching ${
          CONSTRAINT_WORDS[r.across_track_limited_by] ?? r.across_track_limited_by
        }</li>`;
  return html`<div id="tolerances" class="tolerances">
    <p>The timed plan tolerates, each on its own:</p>
    <ul>
      <li>a start skew of <strong>${r.start_skew_capped ? 'at least ' : ''}${fmt(r.start_skew_s, 's', 2)}</strong>${pair}
        — the UAVs must leave their starts within it</li>
      <li>ahead of or behind the timetable by up to <strong>${fmt(r.along_track_m, 'm', 1)}</strong> along the track</li>
      ${across}
    </ul>
  </div>`;
}

/** Each path's highest point above the terrain (the ceiling, along the whole flight). */
function highestTable(cert, where) {
  const rows = cert.highest_agl ?? [];
  if (!rows.length) return nothing;
  const ceiling = cert.checks.find((c) => c.constraint === 'altitude_band')?.limit_m;
  return html`<table class="grid checks" id="highest-agl">
    <caption>Highest above the terrain, per UAV (ceiling ${fmt(ceiling, 'm', 0)})</caption>
    <thead><tr><th scope="col">UAV</th><th scope="col">Highest</th><th scope="col">Where</th></tr></thead>
    <tbody>${rows.map(
      (h) => html`<tr data-uav=${h.uav}><th scope="row">${h.uav}</th>
        <td>${fmt(h.agl_m, 'm', 2)}</td><td>${where(h.where)}</td></tr>`,
    )}</tbody>
  </table>`;
}

/** The verdict as a banner: green when field-safe, red with the reasons otherwise; for the plan
 * on show once the scenario has changed since it was planned, "OUT OF DATE — replan" (never
 * green), and while an edit is being checked, neither. */
export function banner(plan, id) {
  const v = verdict(plan);
  const fresh = plan === state.plan ? freshness(plan) : 'current';
  if (fresh === 'checking')
    return html`<div id=${id} class="safety checking" role="status"><strong>Checking</strong> the plan against the edited scenario…</div>`;
  if (fresh === 'outdated') {
    const was = v.safe
      ? 'it was field-safe for that one; nothing is checked for this one'
      : v.reasons.join('; ');
    return html`<div id=${id} class="safety outdated" role="alert"><strong>OUT OF DATE — replan</strong> — ${outdatedText()} (${was})</div>`;
  }
  const about = v.safe
    ? `— ${plan.algorithm}, ${plan.scenario.name}: every margin holds along the whole flight`
    : `— ${plan.algorithm}, ${plan.scenario.name}: ${v.reasons.join('; ')}`;
  return html`<div id=${id} class=${`safety ${v.safe ? 'safe' : 'unsafe'}`} role=${v.safe ? 'status' : 'alert'}><strong>${
    v.safe ? 'Field-safe' : 'NOT field-safe'
  }</strong> ${about}${stoppedEarly(plan)}</div>`;
}

/** Said of a plan kept by "Finish now": how far it got (its equilibrium is not measured). */
const stoppedEarly = (plan) => {
  const at = plan.metrics.stopped_early_at;
  if (at === null || at === undefined) return nothing;
  return html`<span class="hint stopped-early"> · finished early after ${at} of ${plan.scenario.pso.outer.iterations} outer iterations (best so far kept; equilibrium not measured)</span>`;
};

// ----------------------------------------------------------------- under the map
let strip = null;
let profiles = null;
let profileJob = null;
let shownUav = null;

async function loadProfiles() {
  if (state.planJobId === profileJob) return;
  profileJob = state.planJobId;
  profiles = null;
  if (!state.planJobId) return;
  const job = state.planJobId;
  try {
    const got = await get(`/api/jobs/${job}/profile`);
    if (job === state.planJobId) profiles = got;
  } catch (e) {
    profiles = { error: describe(e) };
  }
  draw();
}

function profileView(plan) {
  if (!profiles) return html`<p class="hint">Loading the altitude profiles…</p>`;
  if (profiles.error) return html`<p class="err">no altitude profile: ${profiles.error}</p>`;
  const ids = profiles.map((p) => p.uav_id);
  if (!ids.includes(shownUav)) shownUav = ids[0];
  const p = profiles.find((x) => x.uav_id === shownUav);
  const lowest = Math.min(...p.altitude_m.map((a, i) => a - p.ground_m[i]));
  const band = plan.scenario.altitude;
  const choose = (e) => {
    shownUav = e.target.value;
    draw();
  };
  return html`<div class="row"><label class="inline">Altitude profile of <select aria-label="Altitude profile of" @change=${choose}>
      ${ids.map((id) => html`<option value=${id} .selected=${id === shownUav}>${id}</option>`)}
    </select></label><span class="hint">terrain, path and band [${band.h_min_m}, ${band.h_max_m}] m
      above it, m AMSL; lowest clearance ${fmt(lowest, 'm', 2)}</span></div>
    <div class="plot" id="profile-plot"></div>`;
}

/** Whether the altitude profile under the map is open (kept in this browser; closed at first on
 * a short screen, where the map needs the height). */
const OPEN_KEY = 'gpso-profile-open';
const profileOpen = () =>
  (localStorage.getItem(OPEN_KEY) ?? (window.innerHeight >= 900 ? '1' : '0')) === '1';

function toggled(e) {
  const open = e.target.open;
  if (open === profileOpen()) return;
  localStorage.setItem(OPEN_KEY, open ? '1' : '0');
  draw();
  window.dispatchEvent(new Event('resize')); // the map gets or gives back the height
}

/** Whether the verdict under the map shows its whole text (kept in this browser; one line at
 * first on a short screen: its headline stays, the reasons are a click away). */
const VERDICT_KEY = 'gpso-verdict-open';
const verdictOpen = () =>
  (localStorage.getItem(VERDICT_KEY) ?? (window.innerHeight >= 900 ? '1' : '0')) === '1';

function toggleVerdict() {
  localStorage.setItem(VERDICT_KEY, verdictOpen() ? '0' : '1');
  draw();
  window.dispatchEvent(new Event('resize'));
}

function draw() {
  const plan = state.plan;
  strip.hidden = !plan;
  const open = profileOpen();
  const whole = verdictOpen();
  render(
    plan
      ? html`<div class=${`verdict-fold ${whole ? 'open' : 'folded'}`} id="verdict-fold">${banner(plan, 'map-verdict')}<button
          type="button" class="fold" id="verdict-toggle" aria-controls="map-verdict" aria-expanded=${String(whole)}
          title=${whole ? 'Show the verdict on one line' : 'Show the whole verdict'} @click=${toggleVerdict}>${
            whole ? 'less' : 'more'
          }</button></div><details id="profile-details" ?open=${open} @toggle=${toggled}>
          <summary>Altitude profile</summary>${open ? profileView(plan) : nothing}</details>`
      : nothing,
    strip,
  );
  const plot = strip.querySelector('#profile-plot');
  if (!plan || !plot) return;
  const p = profiles.find((x) => x.uav_id === shownUav);
  const n = plan.uavs.findIndex((u) => u.id === shownUav);
  chart(
    plot,
    p.distance_m,
    [
      { label: 'terrain', color: '#7a5a2f', values: p.ground_m },
      { label: 'h_min above terrain', color: '#d08020', values: p.band_low_m },
      { label: 'h_max above terrain', color: '#9aa5b1', values: p.band_high_m },
      { label: `${p.uav_id} path`, color: colorOf(n), values: p.altitude_m },
    ],
    { xLabel: 'distance along the path (m)', yLabel: 'altitude (m AMSL)', height: 180 },
  );
}

/** The verdict and the altitude profile under the map, in `el`. */
export function mount(el) {
  strip = el;
  on('plan', () => {
    draw();
    loadProfiles();
  });
  on('freshness', draw);
  draw();
}
