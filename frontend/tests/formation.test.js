import { describe, expect, it } from 'vitest';
import {
  applyPreset,
  defaultWeights,
  MAX_UAVS,
  presetCount,
  presetEdges,
  shapeOffsets,
} from '../src/formation.js';

const base = {
  name: 't',
  formation: { edges: [], reference: null },
  uavs: [
    {
      id: 'leader',
      role: 'leader',
      leader: null,
      start: [15, 18.66, 20],
      target: [85, 88.66, 20],
      edge_weights: [],
    },
  ],
};

describe('formation presets', () => {
  it('reproduces the paper triangle (side 10 m, north-up)', () => {
    const s = applyPreset(base, 'triangle', { spacing: 10 });
    expect(s.uavs.map((u) => u.id)).toEqual(['leader', 'f1', 'f2']);
    expect(s.uavs[1].start).toEqual([10, 10, 20]);
    expect(s.uavs[2].start).toEqual([20, 10, 20]);
    expect(s.uavs[2].target).toEqual([90, 80, 20]);
    expect(s.formation.edges).toEqual([
      ['leader', 'f1'],
      ['leader', 'f2'],
      ['f1', 'f2'],
    ]);
    // The triangle scenario's weight vectors.
    expect(s.uavs.map((u) => u.edge_weights)).toEqual([
      [1, 1, 0],
      [1, 0, 0.01],
      [0, 1, 0.01],
    ]);
  });

  it('reproduces the diamond of section IV.B (side 80 m)', () => {
    const leader = { ...base.uavs[0], start: [100, 150, 20], target: [900, 900, 20] };
    const s = applyPreset({ ...base, uavs: [leader] }, 'diamond', { spacing: 80 });
    expect(s.uavs[1].start).toEqual([60, 80.718, 20]);
    expect(s.uavs[3].start).toEqual([100, 11.436, 20]);
    expect(s.formation.edges).toHaveLength(6);
  });

  it('orients along the track when asked', () => {
    const leader = { ...base.uavs[0], start: [0, 0, 20], target: [100, 0, 20] };
    const s = applyPreset({ ...base, uavs: [leader] }, 'line', {
      spacing: 5,
      orientation: 'track',
    });
    // Heading east: "right" is south, so the first follower (left) is north of the leader.
    expect(s.uavs[1].start).toEqual([0, 5, 20]);
  });

  it('keeps the drawn starts and copies their shape to the target', () => {
    const uavs = [
      base.uavs[0],
      {
        id: 'a',
        role: 'follower',
        leader: 'leader',
        start: [5, 5, 10],
        target: [0, 0, 10],
        edge_weights: [],
      },
    ];
    const s = applyPreset({ ...base, uavs }, 'starts');
    expect(s.uavs[1].start).toEqual([5, 5, 10]);
    expect(s.uavs[1].target).toEqual([75, 75, 10]);
  });

  it('a V or a line of any count from 2 to 32, asked for', () => {
    const nine = applyPreset(base, 'v', { spacing: 10, count: 9 });
    expect(nine.uavs).toHaveLength(9);
    // The leader to each follower; each arm's neighbours (f1–f3, f3–f5, f5–f7 and the same on
    // the right) and the two nearest the leader (f1–f2), all 10 m apart.
    expect(nine.formation.edges).toHaveLength(8 + 7);
    expect(new Set(nine.uavs.map((u) => u.start.join())).size).toBe(9);
    expect(presetCount('line', 3, 100)).toBe(MAX_UAVS);
    expect(presetCount('line', 3, 1)).toBe(2);
    expect(presetCount('diamond', 3, 9)).toBe(4);
    expect(presetCount('starts', 5, 9)).toBe(5);
    // Fewer than there are: the last followers go.
    const two = applyPreset(nine, 'line', { spacing: 5, count: 2 });
    expect(two.uavs.map((u) => u.id)).toEqual(['leader', 'f1']);
  });

  it('V and line shapes place n UAVs without overlap', () => {
    for (const kind of ['v', 'line']) {
      const pts = shapeOffsets(kind, 7, 4).map((p) => p.join());
      expect(new Set(pts).size).toBe(7);
    }
  });

  it('a grid and a ring of 32 keep the leader in front and link only neighbours', () => {
    const grid = shapeOffsets('grid', 32, 5);
    expect(grid[0]).toEqual([0, 0]);
    expect(Math.max(...grid.map(([, f]) => f))).toBe(0); // nobody ahead of the leader
    expect(new Set(grid.map((p) => p.join())).size).toBe(32);
    const ids = ['l', ...Array.from({ length: 31 }, (_, j) => `f${j + 1}`)];
    // 6 columns: rows of 6, 6, 6, 6, 6 and 2; horizontal and vertical neighbours among the
    // followers (the leader's own are leader edges).
    const edges = presetEdges(ids, grid, 5);
    expect(edges.length).toBeLessThan(31 + 60);
    expect(edges.length).toBeGreaterThan(31 + 40);
    const ring = shapeOffsets('ring', 12, 10);
    expect(ring[0]).toEqual([0, 0]);
    const side = Math.hypot(ring[1][0] - ring[0][0], ring[1][1] - ring[0][1]);
    expect(side).toBeCloseTo(10, 9);
    // A ring's neighbours: each follower with the next, except through the leader.
    expect(presetEdges(ids.slice(0, 12), ring, 10)).toHaveLength(11 + 10);
    expect(presetCount('ring', 5, 2)).toBe(3);
  });
});

describe('edges and weights', () => {
  it('joins leader to followers then followers pairwise', () => {
    expect(presetEdges(['l', 'a', 'b', 'c'])).toEqual([
      ['l', 'a'],
      ['l', 'b'],
      ['l', 'c'],
      ['a', 'b'],
      ['a', 'c'],
      ['b', 'c'],
    ]);
  });

  it('weights 1 to leader/followers, 0.01 to peers, 0 elsewhere', () => {
    const uavs = [{ id: 'l' }, { id: 'a', leader: 'l' }, { id: 'b', leader: 'a' }];
    const w = defaultWeights(uavs, [
      ['l', 'a'],
      ['a', 'b'],
      ['l', 'b'],
    ]);
    expect(w).toEqual([
      [1, 0, 0.01],
      [1, 1, 0],
      [0, 1, 0.01],
    ]);
  });
});
