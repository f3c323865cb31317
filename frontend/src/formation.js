/**
 * Formation presets and the default edge weights of the paper's examples.
 *
 * Shapes are offsets from the leader in a (right, forward) frame, in metres; "north-up" puts
 * forward along +y as the paper's scenarios do, "along track" along the leader's start → target.
 * Every preset is one layer: each follower follows the leader. Its edges are leader–follower plus
 * every pair of followers that are neighbours in the shape (at the spacing): for the triangle and
 * the diamond that is every pair, the paper's graphs in the same order; for a large formation it
 * keeps the graph, and so the cost of each evaluation, growing with the UAV count instead of
 * its square (32 UAVs: 31 + 45 edges on the grid instead of 496).
 */

const SQRT3_2 = Math.sqrt(3) / 2;

/** Presets: name → {label, count (fixed, or null: any count from 2 to MAX_UAVS)}. */
export const PRESETS = {
  triangle: { label: 'Triangle (3)', count: 3 },
  diamond: { label: 'Diamond (4)', count: 4 },
  line: { label: 'Line abreast (2–64)', count: null },
  v: { label: 'V (2–64)', count: null },
  grid: { label: 'Grid (2–64)', count: null },
  ring: { label: 'Ring (3–64)', count: null },
  starts: { label: 'From the current starts', count: null },
};
/** The most UAVs a scenario may have (gpso.scenario.LIMITS["uavs"]). */
export const MAX_UAVS = 64;

/** How many UAVs ``preset`` makes when the operator asks for ``wanted`` (the current count by
 * default); "starts" keeps the UAVs there are. */
export function presetCount(preset, current, wanted = current) {
  if (PRESETS[preset].count) return PRESETS[preset].count;
  if (preset === 'starts') return current;
  return Math.min(Math.max(preset === 'ring' ? 3 : 2, Math.round(wanted)), MAX_UAVS);
}

/**
 * Offsets (right, forward) of n UAVs for a preset with spacing s; index 0 is the leader.
 * @returns {Array<[number, number]>}
 */
export function shapeOffsets(preset, n, s) {
  if (preset === 'triangle')
    return [
      [0, 0],
      [-s / 2, -s * SQRT3_2],
      [s / 2, -s * SQRT3_2],
    ];
  if (preset === 'diamond') {
    return [
      [0, 0],
      [-s / 2, -s * SQRT3_2],
      [s / 2, -s * SQRT3_2],
      [0, -2 * s * SQRT3_2],
    ];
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
      return [((j % 2 === 1 ? -1 : 1) * rank * s) / 2, -rank * s * SQRT3_2];
    });
  }
  if (preset === 'grid') {
    // Rows of ⌈√n⌉ behind the leader, who flies in the middle of the front row.
    const cols = Math.ceil(Math.sqrt(n));
    const cells = Array.from({ length: Math.ceil(n / cols) * cols }, (_, j) => [
      j % cols,
      Math.floor(j / cols),
    ])
      .sort(
        ([ca, ra], [cb, rb]) =>
          ra - rb || Math.abs(ca - (cols - 1) / 2) - Math.abs(cb - (cols - 1) / 2) || ca - cb,
      )
      .slice(0, n);
    const [c0, r0] = cells[0];
    return cells.map(([c, r]) => [(c - c0) * s, (r0 - r) * s]);
  }
  if (preset === 'ring') {
    // Equally spaced on a circle whose neighbours are s apart; the leader at its front.
    const radius = s / (2 * Math.sin(Math.PI / n));
    const at = (j) => {
      const a = Math.PI / 2 + (2 * Math.PI * j) / n;
      return [radius * Math.cos(a), radius * Math.sin(a)];
    };
    const [x0, y0] = at(0);
    return Array.from({ length: n }, (_, j) => {
      const [x, y] = at(j);
      return [x - x0, y - y0];
    });
  }
  throw new Error(`unknown formation preset ${preset}`);
}

