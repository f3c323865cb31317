/**
 * The scenario editor's side panel: map window, altitude band, terrain (with DEM upload),
 * obstacles, UAVs, formation (presets and the edge/weight table), budget, and the run buttons.
 * Every input is bound to the scenario (dom.bound); validation problems show next to the input
 * whose loc they name (or the row/section that holds it), as the operator edits. The panel is
 * one lit-html template rendered again on every change of what it shows.
 */
import { describe, get, post } from './api.js';
import { bound, field, html, nothing, progressBar, render, uploadWithBar } from './dom.js';
import { applyPreset, defaultWeights, MAX_UAVS, PRESETS, presetCount } from './formation.js';
import { colorOf } from './palette.js';
import { cancel, finishNow, replan, run } from './runs.js';
import { autoReplan, budget, finishable, liveJobs, replanOk, setAutoReplan } from './runstate.js';
import { editScenario, on, state } from './state.js';
import { owner } from './validation.js';

let root = null;
let dems = [];
/** The DEM upload's progress ({fraction, text}), its outcome ({detail} or {error}), or null. */
let uploadState = null;
/** The formation preset's controls (not part of the scenario until Apply). */
const formation = {
  preset: Object.keys(PRESETS)[0],
  spacing: 10,
  orientation: 'north',
  count: null,
};

const section = (title, ...content) =>
  html`<details class="section" open><summary>${title}</summary>${content}</details>`;
const row = (...content) => html`<div class="row">${content}</div>`;
const err = (loc) => html`<span class="err" data-for=${loc}></span>`;
const off = () => Boolean(state.viewing);

function generalSection(s) {
  return section(
    'Scenario',
    field('Name', ['name'], { type: 'text' }),
    row(
      field('x min', ['window', 'x_min_m'], { unit: 'm' }),
      field('x max', ['window', 'x_max_m'], { unit: 'm' }),
    ),
    row(
      field('y min', ['window', 'y_min_m'], { unit: 'm' }),
      field('y max', ['window', 'y_max_m'], { unit: 'm' }),
    ),
    err('window'),
    row(
      field('h min', ['altitude', 'h_min_m'], { unit: 'm AGL', min: 0 }),
      field('h max', ['altitude', 'h_max_m'], { unit: 'm AGL', min: 0 }),
    ),
    err('altitude'),
    row(
      field('Safety clearance dₛ', ['safety_clearance_m'], { unit: 'm', min: 0 }),
      field('Waypoints K', ['waypoints'], { step: 1, min: 1, max: 50 }),
    ),
    field('Safety model', ['safety', 'mode'], {
      options: [
        ['field', 'field: margins along the whole flight (flies)'],
        ['paper', 'paper: waypoint checks, soft dₛ (reproduction only)'],
      ],
    }),
    field('Reference speed ν_ref', ['nu_ref_mps'], { unit: 'm/s', min: 0 }),
    originRow(s),
  );
}

/** The last derived origin shown: {key: the DEM and window it is of, text}. */
let derivedOrigin = { key: null, text: '' };

/** The geographic origin: editable for a flat map (it places the tangent plane); for a DEM in
 * its CRS it follows from the DEM's projection, so it is shown read-only, as the exports and the
 * drones will use it (POST /api/scenarios/where at the local origin). */
