import { describe, expect, it } from 'vitest';
import { costValue, duration, fmt, timing } from '../src/format.js';
import { byLoc, owner, problemsAt } from '../src/validation.js';

describe('fmt', () => {
  it('puts units on numbers and marks missing and infinite values', () => {
    expect(fmt(12.345, 'm')).toBe('12.3 m');
    expect(fmt(0.5, 'm/s', 2)).toBe('0.50 m/s');
    expect(fmt(null, 'm')).toBe('—');
    expect(fmt('Infinity')).toBe('∞');
    expect(fmt(-Infinity, 'm')).toBe('−∞ m');
  });
  it('formats durations', () => {
    expect(duration(75)).toBe('1:15');
    expect(duration(3725)).toBe('1:02:05');
    expect(duration(null)).toBe('—');
  });
  it('turns API costs into plot values', () => {
    expect(costValue('Infinity')).toBeNull();
    expect(costValue(3)).toBe(3);
  });
});

describe('validation problems', () => {
  const problems = [
    { loc: 'uavs[2].start', message: "inside obstacle 'c1'" },
    { loc: 'uavs[12].id', message: 'dup' },
    { loc: 'window', message: 'too small' },
  ];
  it('finds the problems inside a path, not its namesakes', () => {
    expect(problemsAt(problems, 'uavs[2]').map((p) => p.message)).toEqual(["inside obstacle 'c1'"]);
    expect(problemsAt(problems, 'uavs[1]')).toEqual([]);
  });
  it('gives a problem to the most specific editor key', () => {
    expect(owner('uavs[2].start', ['uavs', 'uavs[2]', 'uavs[2].start'])).toBe('uavs[2].start');
    expect(owner('formation.edges[1]', ['formation.edges'])).toBe('formation.edges');
    expect(owner('seed', ['uavs'])).toBeNull();
  });
  it('groups by loc', () => {
    expect(byLoc(problems).get('window')).toEqual(['too small']);
  });
});

import { getIn, locOf, setIn } from '../src/paths.js';

describe('paths', () => {
  it('maps paths to the backend loc', () => {
    expect(locOf(['uavs', 2, 'start', 0])).toBe('uavs[2].start');
    expect(locOf(['obstacles', 0, 'radius_m'])).toBe('obstacles[0].radius_m');
    expect(locOf(['uavs', 1, 'edge_weights', 3])).toBe('uavs[1].edge_weights[3]');
    expect(locOf(['pso', 'outer', 'particles'])).toBe('pso.outer.particles');
  });
  it('reads and writes nested values', () => {
    const o = { a: [{ b: 1 }] };
    expect(getIn(o, ['a', 0, 'b'])).toBe(1);
    setIn(o, ['a', 0, 'c', 'd'], 2);
    expect(o.a[0].c.d).toBe(2);
    expect(getIn(o, ['x', 'y'])).toBeUndefined();
  });
});

import { histogram } from '../src/stats.js';

describe('histogram', () => {
  it('counts values into equal bins, the maximum in the last', () => {
    const { centres, counts } = histogram([0, 1, 2, 3, 4, 10, Infinity], 2);
    expect(counts).toEqual([5, 1]);
    expect(centres).toEqual([2.5, 7.5]);
  });
});

describe('job timing', () => {
  it('says the time elapsed and, from the pace so far, the time left', () => {
    const start = '2026-12-14T08:00:00Z';
    const now = Date.parse('2026-12-14T08:01:00Z');
    expect(timing(start, 0.25, now)).toBe('1:00 elapsed · ~3:00 left');
    expect(timing(start, 0.01, now)).toBe('1:00 elapsed'); // too early to tell
    expect(timing(null, 0.5, now)).toBe('');
  });
});

describe('chart ticks', () => {
  it('keep three significant digits, so small values are not all 0', async () => {
    const { tick } = await import('../src/plots.js');
    expect([0, 0.0005, 0.001, 0.0015].map(tick)).toEqual(['0', '0.0005', '0.001', '0.0015']);
    expect([12.345, 2500.4, -0.25].map(tick)).toEqual(['12.3', '2500', '-0.25']);
  });
});
