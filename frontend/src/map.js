/**
 * The 2-D map: Leaflet with CRS.Simple, so that a map unit is a local metre (lat = y north,
 * lng = x east). The backdrop is the terrain's hillshade over exactly the map window (POST
 * /api/scenarios/terrain.png) or a metre grid for flat ground, over the operator's basemap
 * imagery when one is chosen (basemap.js; the hillshade then multiplies onto it). Obstacles are circles with a
 * draggable centre and a radius handle; each UAV has a draggable start (●) and target (■).
 * A plan on show is drawn over it: per-UAV paths, numbered waypoints, obstacle safety rings, and
 * where each margin of its safety certificate is smallest. While a GPSO job runs from this
 * editor, its best plan so far is drawn dashed and redrawn as it improves (anytime plans).
 */
import L from 'leaflet';
import 'leaflet/dist/leaflet.css';
import { describe, post } from './api.js';
import { basemapChoice, basemapProblem, onBasemapChange } from './basemap.js';
import { freshness } from './freshness.js';
import { placeLabels } from './labels.js';
import { colorOf } from './palette.js';
import { editScenario, on, state } from './state.js';
import { problemsAt } from './validation.js';
import { element, html, nothing, progressBar, render } from './dom.js';
import { cancel, finishNow } from './runs.js';
import { finishable, liveJobs, progressText } from './runstate.js';

let map = null;
let mapEl = null;
let backdrop = null;
let editLayer = null;
let planLayer = null;
let liveLayer = null;
let flightLayer = null;
let legendControl = null;
let liveNote = null;
let progressStrip = null;
let reliefLegend = null;
let problemList = null;
let readout = null;
/** Editable markers by the loc their problems name ("uavs[2].start", "obstacles[0]"). */
const markers = new Map();
let dragging = false;
let backdropKey = null;
let backdropUrl = null;
let backdropTimer = null;
let framedWindow = null;
let imagery = null; // { overlay, url } of the basemap on show

const ll = (x, y) => L.latLng(y, x);
/** A drag's edit, once the marker is dropped ("auto" replanning replans on these). */
const DRAG = { source: 'drag', committed: true };
const round = (v) => Math.round(v * 100) / 100;

function icon(kind, color, label) {
  const cls = `marker ${kind}`;
  return L.divIcon({
    className: '',
    iconSize: [0, 0],
    html: `<div class="${cls}" style="--c:${color}"><span>${label}</span></div>`,
  });
}

/** The terrain backdrop (and the basemap), fetched again only when the terrain, the window or
 * the basemap changes. */
