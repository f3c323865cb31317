/**
 * What the editor's run bar and the Runs tab both need to know about runs: the budget chosen,
 * whether "auto" replanning is on, which jobs are live, which can finish early, and whether the
 * plan on show can seed a replan. Pure functions of `state` (and the browser's storage).
 */
import { timing } from './format.js';
import { state } from './state.js';

/** The run budget: "quick" and "paper" are the server's presets, "custom" the editor's fields. */
export const budget = { preset: 'quick' };

const AUTO_KEY = 'gpso-auto-replan';
/** "auto": replan on every committed drag (kept in this browser; on unless turned off), so
 * that a small edit brings a new certified plan without being asked. */
export const autoReplan = () => localStorage.getItem(AUTO_KEY) !== 'off';
export const setAutoReplan = (on) => localStorage.setItem(AUTO_KEY, on ? 'on' : 'off');

/** A running single-trial GPSO job can stop early and keep its best plan so far. */
export const finishable = (j) =>
  j.status === 'running' && j.algorithm === 'gpso' && (j.trials ?? 1) === 1;

/** A job that still needs the runner. */
export const isLive = (j) => ['queued', 'running'].includes(j.status);

/** The live jobs (queued or running), newest first. */
export const liveJobs = () =>
  [...state.jobs.values()].filter(isLive).sort((a, b) => (a.created_at < b.created_at ? 1 : -1));

/** A replan can start from the plan on show: a GPSO plan, the scenario editable and valid. */
export const replanOk = () =>
  Boolean(
    state.plan &&
      state.planJobId &&
      state.plan.algorithm === 'gpso' &&
      !state.viewing &&
      state.problems.length === 0,
  );

/**
 * Add a progress event's best costs to a job's live convergence points (`live`, in place). The
 * planner reports its first iteration midway ("midway": true) and at its end: an event of the
 * last point's iteration replaces that point, so there is one per iteration.
 */
export function addLivePoint(live, iteration, costs) {
  const last = live[live.length - 1];
  if (last?.iteration === iteration) last.costs = costs;
  else live.push({ iteration, costs });
}

/** The job's progress as the Runs tab says it: "3 / 101 iterations · 12 s left", or its status. */
export function progressText(j) {
  if (j.status !== 'running') return j.status;
  return [
    `${j.iteration + 1} / ${j.iterations + 1} iterations`,
    timing(j.started_at, j.progress ?? 0),
  ]
    .filter(Boolean)
    .join(' · ');
}