function originRow(s) {
  if (s.terrain.kind === 'geotiff' && s.terrain.units === 'crs') {
    const key = JSON.stringify([s.terrain, s.window]);
    if (derivedOrigin.key !== key) {
      // asked once per DEM and window, not at every render
      derivedOrigin = { key, text: 'Origin: from the DEM’s projection…' };
      const body = { terrain: s.terrain, window: s.window };
      Promise.all([
        post('/api/scenarios/where', { ...body, points: [[0, 0]] }),
        post('/api/scenarios/placement', body),
      ])
        .then(([[p], placed]) => {
          derivedOrigin = {
            key,
            text: `Origin (0, 0): ${p.lat_deg.toFixed(6)}°, ${p.lon_deg.toFixed(6)}°, from the DEM’s projection (read-only). The DEM is ${placed.frame}; ${placed.heights}.`,
          };
        })
        .catch(() => {
          derivedOrigin = {
            key,
            text: 'Origin: from the DEM’s projection (the DEM is not readable yet)',
          };
        })
        .finally(draw);
    }
    return html`<p class="hint" id="derived-origin">${derivedOrigin.text}</p>`;
  }
  if (!s.geo_origin || s.terrain.kind === 'geotiff') return nothing; // DEM pixels: no geography
  return row(
    field('Origin lat', ['geo_origin', 'lat_deg'], { unit: '°', width: '10em' }),
    field('Origin lon', ['geo_origin', 'lon_deg'], { unit: '°', width: '10em' }),
  );
}

function chooseTerrain(e) {
  editScenario(
    (sc) => {
      sc.terrain =
        e.target.value === 'flat'
          ? { kind: 'flat', elevation_m: 0 }
          : {
              kind: 'geotiff',
              path: dems[0]?.file_name ?? '',
              origin: dems[0] ? [dems[0].bounds[0], dems[0].bounds[1]] : [0, 0],
              units: 'crs',
            };
    },
    { structure: true },
  );
}

function terrainSection(s) {
  const t = s.terrain;
  const kind = html`<label class="field"><span class="name">Terrain</span><select
      aria-label="Terrain kind" data-loc="terrain" ?disabled=${off()} @change=${chooseTerrain}>
      <option value="flat" .selected=${t.kind === 'flat'}>Flat ground</option>
      <option value="geotiff" .selected=${t.kind === 'geotiff'}>DEM (GeoTIFF)</option>
    </select>${err('terrain')}</label>`;
  let body;
  if (t.kind === 'flat') {
    body = field('Ground elevation', ['terrain', 'elevation_m'], { unit: 'm AMSL' });
  } else {
    const names = new Map(
      dems.map((d) => [
        d.file_name,
        `${d.original_name} (${d.size[0]}×${d.size[1]}, ${d.resolution_m[0].toFixed(2)} m)`,
      ]),
    );
    if (t.path && !names.has(t.path)) names.set(t.path, t.path);
    const unit = t.units === 'pixels' ? 'px' : 'm';
    body = [
      field('DEM file', ['terrain', 'path'], { options: [...names.entries()] }),
      tilesField(t),
      html`<button type="button" id="fit-window" ?disabled=${off()} @click=${fitWindowToDem}
        title="Make the map window the whole DEM and its tiles (the origin moves to their corner)">Fit window to DEM</button>`,
      row(
        field('Origin E', ['terrain', 'origin', 0], { unit, width: '9em' }),
        field('Origin N', ['terrain', 'origin', 1], { unit, width: '9em' }),
      ),
      err('terrain.origin'),
      field('Units', ['terrain', 'units'], {
        options: [
          ['crs', 'DEM CRS metres'],
          ['pixels', 'pixels (authors’ code)'],
        ],
      }),
    ];
  }
  const file = html`<label class="field"><span class="name">Upload DEM</span><input type="file" id="dem-file"
    accept=".tif,.tiff,image/tiff" aria-label="Upload a DEM (GeoTIFF)" ?disabled=${off()}
    @change=${(e) => e.target.files[0] && uploadDem(e.target.files[0])}></label>`;
  let progress = nothing;
  if (uploadState?.error) progress = html`<p class="err" role="alert">${uploadState.error}</p>`;
  else if (uploadState) {
    progress = html`${progressBar(uploadState.fraction, uploadState.text, 'DEM upload')}${
      uploadState.detail
        ? html`<p class="hint" id="dem-upload-detail" role="status">${uploadState.detail}</p>`
        : nothing
    }`;
  }
  return section('Terrain', kind, body, file, progress);
}