async function drawBackdrop(s) {
  const { id } = basemapChoice();
  const contour = contourInterval();
  const key = JSON.stringify([s.terrain, s.window, s.geo_origin, id, contour]);
  if (key === backdropKey) return;
  backdropKey = key;
  const w = s.window;
  const bounds = L.latLngBounds(ll(w.x_min_m, w.y_min_m), ll(w.x_max_m, w.y_max_m));
  backdrop.clearLayers();
  dropImagery();
  L.rectangle(bounds, { color: '#333', weight: 1, fill: false, interactive: false }).addTo(
    backdrop,
  );
  if (s.terrain.kind === 'flat') drawGrid(w);
  const wkey = JSON.stringify(s.window);
  if (wkey !== framedWindow) {
    framedWindow = wkey;
    // The operator's own view of this window comes back after a reload; else the window.
    const kept = keptView(wkey);
    if (kept) map.setView(kept.center, kept.zoom, { animate: false });
    else map.fitBounds(bounds.pad(0.05), { animate: false });
  }
  if (s.terrain.kind === 'flat') drawLegend(null);
  if (s.terrain.kind === 'flat' && !id) return;
  // Pictures are fetched once the window or terrain stops changing (e.g. while typing).
  clearTimeout(backdropTimer);
  await new Promise((r) => {
    backdropTimer = setTimeout(r, 200);
  });
  if (key !== backdropKey) return; // changed meanwhile
  const placed = { terrain: s.terrain, window: s.window, geo_origin: s.geo_origin ?? undefined };
  const [shade, photo] = await Promise.allSettled([
    s.terrain.kind === 'flat'
      ? null
      : post(
          '/api/scenarios/terrain.png',
          { terrain: s.terrain, window: s.window, contour_m: contour },
          { as: 'response' },
        ),
    id ? post(`/api/basemaps/${id}/window.png?size=1024`, placed, { as: 'blob' }) : null,
  ]);
  if (key !== backdropKey) return;
  if (shade.status === 'fulfilled' && shade.value) {
    const span = (shade.value.headers.get('X-Heights-M') ?? '').split(',').map(Number);
    const blob = await shade.value.blob();
    if (key !== backdropKey) return;
    drawLegend(span.length === 2 && span.every(Number.isFinite) ? span : null);
    if (backdropUrl) URL.revokeObjectURL(backdropUrl);
    backdropUrl = URL.createObjectURL(blob);
    L.imageOverlay(backdropUrl, bounds, { interactive: false, className: 'terrain' })
      .addTo(backdrop)
      .bringToBack();
  } else if (shade.status === 'rejected') {
    drawGrid(w);
    document.getElementById('status').textContent = `terrain not shown: ${describe(shade.reason)}`;
  }
  if (photo.status === 'fulfilled' && photo.value) {
    const url = URL.createObjectURL(photo.value);
    const overlay = L.imageOverlay(url, bounds, {
      interactive: false,
      className: 'basemap',
      opacity: basemapChoice().opacity,
      alt: 'basemap imagery',
    })
      .addTo(backdrop)
      .bringToBack();
    imagery = { overlay, url };
    basemapProblem(null);
  } else if (photo.status === 'rejected') {
    basemapProblem(`basemap not shown: ${describe(photo.reason)}`);
  }
  mapEl.classList.toggle('with-basemap', imagery !== null);
}

function dropImagery() {
  if (imagery) URL.revokeObjectURL(imagery.url);
  imagery = null;
  mapEl.classList.remove('with-basemap');
}

/** Grid lines every "nice" spacing (1, 2 or 5 × 10ⁿ m, about ten lines across). */
function drawGrid(w) {
  const span = Math.max(w.x_max_m - w.x_min_m, w.y_max_m - w.y_min_m);
  const raw = span / 10;
  const p = 10 ** Math.floor(Math.log10(raw));
  const step = [1, 2, 5, 10].map((m) => m * p).find((v) => v >= raw);
  const style = { color: '#999', weight: 0.5, interactive: false };
  for (let x = Math.ceil(w.x_min_m / step) * step; x <= w.x_max_m; x += step) {
    L.polyline([ll(x, w.y_min_m), ll(x, w.y_max_m)], style).addTo(backdrop);
    L.marker(ll(x, w.y_min_m), {
      interactive: false,
      keyboard: false,
      icon: L.divIcon({ className: 'grid-label', html: `${round(x)} m`, iconSize: [0, 0] }),
    }).addTo(backdrop);
  }
  for (let y = Math.ceil(w.y_min_m / step) * step; y <= w.y_max_m; y += step) {
    L.polyline([ll(w.x_min_m, y), ll(w.x_max_m, y)], style).addTo(backdrop);
    L.marker(ll(w.x_min_m, y), {
      interactive: false,
      keyboard: false,
      icon: L.divIcon({ className: 'grid-label', html: `${round(y)} m`, iconSize: [0, 0] }),
    }).addTo(backdrop);
  }
}

/** A length to draw: an invalid one (negative, empty, not a number) is drawn small, so that
 * its obstacle stays on the map, outlined as invalid, instead of vanishing. */
const drawable = (r) => (Number.isFinite(r) && r > 0 ? r : 1);

