/**
 * Map labels placed without overlap. Each marker's label takes the first place around its
 * marker where its box meets no label placed before it and no marker; where every near place is
 * taken, it goes further out, joined to its marker by a leader line. Greedy in the given order
 * (the caller puts the labels that matter most first), in screen pixels.
 */

/** Whether boxes a and b ({x, y, w, h}, top-left corner) overlap, with `gap` px between. */
const hits = (a, b, gap) =>
  a.x < b.x + b.w + gap && b.x < a.x + a.w + gap && a.y < b.y + b.h + gap && b.y < a.y + a.h + gap;

/** The places tried for a label of w × h px around a marker of radius r: beside it (right,
 * left, above, below), then ever further out to the right and left (with a leader line). */
function candidates(w, h, r) {
  const near = [
    [r + 3, -h / 2],
    [-r - 3 - w, -h / 2],
    [-w / 2, -r - 3 - h],
    [-w / 2, r + 3],
  ].map(([dx, dy]) => ({ dx, dy, leader: false }));
  const far = [];
  for (let k = 1; k <= 8; k += 1) {
    for (const side of [1, -1]) {
      for (const up of [-1, 1]) {
        const dy = -h / 2 + up * k * (h + 2);
        far.push({ dx: side > 0 ? r + 14 : -r - 14 - w, dy, leader: true });
      }
    }
  }
  return [...near, ...far];
}

/**
 * Where each label goes: `items` [{x, y, w, h, r}] (its marker's centre, the label's size, the
 * marker's radius), in order of importance; returns [{dx, dy, leader}] (the label's top-left
 * corner from the marker's centre, and whether it needs a leader line).
 */
export function placeLabels(items, gap = 2) {
  const taken = items.map((it) => ({ x: it.x - it.r, y: it.y - it.r, w: 2 * it.r, h: 2 * it.r }));
  return items.map((it) => {
    const tries = candidates(it.w, it.h, it.r);
    const fits = (c) => {
      const box = { x: it.x + c.dx, y: it.y + c.dy, w: it.w, h: it.h };
      return !taken.some((t) => hits(box, t, gap));
    };
    const chosen = tries.find(fits) ?? tries[0];
    taken.push({ x: it.x + chosen.dx, y: it.y + chosen.dy, w: it.w, h: it.h });
    return chosen;
  });
}
