/** Numbers for people: units on every value, and honest marks for the missing and the infinite. */

/**
 * A value with its unit, e.g. fmt(12.345, 'm') → "12.3 m".
 * null/undefined → "—" (not measured); ±Infinity or the API's "Infinity" string → "∞".
 * @param {number|string|null|undefined} value
 * @param {string} [unit]
 * @param {number} [digits]
 */
export function fmt(value, unit = '', digits = 1) {
  if (value === null || value === undefined || value === '') return '—';
  const v = typeof value === 'string' ? Number(value) : value;
  if (Number.isNaN(v)) return '—';
  const text = Number.isFinite(v) ? v.toFixed(digits) : v > 0 ? '∞' : '−∞';
  return unit ? `${text} ${unit}` : text;
}

/** Seconds as "m:ss" (or "h:mm:ss"), for flight and run times. */
export function duration(seconds) {
  if (seconds === null || seconds === undefined || !Number.isFinite(seconds)) return '—';
  const s = Math.round(seconds);
  const h = Math.floor(s / 3600);
  const m = Math.floor((s % 3600) / 60);
  const ss = String(s % 60).padStart(2, '0');
  return h > 0 ? `${h}:${String(m).padStart(2, '0')}:${ss}` : `${m}:${ss}`;
}

/** "1:05 elapsed · ~2:10 left" for a job ``fraction`` done that started at ``startedIso``
 * (the remaining time from the pace so far, once there is some progress to go by). */
export function timing(startedIso, fraction, now = Date.now()) {
  if (!startedIso) return '';
  const elapsed = Math.max(0, (now - Date.parse(startedIso)) / 1000);
  const left = fraction > 0.02 && fraction < 1 ? (elapsed * (1 - fraction)) / fraction : null;
  return `${duration(elapsed)} elapsed${left !== null ? ` · ~${duration(left)} left` : ''}`;
}

/** A cost as the API sends it (number, null, or "Infinity") as a number for plots (null = gap). */
export function costValue(value) {
  if (value === null || value === undefined) return null;
  const v = Number(value);
  return Number.isFinite(v) ? v : null;
}
