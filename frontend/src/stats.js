/** Small statistics for the plots. */

/** Counts of `values` in `bins` equal bins: {centres, counts}. */
export function histogram(values, bins = 10) {
  const finite = values.filter((v) => Number.isFinite(v));
  if (!finite.length) return { centres: [], counts: [] };
  const lo = Math.min(...finite);
  const hi = Math.max(...finite);
  const w = hi > lo ? (hi - lo) / bins : 1;
  const counts = new Array(bins).fill(0);
  for (const v of finite) counts[Math.min(bins - 1, Math.floor((v - lo) / w))] += 1;
  return { centres: counts.map((_, i) => lo + (i + 0.5) * w), counts };
}