/** The stored DEMs in the DEM file's CRS, each a tick box: ticked, it is one of the
 * scenario's ``terrain.tiles``, used with the DEM file as one surface (gpso.terrain mosaics
 * them). Tiles the scenario names that are not stored stay listed, ticked, so that the
 * problem the server names for them has a place. */
function tilesField(t) {
  const main = dems.find((d) => d.file_name === t.path);
  const tiles = t.tiles ?? [];
  const same = main ? dems.filter((d) => d.file_name !== t.path && d.crs === main.crs) : [];
  const rows = [
    ...same.map((d) => [d.file_name, `${d.original_name} (${d.size[0]}×${d.size[1]})`]),
    ...tiles.filter((n) => !same.some((d) => d.file_name === n)).map((n) => [n, n]),
  ];
  if (rows.length === 0) return nothing;
  return html`<fieldset class="tiles" data-loc="terrain.tiles"><legend>Tiles used with it</legend>
    ${rows.map(
      ([name, label]) => html`<label class="check"><input type="checkbox" data-tile=${name}
        .checked=${tiles.includes(name)} ?disabled=${off()}
        @change=${(e) => toggleTile(name, e.target.checked)}> ${label}</label>`,
    )}
    <p class="hint">Stored DEMs in the same CRS, one surface with the DEM file (neighbouring
      SRTM tiles, say).</p>${err('terrain.tiles')}</fieldset>`;
}

function toggleTile(name, on) {
  editScenario(
    (s) => {
      const tiles = (s.terrain.tiles ?? []).filter((n) => n !== name);
      s.terrain = { ...s.terrain, tiles: on ? [...tiles, name] : tiles };
    },
    { structure: true },
  );
}

async function uploadDem(file) {
  try {
    const sending = uploadWithBar('/api/dems', file, (st) => {
      uploadState = st;
      draw();
    });
    const info = await sending;
    uploadState = {
      fraction: 1,
      text: `${file.name}: stored`,
      detail:
        `${file.name}: ${info.size[0]} × ${info.size[1]} cells of ${info.resolution_m[0].toFixed(2)} m, ground ${info.min_m.toFixed(0)}–${info.max_m.toFixed(0)} m; ${info.heights}. ` +
        'The map window stays as it was, centred on the DEM; “Fit window to DEM” uses all of it.',
    };
    dems = await get('/api/dems');
    const [left, bottom, right, top] = info.bounds;
    const [perX, perY] = metresPerUnit(info);
    // The window (and everything placed in it) keeps its size and place in the local frame; the
    // origin (in the DEM's CRS: degrees for SRTM-like DEMs) puts it over the middle of the DEM.
    editScenario(
      (s) => {
        const w = s.window;
        const origin = [
          (left + right) / 2 - (w.x_min_m + w.x_max_m) / 2 / perX,
          (bottom + top) / 2 - (w.y_min_m + w.y_max_m) / 2 / perY,
        ];
        s.terrain = {
          kind: 'geotiff',
          path: info.file_name,
          origin: origin.map((v) => Math.round(v * 100) / 100),
          units: 'crs',
        };
      },
      { structure: true },
    );
  } catch (e) {
    uploadState = { error: `DEM refused: ${describe(e)}` };
    draw();
  }
}

/** Local metres per unit of a stored DEM's CRS, east and north (at its centre): 1 for a
 * UTM-like grid, whose scale within 1e-3 of 1 the planner keeps (gpso.terrain.placement);
 * else metres on the ground: about 111 km for degrees. */
export function metresPerUnit(dem) {
  const [left, bottom, right, top] = dem.bounds;
  const [width, height] = dem.size;
  const per = [
    dem.resolution_m[0] / ((right - left) / width),
    dem.resolution_m[1] / ((top - bottom) / height),
  ];
  return per.every((k) => Math.abs(k - 1) <= 1e-3) ? [1, 1] : per;
}

/** The operator's explicit choice: the map window becomes the whole extent of the DEM and
 * its tiles. */
