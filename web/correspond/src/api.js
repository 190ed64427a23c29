// The server's HTTP API (see README.md). Every call throws an ApiError whose
// message is the server's own ("error" of its JSON answer) when it answers
// an error, so that the banner can show it as it is.

export class ApiError extends Error {
  constructor(message, status) {
    super(message);
    this.name = 'ApiError';
    this.status = status; // HTTP status, 0 when the server could not be reached
  }
}

// method, path: the request; body: an object (sent as JSON), a string (sent
// as it is) or undefined; binary: answer as an ArrayBuffer instead of JSON.
export async function request(method, path, { body, binary = false } = {}) {
  const init = { method, headers: {} };
  if (body !== undefined) {
    init.body = typeof body === 'string' ? body : JSON.stringify(body);
    init.headers['Content-Type'] = 'application/json';
  }
  let response;
  try {
    response = await fetch(path, init);
  } catch (error) {
    throw new ApiError(`cannot reach the server (${error.message})`, 0);
  }
  if (!response.ok) throw new ApiError(await errorMessage(response), response.status);
  if (binary) return response.arrayBuffer();
  const text = await response.text();
  let json;
  try {
    json = JSON.parse(text);
  } catch {
    throw new ApiError(`${method} ${path}: the answer is not JSON: ${text.slice(0, 200)}`, response.status);
  }
  // A 2xx answer can still be an error object.
  if (json && typeof json === 'object' && typeof json.error === 'string') {
    throw new ApiError(json.error, response.status);
  }
  return json;
}

async function errorMessage(response) {
  const text = await response.text().catch(() => '');
  try {
    const json = JSON.parse(text);
    if (json && typeof json.error === 'string') return json.error;
  } catch {
    // not JSON: the text itself, or the status
  }
  return text.trim() ? text.trim().slice(0, 500) : `HTTP ${response.status} ${response.statusText}`;
}

export const api = {
  session: () => request('GET', '/api/session'),
  mesh: (which) => request('GET', `/api/mesh/${which}`, { binary: true }),
  labels: () => request('GET', '/api/template/labels'),
  correspondences: () => request('GET', '/api/correspondences'),
  check: (body) => request('POST', '/api/check', { body }),
  save: (body) => request('POST', '/api/correspondences', { body }),
  suggest: (body) => request('POST', '/api/suggest', { body }),
  preview: (body) => request('POST', '/api/preview', { body, binary: true }),
};
