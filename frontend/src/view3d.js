/**
 * The 3-D view: the backend's viser scene (gpso.viz) in an iframe, served and relayed by the API on
 * this page's own origin (behind the same token as every route). Opening the tab shows the
 * plan on show (or the edited scenario) there; while the tab is open the client polls the scene,
 * and obstacles dragged with the viewer's gizmos move in the editor.
 */
import { describe, get, post } from './api.js';
import { editScenario, on, state } from './state.js';

let frame = null;
let note = null;
let shownKey = null;
let seenRevision = null;
let timer = null;

function say(text) {
  note.textContent = text;
}

async function open() {
  let viz;
  try {
    viz = await get('/api/viz');
  } catch (e) {
    say(`The 3-D view is not available: ${describe(e)}`);
    return;
  }
  if (frame.dataset.src !== viz.url) {
    frame.dataset.src = viz.url;
    frame.src = viz.url;
  }
  const key = state.planJobId
    ? `job:${state.planJobId}`
    : `scenario:${JSON.stringify(state.scenario)}`;
  if (key !== shownKey) {
    try {
      viz = await post(
        '/api/viz/show',
        state.planJobId ? { job_id: state.planJobId } : { scenario: state.scenario },
      );
      shownKey = key;
      say(
        state.planJobId
          ? `Plan ${state.planJobId.slice(0, 8)} (${state.plan.algorithm}): press Play or move the time slider in the viewer’s panel; click an obstacle to show its arrows, and drag them to move it in the editor.`
          : 'The scenario (no plan on show): click an obstacle to show its arrows, and drag them to move it in the editor.',
      );
    } catch (e) {
      say(`The scene could not be shown: ${describe(e)}`);
      return;
    }
  }
  seenRevision = viz.revision;
  clearInterval(timer);
  timer = setInterval(poll, 1000);
}

/** Take obstacle positions dragged in the 3-D view into the edited scenario (by name). */
async function poll() {
  let viz;
  try {
    viz = await get('/api/viz');
  } catch {
    return;
  }
  if (seenRevision === null || viz.revision === seenRevision) return;
  seenRevision = viz.revision;
  if (state.viewing) {
    // a job's scenario is read-only: the move is undone in the scene, said
    shownKey = null;
    await open();
    say(
      'Moves in the 3-D view are not taken while a job’s scenario is on show read-only: “Edit a copy” (above the map) first.',
    );
    return;
  }
  const moved = [];
  editScenario(
    (s) => {
      for (const o of viz.obstacles) {
        const mine = s.obstacles.find((m) => m.name === o.name);
        if (mine && (mine.x !== o.x || mine.y !== o.y)) {
          mine.x = o.x;
          mine.y = o.y;
          moved.push(o.name);
        }
      }
    },
    { source: '3d', committed: true },
  );
  if (moved.length)
    say(
      `Moved in the 3-D view: ${moved.join(', ')} — the editor has the new position; run again to re-plan.`,
    );
}

/** The 3-D tab: the viewer in `iframe`, what it shows said in `status`. */
export function mount(iframe, status) {
  frame = iframe;
  note = status;
  on('tab', ({ tab }) => {
    if (tab === '3d') open();
    else {
      clearInterval(timer);
      timer = null;
    }
  });
}