function drawObstacles(s) {
  s.obstacles.forEach((o, k) => {
    if (!Number.isFinite(o.x) || !Number.isFinite(o.y)) return; // no place to draw it
    const invalid = problemsAt(state.problems, `obstacles[${k}]`).length > 0;
    const clearance = Number.isFinite(s.safety_clearance_m) ? s.safety_clearance_m : 0;
    const ring = L.circle(ll(o.x, o.y), {
      radius: drawable(o.radius_m + clearance),
      color: '#d08020',
      weight: 1,
      dashArray: '4 3',
      fill: false,
      interactive: false,
    }).addTo(editLayer);
    const circle = L.circle(ll(o.x, o.y), {
      radius: drawable(o.radius_m),
      color: invalid ? '#d00' : '#a33',
      weight: invalid ? 4 : 2,
      dashArray: invalid ? '3 3' : null,
      fillOpacity: 0.35,
      interactive: false,
    }).addTo(editLayer);
    const centre = L.marker(ll(o.x, o.y), {
      draggable: !state.viewing,
      keyboard: true,
      title: `obstacle ${o.name}`,
      alt: `obstacle ${o.name}`,
      icon: icon('obstacle', '#a33', o.name),
      zIndexOffset: 1000,
    }).addTo(editLayer);
    markers.set(`obstacles[${k}]`, { marker: centre });
    keyboardMovable(centre, (dx, dy) =>
      editScenario((sc) => {
        sc.obstacles[k].x = round(sc.obstacles[k].x + dx);
        sc.obstacles[k].y = round(sc.obstacles[k].y + dy);
      }),
    );
    const handle = L.marker(ll(o.x + o.radius_m, o.y), {
      draggable: !state.viewing,
      title: `radius of ${o.name}`,
      alt: `radius of ${o.name}`,
      icon: icon('handle', '#a33', '', false),
    }).addTo(editLayer);
    centre.on('drag', (e) => {
      const p = e.target.getLatLng();
      circle.setLatLng(p);
      ring.setLatLng(p);
      handle.setLatLng(ll(p.lng + o.radius_m, p.lat));
    });
    for (const m of [centre, handle])
      m.on('dragstart', () => {
        dragging = true;
      });
    centre.on('dragend', (e) => {
      dragging = false;
      const p = e.target.getLatLng();
      editScenario((sc) => {
        Object.assign(sc.obstacles[k], { x: round(p.lng), y: round(p.lat) });
      }, DRAG);
    });
    handle.on('drag', (e) => {
      const p = e.target.getLatLng();
      const r = Math.max(Math.hypot(p.lng - o.x, p.lat - o.y), 0.01);
      circle.setRadius(r);
      ring.setRadius(r + s.safety_clearance_m);
    });
    handle.on('dragend', (e) => {
      dragging = false;
      const p = e.target.getLatLng();
      editScenario((sc) => {
        sc.obstacles[k].radius_m = Math.max(round(Math.hypot(p.lng - o.x, p.lat - o.y)), 0.01);
      }, DRAG);
    });
  });
}

function drawUavs(s) {
  s.uavs.forEach((u, n) => {
    for (const end of ['start', 'target']) {
      const [x, y] = u[end];
      const marker = L.marker(ll(x, y), {
        draggable: !state.viewing,
        keyboard: true,
        title: `${u.id} ${end}`,
        alt: `${u.id} ${end}`,
        icon: icon(end, colorOf(n), u.id),
      }).addTo(editLayer);
      markers.set(`uavs[${n}].${end}`, { marker });
      keyboardMovable(marker, (dx, dy) =>
        editScenario((sc) => {
          const p = sc.uavs[n][end];
          sc.uavs[n][end] = [round(p[0] + dx), round(p[1] + dy), p[2]];
        }),
      );
      marker.on('dragstart', () => {
        dragging = true;
      });
      marker.on('dragend', (e) => {
        dragging = false;
        const p = e.target.getLatLng();
        editScenario((sc) => {
          sc.uavs[n][end] = [round(p.lng), round(p.lat), sc.uavs[n][end][2]];
        }, DRAG);
      });
    }
  });
}

