// The editor's logic (new obstacles and UAVs, removing a UAV, what a preset changes, why Run is
// off) and its panel in a DOM: a re-render keeps the field being typed in, and problems show at
// their fields.
import { afterEach, beforeEach, describe, expect, it } from 'vitest';
import {
  addObstacle,
  addUav,
  freeName,
  mount,
  presetChange,
  removeUav,
  runBlocked,
  setLeader,
  metresPerUnit,
} from '../src/editor.js';
import { emit, setScenario, state } from '../src/state.js';
import { triangle } from './scenario.js';

describe('new obstacles and UAVs', () => {
  it('take the next free name', () => {
    expect(freeName(['c1', 'c2', 'c4'], 'c', 3)).toBe('c3');
    expect(freeName(['c1', 'c2', 'c3'], 'c', 3)).toBe('c4');
  });

  it('an obstacle goes in the middle of the window, 1/25 of its width across', () => {
    const s = triangle();
    s.window = { x_min_m: 0, x_max_m: 250, y_min_m: 0, y_max_m: 100 };
    addObstacle(s);
    expect(s.obstacles.at(-1)).toEqual({ name: 'c5', x: 125, y: 50, radius_m: 10 });
  });

  it('a UAV follows the top leader, shifted by 1/40 of the window, with no edge weight', () => {
    const s = triangle();
    const lead = s.uavs[0];
    addUav(s);
    const u = s.uavs.at(-1);
    const shift = (s.window.x_max_m - s.window.x_min_m) / 40;
    expect([u.id, u.role, u.leader, u.weights]).toEqual(['f3', 'follower', 'leader', null]);
    expect(u.start).toEqual([lead.start[0] + shift, lead.start[1] - shift, lead.start[2]]);
    expect(u.edge_weights).toEqual([0, 0, 0]);
  });
});

describe('removing a UAV', () => {
  it('drops its edges and their weights, and its followers follow its leader', () => {
    const s = triangle();
    setLeader(s, 2, 'f1'); // f2 follows f1
    removeUav(s, 1); // f1 goes
    expect(s.uavs.map((u) => u.id)).toEqual(['leader', 'f2']);
    expect(s.formation.edges).toEqual([['leader', 'f2']]);
    expect(s.uavs.map((u) => u.edge_weights.length)).toEqual([1, 1]);
    expect([s.uavs[1].leader, s.uavs[1].role]).toEqual(['leader', 'follower']);
  });

  it('a UAV without a leader is the top one', () => {
    const s = triangle();
    setLeader(s, 1, null);
    expect([s.uavs[1].leader, s.uavs[1].role]).toEqual([null, 'leader']);
  });
});

describe('what the operator is told', () => {
  it('a preset says which UAVs it adds or removes', () => {
    expect(presetChange(['a', 'b'], ['a', 'b', 'c', 'd'])).toBe('add 2 UAVs (c, d)');
    expect(presetChange(['a', 'b', 'c'], ['a', 'b'])).toBe('remove 1 UAV (c)');
    expect(presetChange(['a'], ['a'])).toBe('');
  });

  it('Run is off while a job is viewed or the scenario has problems, listing them', () => {
    expect(runBlocked(null, [])).toBe('');
    expect(runBlocked({ jobId: 'x' }, [])).toMatch('Edit a copy');
    const radius = 'Obstacle c2: radius must be more than 0 m (it is −5 m)';
    expect(runBlocked(null, [{ loc: 'obstacles[1].radius_m', message: radius }])).toBe(
      `Fix the problem first: ${radius}`,
    );
    const four = ['one', 'two', 'three', 'four'].map((message) => ({ loc: 'a', message }));
    expect(runBlocked(null, four.slice(0, 2))).toBe('Fix the 2 problems first: one; two');
    expect(runBlocked(null, four)).toBe('Fix the 4 problems first: one; two; three; …');
  });
});

