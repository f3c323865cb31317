/**
 * The client's state and its change events. Views read `state` and subscribe to what they show:
 *   "scenario"  – the edited scenario changed (structure or values); detail says what
 *   "problems"  – the validation result of the current scenario
 *   "jobs"      – the job list or a job's progress
 *   "plan"      – the plan shown as result (state.plan) or the comparison changed
 */

export const state = {
  /** The edited Scenario (JSON, as GET /api/scenarios/{id} returns it). */
  scenario: null,
  /** Id of the stored scenario it came from (null for a new or imported one). */
  storedId: null,
  /** [{loc, message}] from the last validation. */
  problems: [],
  /** Job id → JobPublic, with `live` = [{iteration, best_costs}] from its event stream. */
  jobs: new Map(),
  /** The plan on show (plan.json) and its job id. */
  plan: null,
  planJobId: null,
  /** The comparison being filled: {id, jobs: {algorithm: job}, plans: {algorithm: plan}}. */
  comparison: null,
};

const listeners = new Map();

export function on(topic, fn) {
  if (!listeners.has(topic)) listeners.set(topic, []);
  listeners.get(topic).push(fn);
}

export function emit(topic, detail = {}) {
  for (const fn of listeners.get(topic) ?? []) fn(detail);
}

/**
 * Change the scenario through `mutate(copy)` (a deep copy, so the old one stays intact for the
 * views that compare) and announce it. `detail.source` lets the view that made the change skip
 * re-rendering itself (e.g. the map while a marker is dragged).
 */
export function editScenario(mutate, detail = {}) {
  const copy = structuredClone(state.scenario);
  mutate(copy);
  state.scenario = copy;
  emit('scenario', detail);
}

/** A scenario loaded or imported: it replaces the edited one, and no plan of it is on show. */
export function setScenario(scenario, storedId = null) {
  state.scenario = structuredClone(scenario);
  state.storedId = storedId;
  state.plan = null;
  state.planJobId = null;
  emit('scenario', { structure: true, loaded: true });
  emit('plan');
}
