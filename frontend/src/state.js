/**
 * The client's state and its change events. Views read `state` and subscribe to what they show;
 * the bus carries state changes only (a view that wants something done calls the module that
 * does it: `runs.run`, `tabs.showTab` …). The topics:
 *   "scenario"  – the edited scenario changed (structure or values); detail says what
 *                 ({source: "form" | "drag" | "3d", committed, structure, loaded, path})
 *   "history"   – undo, redo or the unsaved state changed
 *   "problems"  – the validation result of the current scenario (state.problems, and its
 *                 fingerprint state.fingerprint)
 *   "freshness" – whether the plan on show is still for the working scenario may have changed
 *                 (freshness.js)
 *   "jobs"      – the job list or a job's progress (state.jobs)
 *   "plan"      – the plan shown as result (state.plan) or the comparison changed
 *   "viewing"   – a job's scenario went on show read-only, or the operator's own came back
 *   "live"      – the best plan so far of a job running from this editor (state.live) changed
 *   "flight"    – the formation flight followed in the Fly tab (state.flight) moved on
 *   "tab"       – the view on show changed ({tab: "map" | "runs" | "results" | "3d" | "fleet" |
 *                 "fly"})
 */

export const state = {
  /** The live state of the flight followed (GET /api/flights/{id}/live), or null. */
  flight: null,
  /** The edited Scenario (JSON, as GET /api/scenarios/{id} returns it). */
  scenario: null,
  /** Id of the stored scenario it came from (null for a new or imported one). */
  storedId: null,
  /** [{loc, message}] from the last validation. */
  problems: [],
  /** The working scenario's fingerprint from its last validation ({scenario, terrain}; null
   * when it is invalid; undefined while an edit is not validated yet). */
  fingerprint: undefined,
  /** Job id → JobPublic, with `live` = [{iteration, best_costs}] from its event stream. */
  jobs: new Map(),
  /** The plan on show (plan.json) and its job id. */
  plan: null,
  planJobId: null,
  /** The comparison being filled: {id, jobs: {algorithm: job}, plans: {algorithm: plan}}. */
  comparison: null,
  /** A job's scenario on show read-only ({jobId, algorithm}), the operator's own kept aside;
   * null while editing. */
  viewing: null,
  /** The best waypoints so far of the GPSO job running from this editor, as its events send
   * them: {jobId, iteration, iterations, paths: {uav id: [[x, y, z_agl], ...]}}; null if none. */
  live: null,
};

const listeners = new Map();

export function on(topic, fn) {
  if (!listeners.has(topic)) listeners.set(topic, []);
  listeners.get(topic).push(fn);
}

export function emit(topic, detail = {}) {
  for (const fn of listeners.get(topic) ?? []) fn(detail);
}

/** Undo and redo: the scenarios before each edit (bounded), and the ones undone. Edits of one
 * field or one drag within MERGE_MS are one step, so that undo takes back a typed number or a
 * dragged marker at once, not a keystroke or a pixel at a time. */
const HISTORY = 200;
const MERGE_MS = 800;
const undone = [];
const done = [];
let lastEdit = { key: null, at: 0 };
/** Where the working scenario is kept in this browser, so that a reload or a closed tab loses
 * nothing. */
const WORKING_KEY = 'gpso-working-scenario';

/** The scenario as last loaded or saved (JSON), to tell whether there are unsaved changes. */
let savedJson = null;

/** The operator's own work while a job's scenario is on show: what `backToMine` restores. */
let mine = null;

function keep() {
  const own = mine ?? { scenario: state.scenario, storedId: state.storedId, savedJson };
  try {
    localStorage.setItem(
      WORKING_KEY,
      JSON.stringify({ scenario: own.scenario, storedId: own.storedId, savedJson: own.savedJson }),
    );
  } catch {
    /* storage full or off: the work is still on screen */
  }
}

/**
 * Change the scenario through `mutate(copy)` (a deep copy, so the old one stays intact for the
 * views that compare) and announce it. `detail.source` lets the view that made the change skip
 * re-rendering itself (e.g. the map while a marker is dragged); `detail.path` (a form field) or
 * `detail.source` groups quick successive edits into one undo step.
 */
export function editScenario(mutate, detail = {}) {
  if (state.viewing) return; // read-only: "edit a copy" first
  const before = state.scenario;
  const copy = structuredClone(before);
  mutate(copy);
  const key = detail.path ? JSON.stringify(detail.path) : (detail.source ?? null);
  const now = Date.now();
  if (!(key && key === lastEdit.key && now - lastEdit.at < MERGE_MS)) {
    done.push(before);
    if (done.length > HISTORY) done.shift();
  }
  lastEdit = { key, at: now };
  undone.length = 0;
  state.scenario = copy;
  keep();
  emit('scenario', detail);
  emit('history');
}

