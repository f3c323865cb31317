// Labels beside their markers, never over another label or marker.
import { describe, expect, it } from 'vitest';
import { placeLabels } from '../src/labels.js';

const box = (it, p) => ({ x: it.x + p.dx, y: it.y + p.dy, w: it.w, h: it.h });
const overlap = (a, b) => a.x < b.x + b.w && b.x < a.x + a.w && a.y < b.y + b.h && b.y < a.y + a.h;

describe('labels', () => {
  it('a lone label sits right of its marker', () => {
    expect(placeLabels([{ x: 100, y: 100, w: 30, h: 12, r: 7 }])).toEqual([
      { dx: 10, dy: -6, leader: false },
    ]);
  });

  it('crowded markers get labels that overlap nothing, far ones with a leader line', () => {
    // Five starts 6 px apart: the four near places cannot hold them all.
    const items = [0, 1, 2, 3, 4].map((k) => ({ x: 200 + 6 * k, y: 200, w: 36, h: 12, r: 7 }));
    const placed = placeLabels(items);
    const boxes = placed.map((p, k) => box(items[k], p));
    for (let a = 0; a < boxes.length; a += 1) {
      for (let b = a + 1; b < boxes.length; b += 1) expect(overlap(boxes[a], boxes[b])).toBe(false);
      for (const m of items) {
        const marker = { x: m.x - m.r, y: m.y - m.r, w: 2 * m.r, h: 2 * m.r };
        expect(overlap(boxes[a], marker)).toBe(false);
      }
    }
    expect(placed.some((p) => p.leader)).toBe(true);
  });
});