describe('the panel', () => {
  let root;
  beforeEach(() => {
    document.body.innerHTML = '<span id="status"></span><aside id="editor"></aside>';
    root = document.getElementById('editor');
    setScenario(triangle(), 'triangle');
    state.problems = [];
    mount(root);
  });
  afterEach(() => {
    document.body.innerHTML = '';
  });

  const input = (label) => root.querySelector(`[aria-label="${label}"]`);

  it('keeps the field being typed in, its text and its focus, through the re-render', () => {
    const field = input('h max');
    field.focus();
    field.value = '40.';
    field.dispatchEvent(new Event('input'));
    expect(state.scenario.altitude.h_max_m).toBe(40);
    expect(input('h max')).toBe(field); // the same element, not a new one
    expect(document.activeElement).toBe(field);
    expect(field.value).toBe('40.'); // as typed: the state's 40 does not overwrite it
  });

  it('shows an edit made elsewhere (undo, a drag) in its field', () => {
    const field = input('c1 x (m)');
    state.scenario.obstacles[0].x = 12.5;
    emit('scenario', { source: 'drag' });
    expect(input('c1 x (m)')).toBe(field);
    expect(field.value).toBe('12.5');
  });

  it('marks a number that does not parse, and writes nothing', () => {
    const before = state.scenario.altitude.h_min_m;
    const field = input('h min');
    field.value = '';
    field.dispatchEvent(new Event('input'));
    expect(field.getAttribute('aria-invalid')).toBe('true');
    expect(state.scenario.altitude.h_min_m).toBe(before);
  });

  it('says each problem at the field or the row it names, the rest in the list', () => {
    state.problems = [
      { loc: 'altitude', message: 'empty band' },
      { loc: 'obstacles[1].radius_m', message: 'must be > 0' },
      { loc: 'mystery', message: 'somewhere' },
    ];
    emit('problems');
    expect(root.querySelector('.err[data-for="altitude"]').textContent).toMatch('empty band');
    expect(root.querySelector('.err[data-for="obstacles[1]"]').textContent).toMatch('must be > 0');
    expect(input('c2 radius (m)').getAttribute('aria-invalid')).toBe('true');
    expect(root.querySelector('#editor-problems').textContent).toMatch('somewhere');
    expect(root.querySelector('#run-gpso').disabled).toBe(true);
    expect(root.querySelector('#run-why').textContent).toMatch('Fix the 3 problems first');
  });

  it('deletes the row a button names, and adds one', () => {
    root.querySelector('[aria-label="delete obstacle c2"]').click();
    expect(state.scenario.obstacles.map((o) => o.name)).toEqual(['c1', 'c3', 'c4']);
    expect(root.querySelectorAll('[aria-label^="delete obstacle"]').length).toBe(3);
    [...root.querySelectorAll('button')].find((b) => b.textContent === '+ Add obstacle').click();
    expect(input('c5 x (m)')).not.toBeNull();
  });

  it('is read-only while a job’s scenario is on show', () => {
    state.viewing = { jobId: 'abcdef0123', algorithm: 'gpso' };
    emit('viewing');
    expect(root.querySelector('#read-only-note')).not.toBeNull();
    expect(input('h max').disabled).toBe(true);
    expect(root.querySelector('#run-gpso').disabled).toBe(true);
    state.viewing = null;
    emit('viewing');
    expect(input('h max').disabled).toBe(false);
  });
});

describe('a DEM in degrees', () => {
  it('converts its CRS units to metres on the ground for the window and the origin', () => {
    const srtm = {
      bounds: [105.5, -10.6, 105.7, -10.4],
      size: [720, 720],
      resolution_m: [30.4, 30.7],
    };
    const [perX, perY] = metresPerUnit(srtm);
    expect(perX).toBeCloseTo(30.4 * 3600, 6);
    expect(perY).toBeCloseTo(30.7 * 3600, 6);
    const utm = { bounds: [0, 0, 800, 800], size: [160, 160], resolution_m: [5.0003, 5.0003] };
    expect(metresPerUnit(utm)).toEqual([1, 1]); // planned in its own CRS: window in its units
  });
});
