/**
 * Runs: submitting GPSO alone or the comparison (GPSO, rigid, independent) for the edited
 * scenario, the job list with a progress bar per job from its event stream, cancel, finish now,
 * replanning from the plan on show, and the live convergence plot (leader's best cost and the
 * followers' costs per outer iteration, Fig. 6). The commands are this module's functions; the
 * job table is a lit-html template rendered again on every change.
 */
import { repeat } from 'lit-html/directives/repeat.js';
import { describe, followJob, get, post } from './api.js';
import { html, nothing, progressBar, render, say } from './dom.js';
import { costValue, fmt } from './format.js';
import { colorOf } from './palette.js';
import { chart } from './plots.js';
import {
  addLivePoint,
  autoReplan,
  budget,
  finishable,
  isLive,
  progressText,
  replanOk,
} from './runstate.js';
import { verdict } from './safety.js';
import {
  backToMine,
  discardOk,
  emit,
  myScenario,
  on,
  setScenario,
  state,
  viewJobScenario,
} from './state.js';
import { showTab } from './tabs.js';

let panel = null;
const streams = new Map();
/** Jobs submitted from this editor: their best plans so far are drawn on the map. */
const mine = new Set();
/** The job whose convergence is plotted: the newest submitted, or the one last shown. */
let focusJob = null;
/** The replan in flight (cancelled when the next edit asks for another). */
let replanJob = null;

function budgetFields(s) {
  return { preset: budget.preset === 'custom' ? null : budget.preset, seed: s.seed };
}

/** Submit the edited scenario with `algorithms` (one job, or a comparison of several);
 * `warmFrom`: a finished job whose plan seeds the swarms (replanning). */
export async function run({ algorithms, warmFrom = null }) {
  const s = state.scenario;
  try {
    let jobs;
    if (algorithms.length === 1) {
      const warm = warmFrom ? { warm_start_from: warmFrom } : {};
      const job = await post('/api/jobs', {
        scenario: s,
        algorithm: algorithms[0],
        trials: s.trials,
        ...budgetFields(s),
        ...warm,
      });
      if (warmFrom) replanJob = job.id;
      jobs = [job];
      // One algorithm again: its column is replaced, the comparison's others stay (each says
      // whether it was planned for the scenario on show).
      const before = state.comparison ?? { jobs: {}, plans: {} };
      const { [job.algorithm]: _old, ...plans } = before.plans;
      state.comparison = { id: null, jobs: { ...before.jobs, [job.algorithm]: job }, plans };
    } else {
      const c = await post('/api/comparisons', { scenario: s, algorithms, ...budgetFields(s) });
      jobs = Object.values(c.jobs);
      state.comparison = { id: c.id, jobs: c.jobs, plans: {} };
    }
    emit('plan');
    focusJob = jobs[0].id;
    for (const job of jobs) {
      mine.add(job.id);
      track(job);
    }
    const seeded = warmFrom ? `, seeded with plan ${warmFrom.slice(0, 8)}` : '';
    say(`queued ${jobs.map((j) => j.algorithm).join(', ')} for ${s.name}${seeded}`);
    // The view stays as it is: the map shows the runs' progress and the best plan so far.
  } catch (e) {
    say(`not submitted: ${describe(e)}`);
    if (e.errors?.length) {
      state.problems = e.errors;
      emit('problems');
    }
  }
}

/** Keep `job` in the list and follow its events until it finishes. */
function track(job) {
  state.jobs.set(job.id, { ...job, live: state.jobs.get(job.id)?.live ?? [] });
  changed();
  if (streams.has(job.id) || !isLive(job)) return;
  streams.set(
    job.id,
    followJob(job.id, {
      progress: (d) => {
        const j = state.jobs.get(job.id);
        j.status = 'running';
        j.iteration = d.iteration;
        j.iterations = d.iterations;
        j.progress = Math.min(1, (d.iteration + 1) / (d.iterations + 1));
        j.best_costs = d.best_costs;
        addLivePoint(j.live, d.iteration, d.best_costs);
        if (d.paths && mine.has(job.id) && job.algorithm === 'gpso') {
          state.live = {
            jobId: job.id,
            iteration: d.iteration,
            iterations: d.iterations,
            paths: d.paths,
          };
          emit('live');
        }
        changed();
        if (mine.has(job.id)) say(`${job.algorithm} running: ${progressText(j)}`);
        if (focusJob === job.id) plotConvergence();
      },
      done: () => finished(job.id),
      failed: (d) => finished(job.id, d.error),
      cancelled: (d) => finished(job.id, d.error),
    }),
  );
}