function fitWindowToDem() {
  const t = state.scenario.terrain;
  const dem = dems.find((d) => d.file_name === t.path);
  if (!dem) return;
  const parts = [dem, ...dems.filter((d) => (t.tiles ?? []).includes(d.file_name))];
  const left = Math.min(...parts.map((d) => d.bounds[0]));
  const bottom = Math.min(...parts.map((d) => d.bounds[1]));
  const right = Math.max(...parts.map((d) => d.bounds[2]));
  const top = Math.max(...parts.map((d) => d.bounds[3]));
  const [perX, perY] = metresPerUnit(dem);
  // A DEM warped into metres (not a UTM-like grid) is not a rectangle in the local plane: keep
  // the window 1 % inside it.
  const inside = perX === 1 && perY === 1 ? 1 : 0.99;
  editScenario(
    (s) => {
      s.terrain = { ...s.terrain, origin: [left, bottom], units: 'crs' };
      s.window = {
        x_min_m: 0,
        y_min_m: 0,
        x_max_m: Math.min((right - left) * perX * inside, 100000),
        y_max_m: Math.min((top - bottom) * perY * inside, 100000),
      };
    },
    { structure: true },
  );
}

/** The next free name "<prefix><n>" among `names`, from n. */
export function freeName(names, prefix, n) {
  let k = n;
  while (names.includes(`${prefix}${k}`)) k += 1;
  return `${prefix}${k}`;
}

/** A new obstacle in the middle of the window, 1/25 of its width across, with a free name. */
export function addObstacle(sc) {
  const w = sc.window;
  const r = Math.max((w.x_max_m - w.x_min_m) / 25, 1);
  sc.obstacles.push({
    name: freeName(
      sc.obstacles.map((o) => o.name),
      'c',
      sc.obstacles.length + 1,
    ),
    x: (w.x_min_m + w.x_max_m) / 2,
    y: (w.y_min_m + w.y_max_m) / 2,
    radius_m: Math.round(r * 10) / 10,
  });
}

function obstacleSection(s) {
  const rows = s.obstacles.map(
    (o, k) => html`<tr data-loc=${`obstacles[${k}]`}>
        <td>${bound(['obstacles', k, 'name'], { type: 'text', label: `obstacle ${k + 1} name`, width: '5em' })}</td>
        <td>${bound(['obstacles', k, 'x'], { label: `${o.name} x (m)` })}</td>
        <td>${bound(['obstacles', k, 'y'], { label: `${o.name} y (m)` })}</td>
        <td>${bound(['obstacles', k, 'radius_m'], { label: `${o.name} radius (m)`, min: 0 })}</td>
        <td><button class="icon" type="button" aria-label=${`delete obstacle ${o.name}`} ?disabled=${off()}
          @click=${() => editScenario((sc) => sc.obstacles.splice(k, 1), { structure: true })}>✕</button></td>
      </tr>
      <tr class="err-row"><td colspan="5">${err(`obstacles[${k}]`)}</td></tr>`,
  );
  return section(
    `Obstacles (${s.obstacles.length})`,
    html`<table class="grid compact"><thead><tr><th>Name</th><th>x (m)</th><th>y (m)</th>
      <th>radius (m)</th><th></th></tr></thead><tbody>${rows}</tbody></table>`,
    html`<button type="button" ?disabled=${off()}
      @click=${() => editScenario(addObstacle, { structure: true })}>+ Add obstacle</button>`,
  );
}

/** A new follower of the top leader, shifted from it by 1/40 of the window, with a free id. */
export function addUav(sc) {
  const lead = sc.uavs.find((u) => !u.leader) ?? sc.uavs[0];
  const shift = Math.max((sc.window.x_max_m - sc.window.x_min_m) / 40, 1);
  sc.uavs.push({
    ...structuredClone(lead),
    id: freeName(
      sc.uavs.map((u) => u.id),
      'f',
      sc.uavs.length,
    ),
    role: 'follower',
    leader: lead.id,
    weights: null,
    start: [lead.start[0] + shift, lead.start[1] - shift, lead.start[2]],
    target: [lead.target[0] + shift, lead.target[1] - shift, lead.target[2]],
    edge_weights: sc.formation.edges.map(() => 0),
  });
}

