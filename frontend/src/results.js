/**
 * Results: the side-by-side table GPSO vs rigid vs independent (lengths, clearances,
 * separation, FFI, Nash gap, feasibility, time), and the plan on show's pictures: FFI per
 * waypoint, speed per UAV and segment, and for multi-trial jobs the histogram of final costs.
 * The tables are lit-html templates; the pictures are uPlot charts drawn into their figures.
 */
import { html, nothing, render } from './dom.js';
import { costValue, duration, fmt } from './format.js';
import { colorOf } from './palette.js';
import { chart } from './plots.js';
import { banner, checksTable, verdict } from './safety.js';
import { histogram } from './stats.js';
import { on, state } from './state.js';

const ORDER = ['gpso', 'rigid', 'independent', 'stag-hunt', 'spso'];
const TERMS = ['formation', 'length', 'threat', 'altitude', 'smoothness'];

let panel = null;
const $ = (id) => panel.querySelector(`#${id}`);

/** The comparison's rows: a label and what each plan shows there. */
export function comparisonRows(ids) {
  return [
    [
      'Safety',
      (p) => {
        const v = verdict(p);
        return v.safe
          ? html`<span class="good">field-safe</span>`
          : html`<span class="bad">NOT field-safe: ${v.reasons.join('; ')}</span>`;
      },
    ],
    [
      'Planned for',
      (p) =>
        samePlanned(p, state.plan)
          ? 'the scenario of the plan on show'
          : html`<span class="bad">an earlier scenario</span>`,
    ],
    ['Optimiser feasible', (p) => (p.feasible ? 'yes' : 'NO')],
    ['Total length', (p) => fmt(p.metrics.total_length_m, 'm')],
    ...ids.map((id) => [
      `Length ${id}`,
      (p) => fmt(p.uavs.find((u) => u.id === id)?.length_m, 'm'),
    ]),
    ...ids.map((id) => [`Cost ${id}`, (p) => costCell(p, id)]),
    ['Min obstacle clearance', (p) => fmt(p.metrics.min_obstacle_clearance_m, 'm', 2)],
    ['Min separation', (p) => fmt(p.metrics.min_separation_m, 'm', 2)],
    ['Min height above ground', (p) => fmt(p.metrics.min_agl_m, 'm', 1)],
    ['Max FFI', (p) => fmt(p.metrics.max_ffi, '', 3)],
    ['Nash gap ε', (p) => nashGap(p)],
    ['Flight time', (p) => `${duration(p.segment_times.reduce((a, b) => a + b, 0))} (m:ss)`],
    ['Evaluations', (p) => p.metrics.evaluations.toLocaleString('en')],
    ['Planning time', (p) => fmt(p.metrics.wall_s, 's', 1)],
  ];
}

function comparisonTable() {
  const c = state.comparison;
  const plans = c ? ORDER.filter((a) => c.jobs[a]).map((a) => [a, c.plans[a]]) : [];
  if (!plans.length) {
    return html`<p class="hint">Run GPSO or the comparison from the editor; finished plans fill this table.</p>`;
  }
  const ids = plans.find(([, p]) => p)?.[1].uavs.map((u) => u.id) ?? [];
  const cell = (f, a, p) =>
    p
      ? html`<td data-alg=${a}>${f(p)}</td>`
      : html`<td class="pending">${c.jobs[a]?.status ?? 'pending'}</td>`;
  return html`<table class="grid" id="comparison-table">
    <thead><tr><th></th>${plans.map(
      ([a]) =>
        html`<th scope="col">${a}${c.jobs[a]?.id ? html`<span class="hint"> job ${c.jobs[a].id.slice(0, 8)}</span>` : nothing}</th>`,
    )}</tr></thead>
    <tbody>${comparisonRows(ids).map(
      ([label, f]) =>
        html`<tr><th scope="row">${label}</th>${plans.map(([a, p]) => cell(f, a, p))}</tr>`,
    )}</tbody>
  </table>`;
}

/** Two plans made for the same scenario and terrain (their fingerprints). */
const samePlanned = (a, b) =>
  Boolean(a?.fingerprint && b?.fingerprint) &&
  a.fingerprint.scenario === b.fingerprint.scenario &&
  a.fingerprint.terrain === b.fingerprint.terrain;

/** A UAV's cost J = Σ ω_i J_i, its five terms and their weights on hover (eq. 1). */
function costCell(p, id) {
  const u = p.uavs.find((x) => x.id === id);
  if (!u) return '—';
  const su = p.scenario.uavs.find((x) => x.id === id);
  const w = su?.weights ?? p.scenario.role_weights[su?.role ?? 'follower'];
  const terms = TERMS.map(
    (t, i) =>
      `J${i + 1} ${t} ${fmt(u.cost_terms[i], '', 3)} × ω ${w[t]} = ${fmt(u.cost_terms[i] * w[t], '', 2)}`,
  );
  return html`<span title=${terms.join('\n')} data-terms=${id}>${fmt(costValue(u.cost), '', 2)}</span>`;
}