function step(from, to) {
  if (!from.length || state.viewing) return false;
  to.push(state.scenario);
  state.scenario = from.pop();
  lastEdit = { key: null, at: 0 };
  keep();
  emit('scenario', { structure: true });
  emit('history');
  return true;
}

/** Take back the last edit (Ctrl+Z); false when there is none. */
export const undo = () => step(done, undone);
/** Redo the last edit taken back (Ctrl+Shift+Z); false when there is none. */
export const redo = () => step(undone, done);
export const canUndo = () => done.length > 0 && !state.viewing;
export const canRedo = () => undone.length > 0 && !state.viewing;

/** The scenario is not what the store holds: never stored (imported), or edited since it was
 * loaded or saved. */
export const unsaved = () => {
  const own = mine ?? { scenario: state.scenario, savedJson };
  return (
    own.scenario !== null &&
    (own.savedJson === null || JSON.stringify(own.scenario) !== own.savedJson)
  );
};

/** The scenario as it is now is what the store holds (after a save). */
export function markSaved() {
  savedJson = JSON.stringify(state.scenario);
  keep();
  emit('history');
}

/** Ask before replacing a scenario with unsaved changes by ``what`` (true: go ahead). */
export function discardOk(what) {
  const name = (mine ?? state).scenario.name;
  return !unsaved() || window.confirm(`“${name}” has unsaved changes. ${what} and lose them?`);
}

/** The working scenario this browser kept (null if none): {scenario, storedId, savedJson}. */
export function keptWork() {
  try {
    return JSON.parse(localStorage.getItem(WORKING_KEY) ?? 'null');
  } catch {
    return null;
  }
}

/** A scenario loaded or imported: it replaces the edited one, and no plan of it is on show.
 * ``saved``: the stored form it came from (default: this one; null for one never stored). */
export function setScenario(scenario, storedId = null, { saved = scenario } = {}) {
  const wasViewing = state.viewing !== null;
  mine = null;
  state.viewing = null;
  state.scenario = structuredClone(scenario);
  state.storedId = storedId;
  savedJson = saved === null ? null : typeof saved === 'string' ? saved : JSON.stringify(saved);
  done.length = 0;
  undone.length = 0;
  lastEdit = { key: null, at: 0 };
  replaced(wasViewing);
}

/** Key order and the planner's seed (`initial_paths`, a replan's) aside, the same scenario (a
 * plan's copy of it, say). */
export function sameScenario(a, b) {
  const canon = (v) =>
    Array.isArray(v)
      ? v.map(canon)
      : v && typeof v === 'object'
        ? Object.fromEntries(
            Object.keys(v)
              .sort()
              .map((k) => [k, canon(v[k])]),
          )
        : v;
  const flight = ({ initial_paths: _seed, ...rest }) => canon(rest);
  return JSON.stringify(flight(a)) === JSON.stringify(flight(b));
}

/** The operator's own scenario (the one kept aside while viewing a job's). */
export const myScenario = () => (mine ?? state).scenario;

/** Put a job's scenario on show read-only (its plan is then shown by the caller); the operator's
 * own scenario, its undo history and unsaved changes are kept aside, and in the browser. */
export function viewJobScenario(scenario, { jobId, algorithm }) {
  mine ??= {
    scenario: state.scenario,
    storedId: state.storedId,
    savedJson,
    done: [...done],
    undone: [...undone],
  };
  state.viewing = { jobId, algorithm };
  state.scenario = structuredClone(scenario);
  state.storedId = null;
  replaced(true);
}

/** Leave the job's scenario: the operator's own comes back as it was, undo history included. */
export function backToMine() {
  if (!mine) return;
  const own = mine;
  mine = null;
  state.viewing = null;
  state.scenario = own.scenario;
  state.storedId = own.storedId;
  savedJson = own.savedJson;
  done.splice(0, done.length, ...own.done);
  undone.splice(0, undone.length, ...own.undone);
  replaced(true);
}

/** Another scenario is on show: no plan of it yet, kept in the browser, announced (and
 * whether the viewing state changed). */
function replaced(viewingChanged) {
  state.plan = null;
  state.planJobId = null;
  keep();
  emit('scenario', { structure: true, loaded: true });
  emit('plan');
  emit('history');
  if (viewingChanged) emit('viewing');
}
