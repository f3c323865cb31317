/**
 * Rendering: lit-html (bundled, offline) for every view, and the pieces the views share: the
 * editor's bound inputs, labelled fields, progress bars, a file download and an upload with its
 * bar. A view renders its whole template again on every change; lit-html keeps the elements that
 * stay, so the field being typed in keeps its focus, caret and text without any special case.
 */
import { html, noChange, nothing, render, svg } from 'lit-html';
import { Directive, directive, PartType } from 'lit-html/directive.js';
import { live } from 'lit-html/directives/live.js';
import { upload } from './api.js';
import { getIn, locOf, setIn } from './paths.js';
import { editScenario, state } from './state.js';

export { html, nothing, render, svg };

/**
 * `.value=${fieldValue(v)}` on a number input: the state's number is written into the field
 * only when the field does not already read as that number, so "10." or "1e3" being typed stays
 * as the operator typed it (the state holds 10 and 1000), and an edit made elsewhere (undo, a
 * drag on the map) still shows.
 */
class FieldValue extends Directive {
  constructor(part) {
    super(part);
    if (part.type !== PartType.PROPERTY) throw new Error('fieldValue is for .value');
  }

  render(value) {
    return value;
  }

  update(part, [value]) {
    const el = part.element;
    const shown = el.value;
    const same =
      typeof value === 'number'
        ? shown.trim() !== '' && Number(shown) === value
        : shown === String(value ?? '');
    if (!same) el.value = value ?? '';
    return noChange;
  }
}
const fieldValue = directive(FieldValue);

/**
 * An input bound to the scenario at `path`: edits go to the state at once, so validation runs
 * as the operator types. Numbers that do not parse are not written: the input is marked and
 * says why. Off while a job's scenario is on show (read-only).
 */
export function bound(
  path,
  { type = 'number', step = 'any', min, max, label, options, width } = {},
) {
  const value = getIn(state.scenario, path);
  const loc = locOf(path);
  const style = width ? `width:${width}` : nothing;
  const off = Boolean(state.viewing);
  const write = (v) => editScenario((s) => setIn(s, path, v), { source: 'form', path });
  if (options) {
    return html`<select aria-label=${label ?? nothing} data-loc=${loc} style=${style}
      ?disabled=${off} @change=${(e) => write(e.target.value === '' ? null : e.target.value)}>
      ${options.map(
        ([v, text]) =>
          html`<option value=${v} .selected=${live(String(v) === String(value ?? ''))}>${text}</option>`,
      )}
    </select>`;
  }
  if (type === 'checkbox') {
    return html`<input type="checkbox" aria-label=${label ?? nothing} data-loc=${loc} style=${style}
      ?disabled=${off} .checked=${live(Boolean(value))} @change=${(e) => write(e.target.checked)}>`;
  }
  if (type === 'text') {
    return html`<input type="text" aria-label=${label ?? nothing} data-loc=${loc} style=${style}
      ?disabled=${off} .value=${live(value ?? '')} @input=${(e) => write(e.target.value)}>`;
  }
  const typed = (e) => {
    const el = e.target;
    const v = el.value.trim() === '' ? Number.NaN : Number(el.value);
    if (!Number.isFinite(v)) {
      el.setAttribute('aria-invalid', 'true');
      el.title = 'not a number';
      return;
    }
    el.title = '';
    write(v);
  };
  return html`<input type="number" aria-label=${label ?? nothing} data-loc=${loc} style=${style}
    step=${step} min=${min ?? nothing} max=${max ?? nothing} ?disabled=${off}
    .value=${fieldValue(value ?? '')} @input=${typed}>`;
}

/** A labelled field: label text, the input, its unit, and a slot for its problems. */
export function field(text, path, opts = {}) {
  return html`<label class="field"><span class="name">${text}</span>${bound(path, { ...opts, label: text })}${
    opts.unit ? html`<span class="unit">${opts.unit}</span>` : nothing
  }<span class="err" data-for=${locOf(path)}></span></label>`;
}

/** A progress bar (role=progressbar) with a text label. */
export function progressBar(fraction, text, label) {
  const pct = Math.round(Math.max(0, Math.min(1, fraction)) * 100);
  return html`<div class="bar" role="progressbar" aria-valuemin="0" aria-valuemax="100"
    aria-valuenow=${pct} aria-label=${label ?? 'progress'}><div class="fill" style=${`width:${pct}%`}></div><span>${
      text ?? `${pct} %`
    }</span></div>`;
}

/** Download text or a blob as a file. */
export function download(name, content, type = 'application/json') {
  const blob = content instanceof Blob ? content : new Blob([content], { type });
  const a = document.createElement('a');
  a.href = URL.createObjectURL(blob);
  a.download = name;
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(a.href), 1000);
}

/**
 * Upload `file` to `path`; `onState({fraction, text})` is called before this returns and as the
 * upload goes, so that the caller's view renders its bar. Resolves with the answer.
 */
export function uploadWithBar(path, file, onState) {
  onState({ fraction: 0, text: `uploading ${file.name}` });
  return upload(path, file, (f) => {
    onState({ fraction: f, text: `uploading ${file.name}: ${Math.round(f * 100)} %` });
  });
}

/** A new div of class `className` holding `template`, for a widget that wants an element of its
 * own (a Leaflet control); `attrs` are set on it. */
export function element(className, template, attrs = {}) {
  const el = document.createElement('div');
  el.className = className;
  for (const [k, v] of Object.entries(attrs)) el.setAttribute(k, v);
  if (template) render(template, el);
  return el;
}

/** Say `text` in the status line of the top bar (a polite live region). */
export function say(text) {
  const el = document.getElementById('status');
  el.textContent = text;
  el.title = text; // the whole message, where the line cuts it
}
