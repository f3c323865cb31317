/**
 * Whether the plan on show is still a plan for the working scenario. Each plan carries the
 * fingerprint of the scenario and terrain it was planned for (gpso.terrain.fingerprint); every
 * validation of the edited scenario returns its own (state.fingerprint). They differ: the plan
 * is out of date — the map, Results and Fleet say "OUT OF DATE — replan", its verdict is not
 * shown green, and its upload needs the operator's override (the server refuses it too, 409).
 * The differences are named by the server, in the operator's words.
 */
import { describe, post } from './api.js';
import { emit, on, state } from './state.js';

/** What the server said differs, for the plan job it was asked about. */
let named = { jobId: null, key: null, differences: [] };

/**
 * 'current' | 'outdated' | 'checking' (an edit not yet validated). A job's own scenario on
 * show read-only is what its plan was planned for.
 */
export function freshness(plan = state.plan) {
  if (!plan || state.viewing) return 'current';
  if (!plan.fingerprint) return 'outdated';
  if (state.fingerprint === undefined) return 'checking';
  const now = state.fingerprint;
  if (!now) return 'outdated'; // the working scenario is invalid: no plan is for it
  return now.scenario === plan.fingerprint.scenario && now.terrain === plan.fingerprint.terrain
    ? 'current'
    : 'outdated';
}

/** The named differences of the working scenario from the plan on show ([] until known). */
export function differences() {
  return named.jobId === state.planJobId && named.key === keyNow() ? named.differences : [];
}

/** How the plan on show is out of date, as one sentence. */
export function outdatedText() {
  const d = differences();
  if (!state.plan?.fingerprint)
    return 'this plan was made before plans recorded what they were planned for';
  return `this plan is for an earlier scenario${d.length ? `: ${d.join('; ')}` : ''}`;
}

const keyNow = () => JSON.stringify(state.fingerprint ?? null);

async function nameDifferences() {
  if (freshness() !== 'outdated' || !state.planJobId || !state.plan?.fingerprint) return;
  const jobId = state.planJobId;
  const key = keyNow();
  if (named.jobId === jobId && named.key === key) return;
  try {
    const got = await post(`/api/jobs/${jobId}/differences`, { scenario: state.scenario });
    if (jobId !== state.planJobId || key !== keyNow()) return; // an older answer
    named = { jobId, key, differences: got.differences };
  } catch (e) {
    named = { jobId, key, differences: [`(cannot say what: ${describe(e)})`] };
  }
  emit('freshness');
}

/** An edit makes the fingerprint unknown until its validation answers. */
export function watch() {
  on('scenario', () => {
    state.fingerprint = undefined;
    emit('freshness');
  });
  on('problems', () => {
    emit('freshness');
    nameDifferences();
  });
  on('plan', () => {
    emit('freshness');
    nameDifferences();
  });
}