/** UAV n gone: its edges and their weights go with it, its followers follow its leader. */
export function removeUav(sc, n) {
  const [gone] = sc.uavs.splice(n, 1);
  const keep = sc.formation.edges.map(([a, b]) => a !== gone.id && b !== gone.id);
  sc.formation.edges = sc.formation.edges.filter((_, j) => keep[j]);
  for (const u of sc.uavs) {
    u.edge_weights = u.edge_weights.filter((_, j) => keep[j]);
    if (u.leader === gone.id) {
      u.leader = gone.leader ?? null;
      u.role = u.leader ? 'follower' : 'leader';
    }
  }
  if (sc.formation.reference) delete sc.formation.reference[gone.id];
}

/** UAV n follows `leader` (null: the top), its role following. */
export function setLeader(sc, n, leader) {
  sc.uavs[n].leader = leader;
  sc.uavs[n].role = leader ? 'follower' : 'leader';
}

function uavSection(s) {
  const ids = s.uavs.map((u) => u.id);
  const rows = s.uavs.map((u, n) => {
    const leaders = [['', '— (top)'], ...ids.filter((id) => id !== u.id).map((id) => [id, id])];
    const choose = (e) =>
      editScenario((sc) => setLeader(sc, n, e.target.value || null), { structure: true });
    const point = (end) =>
      html`<div class="point"><span title=${end} aria-hidden="true">${end === 'start' ? '●' : '■'}</span>${[
        0, 1, 2,
      ].map((i) => bound(['uavs', n, end, i], { label: `${u.id} ${end} ${'xyz'[i]} (m)` }))}</div>`;
    return html`<tr data-loc=${`uavs[${n}]`}>
          <td><span class="swatch" style=${`background:${colorOf(n)}`}></span>${bound(
            ['uavs', n, 'id'],
            { type: 'text', label: `UAV ${n + 1} id`, width: '4.5em' },
          )}</td>
          <td><select aria-label=${`${u.id} leader`} data-loc=${`uavs[${n}].leader`} ?disabled=${off()} @change=${choose}>
            ${leaders.map(([v, t]) => html`<option value=${v} .selected=${(u.leader ?? '') === v}>${t}</option>`)}
          </select></td>
          <td>${point('start')}${point('target')}</td>
          <td><button class="icon" type="button" aria-label=${`delete UAV ${u.id}`} ?disabled=${off() || s.uavs.length === 1}
            @click=${() => editScenario((sc) => removeUav(sc, n), { structure: true })}>✕</button></td>
        </tr>
        <tr class="err-row"><td colspan="4">${err(`uavs[${n}]`)}</td></tr>`;
  });
  return section(
    `UAVs (${s.uavs.length})`,
    html`<p class="hint">Start ● and target ■ in local metres; z is the height above ground (AGL). Wider
      tables scroll sideways; the panel widens from its lower-right corner.</p>`,
    html`<div class="scroll" tabindex=${off() ? 0 : nothing}><table class="grid compact"><thead><tr><th>Id</th><th>Follows</th>
      <th>Start ● / target ■: x, y, z (m)</th><th></th></tr></thead><tbody>${rows}</tbody></table></div>`,
    err('uavs'),
    html`<button type="button" ?disabled=${off()}
      @click=${() => editScenario(addUav, { structure: true })}>+ Add UAV</button>`,
  );
}

/** What applying a preset changes in the UAV list, said for the confirmation ('' if nothing). */
export function presetChange(before, after) {
  const added = after.slice(before.length);
  const removed = before.filter((id) => !after.includes(id));
  const many = (n) => `${n} UAV${n > 1 ? 's' : ''}`;
  return [
    added.length ? `add ${many(added.length)} (${added.join(', ')})` : '',
    removed.length ? `remove ${many(removed.length)} (${removed.join(', ')})` : '',
  ]
    .filter(Boolean)
    .join(' and ');
}