/**
 * Edges of a one-layer formation: leader–follower, then the pairs of followers that are
 * neighbours, i.e. no farther apart than the spacing (every pair without `offsets`).
 * @param {string[]} ids - the leader first
 * @param {Array<[number, number]>} [offsets] - the shape's offsets, by id's index
 * @param {number} [spacing]
 */
export function presetEdges(ids, offsets = null, spacing = Infinity) {
  const [leader, ...followers] = ids;
  const edges = followers.map((f) => [leader, f]);
  const near = (a, b) =>
    !offsets ||
    Math.hypot(offsets[a][0] - offsets[b][0], offsets[a][1] - offsets[b][1]) <= spacing * 1.001;
  for (let a = 1; a < ids.length; a += 1) {
    for (let b = a + 1; b < ids.length; b += 1) if (near(a, b)) edges.push([ids[a], ids[b]]);
  }
  return edges;
}

/**
 * μ^(n) as in the paper's examples: 1 on a UAV's edges to its leader or its own followers,
 * 0.01 on its edges to peers, 0 on edges it is not part of.
 */
export function defaultWeights(uavs, edges) {
  const leaderOf = Object.fromEntries(uavs.map((u) => [u.id, u.leader ?? null]));
  return uavs.map((u) =>
    edges.map(([a, b]) => {
      if (a !== u.id && b !== u.id) return 0;
      const other = a === u.id ? b : a;
      return leaderOf[u.id] === other || leaderOf[other] === u.id ? 1 : 0.01;
    }),
  );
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
export function applyPreset(
  scenario,
  preset,
  { spacing = 10, orientation = 'north', count: wanted } = {},
) {
  const current = scenario.uavs;
  const root = current.find((u) => !u.leader) ?? current[0];
  const others = current.filter((u) => u !== root);
  const count = presetCount(preset, current.length, wanted ?? current.length);
  const template = (j) =>
    others[j - 1] ?? {
      id: `f${j}`,
      role: 'follower',
      start: root.start,
      target: root.target,
      body_radius_m: root.body_radius_m ?? 0.5,
      weights: null,
      edge_weights: [],
    };
  const members = [root, ...Array.from({ length: count - 1 }, (_, j) => template(j + 1))];
  const ids = uniqueIds(members.map((u) => u.id));
  let uavs;
  let offsets = null; // the shape's, for its neighbour edges ("starts" has no shape)
  if (preset === 'starts') {
    uavs = members.map((u, j) => ({
      ...u,
      id: ids[j],
      target: [
        round(root.target[0] + u.start[0] - root.start[0]),
        round(root.target[1] + u.start[1] - root.start[1]),
        u.target[2],
      ],
    }));
  } else {
    const { right, forward } = axes(orientation, root);
    const place = (p, [r, f]) => [
      round(p[0] + r * right[0] + f * forward[0]),
      round(p[1] + r * right[1] + f * forward[1]),
      p[2],
    ];
    offsets = shapeOffsets(preset, count, spacing);
    uavs = members.map((u, j) => {
      const off = offsets[j];
      return { ...u, id: ids[j], start: place(root.start, off), target: place(root.target, off) };
    });
  }
  uavs = uavs.map((u, j) => ({
    ...u,
    role: j === 0 ? 'leader' : 'follower',
    leader: j === 0 ? null : ids[0],
  }));
  const edges = offsets ? presetEdges(ids, offsets, spacing) : presetEdges(ids);
  const weights = defaultWeights(uavs, edges);
  uavs = uavs.map((u, j) => ({ ...u, edge_weights: weights[j] }));
  return { ...scenario, uavs, formation: { ...scenario.formation, edges, reference: null } };
}

function uniqueIds(ids) {
  const seen = new Set();
  return ids.map((id, j) => {
    let out = id;
    let k = j;
    while (seen.has(out)) {
      k += 1;
      out = `f${k}`;
    }
    seen.add(out);
    return out;
  });
}
