// The daemon's REST API (api/openapi.yaml): JSON in and out, errors as ApiError, and the
// bearer token asked for once per tab when a request that changes state is answered 401.
import { askToken } from './token.js';

const TOKEN_KEY = 'sanrld.token';

// An error the daemon answered with: {"error":{"code","message","path"?}} and its status.
export class ApiError extends Error {
  constructor(status, code, message, path) {
    super(message);
    this.status = status;
    this.code = code;
    this.path = path;
  }
}

export function storedToken() {
  try {
    return sessionStorage.getItem(TOKEN_KEY) || '';
  } catch {
    return '';
  }
}

function storeToken(token) {
  try {
    if (token) sessionStorage.setItem(TOKEN_KEY, token);
    else sessionStorage.removeItem(TOKEN_KEY);
  } catch {
    // Storage disabled: the token lives as long as the page.
  }
}

async function errorOf(response) {
  let body = null;
  try {
    body = await response.json();
  } catch {
    // Not JSON: a proxy in between, or the connection broke.
  }
  const e = body && typeof body === 'object' ? body.error : null;
  if (e && typeof e.code === 'string' && typeof e.message === 'string') {
    return new ApiError(response.status, e.code, e.message, typeof e.path === 'string' ? e.path : undefined);
  }
  return new ApiError(response.status, `http_${response.status}`, response.statusText || 'unexpected answer');
}

const MUTATING = new Set(['POST', 'PUT', 'DELETE']);

// One request; resolves to the parsed JSON body (null for 204), rejects with ApiError.
export async function request(method, path, body) {
  const mutating = MUTATING.has(method);
  for (;;) {
    const headers = { Accept: 'application/json' };
    if (body !== undefined) headers['Content-Type'] = 'application/json';
    const token = mutating ? storedToken() : '';
    if (token) headers.Authorization = `Bearer ${token}`;
    let response;
    try {
      response = await fetch(path, {
        method,
        headers,
        body: body === undefined ? undefined : JSON.stringify(body),
        cache: 'no-store',
      });
    } catch (err) {
      throw new ApiError(0, 'network', `the daemon cannot be reached (${err.message})`);
    }
    if (response.ok) {
      if (response.status === 204) return null;
      const text = await response.text();
      return text ? JSON.parse(text) : null;
    }
    const error = await errorOf(response);
    if (response.status !== 401 || !mutating) throw error;
    // A token is configured: ask for it (once per tab; again, saying why, when the one sent
    // was refused).
    if (token) storeToken('');
    const given = await askToken(token ? error : null);
    if (!given) throw error;
    storeToken(given);
  }
}

export const api = {
  health: () => request('GET', '/v1/health'),
  networks: () => request('GET', '/v1/networks'),
  network: (name) => request('GET', `/v1/networks/${encodeURIComponent(name)}`),
  maps: () => request('GET', '/v1/maps'),
  map: (name) => request('GET', `/v1/maps/${encodeURIComponent(name)}`),
  agents: (offset, limit) => request('GET', `/v1/agents?offset=${offset}&limit=${limit}`),
  agent: (id) => request('GET', `/v1/agents/${id}`),
  createAgent: (body) => request('POST', '/v1/agents', body),
  deleteAgent: (id) => request('DELETE', `/v1/agents/${id}`),
  priorities: (id) => request('GET', `/v1/agents/${id}/priorities`),
  setPriorities: (id, body) => request('PUT', `/v1/agents/${id}/priorities`, body),
  startRun: (id, body) => request('POST', `/v1/agents/${id}/runs`, body),
  run: (id, run) => request('GET', `/v1/agents/${id}/runs/${run}`),
  cancelRun: (id, run) => request('DELETE', `/v1/agents/${id}/runs/${run}`),
  episodes: (id, offset, limit) => request('GET', `/v1/agents/${id}/episodes?offset=${offset}&limit=${limit}`),
  qtable: (id) => request('GET', `/v1/agents/${id}/qtable`),
  policy: (id) => request('GET', `/v1/agents/${id}/policy`),
};

// Every stored episode of an agent, oldest first, paged through at the API's largest limit.
export async function allEpisodes(id, from = 0) {
  const limit = 1000;
  const items = [];
  let offset = from;
  for (;;) {
    const page = await api.episodes(id, offset, limit);
    items.push(...page.items);
    offset += page.items.length;
    if (page.items.length === 0 || offset >= page.total) return items;
  }
}