function applyFormation() {
  // A preset that adds or removes UAVs says which, and asks first.
  const before = state.scenario.uavs.map((u) => u.id);
  const next = applyPreset(state.scenario, formation.preset, {
    spacing: formation.spacing,
    orientation: formation.orientation,
    count: formationCount(),
  });
  const change = presetChange(
    before,
    next.uavs.map((u) => u.id),
  );
  const label = PRESETS[formation.preset].label;
  if (change && !window.confirm(`${label}: this will ${change}. Go ahead?`)) return;
  formation.count = null; // the count follows the scenario's again
  editScenario(
    (sc) => {
      Object.assign(sc, next);
    },
    { structure: true },
  );
}

/** The UAV count a preset gets: its own when it fixes one, else the operator's. */
const countFixed = () => Boolean(PRESETS[formation.preset].count) || formation.preset === 'starts';
const formationCount = () =>
  countFixed()
    ? presetCount(formation.preset, state.scenario.uavs.length)
    : (formation.count ?? state.scenario.uavs.length);

function formationSection(s) {
  const set = (key, read) => (e) => {
    formation[key] = read(e.target);
    draw();
  };
  const ids = s.uavs.map((u) => u.id);
  const idOptions = (value) =>
    ids.map((id) => html`<option value=${id} .selected=${id === value}>${id}</option>`);
  const setEnd = (j, end) => (e) =>
    editScenario((sc) => {
      sc.formation.edges[j][end] = e.target.value;
    });
  const deleteEdge = (j) =>
    editScenario(
      (sc) => {
        sc.formation.edges.splice(j, 1);
        for (const u of sc.uavs) u.edge_weights.splice(j, 1);
      },
      { structure: true },
    );
  const rows = s.formation.edges.map(
    ([a, b], j) => html`<tr data-loc=${`formation.edges[${j}]`}>
        <td><select aria-label=${`edge ${j + 1} head`} ?disabled=${off()} @change=${setEnd(j, 0)}>${idOptions(a)}</select></td>
        <td><select aria-label=${`edge ${j + 1} tail`} ?disabled=${off()} @change=${setEnd(j, 1)}>${idOptions(b)}</select></td>
        ${s.uavs.map(
          (u, n) =>
            html`<td>${bound(['uavs', n, 'edge_weights', j], { label: `μ of ${u.id} on edge ${a}–${b}`, min: 0, width: '4.6em' })}</td>`,
        )}
        <td><button class="icon" type="button" aria-label=${`delete edge ${a}–${b}`} ?disabled=${off()}
          @click=${() => deleteEdge(j)}>✕</button></td>
      </tr>
      <tr class="err-row"><td colspan=${3 + s.uavs.length}>${err(`formation.edges[${j}]`)}</td></tr>`,
  );
  const addEdge = () =>
    editScenario(
      (sc) => {
        sc.formation.edges.push([sc.uavs[0].id, sc.uavs[Math.min(1, sc.uavs.length - 1)].id]);
        for (const u of sc.uavs) u.edge_weights.push(0);
      },
      { structure: true },
    );
  const resetWeights = () =>
    editScenario(
      (sc) => {
        defaultWeights(sc.uavs, sc.formation.edges).forEach((w, n) => {
          sc.uavs[n].edge_weights = w;
        });
      },
      { structure: true },
    );
  return section(
    'Formation',
    html`<div class="row">
      <select aria-label="Formation preset" id="formation-preset" ?disabled=${off()} @change=${set('preset', (el) => el.value)}>
        ${Object.entries(PRESETS).map(([k, p]) => html`<option value=${k} .selected=${k === formation.preset}>${p.label}</option>`)}
      </select>
      <label class="inline">UAVs <input type="number" min="2" max=${MAX_UAVS} step="1" aria-label="Formation UAVs"
        id="formation-count" style="width:4em" ?disabled=${off() || countFixed()} .value=${String(formationCount())}
        @input=${set('count', (el) => Number(el.value))}></label>
      <label class="inline">spacing <input type="number" min="0" step="any" aria-label="Formation spacing (m)"
        id="formation-spacing" ?disabled=${off()} .value=${String(formation.spacing)}
        @input=${set('spacing', (el) => Number(el.value))}> m</label>
      <select aria-label="Formation orientation" ?disabled=${off()} @change=${set('orientation', (el) => el.value)}>
        <option value="north" .selected=${formation.orientation === 'north'}>north-up (as the paper)</option>
        <option value="track" .selected=${formation.orientation === 'track'}>along the leader’s track</option>
      </select>
      <button type="button" id="apply-formation" ?disabled=${off()} @click=${applyFormation}>Apply</button>
    </div>`,
    html`<p class="hint">Edges of the formation graph and each UAV’s weight vector μ⁽ⁿ⁾ (one column per UAV).</p>`,
    html`<div class="scroll" tabindex=${off() ? 0 : nothing}><table class="grid compact"><thead><tr><th>From</th><th>To</th>
      ${s.uavs.map((u) => html`<th>μ ${u.id}</th>`)}<th></th></tr></thead><tbody>${rows}</tbody></table></div>`,
    err('formation'),
    row(
      html`<button type="button" ?disabled=${off()} @click=${addEdge}>+ Add edge</button>`,
      html`<button type="button" ?disabled=${off()} @click=${resetWeights}>Default weights</button>`,
    ),
  );
}