/** Where each margin of the certificate is smallest: a marker per check, red if it fails. */
function drawMargins(plan) {
  for (const c of plan.certificate?.checks ?? []) {
    const w = c.where;
    if (!w) continue;
    const text = `${c.message}`;
    L.marker(ll(w.x_m, w.y_m), {
      title: text,
      alt: text,
      keyboard: false,
      zIndexOffset: 2000,
      icon: L.divIcon({
        className: '',
        iconSize: [0, 0],
        html: `<div class="margin ${c.passed ? 'pass' : 'fail'}" data-constraint="${c.constraint}"><span>${c.passed ? '' : '!'}</span></div>`,
      }),
    })
      .bindTooltip(text)
      .addTo(planLayer);
  }
}

/** Line styles of the plans compared with the one on show, and the ones the operator hid. */
const DASHES = {
  gpso: null,
  rigid: '10 6',
  independent: '2 6',
  'stag-hunt': '12 4 2 4',
  spso: '6 3 2 3',
};
const SWATCH = {
  gpso: 'solid',
  rigid: 'dashed',
  independent: 'dotted',
  'stag-hunt': 'dashed',
  spso: 'dashed',
};
const hiddenPlans = new Set();

/** The plans of the comparison on show, by algorithm (the shown one first). */
function plansOnMap() {
  const plan = state.plan;
  const others = Object.entries(state.comparison?.plans ?? {}).filter(
    ([alg, p]) => p && alg !== plan.algorithm && p.scenario.name === plan.scenario.name,
  );
  return [[plan.algorithm, plan, true], ...others.map(([alg, p]) => [alg, p, false])];
}

/** A legend with one toggle per plan: the one on show solid, the others dashed. */
function legend(entries) {
  const toggle = (alg) => (e) => {
    if (e.target.checked) hiddenPlans.delete(alg);
    else hiddenPlans.add(alg);
    drawPlan();
  };
  return html`<div class="map-legend" role="group" aria-label="Plans on the map">${entries.map(
    ([alg, , shown]) => html`<label><input type="checkbox" .checked=${!hiddenPlans.has(alg)}
      aria-label=${`show the ${alg} plan`} @change=${toggle(alg)}><span class="swatch" aria-hidden="true"
      style=${`border-top-style:${SWATCH[alg] ?? 'dashed'}`}></span> ${alg}${shown ? ' (on show)' : ''}</label>`,
  )}</div>`;
}

/** The plan on show: paths, numbered waypoints (every waypoint of short plans), and where each
 * safety margin is smallest. */
function drawPlan() {
  planLayer.clearLayers();
  legendControl.remove();
  const plan = state.plan;
  if (!plan) return;
  const entries = plansOnMap();
  if (entries.length > 1) {
    legendControl.addTo(map);
    const el = legendControl.getContainer();
    render(legend(entries), el);
    L.DomEvent.disableClickPropagation(el);
  }
  for (const [alg, other, shown] of entries) {
    if (shown || hiddenPlans.has(alg)) continue;
    other.uavs.forEach((u, n) => {
      L.polyline(
        u.waypoints.map(([x, y]) => ll(x, y)),
        {
          color: colorOf(n),
          weight: 2,
          opacity: 0.8,
          dashArray: DASHES[alg] ?? '4 4',
          className: `overlay-path overlay-${alg}`,
        },
      )
        .bindTooltip(`${u.id} (${alg}): ${u.length_m.toFixed(1)} m`)
        .addTo(planLayer);
    });
  }
  if (hiddenPlans.has(plan.algorithm)) return;
  const stale = freshness(plan) === 'outdated';
  drawMargins(plan);
  plan.uavs.forEach((u, n) => {
    const pts = u.waypoints.map(([x, y]) => ll(x, y));
    // Out of date (the scenario changed since): kept on show dashed until a new plan is
    // certified, as the last one planned, not as the plan for what is on the map.
    L.polyline(pts, {
      color: colorOf(n),
      weight: 3,
      dashArray: stale ? '8 6' : null,
      className: `plan-path path-${u.id}${stale ? ' outdated' : ''}`,
    })
      .bindTooltip(`${u.id}: ${u.length_m.toFixed(1)} m`)
      .addTo(planLayer);
    pts.forEach((p, k) => {
      if (k === 0 || k === pts.length - 1) return;
      L.marker(p, {
        interactive: false,
        keyboard: false,
        icon: L.divIcon({
          className: '',
          iconSize: [0, 0],
          html: `<div class="wp" style="--c:${colorOf(n)}">${k}</div>`,
        }),
      }).addTo(planLayer);
    });
  });
}

