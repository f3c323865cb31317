/**
 * Validation problems from POST /api/scenarios/validate, grouped for the editor.
 *
 * A problem's `loc` is the field path the backend names, e.g. "uavs[2].start",
 * "obstacles[0].radius_m", "formation.edges[3]", "window". A field shows every problem whose
 * loc is the field's own path or lies inside it ("uavs[2]" shows "uavs[2].start" too).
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

/** Names of the scenario's parts as the operator calls them. */
const PARTS = {
  window: 'map window',
  altitude: 'altitude band',
  terrain: 'terrain',
  'terrain.path': 'DEM file',
  'terrain.origin': 'DEM origin',
  'terrain.tiles': 'DEM tiles',
  formation: 'formation',
  safety_clearance_m: 'safety clearance dₛ',
  waypoints: 'waypoints K',
  pso: 'budget',
  seed: 'seed',
  trials: 'trials',
  name: 'name',
};
const ENDS = {
  start: 'start',
  target: 'target',
  edge_weights: 'edge weights μ',
  body_radius_m: 'body radius',
  weights: 'weights',
};

/**
 * A problem's place as the operator names it: "leader's start", "obstacle c2", "edge leader–f1"
 * (the field path stays in `loc` for REST clients and the inputs).
 */
export function placeName(loc, scenario) {
  if (!loc) return 'scenario';
  const uav = /^uavs\[(\d+)\](?:\.(\w+))?/.exec(loc);
  if (uav) {
    const id = scenario?.uavs?.[Number(uav[1])]?.id ?? `UAV ${Number(uav[1]) + 1}`;
    return uav[2] ? `${id}'s ${ENDS[uav[2]] ?? uav[2].replace(/_/g, ' ')}` : `UAV ${id}`;
  }
  const obstacle = /^obstacles\[(\d+)\](?:\.(\w+))?/.exec(loc);
  if (obstacle) {
    const name = scenario?.obstacles?.[Number(obstacle[1])]?.name ?? `${Number(obstacle[1]) + 1}`;
    return `obstacle ${name}${obstacle[2] ? ` ${obstacle[2].replace('_m', '').replace(/_/g, ' ')}` : ''}`;
  }
  const edge = /^formation\.edges\[(\d+)\]/.exec(loc);
  if (edge) {
    const e = scenario?.formation?.edges?.[Number(edge[1])];
    return e ? `edge ${e[0]}–${e[1]}` : `edge ${Number(edge[1]) + 1}`;
  }
  for (const [path, name] of Object.entries(PARTS).sort((a, b) => b[0].length - a[0].length)) {
    if (loc === path || loc.startsWith(`${path}.`) || loc.startsWith(`${path}[`)) return name;
  }
  return loc;
}