function chooseBudget(e) {
  budget.preset = e.target.value;
  if (budget.preset === 'paper') {
    editScenario(
      (sc) => {
        for (const loop of ['outer', 'inner'])
          Object.assign(sc.pso[loop], { particles: 150, iterations: 100 });
      },
      { structure: true },
    );
  } else {
    draw();
  }
}

function budgetSection() {
  const loop = (who, key) =>
    row(
      field(`${who} particles`, ['pso', key, 'particles'], { step: 1, min: 2 }),
      field(`${who} iterations`, ['pso', key, 'iterations'], { step: 1, min: 1 }),
      field(`${who} patience`, ['pso', key, 'patience'], { step: 1, min: 0, unit: 'iterations' }),
      field(`${who} tolerance`, ['pso', key, 'tolerance'], { step: 0.0001, min: 0, max: 1 }),
    );
  const choice = (value, text) =>
    html`<option value=${value} .selected=${budget.preset === value}>${text}</option>`;
  return section(
    'Budget and runs',
    html`<label class="field"><span class="name">Budget</span><select id="budget-preset" aria-label="Budget preset"
      ?disabled=${off()} @change=${chooseBudget}>
      ${choice('quick', 'Quick (warm-started, patience; ~3 % of the paper’s work)')}
      ${choice('paper', 'Paper: outer 150×100, inner 150×100')}
      ${choice('custom', 'Custom (below)')}
    </select></label>`,
    budget.preset !== 'quick'
      ? [loop('Leader (outer loop)', 'outer'), loop('Followers (inner loop)', 'inner')]
      : nothing,
    row(
      field('Seed', ['seed'], { step: 1, min: 0 }),
      field('Trials', ['trials'], { step: 1, min: 1 }),
    ),
  );
}

/** Why Run is off ('' when it is on): a job's scenario on show, or the scenario's problems. */
export function runBlocked(viewing, problems) {
  if (viewing) return 'Viewing a job’s scenario: “Edit a copy” to change or plan it.';
  const n = problems.length;
  if (!n) return '';
  const listed = problems.slice(0, 3).map((p) => p.message);
  return `Fix ${n === 1 ? 'the problem' : `the ${n} problems`} first: ${listed.join('; ')}${n > 3 ? '; …' : ''}`;
}

/** The actions, always in view at the foot of the panel: Run and Compare (off while the scenario
 * has problems, with the reason beside them), Cancel for the newest live job and, for a running
 * GPSO job, Finish now (keep its best plan so far). */