/** The running job's best plan so far (state.live), dashed, with what it is and how far. */
function drawLive() {
  liveLayer.clearLayers();
  liveNote.remove();
  const live = state.live;
  if (!live || state.planJobId === live.jobId) return;
  state.scenario?.uavs.forEach((u, n) => {
    const pts = live.paths[u.id];
    if (!pts) return;
    L.polyline(
      pts.map(([x, y]) => ll(x, y)),
      {
        color: colorOf(n),
        weight: 3,
        dashArray: '2 6',
        className: `live-path live-${u.id}`,
        interactive: false,
      },
    ).addTo(liveLayer);
  });
  liveNote.addTo(map);
  liveNote.getContainer().textContent = `best so far — gpso ${live.jobId.slice(0, 8)}, iteration ${live.iteration} of ${live.iterations} (Finish now keeps it)`;
}

/** The formation flying now (state.flight, the Fly tab's live stream): each vehicle's trail,
 * where it is (a dot, grey when lost) and where the timetable wants it (a ring). */
function drawFlight() {
  flightLayer.clearLayers();
  const live = state.flight;
  if (!live) return;
  const order = (state.plan?.uavs ?? []).map((u) => u.id);
  for (const u of live.uavs) {
    const color = colorOf(Math.max(order.indexOf(u.uav), 0));
    if (u.trail.length > 1)
      L.polyline(
        u.trail.map(([x, y]) => ll(x, y)),
        { color, weight: 3, className: `flight-trail trail-${u.uav}`, interactive: false },
      ).addTo(flightLayer);
    if (u.planned_x_m != null)
      L.circleMarker(ll(u.planned_x_m, u.planned_y_m), {
        radius: 8,
        color,
        weight: 2,
        fill: false,
        className: 'flight-timed',
        interactive: false,
      }).addTo(flightLayer);
    if (u.x_m != null)
      L.circleMarker(ll(u.x_m, u.y_m), {
        radius: 6,
        color: u.lost ? '#888' : color,
        fillOpacity: 1,
        className: `flight-vehicle vehicle-${u.uav}`,
      })
        .bindTooltip(`${u.uav}: ${u.mode ?? '—'}${u.lost ? ' — LOST' : ''}`)
        .addTo(flightLayer);
  }
}

function listProblems() {
  render(
    state.problems.map((p) => html`<li title=${p.loc}>${p.message}</li>`),
    problemList,
  );
}

/**
 * Arrow keys move a focused marker by 1 % of the window (Shift: 10 %): the keyboard's way to do
 * what a drag does. `move(dx, dy)` commits the change.
 */
function keyboardMovable(marker, move) {
  marker.getElement()?.addEventListener('keydown', (e) => {
    const dir = { ArrowLeft: [-1, 0], ArrowRight: [1, 0], ArrowUp: [0, 1], ArrowDown: [0, -1] }[
      e.key
    ];
    if (!dir) return;
    e.preventDefault();
    const w = state.scenario.window;
    const step = Math.max(w.x_max_m - w.x_min_m, w.y_max_m - w.y_min_m) * (e.shiftKey ? 0.1 : 0.01);
    move(dir[0] * step, dir[1] * step);
  });
}

/**
 * Mark the markers whose loc has problems (red ring, a permanent tooltip with the reason). The
 * markers stay in place: a validation answer must not interrupt a drag in progress.
 */
function markProblems() {
  for (const [loc, { marker }] of markers) {
    const messages = problemsAt(state.problems, loc).map((p) => p.message);
    marker
      .getElement()
      ?.querySelector('.marker')
      ?.classList.toggle('invalid', messages.length > 0);
    marker.unbindTooltip();
    if (messages.length) {
      marker
        .bindTooltip(messages.join('; '), {
          permanent: true,
          direction: 'right',
          className: 'problem-tip',
        })
        .openTooltip();
    }
  }
}