async function finished(jobId, error) {
  streams.get(jobId)?.close();
  streams.delete(jobId);
  if (state.live?.jobId === jobId) {
    state.live = null;
    emit('live');
  }
  const job = await get(`/api/jobs/${jobId}`);
  state.jobs.set(jobId, { ...job, live: state.jobs.get(jobId)?.live ?? [] });
  changed();
  if (job.status !== 'done') {
    say(`${job.algorithm} ${job.status}${error ? `: ${error}` : ''}`);
    return;
  }
  const c = state.comparison;
  if (c && Object.values(c.jobs).some((j) => j.id === jobId)) {
    const plan = await get(`/api/jobs/${jobId}/plan`);
    c.plans[job.algorithm] = plan;
    c.jobs[job.algorithm] = job;
    if (job.algorithm === 'gpso' || !state.plan) show(plan, jobId);
    else emit('plan');
    const feasible = plan.feasible ? 'feasible' : 'NOT feasible';
    say(`${job.algorithm} done: ${feasible}, ${fmt(plan.metrics.total_length_m, 'm')} in total`);
  }
}

/** What is on show is kept in this browser (the plan's job and the comparison's jobs), so
 * that a reload brings it back (`restoreOnShow`). */
const SHOW_KEY = 'gpso-on-show';

function keepOnShow() {
  const c = state.comparison;
  const jobs = c ? Object.fromEntries(Object.entries(c.jobs).map(([a, j]) => [a, j.id])) : {};
  localStorage.setItem(
    SHOW_KEY,
    JSON.stringify({ jobId: state.planJobId, comparison: c ? { id: c.id, jobs } : null }),
  );
}

/** Put a plan on show (map, results, 3-D, fleet). */
function show(plan, jobId) {
  state.plan = plan;
  state.planJobId = jobId;
  focusJob = jobId;
  keepOnShow();
  emit('plan');
  plotConvergence();
}

/** Put the plan of finished job `jobId` on show, with its comparison. A plan for the
 * operator's own scenario (the server finds no difference that matters to the flight) is
 * shown over it; a plan of any other scenario, or of this one before later edits, brings its
 * own, read-only ("viewing job …"), and the operator's work is kept aside for "back to my
 * scenario". */
async function showJob(jobId, { tab = 'map' } = {}) {
  try {
    const job = state.jobs.get(jobId) ?? (await get(`/api/jobs/${jobId}`));
    const plan = await get(`/api/jobs/${jobId}/plan`);
    const mineNow = await post(`/api/jobs/${jobId}/differences`, { scenario: myScenario() });
    if (mineNow.current) backToMine();
    else viewJobScenario(plan.scenario, { jobId, algorithm: job.algorithm });
    state.comparison = {
      id: null,
      jobs: { [job.algorithm]: job },
      plans: { [job.algorithm]: plan },
    };
    if (job.comparison_id) await loadComparison(job.comparison_id);
    show(plan, jobId);
    if (tab) showTab(tab);
  } catch (e) {
    say(`cannot show the plan: ${describe(e)}`);
  }
}

/** After a reload: the plan and the comparison that were on show (jobs still on the server). */
export async function restoreOnShow() {
  let kept = null;
  try {
    kept = JSON.parse(localStorage.getItem(SHOW_KEY) ?? 'null');
  } catch {
    kept = null;
  }
  if (!kept?.jobId) return;
  await showJob(kept.jobId, { tab: null });
  const c = kept.comparison;
  if (!c || c.id || !state.plan) return; // a stored comparison came back with its job
  const plans = { ...state.comparison.plans };
  const jobs = { ...state.comparison.jobs };
  for (const [alg, id] of Object.entries(c.jobs)) {
    if (jobs[alg]) continue;
    try {
      jobs[alg] = await get(`/api/jobs/${id}`);
      if (jobs[alg].status === 'done') plans[alg] = await get(`/api/jobs/${id}/plan`);
    } catch {
      /* a job deleted since: its column goes */
    }
  }
  state.comparison = { id: null, jobs, plans };
  keepOnShow();
  emit('plan');
}

/** The job's scenario on show becomes the operator's own: a new, unsaved scenario (Save as
 * new stores it), with the plan still on show. */
export function editCopy() {
  if (!state.viewing || !discardOk('Edit a copy of the job’s scenario')) return;
  // a replan's seed stays with its job
  const {
    scenario: { initial_paths: _seed, ...scenario },
    plan,
    planJobId,
  } = state;
  setScenario(scenario, null, { saved: null });
  show(plan, planJobId);
  say(`editing a copy of “${scenario.name}” (not stored yet: Save as new)`);
}

async function loadComparison(id) {
  const c = await get(`/api/comparisons/${id}`);
  const plans = {};
  for (const [alg, j] of Object.entries(c.jobs)) {
    if (j.status === 'done') plans[alg] = await get(`/api/jobs/${j.id}/plan`);
  }
  state.comparison = { id, jobs: c.jobs, plans };
}

/** The 30 newest jobs, newest first. */
export const shownJobs = (jobs) =>
  [...jobs.values()].sort((a, b) => (a.created_at < b.created_at ? 1 : -1)).slice(0, 30);

/** The plan of job `id` if this client has it (on show, or in the comparison). */
function knownPlan(id) {
  if (state.planJobId === id) return state.plan;
  const c = state.comparison;
  const alg = c && Object.keys(c.jobs).find((a) => c.jobs[a]?.id === id);
  return alg ? c.plans[alg] : null;
}