function runBar() {
  const why = runBlocked(state.viewing, state.problems);
  const live = liveJobs();
  const newest = live[0];
  return html`<div class="runbar" id="run-bar" role="group" aria-label="Run">
    <button class="primary" type="button" id="run-gpso" ?disabled=${Boolean(why)}
      @click=${() => run({ algorithms: ['gpso'] })}>Run GPSO</button>
    <button type="button" id="run-compare" ?disabled=${Boolean(why)}
      @click=${() => run({ algorithms: ['gpso', 'rigid', 'independent'] })}>Compare GPSO · rigid · independent</button>
    <button type="button" id="run-cancel" ?hidden=${!newest} @click=${() => newest && cancel(newest.id)}>${
      newest ? `Cancel ${newest.algorithm} ${newest.id.slice(0, 8)}` : 'Cancel'
    }</button>
    <button type="button" id="run-finish" title="Stop now and keep the best plan so far"
      ?hidden=${!(newest && finishable(newest))} @click=${() => newest && finishNow(newest.id)}>Finish now</button>
    <button type="button" id="run-replan" title="Plan the edited scenario again, seeded with the plan on show"
      ?disabled=${!replanOk()} @click=${replan}>Replan</button>
    <label class="inline" title="Replan on every dropped drag of an obstacle, start or target"><input type="checkbox"
      id="auto-replan" ?disabled=${off()} .checked=${autoReplan()} @change=${(e) => setAutoReplan(e.target.checked)}> auto</label>
    <p class="hint" id="run-why" aria-live="polite">${why}</p>
  </div>`;
}

/** The panel as it is now. */
function draw() {
  const s = state.scenario;
  if (!s || !root) return;
  render(
    html`${
      state.viewing
        ? html`<p class="hint read-only" id="read-only-note">Read-only: the scenario the job on show was planned with. “Edit a copy” (above the map) to change it.</p>`
        : nothing
    }<ul class="problems" id="editor-problems" aria-live="polite"></ul>
      ${generalSection(s)}${terrainSection(s)}${obstacleSection(s)}${uavSection(s)}
      ${formationSection(s)}${budgetSection()}${runBar()}`,
    root,
  );
  showProblems();
}

/** Mark each problem at its input (or the nearest row/section holding it); the rest in a list. */
function showProblems() {
  for (const el of root.querySelectorAll('[aria-invalid]')) el.removeAttribute('aria-invalid');
  for (const el of root.querySelectorAll('.err')) el.textContent = '';
  const slots = new Map(
    [...root.querySelectorAll('.err[data-for]')].map((el) => [el.dataset.for, el]),
  );
  const inputs = [...root.querySelectorAll('[data-loc]')];
  const summary = root.querySelector('#editor-problems');
  summary.replaceChildren();
  for (const p of state.problems) {
    // The field itself, or every field of the part the problem is about (both ends of the
    // altitude band for "the floor must be below the ceiling").
    const inside = (loc) =>
      loc === p.loc || (p.loc && (loc.startsWith(`${p.loc}.`) || loc.startsWith(`${p.loc}[`)));
    for (const el of inputs.filter((i) => inside(i.dataset.loc)))
      el.setAttribute('aria-invalid', 'true');
    const slot = owner(p.loc, [...slots.keys()]);
    const said = p.message;
    if (slot !== null) {
      const el = slots.get(slot);
      el.textContent = el.textContent ? `${el.textContent}; ${said}` : said;
      el.title = p.loc; // the field path, as REST clients see it
    } else {
      const li = document.createElement('li');
      li.title = p.loc;
      li.textContent = said;
      summary.append(li);
    }
  }
}

/** The DEMs the server has, for the terrain's file list. */
export async function refreshDems() {
  try {
    dems = await get('/api/dems');
  } catch {
    dems = [];
  }
  draw();
}

/** Draw the editor into `el` and keep it drawn as the scenario, its problems and the jobs change. */
export function mount(el) {
  root = el;
  for (const topic of ['scenario', 'viewing', 'problems', 'jobs', 'plan']) on(topic, draw);
  draw();
}