/** The markers' labels placed without overlap (labels.js), the UAVs' first, with a leader line
 * where a label had to go further out; again after every zoom. */
function declutter() {
  const entries = [];
  for (const [loc, { marker }] of markers) {
    const el = marker.getElement()?.querySelector('.marker');
    const span = el?.querySelector(':scope > span');
    if (!span?.textContent) continue;
    const p = map.latLngToContainerPoint(marker.getLatLng());
    const r = el.offsetWidth / 2;
    const item = { x: p.x, y: p.y, w: span.offsetWidth, h: span.offsetHeight, r };
    entries.push({ uav: loc.startsWith('uavs'), el, span, item });
  }
  entries.sort((a, b) => Number(b.uav) - Number(a.uav));
  const placed = placeLabels(entries.map((e) => e.item));
  entries.forEach(({ el, span, item }, k) => {
    const { dx, dy, leader } = placed[k];
    const cx = el.clientWidth / 2;
    const cy = el.clientHeight / 2;
    span.style.left = `${cx + dx}px`;
    span.style.top = `${cy + dy}px`;
    el.querySelector(':scope > i.leader')?.remove();
    if (!leader) return;
    // From the marker's centre to the label's near edge, at its middle.
    const tx = dx > 0 ? dx : dx + item.w;
    const ty = dy + item.h / 2;
    const line = document.createElement('i');
    line.className = 'leader';
    line.style.left = `${cx}px`;
    line.style.top = `${cy}px`;
    line.style.width = `${Math.hypot(tx, ty)}px`;
    line.style.transform = `rotate(${Math.atan2(ty, tx)}rad)`;
    el.append(line);
  });
}

function draw() {
  const s = state.scenario;
  if (!s || dragging) return;
  const focused = document.activeElement?.closest?.('.leaflet-marker-icon')?.getAttribute('title');
  drawBackdrop(s);
  editLayer.clearLayers();
  markers.clear();
  drawObstacles(s);
  drawUavs(s);
  markProblems();
  declutter();
  if (focused)
    document.querySelector(`.leaflet-marker-icon[title="${CSS.escape(focused)}"]`)?.focus();
}

// ----------------------------------------------------------------- where the cursor is
// Latitude/longitude and ground height come from the server (POST /api/scenarios/where: the
// frame the exports and uploads use, the terrain the planner reads); one request at a time, the
// latest cursor position next.
let asking = false;
let nextPoint = null;

const hemi = (v, pos, neg) => `${Math.abs(v).toFixed(6)}° ${v >= 0 ? pos : neg}`;

/** The plan's waypoint nearest (horizontally) to (x, y): its UAV, index and AGL. */
function nearestWaypoint(x, y) {
  let best = null;
  for (const u of state.plan?.uavs ?? []) {
    u.waypoints.forEach(([wx, wy, z], k) => {
      const d = Math.hypot(wx - x, wy - y);
      if (!best || d < best.d) best = { d, id: u.id, k, z };
    });
  }
  return best;
}

async function ask(x, y) {
  if (asking) {
    nextPoint = [x, y];
    return;
  }
  asking = true;
  try {
    const s = state.scenario;
    const [p] = await post('/api/scenarios/where', {
      terrain: s.terrain,
      window: s.window,
      geo_origin: s.geo_origin ?? undefined,
      points: [[x, y]],
    });
    const where =
      p.lat_deg === null
        ? 'no geographic frame (DEM pixels)'
        : `${hemi(p.lat_deg, 'N', 'S')}, ${hemi(p.lon_deg, 'E', 'W')}`;
    const near = nearestWaypoint(x, y);
    const path = near
      ? ` · nearest path point: ${near.id} waypoint ${near.k}, ${near.z.toFixed(1)} m AGL (${near.d.toFixed(0)} m away)`
      : '';
    readout.textContent = `x ${p.x_m.toFixed(1)} m, y ${p.y_m.toFixed(1)} m · ${where} · ground ${p.ground_m.toFixed(1)} m AMSL${path}`;
    readout.dataset.lat = p.lat_deg ?? '';
    readout.dataset.lon = p.lon_deg ?? '';
    readout.dataset.x = p.x_m;
    readout.dataset.y = p.y_m;
  } catch {
    /* mid-edit terrain the server refuses: the validation says why */
  }
  asking = false;
  if (nextPoint) {
    const [nx, ny] = nextPoint;
    nextPoint = null;
    ask(nx, ny);
  }
}

