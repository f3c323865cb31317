/**
 * Formation presets and the default edge weights of the paper's examples.
 *
 * Shapes are offsets from the leader in a (right, forward) frame, in metres; "north-up" puts
 * forward along +y as the paper's scenarios do, "along track" along the leader's start → target.
 * Every preset is one layer: each follower follows the leader. Its edges are leader–follower plus
 * every pair of followers (the paper's triangle and diamond graphs, in the same order).
 */

const SQRT3_2 = Math.sqrt(3) / 2;

/** Presets: name → {label, count (fixed, or null: any count from 2 to MAX_UAVS)}. */
export const PRESETS = {
  triangle: { label: 'Triangle (3)', count: 3 },
  diamond: { label: 'Diamond (4)', count: 4 },
  line: { label: 'Line abreast (2–32)', count: null },
  v: { label: 'V (2–32)', count: null },
  starts: { label: 'From the current starts', count: null },
};
/** The most UAVs a scenario may have (gpso.scenario.LIMITS["uavs"]). */
export const MAX_UAVS = 32;

/** How many UAVs ``preset`` makes when the operator asks for ``wanted`` (the current count by
 * default); "starts" keeps the UAVs there are. */
export function presetCount(preset, current, wanted = current) {
  if (PRESETS[preset].count) return PRESETS[preset].count;
  if (preset === 'starts') return current;
  return Math.min(Math.max(2, Math.round(wanted)), MAX_UAVS);
}

/**
 * Offsets (right, forward) of n UAVs for a preset with spacing s; index 0 is the leader.
 * @returns {Array<[number, number]>}
 */
export function shapeOffsets(preset, n, s) {
  if (preset === 'triangle') return [[0, 0], [-s / 2, -s * SQRT3_2], [s / 2, -s * SQRT3_2]];
  if (preset === 'diamond') {
    return [[0, 0], [-s / 2, -s * SQRT3_2], [s / 2, -s * SQRT3_2], [0, -2 * s * SQRT3_2]];
  }
  if (preset === 'line') {
    // The leader in the middle, followers alternately left and right of it.
    return Array.from({ length: n }, (_, j) => {
      const rank = Math.ceil(j / 2);
      return [(j % 2 === 1 ? -rank : rank) * s, 0];
    });
  }
  if (preset === 'v') {
    return Array.from({ length: n }, (_, j) => {
      const rank = Math.ceil(j / 2);
      return [(j % 2 === 1 ? -1 : 1) * rank * s / 2, -rank * s * SQRT3_2];
    });
  }
  throw new Error(`unknown formation preset ${preset}`);
}

/** Edges of a one-layer formation: leader–follower, then every pair of followers. */
export function presetEdges(ids) {
  const [leader, ...followers] = ids;
  const edges = followers.map((f) => [leader, f]);
  for (let a = 0; a < followers.length; a += 1) {
    for (let b = a + 1; b < followers.length; b += 1) edges.push([followers[a], followers[b]]);
  }
  return edges;
}

/**
 * μ^(n) as in the paper's examples: 1 on a UAV's edges to its leader or its own followers,
 * 0.01 on its edges to peers, 0 on edges it is not part of.
 */
export function defaultWeights(uavs, edges) {
  const leaderOf = Object.fromEntries(uavs.map((u) => [u.id, u.leader ?? null]));
  return uavs.map((u) => edges.map(([a, b]) => {
    if (a !== u.id && b !== u.id) return 0;
    const other = a === u.id ? b : a;
    return leaderOf[u.id] === other || leaderOf[other] === u.id ? 1 : 0.01;
  }));
}

/** Unit vectors (right, forward) in the local frame for an orientation. */
function axes(orientation, leader) {
  if (orientation === 'track') {
    const dx = leader.target[0] - leader.start[0];
    const dy = leader.target[1] - leader.start[1];
    const len = Math.hypot(dx, dy);
    if (len > 1e-9) {
      const f = [dx / len, dy / len];
      return { right: [f[1], -f[0]], forward: f };
    }
  }
  return { right: [1, 0], forward: [0, 1] };
}

const round = (v) => Math.round(v * 1000) / 1000;

/**
 * The scenario's UAVs, edges and weights for a preset: the leader keeps its start and target
 * (and altitudes); followers are placed at the shape's offsets around both.
 * "starts" keeps every start and puts each target at the leader's target plus its start offset.
 * @param {object} scenario - a Scenario (JSON), not modified
 * @param {string} preset - a key of PRESETS
 * @param {{spacing?: number, orientation?: 'north'|'track', count?: number}} [options] count:
 *   the UAVs wanted, for the presets of any count
 * @returns {object} the new scenario
 */
export function applyPreset(scenario, preset, { spacing = 10, orientation = 'north', count: wanted } = {}) {
  const current = scenario.uavs;
  const root = current.find((u) => !u.leader) ?? current[0];
  const others = current.filter((u) => u !== root);
  const count = presetCount(preset, current.length, wanted ?? current.length);
  const template = (j) => others[j - 1] ?? {
    id: `f${j}`, role: 'follower', start: root.start, target: root.target,
    body_radius_m: root.body_radius_m ?? 0.5, weights: null, edge_weights: [],
  };
  const members = [root, ...Array.from({ length: count - 1 }, (_, j) => template(j + 1))];
  const ids = uniqueIds(members.map((u) => u.id));
  let uavs;
  if (preset === 'starts') {
    uavs = members.map((u, j) => ({
      ...u, id: ids[j],
      target: [
        round(root.target[0] + u.start[0] - root.start[0]),
        round(root.target[1] + u.start[1] - root.start[1]),
        u.target[2],
      ],
    }));
  } else {
    const { right, forward } = axes(orientation, root);
    const place = (p, [r, f]) => [round(p[0] + r * right[0] + f * forward[0]),
      round(p[1] + r * right[1] + f * forward[1]), p[2]];
    uavs = members.map((u, j) => {
      const off = shapeOffsets(preset, count, spacing)[j];
      return { ...u, id: ids[j], start: place(root.start, off), target: place(root.target, off) };
    });
  }
  uavs = uavs.map((u, j) => ({ ...u, role: j === 0 ? 'leader' : 'follower',
    leader: j === 0 ? null : ids[0] }));
  const edges = presetEdges(ids);
  const weights = defaultWeights(uavs, edges);
  uavs = uavs.map((u, j) => ({ ...u, edge_weights: weights[j] }));
  return { ...scenario, uavs, formation: { ...scenario.formation, edges, reference: null } };
}

function uniqueIds(ids) {
  const seen = new Set();
  return ids.map((id, j) => {
    let out = id;
    let k = j;
    while (seen.has(out)) { k += 1; out = `f${k}`; }
    seen.add(out);
    return out;
  });
}
