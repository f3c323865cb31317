// What the run bar and the Runs tab know about jobs, and the job table in a DOM: one row per
// job, newest first, its buttons by its state, rows kept across updates.
import { beforeEach, describe, expect, it } from 'vitest';
import { mount, shownJobs } from '../src/runs.js';
import {
  addLivePoint,
  finishable,
  isLive,
  liveJobs,
  progressText,
  replanOk,
} from '../src/runstate.js';
import { emit, state } from '../src/state.js';

const job = (id, status, extra = {}) => ({
  id: `${id}0000000000`,
  algorithm: 'gpso',
  scenario_name: 'triangle',
  status,
  created_at: `2026-12-18T10:00:0${id}Z`,
  trials: 1,
  progress: 0,
  live: [],
  ...extra,
});

describe('jobs', () => {
  it('a running single-trial GPSO job can finish early; nothing else', () => {
    expect(finishable(job(1, 'running'))).toBe(true);
    expect(finishable(job(1, 'running', { trials: 5 }))).toBe(false);
    expect(finishable(job(1, 'running', { algorithm: 'rigid' }))).toBe(false);
    expect(finishable(job(1, 'queued'))).toBe(false);
    expect([isLive(job(1, 'queued')), isLive(job(1, 'done'))]).toEqual([true, false]);
  });

  it('the live ones newest first, and at most 30 in the table', () => {
    state.jobs = new Map(
      [job(1, 'running'), job(3, 'queued'), job(2, 'done')].map((j) => [j.id, j]),
    );
    expect(liveJobs().map((j) => j.id[0])).toEqual(['3', '1']);
    const many = new Map();
    for (let k = 0; k < 40; k += 1) {
      const j = job(0, 'done', {
        id: `j${k}`,
        created_at: `2026-12-18T10:${String(k).padStart(2, '0')}:00Z`,
      });
      many.set(j.id, j);
    }
    const shown = shownJobs(many);
    expect(shown.length).toBe(30);
    expect(shown[0].id).toBe('j39');
  });

  it('says a running job’s iterations, and the status of the others', () => {
    const running = job(1, 'running', { iteration: 2, iterations: 100, started_at: null });
    expect(progressText(running)).toBe('3 / 101 iterations');
    expect(progressText(job(1, 'done'))).toBe('done');
  });

  it('one convergence point per iteration: the first, seen midway and at its end, is the newest', () => {
    const live = [];
    addLivePoint(live, 0, { leader: 9 });
    addLivePoint(live, 0, { leader: 7 });
    addLivePoint(live, 1, { leader: 6 });
    expect(live).toEqual([
      { iteration: 0, costs: { leader: 7 } },
      { iteration: 1, costs: { leader: 6 } },
    ]);
  });

  it('a replan needs a GPSO plan on show and a valid, editable scenario', () => {
    state.plan = { algorithm: 'gpso' };
    state.planJobId = 'p';
    state.viewing = null;
    state.problems = [];
    expect(replanOk()).toBe(true);
    state.problems = [{ loc: 'x', message: 'bad' }];
    expect(replanOk()).toBe(false);
    state.problems = [];
    state.plan = { algorithm: 'rigid' };
    expect(replanOk()).toBe(false);
  });
});

describe('the job table', () => {
  let panel;
  beforeEach(() => {
    document.body.innerHTML = `<span id="status"></span><section id="panel-runs">
      <table id="job-table"><tbody></tbody></table><h2 id="convergence-title"></h2>
      <div id="convergence-plot"></div></section>`;
    panel = document.getElementById('panel-runs');
    state.plan = null;
    state.planJobId = null;
    state.jobs = new Map(
      [
        job(1, 'running', { iteration: 0, iterations: 10 }),
        job(2, 'done'),
        job(3, 'queued', { algorithm: 'rigid' }),
      ].map((j) => [j.id, j]),
    );
  });

  const buttons = (tr) => [...tr.querySelectorAll('button')].map((b) => b.textContent);

  it('one row per job, newest first, its buttons by its state', () => {
    mount(panel);
    const rows = [...panel.querySelectorAll('tbody tr')];
    expect(rows.map((r) => r.dataset.status)).toEqual(['queued', 'done', 'running']);
    expect(buttons(rows[0])).toEqual(['Cancel', 'Plot']);
    expect(buttons(rows[1])).toEqual(['Show', 'Plot']);
    expect(buttons(rows[2])).toEqual(['Cancel', 'Finish now', 'Plot']);
    expect(rows[2].querySelector('[role="progressbar"]').getAttribute('aria-label')).toBe(
      'progress of gpso job 10000000',
    );
  });

  it('keeps each job’s row when another job changes', () => {
    mount(panel);
    const doneRow = panel.querySelector('tr[data-status="done"]');
    state.jobs.get('10000000000').status = 'done';
    emit('jobs'); // what the views hear; the table redraws on its own changes
    mount(panel); // a redraw
    expect(panel.querySelector(`tr[data-job="20000000000"]`)).toBe(doneRow);
    expect(panel.querySelectorAll('tr[data-status="done"]').length).toBe(2);
  });
});
