/** Small DOM helpers: element creation and the editor's bound inputs. */
import { upload } from './api.js';
import { editScenario, emit, state } from './state.js';
import { getIn, locOf, setIn } from './paths.js';

/** h('tag.class', {attr: v, onclick: fn}, ...children) */
export function h(spec, attrs = {}, ...children) {
  const [tag, ...classes] = spec.split('.');
  const el = document.createElement(tag);
  if (classes.length) el.className = classes.join(' ');
  for (const [k, v] of Object.entries(attrs ?? {})) {
    if (v === undefined || v === null || v === false) continue;
    if (k.startsWith('on')) el.addEventListener(k.slice(2), v);
    else if (k === 'dataset') Object.assign(el.dataset, v);
    else if (k in el && typeof v !== 'string') el[k] = v;
    else el.setAttribute(k, v === true ? '' : v);
  }
  for (const c of children.flat()) {
    if (c !== null && c !== undefined && c !== false) el.append(c instanceof Node ? c : String(c));
  }
  return el;
}

/**
 * An input bound to the scenario at `path`: edits go to the state at once (source "form"),
 * so validation runs as the operator types. Numbers that do not parse are not written: the
 * input is marked and says why.
 */
export function bound(path, { type = 'number', step = 'any', min, max, label, options, width } = {}) {
  const value = getIn(state.scenario, path);
  const loc = locOf(path);
  const common = { 'aria-label': label, dataset: { loc }, style: width ? `width:${width}` : undefined };
  let el;
  if (options) {
    el = h('select', common, options.map(([v, text]) => h('option', { value: v, selected: String(v) === String(value ?? '') }, text)));
  } else if (type === 'checkbox') {
    el = h('input', { ...common, type: 'checkbox', checked: Boolean(value) });
  } else {
    el = h('input', { ...common, type, step: type === 'number' ? step : undefined, min, max, value: value ?? '' });
  }
  const read = () => {
    if (type === 'checkbox') return el.checked;
    if (options) return el.value === '' ? null : el.value;
    if (type !== 'number') return el.value;
    return el.value.trim() === '' ? NaN : Number(el.value);
  };
  el.addEventListener(options || type === 'checkbox' ? 'change' : 'input', () => {
    const v = read();
    if (typeof v === 'number' && !Number.isFinite(v)) {
      el.setAttribute('aria-invalid', 'true');
      el.title = 'not a number';
      return;
    }
    el.title = '';
    editScenario((s) => setIn(s, path, v), { source: 'form', path });
  });
  if (type === 'text') {
    // A renamed UAV or obstacle appears in other rows' selects: redraw when the edit is done.
    el.addEventListener('change', () => emit('scenario', { structure: true }));
  }
  return el;
}

/** A labelled field: label text, the input, its unit, and a slot for its problems. */
export function field(text, path, opts = {}) {
  const input = bound(path, { ...opts, label: text });
  return h('label.field', {}, h('span.name', {}, text), input,
    opts.unit ? h('span.unit', {}, opts.unit) : null, h('span.err', { dataset: { for: locOf(path) } }));
}

export function clear(el) { while (el.firstChild) el.firstChild.remove(); return el; }

/** Download text or a blob as a file. */
export function download(name, content, type = 'application/json') {
  const blob = content instanceof Blob ? content : new Blob([content], { type });
  const a = h('a', { href: URL.createObjectURL(blob), download: name });
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(a.href), 1000);
}

/** A progress bar (role=progressbar) with a text label. */
export function progressBar(fraction, text, label) {
  const pct = Math.round(Math.max(0, Math.min(1, fraction)) * 100);
  return h('div.bar', { role: 'progressbar', 'aria-valuemin': 0, 'aria-valuemax': 100,
    'aria-valuenow': pct, 'aria-label': label ?? 'progress' },
  h('div.fill', { style: `width:${pct}%` }), h('span', {}, text ?? `${pct} %`));
}

/**
 * Upload `file` to `path`, its progress bar (named `label`) redrawn in `root` as it goes;
 * `onState({fraction, text})` keeps the progress for the view's own re-renders (called once
 * before this returns, so the caller can render the bar at once). Resolves with the answer.
 */
export function uploadWithBar(path, file, root, label, onState) {
  onState({ fraction: 0, text: `uploading ${file.name}` });
  return upload(path, file, (f) => {
    const text = `uploading ${file.name}: ${Math.round(f * 100)} %`;
    onState({ fraction: f, text });
    root.querySelector(`[aria-label="${label}"]`)?.replaceWith(progressBar(f, text, label));
  });
}
