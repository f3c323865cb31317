/**
 * The offline basemap the operator brings (an orthophoto GeoTIFF or an MBTiles package): the
 * controls above the map (which one, its opacity, upload with a progress bar) and the choice,
 * kept in the browser (localStorage `gpso-basemap`) because it is a view, not part of the plan.
 * The server warps it into the map window (POST /api/basemaps/{id}/window.png); map.js draws it
 * under the hillshade and the plan.
 */
import { describe, get } from './api.js';
import { html, nothing, progressBar, render, uploadWithBar } from './dom.js';

const KEY = 'gpso-basemap';
let root = null;
let basemaps = [];
let status = null; // { fraction, text } while uploading, { error } or { text } after
const listeners = [];

function stored() {
  try {
    const v = JSON.parse(localStorage.getItem(KEY) ?? '{}');
    return {
      id: typeof v.id === 'string' ? v.id : '',
      opacity: Number.isFinite(v.opacity) ? v.opacity : 0.8,
    };
  } catch {
    return { id: '', opacity: 0.8 };
  }
}

let choice = stored();

/** The basemap to draw ({ id: '' for none, opacity 0–1 }). */
export const basemapChoice = () => choice;

/** Call `fn(choice, { opacityOnly })` whenever the operator changes the basemap. */
export function onBasemapChange(fn) {
  listeners.push(fn);
}

function choose(update) {
  const opacityOnly = Object.keys(update).every((k) => k === 'opacity');
  choice = { ...choice, ...update };
  localStorage.setItem(KEY, JSON.stringify(choice));
  for (const fn of listeners) fn(choice, { opacityOnly });
}

/** What the map could not draw (e.g. imagery that does not cover the window), or null. */
export function basemapProblem(text) {
  status = text ? { error: text } : status?.error ? null : status;
  draw();
}

const label = (b) =>
  `${b.original_name} (${b.driver === 'MBTiles' ? 'MBTiles' : 'GeoTIFF'}, ${b.resolution_m.toFixed(2)} m)`;

function draw() {
  if (!root) return;
  let note = nothing;
  if (status?.error)
    note = html`<p class="err" id="basemap-status" role="alert">${status.error}</p>`;
  else if (status?.fraction !== undefined)
    note = progressBar(status.fraction, status.text, 'basemap upload');
  else if (status?.text)
    note = html`<span class="hint" id="basemap-status" role="status">${status.text}</span>`;
  render(
    html`<label class="inline">Basemap <select id="basemap-select" aria-label="Basemap imagery"
        @change=${(e) => choose({ id: e.target.value })}>
        <option value="" .selected=${!choice.id}>none</option>
        ${basemaps.map((b) => html`<option value=${b.id} .selected=${b.id === choice.id}>${label(b)}</option>`)}
      </select></label><label class="inline">opacity <input id="basemap-opacity" type="range" min="0" max="1"
        step="0.05" .value=${String(choice.opacity)} aria-label="Basemap opacity" ?disabled=${!choice.id}
        @input=${(e) => choose({ opacity: Number(e.target.value) })}></label><label class="inline">add imagery <input
        id="basemap-file" type="file" accept=".tif,.tiff,.mbtiles,image/tiff"
        aria-label="Upload basemap imagery (GeoTIFF orthophoto or MBTiles)"
        @change=${(e) => e.target.files[0] && send(e.target.files[0])}></label>${note}`,
    root,
  );
}

async function send(file) {
  try {
    const info = await uploadWithBar('/api/basemaps', file, (st) => {
      status = st;
      draw();
    });
    basemaps = await get('/api/basemaps');
    status = { text: `${file.name}: stored, shown under the map` };
    draw();
    choose({ id: info.id });
  } catch (e) {
    status = { error: `imagery refused: ${describe(e)}` };
    draw();
  }
}

/** The basemap controls in `el`: the stored basemaps fetched (a choice whose file is gone is
 * dropped). */
export async function mount(el) {
  root = el;
  try {
    basemaps = await get('/api/basemaps');
  } catch {
    basemaps = [];
  }
  if (choice.id && !basemaps.some((b) => b.id === choice.id)) choice = { ...choice, id: '' };
  draw();
}