/** The contour interval of the terrain backdrop (m; null: none), kept in this browser. */
const CONTOUR_KEY = 'gpso-contour-m';
const CONTOURS = [1, 2, 5, 10, 20, 50, 100];
function contourInterval() {
  const v = Number(localStorage.getItem(CONTOUR_KEY));
  return CONTOURS.includes(v) ? v : null;
}

/** The terrain's legend under the map: the tint from the lowest to the highest ground in the
 * window, and the contour interval (a choice). `span`: [lowest, highest] m AMSL, or null (flat
 * ground: no legend). */
function drawLegend(span) {
  if (!span) {
    reliefLegend.remove();
    return;
  }
  if (!reliefLegend.getContainer()?.isConnected) reliefLegend.addTo(map);
  const chosen = contourInterval();
  const choose = (e) => {
    localStorage.setItem(CONTOUR_KEY, e.target.value);
    if (state.scenario) drawBackdrop(state.scenario);
  };
  render(
    html`<div class="tint" aria-hidden="true"></div><div class="tint-ends"><span>${Math.round(
      span[0],
    )} m</span><span>ground, AMSL</span><span>${Math.round(span[1])} m</span></div>
      <label class="inline">contours <select id="contour-interval" aria-label="Contour interval"
        @change=${choose}><option value="" .selected=${chosen === null}>off</option>${CONTOURS.map(
          (c) => html`<option value=${c} .selected=${chosen === c}>every ${c} m</option>`,
        )}</select></label>`,
    reliefLegend.getContainer(),
  );
}

/** The runs in flight as a compact strip on the map (Run keeps the view on show): each one's
 * progress, with Cancel and, for a running GPSO job, Finish now. */
function drawProgress() {
  const live = liveJobs();
  const el = progressStrip.getContainer();
  if (!live.length) {
    progressStrip.remove();
    return;
  }
  if (!el?.isConnected) progressStrip.addTo(map);
  render(
    live.map(
      (j) =>
        html`<div class="run-strip" data-job=${j.id}>${progressBar(
          j.progress ?? 0,
          `${j.algorithm} · ${progressText(j)}`,
          `progress of ${j.algorithm} job ${j.id.slice(0, 8)}`,
        )}<button type="button" class="small" @click=${() => cancel(j.id)}>Cancel</button>${
          finishable(j)
            ? html`<button type="button" class="small" title="Stop now and keep the best plan so far"
              @click=${() => finishNow(j.id)}>Finish now</button>`
            : nothing
        }</div>`,
    ),
    progressStrip.getContainer(),
  );
}

/** Everything the mission involves: the window, every start and target, the plan on show. */
function missionBounds() {
  const s = state.scenario;
  const w = s.window;
  const b = L.latLngBounds(ll(w.x_min_m, w.y_min_m), ll(w.x_max_m, w.y_max_m));
  for (const u of s.uavs) for (const p of [u.start, u.target]) b.extend(ll(p[0], p[1]));
  for (const u of state.plan?.uavs ?? []) for (const [x, y] of u.waypoints) b.extend(ll(x, y));
  return b;
}

/** "Fit to mission": the whole mission in view, centred. */
export function fitMission() {
  if (state.scenario) map.fitBounds(missionBounds().pad(0.05), { animate: false });
}

/** The map's view (centre and zoom) of one window, kept in this browser. */
const VIEW_KEY = 'gpso-map-view';

function keptView(wkey) {
  try {
    const v = JSON.parse(localStorage.getItem(VIEW_KEY) ?? 'null');
    return v?.window === wkey ? v : null;
  } catch {
    return null;
  }
}