/** The ε-Nash gap with its share of the follower's cost, the search that measured it as a
 * tooltip; for a hierarchy deeper than two layers, the largest relative gap of each layer too. */
export function gapText(p) {
  const m = p.metrics;
  if (m.nash_gap == null) return '—';
  const share =
    m.nash_gap_relative == null
      ? ''
      : ` (${(100 * m.nash_gap_relative).toFixed(1)} % of the follower's cost)`;
  const layers = Object.entries(p.equilibrium.layer_gaps ?? {});
  const perLayer =
    layers.length < 2
      ? ''
      : `; per layer ${layers.map(([k, v]) => `${k}: ${(100 * v).toFixed(1)} %`).join(', ')}`;
  return `${fmt(m.nash_gap, '', 3)}${share}${perLayer}`;
}

const nashGap = (p) =>
  html`<span title=${p.metrics.nash_gap == null ? nothing : p.equilibrium.method || ''}>${gapText(p)}</span>`;

function plotsOfPlan() {
  const plan = state.plan;
  const ffiEl = $('ffi-plot');
  const speedEl = $('speed-plot');
  const histFig = $('histogram-figure');
  if (!plan) {
    chart(ffiEl, [], []);
    chart(speedEl, [], []);
    histFig.hidden = true;
    return;
  }
  // Every picture says whose it is: the algorithm and the job.
  const whose = `${plan.algorithm}, job ${state.planJobId?.slice(0, 8) ?? '—'}`;
  ffiEl
    .closest('figure')
    .querySelector('figcaption').textContent = `FFI per waypoint (eq. 25) — ${whose}`;
  speedEl
    .closest('figure')
    .querySelector('figcaption').textContent = `Speed per segment (Algorithm 4) — ${whose}`;
  const k = plan.uavs[0].waypoints.map((_, i) => i);
  chart(
    ffiEl,
    k,
    plan.uavs.map((u, n) => ({ label: u.id, color: colorOf(n), values: u.ffi })),
    { xLabel: 'waypoint k', yLabel: 'FFI ξ (–)' },
  );
  const seg = plan.segment_times.map((_, i) => i);
  // Stepped: the speed holds over segment k (from waypoint k to k+1); the last step repeats.
  const xs = [...seg, seg.length];
  chart(
    speedEl,
    xs,
    plan.uavs.map((u, n) => ({
      label: `${u.id} (m/s)`,
      color: colorOf(n),
      values: [...u.segment_speeds, u.segment_speeds[u.segment_speeds.length - 1]],
    })),
    { xLabel: 'segment k (waypoint k → k+1)', yLabel: 'speed (m/s)', steps: true },
  );
  histFig.hidden = !plan.trials || plan.trials.length < 2;
  const histEl = $('histogram-plot');
  // One histogram per UAV, as the paper's Fig. 7 (the costs of different UAVs differ in scale).
  const uavs = histFig.hidden ? [] : plan.uavs;
  render(
    uavs.map((u) => html`<div class="plot" data-uav=${u.id}></div>`),
    histEl,
  );
  if (histFig.hidden) return;
  const feasible = plan.trials.filter((t) => t.feasible).length;
  plan.uavs.forEach((u, n) => {
    const el = histEl.querySelector(`[data-uav="${CSS.escape(u.id)}"]`);
    const { centres, counts } = histogram(
      plan.trials.map((t) => Number(t.costs[u.id])),
      10,
    );
    chart(el, centres, [{ label: `${u.id}: trials`, color: colorOf(n), values: counts }], {
      xLabel: `final cost of ${u.id} (${plan.trials.length} trials; ${feasible} feasible)`,
      yLabel: 'trials',
      bars: true,
      height: 180,
    });
  });
}

function safetyOfPlan() {
  const plan = state.plan;
  $('safety-title').textContent = plan
    ? `Safety certificate — ${plan.algorithm}, ${plan.scenario.name}`
    : 'Safety certificate';
  const f = plan?.certificate?.flown;
  const flown = f
    ? html`<p class="hint">As flown (point mass, ${f.model.acceleration_mps2} m/s², waypoint radius ${f.model.waypoint_radius_m} m): ${duration(
        f.duration_s,
      )} vs ${duration(f.planned_duration_s)} planned; largest arrival spread ${fmt(
        Math.max(...f.arrival_spread_s),
        's',
        1,
      )}; farthest from the path ${fmt(f.max_deviation_m, 'm', 2)}.</p>`
    : nothing;
  render(
    plan ? html`${banner(plan, 'results-verdict')}${checksTable(plan)}${flown}` : nothing,
    $('safety'),
  );
}

function draw() {
  render(comparisonTable(), $('comparison'));
  plotsOfPlan();
  safetyOfPlan();
}

/** The Results tab in `el` (comparison, safety, figures). */
export function mount(el) {
  panel = el;
  on('plan', draw);
  on('freshness', safetyOfPlan);
  on('tab', ({ tab }) => {
    if (tab === 'results') draw();
  });
  draw();
}