function jobRow(j) {
  const focus = () => {
    focusJob = j.id;
    plotConvergence();
  };
  // "done" is not "safe": the server's verdict of every done job (a plan this client has, or
  // one done before the server kept verdicts, says its own).
  const plan = j.status === 'done' ? knownPlan(j.id) : null;
  const unsafe =
    j.status === 'done' && (j.field_safe === false || (plan != null && !verdict(plan).safe));
  return html`<tr data-job=${j.id} data-status=${j.status}>
    <td><code>${j.id.slice(0, 8)}</code></td>
    <td>${j.algorithm}</td>
    <td>${j.scenario_name}</td>
    <td class=${`state ${j.status}${unsafe ? ' unsafe' : ''}`}>${
      j.status + (j.error ? ` — ${j.error}` : '') + (unsafe ? ' — NOT field-safe' : '')
    }</td>
    <td>${progressBar(j.progress ?? 0, progressText(j), `progress of ${j.algorithm} job ${j.id.slice(0, 8)}`)}</td>
    <td>${fmt(costValue(j.best_costs?.leader), '', 1)}</td>
    <td>${isLive(j) ? html`<button type="button" @click=${() => cancel(j.id)}>Cancel</button>` : nothing}${
      finishable(j)
        ? html`<button type="button" title="Stop now and keep the best plan so far" @click=${() => finishNow(j.id)}>Finish now</button>`
        : nothing
    }${j.status === 'done' ? html`<button type="button" @click=${() => showJob(j.id)}>Show</button>` : nothing}<button
      type="button" @click=${focus}>Plot</button></td>
  </tr>`;
}

/** The job list changed: redraw it and tell the other views. */
function changed() {
  emit('jobs');
  if (panel) {
    const tbody = panel.querySelector('#job-table tbody');
    render(
      repeat(shownJobs(state.jobs), (j) => j.id, jobRow),
      tbody,
    );
  }
}

export async function cancel(jobId) {
  try {
    track(await post(`/api/jobs/${jobId}/cancel`));
  } catch (e) {
    say(`cancel failed: ${describe(e)}`);
  }
}

export async function finishNow(jobId) {
  try {
    track(await post(`/api/jobs/${jobId}/finish`));
    say('finishing: the best plan so far is kept');
  } catch (e) {
    say(`cannot finish early: ${describe(e)}`);
  }
}

/** Replan the edited scenario seeded with the GPSO plan on show (its best so far drawn live);
 * the replan still in flight, if any, is cancelled first. */
export async function replan() {
  const base = state.planJobId;
  if (!replanOk()) return;
  const previous = replanJob && state.jobs.get(replanJob);
  if (previous && isLive(previous)) await cancel(previous.id);
  await run({ algorithms: ['gpso'], warmFrom: base });
}

/** The focused job's convergence: its plan's history when shown, its live events otherwise. */
function plotConvergence() {
  if (!panel) return;
  const job = state.jobs.get(focusJob);
  const plan = state.planJobId === focusJob ? state.plan : null;
  let x = [];
  let series = [];
  if (plan) {
    x = plan.history.leader.map((_, i) => i);
    series = [{ label: 'leader', color: colorOf(0), values: plan.history.leader.map(costValue) }];
    for (const [id, values] of Object.entries(plan.history.followers)) {
      const n = plan.uavs.findIndex((u) => u.id === id);
      series.push({ label: id, color: colorOf(n), values: values.map(costValue) });
    }
  } else if (job?.live.length) {
    x = job.live.map((e) => e.iteration);
    const ids = Object.keys(job.live[job.live.length - 1].costs);
    series = ids.map((id, n) => ({
      label: id,
      color: colorOf(n),
      values: job.live.map((e) => costValue(e.costs[id])),
    }));
  }
  panel.querySelector('#convergence-title').textContent = job
    ? `Convergence — ${job.algorithm} ${job.id.slice(0, 8)} (${job.status})`
    : 'Convergence';
  chart(panel.querySelector('#convergence-plot'), x, series, {
    xLabel: 'outer iteration',
    yLabel: 'best cost',
    log: true,
  });
}

/** The jobs already on the server (other clients, scripts), kept fresh every few seconds. */
export async function refreshJobs() {
  try {
    const { items } = await get('/api/jobs?limit=30');
    for (const j of items) {
      const known = state.jobs.get(j.id);
      if (!known || known.status !== j.status) track({ ...j, live: known?.live ?? [] });
    }
  } catch {
    /* the status line shows connection problems from the health poll */
  }
}

/** The Runs tab in `el` (its job table, convergence title and plot). */
export function mount(el) {
  panel = el;
  // "auto": every committed drag (map or 3-D) replans, the previous replan cancelled.
  on('scenario', (d) => {
    if (d.committed && autoReplan()) replan();
  });
  on('tab', ({ tab }) => {
    if (tab === 'runs') plotConvergence();
  });
  on('plan', changed); // a plan that came says its verdict in the job list
  changed();
}
