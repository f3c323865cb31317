/**
 * The REST API of gpso-gcs, same origin. Every error becomes an ApiError carrying the server's
 * message and its field problems ({loc, message}), so that views can show them next to fields.
 * A 401 asks for the API token once (see setTokenPrompt), opens a session with it (the server
 * sets a same-site cookie that EventSource streams and download links carry) and retries.
 * Every request carries X-GPSO-Client: the server refuses mutating requests that are neither
 * JSON nor marked so (no cross-site form can reach it).
 */

const TOKEN_KEY = 'gpso-token';
let promptForToken = async () => null;

export class ApiError extends Error {
  constructor(status, message, errors = []) {
    super(message);
    this.status = status;
    this.errors = errors;
  }

  /** The message with its field problems, for a status line. */
  describe() {
    const fields = this.errors.map((e) => (e.loc ? `${e.loc}: ${e.message}` : e.message));
    return [this.message, ...fields].join(' — ');
  }
}

/** What went wrong, for a status line: the server's message and field problems, or the error's. */
export const describe = (e) => (e instanceof ApiError ? e.describe() : e.message);

/** The function that asks the operator for the token (returns it, or null if cancelled). */
export function setTokenPrompt(fn) {
  promptForToken = fn;
}

export const token = {
  get: () => sessionStorage.getItem(TOKEN_KEY),
  set: (v) => (v ? sessionStorage.setItem(TOKEN_KEY, v) : sessionStorage.removeItem(TOKEN_KEY)),
};

function headers(extra = {}) {
  const t = token.get();
  const all = { ...extra, 'X-GPSO-Client': 'web' };
  return t ? { ...all, Authorization: `Bearer ${t}` } : all;
}

let asking = null;

/**
 * The token to retry a request with after a 401, or null. Requests that fail together (the
 * first load) share one prompt; one that was sent before another got the token just retries.
 */
async function tokenAfter401(sent) {
  const current = token.get();
  if (current && current !== sent) return current;
  asking ??= (async () => {
    const given = await promptForToken();
    if (given && (await openSession(given))) {
      token.set(given);
      return given;
    }
    return null;
  })().finally(() => {
    asking = null;
  });
  return asking;
}

/** Trade the token for the session cookie; false if the server refuses it. */
async function openSession(given) {
  const response = await fetch('/api/session', {
    method: 'POST',
    headers: { 'Content-Type': 'application/json', 'X-GPSO-Client': 'web' },
    body: JSON.stringify({ token: given }),
  });
  return response.ok;
}

async function failure(response) {
  let body = {};
  try {
    body = await response.json();
  } catch {
    /* not JSON: keep the status text */
  }
  return new ApiError(
    response.status,
    body.message ?? `${response.status} ${response.statusText}`,
    body.errors ?? [],
  );
}

/**
 * fetch with JSON in and out. `as`: "json" (default), "blob", "text" or "response"; `extra`:
 * headers of this request (a flight's control key).
 * @returns {Promise<any>}
 */
export async function request(
  method,
  path,
  { body, as = 'json', retry = true, headers: extra = {} } = {},
) {
  const sent = token.get();
  let response;
  try {
    response = await fetch(path, {
      method,
      headers: headers({
        ...extra,
        ...(body !== undefined ? { 'Content-Type': 'application/json' } : {}),
      }),
      body: body !== undefined ? JSON.stringify(body) : undefined,
    });
  } catch (e) {
    throw new ApiError(0, `the server does not answer (${e.message}): is gpso serve running?`);
  }
  if (response.status === 401 && retry && (await tokenAfter401(sent))) {
    return request(method, path, { body, as, retry: false, headers: extra });
  }
  if (!response.ok) throw await failure(response);
  if (as === 'response') return response;
  if (response.status === 204) return null;
  if (as === 'blob') return response.blob();
  if (as === 'text') return response.text();
  return response.json();
}

export const get = (path, opts) => request('GET', path, opts);
export const post = (path, body, opts) => request('POST', path, { ...opts, body });
export const put = (path, body, opts) => request('PUT', path, { ...opts, body });

/**
 * Upload a file as multipart (field "file") with progress: onProgress(fraction 0..1).
 * XMLHttpRequest because fetch reports no upload progress.
 */
export function upload(path, file, onProgress) {
  return new Promise((resolve, reject) => {
    const xhr = new XMLHttpRequest();
    xhr.open('POST', path);
    for (const [name, value] of Object.entries(headers())) xhr.setRequestHeader(name, value);
    xhr.upload.onprogress = (e) => {
      if (e.lengthComputable) onProgress(e.loaded / e.total);
    };
    xhr.onerror = () => reject(new ApiError(0, 'the upload was interrupted'));
    xhr.onload = () => {
      let body = {};
      try {
        body = JSON.parse(xhr.responseText);
      } catch {
        /* keep {} */
      }
      if (xhr.status >= 200 && xhr.status < 300) resolve(body);
      else reject(new ApiError(xhr.status, body.message ?? `${xhr.status}`, body.errors ?? []));
    };
    const form = new FormData();
    form.append('file', file, file.name);
    xhr.send(form);
  });
}

/**
 * Follow a job's server-sent events; handlers: {progress(data), done(data), failed(data),
 * cancelled(data), requeued(data)}. Returns the EventSource (close() to stop).
 */
export function followJob(jobId, handlers) {
  const source = new EventSource(`/api/jobs/${jobId}/events`);
  for (const kind of ['progress', 'done', 'failed', 'cancelled', 'requeued']) {
    source.addEventListener(kind, (e) => {
      handlers[kind]?.(JSON.parse(e.data));
      if (kind === 'done' || kind === 'failed' || kind === 'cancelled') source.close();
    });
  }
  source.onerror = () => {
    // The server ended the stream (job finished) or restarted; EventSource retries by itself
    // with Last-Event-ID, and the job list's poll repairs anything missed.
    handlers.error?.();
  };
  return source;
}
