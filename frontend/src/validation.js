/**
 * Validation problems from POST /api/scenarios/validate, grouped for the editor.
 *
 * A problem's `loc` is the field path the backend names, e.g. "uavs[2].start",
 * "obstacles[0].radius_m", "formation.edges[3]", "window". A field shows every problem whose
 * loc is the field's own path or lies inside it ("uavs[2]" shows "uavs[2].start" too). Its
 * `message` is already in the operator's words, its place named (gpso.scenario.wording: the
 * one table of field labels), so the client shows it as it comes.
 */

/** Problems whose loc is `path` or inside it. */
export function problemsAt(problems, path) {
  return problems.filter(
    (p) => p.loc === path || p.loc.startsWith(`${path}.`) || p.loc.startsWith(`${path}[`),
  );
}

/**
 * The most specific editor key a problem belongs to, for problems no input names exactly:
 * the longest prefix of its loc among `keys`, or null when none matches (shown in the summary).
 */
export function owner(loc, keys) {
  let best = null;
  for (const k of keys) {
    const inside = loc === k || loc.startsWith(`${k}.`) || loc.startsWith(`${k}[`);
    if (inside && (best === null || k.length > best.length)) best = k;
  }
  return best;
}

/** The problems as {loc: [messages]}, in the order the backend reported them. */
export function byLoc(problems) {
  const out = new Map();
  for (const p of problems) {
    if (!out.has(p.loc)) out.set(p.loc, []);
    out.get(p.loc).push(p.message);
  }
  return out;
}