function keepView() {
  if (!framedWindow) return;
  const c = map.getCenter();
  localStorage.setItem(
    VIEW_KEY,
    JSON.stringify({ window: framedWindow, center: [c.lat, c.lng], zoom: map.getZoom() }),
  );
}

/** Leaflet measures its container: call when it may have changed size (the sidebar resized). */
export function resize() {
  map?.invalidateSize();
}

/**
 * The map in `el`, the problems listed in `problems`, the cursor said in `cursor`: Leaflet
 * with a scale bar at every zoom (the map's units are local metres, so Leaflet's metric scale
 * reads true distances in CRS.Simple) and a north arrow (the local frame is north-up: grid north
 * of the DEM's projection, or true north of the tangent plane for flat maps).
 */
export function mount(el, problems, cursor) {
  mapEl = el;
  problemList = problems;
  readout = cursor;
  map = L.map(el, {
    crs: L.CRS.Simple,
    minZoom: -6,
    maxZoom: 6,
    zoomSnap: 0.25,
    attributionControl: false,
    keyboard: true,
  });
  L.control.scale({ imperial: false, maxWidth: 160, position: 'bottomleft' }).addTo(map);
  map.on('moveend', keepView);
  map.on('zoomend', declutter);
  const north = L.control({ position: 'topleft' });
  north.onAdd = () =>
    element('leaflet-control north-arrow', html`▲<span>N</span>`, {
      title: 'North (the map is north-up)',
      role: 'img',
      'aria-label': 'north arrow',
    });
  north.addTo(map);
  backdrop = L.layerGroup().addTo(map);
  editLayer = L.layerGroup().addTo(map);
  planLayer = L.layerGroup().addTo(map);
  liveLayer = L.layerGroup().addTo(map);
  flightLayer = L.layerGroup().addTo(map);
  legendControl = L.control({ position: 'topright' });
  legendControl.onAdd = () => element('leaflet-control');
  const fit = L.control({ position: 'topleft' });
  fit.onAdd = () => {
    const el = element('leaflet-control leaflet-bar fit-mission');
    render(
      html`<button type="button" id="fit-mission" title="Fit to mission: the window, every start and target, and the plan"
        aria-label="Fit to mission" @click=${fitMission}>⤢</button>`,
      el,
    );
    L.DomEvent.disableClickPropagation(el);
    return el;
  };
  fit.addTo(map);
  reliefLegend = L.control({ position: 'bottomleft' });
  reliefLegend.onAdd = () => {
    const el = element('leaflet-control relief-legend', null, { id: 'relief-legend' });
    L.DomEvent.disableClickPropagation(el);
    return el;
  };
  progressStrip = L.control({ position: 'topright' });
  progressStrip.onAdd = () => {
    const el = element('leaflet-control progress-strip', null, {
      id: 'map-progress',
      role: 'status',
    });
    L.DomEvent.disableClickPropagation(el);
    return el;
  };
  liveNote = L.control({ position: 'bottomright' });
  liveNote.onAdd = () =>
    element('leaflet-control live-note', null, { id: 'live-note', role: 'status' });
  map.on('mousemove', (e) => {
    if (!state.scenario) return;
    ask(Math.round(e.latlng.lng * 10) / 10, Math.round(e.latlng.lat * 10) / 10);
  });
  onBasemapChange((choice, { opacityOnly }) => {
    if (opacityOnly && imagery) imagery.overlay.setOpacity(choice.opacity);
    else if (state.scenario) drawBackdrop(state.scenario);
  });
  on('scenario', (d) => {
    if (d.loaded) framedWindow = null;
    draw();
  });
  on('problems', () => {
    if (!dragging) markProblems();
    listProblems();
  });
  on('plan', drawPlan);
  on('freshness', drawPlan);
  on('jobs', drawProgress);
  on('live', drawLive);
  on('flight', drawFlight);
  on('plan', drawLive);
  on('tab', ({ tab }) => {
    if (tab === 'map') resize();
  });
}
