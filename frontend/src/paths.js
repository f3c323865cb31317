/** Field paths into a scenario: ['uavs', 2, 'start', 0] ⇄ the backend's loc "uavs[2].start". */

export function getIn(obj, path) {
  return path.reduce((o, k) => (o === null || o === undefined ? undefined : o[k]), obj);
}

/** Set obj at path (creating plain objects on the way); returns obj. */
export function setIn(obj, path, value) {
  let o = obj;
  for (const [i, k] of path.slice(0, -1).entries()) {
    if (o[k] === null || o[k] === undefined) o[k] = typeof path[i + 1] === 'number' ? [] : {};
    o = o[k];
  }
  o[path[path.length - 1]] = value;
  return obj;
}

/**
 * The loc the backend uses for a path; a coordinate inside a point (start, target, origin, an
 * edge end) belongs to its point, as the backend reports problems per point.
 */
export function locOf(path) {
  let parts = path;
  const last = path[path.length - 1];
  const parent = path[path.length - 2];
  if (typeof last === 'number' && ['start', 'target', 'origin'].includes(parent)) {
    parts = path.slice(0, -1);
  }
  return parts.reduce(
    (out, k) => (typeof k === 'number' ? `${out}[${k}]` : out ? `${out}.${k}` : k),
    '',
  );
}
