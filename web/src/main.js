// The sanrld dashboard: agents on the left, the live world in the centre, the network and
// the goal priorities on the right, the learning curve and the episodes below. Everything
// comes from the daemon's REST API and each agent's WebSocket stream (api/openapi.yaml).
import 'uplot/dist/uPlot.min.css';
import './style.css';
import { api, allEpisodes, ApiError } from './api.js';
import { AgentStream } from './stream.js';
import { WorldView } from './world.js';
import { NetworkView, normaliseNetwork, tickConditions } from './network.js';
import { PrioritiesView } from './priorities.js';
import { CurveView } from './curve.js';
import { Designer } from './designer.js';
import { $, el, showError, showInfo } from './ui.js';

const ACTIVE = new Set(['queued', 'running']);
const AGENT_PAGE = 100;  // agents listed at a time: the daemon may host thousands

const state = {
  agents: new Map(),      // id -> Agent: the page of GET /v1/agents shown, and the selected one
  agentsLoaded: false,
  agentOffset: 0,         // the page of the list shown, AGENT_PAGE agents from here
  agentTotal: 0,          // how many agents the daemon hosts
  runs: new Map(),        // id -> the agent's latest Run known (the API lists only the active one)
  networks: new Map(),    // name -> Network
  maps: new Map(),        // name -> Map
  selected: null,         // the selected Agent
  stream: null,
  loadSeq: 0,
  pendingDecision: null,
  pendingConditions: null,  // {conditions, truths} of the latest tick
  selectedNetwork: null,    // the selected agent's network (normaliseNetwork)
};

const world = new WorldView();
const network = new NetworkView();
const curve = new CurveView();
const priorities = new PrioritiesView({
  onPriorities: (p) => {
    if (state.selected) state.selected.priorities = p;
    network.updatePriorities(p);
  },
});

// ---- the URL hash keeps the selected agent (#agent=ID) ----------------------------------

function hashAgent() {
  const m = /(?:^#|&)agent=(\d+)/.exec(location.hash);
  return m ? Number(m[1]) : null;
}

function setHash(id) {
  const want = id ? `#agent=${id}` : '';
  if (location.hash !== want) history.replaceState(null, '', want || location.pathname + location.search);
}

// ---- runs -----------------------------------------------------------------------------

// Records what is learnt of an agent's run (a POST or DELETE answer, a `run` frame, the agent
// list, GET of the run), keeping the newest: answers and frames can arrive in any order, and a
// run that has ended never becomes active again.
function noteRun(agentId, run) {
  if (!run) return;
  const prev = state.runs.get(agentId);
  if (prev) {
    if (run.id < prev.id) return;
    if (run.id === prev.id) {
      if (!ACTIVE.has(prev.status) && ACTIVE.has(run.status)) return;
      if (prev.status === 'running' && run.status === 'queued') return;
      if (ACTIVE.has(run.status) && run.completed < prev.completed) return;
    }
  }
  state.runs.set(agentId, run);
}

// An Agent (GET) names its active run, or null.
function syncRun(agent) {
  noteRun(agent.id, agent.run);
  // A run seen active that the agent no longer names has ended (or the answer is older than
  // the run): ask the run itself.
  const known = activeRun(agent.id);
  if (known && (!agent.run || agent.run.id !== known.id)) {
    api.run(agent.id, known.id).then((run) => { noteRun(agent.id, run); renderRun(); renderAgents(); }).catch(() => {});
  }
}

function activeRun(agentId) {
  const run = state.runs.get(agentId);
  return run && ACTIVE.has(run.status) ? run : null;
}

// ---- daemon status ------------------------------------------------------------------------

async function pollHealth() {
  const box = $('daemon-status');
  try {
    const h = await api.health();
    box.textContent = `v${h.version} · ${h.agents} agent${h.agents === 1 ? '' : 's'} · ${h.active_runs} active run${h.active_runs === 1 ? '' : 's'}${h.status === 'stopping' ? ' · stopping' : ''}`;
    box.dataset.state = h.status;
  } catch (err) {
    box.textContent = 'daemon unreachable';
    box.dataset.state = 'down';
  }
}

// ---- agents list --------------------------------------------------------------------------

function runText(run) {
  if (!run) return '';
  const pct = run.episodes ? Math.round((100 * run.completed) / run.episodes) : 0;
  return `${run.mode} ${run.completed}/${run.episodes} · ${run.status}${ACTIVE.has(run.status) ? ` ${pct}%` : ''}${run.pace === 'realtime' ? ' · realtime' : ''}`;
}

function worldText(agent) {
  const w = agent.world;
  if (w.kind === 'symbolic') return `symbolic · ${w.domain ?? w.name ?? 'inline'}`;
  return w.kind === 'sim' ? `sim · ${w.map}` : `robot · ${w.url}`;
}

function renderAgents() {
  const list = $('agent-list');
  const items = [...state.agents.values()].sort((a, b) => a.id - b.id);
  const total = Math.max(state.agentTotal, items.length);
  $('agent-count').textContent = total ? String(total) : '';
  $('agent-list-empty').hidden = !state.agentsLoaded || items.length > 0;
  const paged = state.agentOffset > 0 || total > AGENT_PAGE;
  $('agent-pager').hidden = !paged;
  if (paged) {
    $('agent-range').textContent = `${Math.min(state.agentOffset + 1, total)}–${Math.min(state.agentOffset + AGENT_PAGE, total)} of ${total}`;
    $('agent-prev').disabled = state.agentOffset === 0;
    $('agent-next').disabled = state.agentOffset + AGENT_PAGE >= total;
  }
  list.replaceChildren(...items.map((a) => {
    const run = state.runs.get(a.id) || null;
    const selected = state.selected && state.selected.id === a.id;
    const link = a.link
      ? el('span', { class: `link link-${a.link.state}`, 'data-testid': 'agent-link', title: a.link.error ? `last error: ${a.link.error}` : `${a.link.connects} connection(s)` }, a.link.state)
      : null;
    const progress = run && ACTIVE.has(run.status)
      ? el('div', { class: 'progress' }, el('div', { class: 'progress-fill', style: `width:${run.episodes ? (100 * run.completed) / run.episodes : 0}%` }))
      : null;
    const li = el('li', {
      class: `agent-item${selected ? ' selected' : ''}`, 'data-testid': 'agent-item', 'data-agent-id': String(a.id),
      tabindex: '0', role: 'button', 'aria-pressed': selected ? 'true' : 'false',
    },
      el('div', { class: 'agent-line1' },
        el('span', { class: 'agent-name', 'data-testid': 'agent-name' }, a.name),
        el('span', { class: 'agent-id' }, `#${a.id}`),
        el('span', { class: 'spacer' }),
        el('span', { class: `badge learner-${a.learner}` }, a.learner)),
      el('div', { class: 'agent-line2' },
        el('span', { class: 'agent-world', title: worldText(a) }, worldText(a)), link),
      el('div', { class: 'agent-line3' },
        el('span', { class: `run-text${run ? ` run-${run.status}` : ''}`, 'data-testid': 'agent-run' }, run ? runText(run) : `${a.episodes} episode${a.episodes === 1 ? '' : 's'}, idle`)),
      progress);
    const pick = () => selectAgent(a.id);
    li.addEventListener('click', pick);
    li.addEventListener('keydown', (ev) => { if (ev.key === 'Enter' || ev.key === ' ') { ev.preventDefault(); pick(); } });
    return li;
  }));
}

async function refreshAgents() {
  let list;
  const offset = state.agentOffset;
  try {
    list = await api.agents(offset, AGENT_PAGE);
  } catch (err) {
    return;
  }
  if (offset !== state.agentOffset) return;  // the user turned the page meanwhile
  state.agentTotal = list.total;
  if (list.items.length === 0 && offset > 0 && list.total > 0) {
    // Past the end (agents were deleted): show the last page instead.
    state.agentOffset = Math.floor((list.total - 1) / AGENT_PAGE) * AGENT_PAGE;
    return refreshAgents();
  }
  const seen = new Set();
  for (const a of list.items) {
    seen.add(a.id);
    state.agents.set(a.id, a);
    syncRun(a);
  }
  // Which ids this page covers: from its first (or the start) to its last (or the end when
  // the page is not full, for an agent newer than the list).
  const first = offset === 0 || !list.items.length ? -Infinity : list.items[0].id;
  const last = list.items.length === AGENT_PAGE ? list.items[list.items.length - 1].id : Infinity;
  for (const id of [...state.agents.keys()]) {
    if (seen.has(id)) continue;
    if (id < first || id > last) {
      // On another page: not listed here (the selected agent stays, as it is shown).
      if (!state.selected || state.selected.id !== id) state.agents.delete(id);
      continue;
    }
    // An agent the list lacks may be newer than the list: it is gone only when GET says so.
    api.agent(id).catch((err) => {
      if (!(err instanceof ApiError && err.status === 404) || !state.agents.has(id)) return;
      if (state.selected && state.selected.id === id) agentGone(id);
      else {
        state.agents.delete(id);
        renderAgents();
      }
    });
  }
  state.agentsLoaded = true;
  const fresh = state.selected ? state.agents.get(state.selected.id) : null;
  if (fresh && fresh !== state.selected) {
    // The list is the daemon's view; keep the live priorities the stream gave us.
    if (JSON.stringify(state.selected.link) !== JSON.stringify(fresh.link)) world.setLink(fresh.link);
    state.selected.link = fresh.link;
    state.selected.episodes = fresh.episodes;
    renderRun();
  }
  renderAgents();
}

function agentGone(id) {
  showInfo(`Agent ${id} no longer exists (it was deleted).`);
  state.agents.delete(id);
  deselect();
  renderAgents();
}

// ---- selection ----------------------------------------------------------------------------

function deselect() {
  if (state.stream) state.stream.stop();
  state.stream = null;
  state.selected = null;
  state.loadSeq += 1;
  setHash(null);
  world.reset(null);
  network.clear();
  state.selectedNetwork = null;
  priorities.clear();
  curve.clear();
  $('agent-title').textContent = '';
  setStreamState('idle', 'no agent');
  renderRun();
}

async function cachedNetwork(name) {
  if (!state.networks.has(name)) state.networks.set(name, normaliseNetwork((await api.network(name)).network));
  return state.networks.get(name);
}

async function cachedMap(name) {
  if (!state.maps.has(name)) state.maps.set(name, (await api.map(name)).map);
  return state.maps.get(name);
}

async function selectAgent(id) {
  if (state.selected && state.selected.id === id) return;
  deselect();
  const seq = state.loadSeq;
  setHash(id);
  let agent;
  try {
    agent = await api.agent(id);
  } catch (err) {
    if (seq !== state.loadSeq) return;
    if (err instanceof ApiError && err.status === 404) {
      showError(err, `opening agent ${id}`);
      setHash(null);
    } else showError(err, `opening agent ${id}`);
    return;
  }
  if (seq !== state.loadSeq) return;
  state.selected = agent;
  state.agents.set(agent.id, agent);
  syncRun(agent);
  renderAgents();
  renderRun();
  $('agent-title').textContent = `${agent.name} #${agent.id}`;
  world.reset(agent);
  let net = null;
  try {
    net = await cachedNetwork(agent.network);
    if (agent.world.map) world.setMap(await cachedMap(agent.world.map));
  } catch (err) {
    showError(err, 'loading the agent\u2019s network or map');
  }
  if (seq !== state.loadSeq) return;
  state.selectedNetwork = net;
  if (net) {
    network.show(agent, net);
    priorities.show(agent, net);
  }
  // Stream first, so nothing between the page of episodes and the first frame is lost.
  state.stream = new AgentStream(agent.id, { onFrame, onState: setStreamState, onReopen: () => resync(seq) });
  await loadEpisodes(seq);
}

async function loadEpisodes(seq) {
  const agent = state.selected;
  if (!agent) return;
  try {
    const items = await allEpisodes(agent.id);
    if (seq !== state.loadSeq) return;
    curve.add(items);
    // The API names only the active run; the latest finished one is found from its episodes.
    if (!state.runs.has(agent.id) && items.length) {
      const last = items[items.length - 1];
      if (last.run_id != null) {
        const run = await api.run(agent.id, last.run_id);
        if (seq !== state.loadSeq) return;
        noteRun(agent.id, run);
        renderRun();
        renderAgents();
      }
    }
  } catch (err) {
    if (seq === state.loadSeq && !(err instanceof ApiError && err.status === 404)) showError(err, 'loading episodes');
  }
  curve.render();
}

// A run ended: the episodes its batches stood for, one by one, for the table and the curve.
async function fillIn(seq) {
  const agent = state.selected;
  const from = curve.firstBatched();
  if (!agent || from == null) return;
  try {
    const items = await allEpisodes(agent.id, from);
    if (seq === state.loadSeq) curve.add(items);
  } catch (err) {
    if (seq === state.loadSeq && !(err instanceof ApiError && err.status === 404)) showError(err, 'loading episodes');
  }
}

// The stream came back after a gap: fetch what it may have missed.
async function resync(seq) {
  if (seq !== state.loadSeq || !state.selected) return;
  try {
    const agent = await api.agent(state.selected.id);
    if (seq !== state.loadSeq) return;
    Object.assign(state.selected, agent);
    syncRun(agent);
    priorities.setValues(agent.priorities);
    network.updatePriorities(agent.priorities);
    renderRun();
    renderAgents();
  } catch (err) {
    if (err instanceof ApiError && err.status === 404) agentGone(state.selected.id);
    return;
  }
  await loadEpisodes(seq);
  priorities.refreshPolicy();
}

function setStreamState(kind, detail) {
  const box = $('stream-status');
  box.dataset.state = kind;
  box.textContent = kind === 'live' ? 'stream: live' : kind === 'connecting' ? 'stream: connecting…' : kind === 'closed' ? `stream: ${detail}` : `stream: ${detail}`;
  // A stream that keeps failing may mean the agent is gone: check.
  if (kind === 'closed' && state.selected) {
    const id = state.selected.id;
    api.agent(id).catch((err) => {
      if (err instanceof ApiError && err.status === 404 && state.selected && state.selected.id === id) agentGone(id);
    });
  }
}

// ---- stream frames ------------------------------------------------------------------------

function onFrame(f) {
  if (typeof f.wall_time === 'number') state.streamLagMs = Date.now() - 1000 * f.wall_time;
  const agent = state.selected;
  if (!agent || f.agent_id !== agent.id) return;
  switch (f.type) {
    case 'tick':
      world.onTick(f);
      state.pendingConditions = state.selectedNetwork ? tickConditions(state.selectedNetwork, f) : { conditions: f.conditions, truths: {} };
      break;
    case 'decision':
      state.pendingDecision = f;
      break;
    case 'episode':
      curve.add([curve.fromFrame(f)]);
      agent.episodes = Math.max(agent.episodes, f.episode + 1);
      priorities.refreshSoon();
      break;
    case 'episodes':
      curve.addBatch(f);
      agent.episodes = Math.max(agent.episodes, f.last + 1);
      priorities.refreshSoon();
      break;
    case 'priorities':
      agent.priorities = f.priorities;
      priorities.onFrame(f.priorities);
      network.updatePriorities(f.priorities);
      break;
    case 'run': {
      const run = f.run;
      noteRun(agent.id, run);
      if (!ACTIVE.has(run.status)) {
        fillIn(state.loadSeq);
        priorities.refreshPolicy();
        if (run.status === 'failed') showError(new Error(run.error || 'the run failed'), `run ${run.id} failed`);
        pollHealth();
      }
      renderRun();
      renderAgents();
      break;
    }
    case 'link':
      agent.link = { url: f.url, state: f.state, error: f.error, connects: f.connects, since: f.since };
      world.setLink(agent.link);
      renderAgents();
      break;
    default:
      break;
  }
}

// Decisions can come thousands a second at pace max: the graph shows the latest per frame.
function graphLoop() {
  if (state.pendingConditions) {
    network.updateConditions(state.pendingConditions.conditions, state.pendingConditions.truths);
    priorities.markState(state.pendingConditions.conditions);
    state.pendingConditions = null;
  }
  if (state.pendingDecision) {
    network.updateActivation(state.pendingDecision);
    state.pendingDecision = null;
  }
  requestAnimationFrame(graphLoop);
}
requestAnimationFrame(graphLoop);

// ---- run controls -------------------------------------------------------------------------

function renderRun() {
  const agent = state.selected;
  const form = $('run-form');
  form.hidden = !agent;
  $('run-empty').hidden = !!agent;
  $('run-agent-name').textContent = agent ? `${agent.name} #${agent.id}` : '';
  if (!agent) return;
  const active = activeRun(agent.id);
  const shown = state.runs.get(agent.id) || null;
  $('run-start').disabled = !!active;
  $('run-cancel').disabled = !active;
  const status = $('run-status');
  status.replaceChildren();
  status.dataset.status = shown ? shown.status : 'none';
  status.dataset.runId = shown ? String(shown.id) : '';
  if (!shown) {
    status.append(el('span', { class: 'muted' }, `${agent.episodes} episode${agent.episodes === 1 ? '' : 's'} stored · no run yet`));
    return;
  }
  const pct = shown.episodes ? (100 * shown.completed) / shown.episodes : 0;
  status.append(
    el('div', { class: 'run-line' },
      el('span', {}, `run ${shown.id}: `, el('b', {}, shown.mode), ` ${shown.completed}/${shown.episodes}`),
      el('span', { class: `run-badge run-${shown.status}`, 'data-testid': 'run-status-badge' }, shown.status)),
    el('div', { class: 'progress' }, el('div', { class: `progress-fill${active ? '' : ' done'}`, style: `width:${pct}%` })));
  if (shown.error) status.append(el('div', { class: 'run-error' }, shown.error));
}

async function startRun(ev) {
  ev.preventDefault();
  const agent = state.selected;
  if (!agent) return;
  const raw = $('run-episodes').value.trim();
  const body = { mode: $('run-mode').value, episodes: raw === '' ? null : Number(raw), pace: $('run-pace').value };
  $('run-start').disabled = true;
  try {
    const run = await api.startRun(agent.id, body);
    if (state.selected !== agent) return;
    noteRun(agent.id, run);
  } catch (err) {
    showError(err, 'starting a run');
  }
  renderRun();
  renderAgents();
  pollHealth();
}

async function cancelRun() {
  const agent = state.selected;
  const active = agent ? activeRun(agent.id) : null;
  if (!active) return;
  $('run-cancel').disabled = true;
  try {
    noteRun(agent.id, await api.cancelRun(agent.id, active.id));
  } catch (err) {
    showError(err, 'cancelling the run');
  }
  renderRun();
  renderAgents();
}

let deleteArmed = null;
async function deleteAgent() {
  const agent = state.selected;
  if (!agent) return;
  const button = $('agent-delete');
  if (!deleteArmed) {
    button.textContent = `Delete ${agent.name} #${agent.id}? Click again`;
    button.classList.add('armed');
    deleteArmed = setTimeout(() => {
      deleteArmed = null;
      button.textContent = 'Delete agent';
      button.classList.remove('armed');
    }, 4000);
    return;
  }
  clearTimeout(deleteArmed);
  deleteArmed = null;
  button.textContent = 'Delete agent';
  button.classList.remove('armed');
  try {
    await api.deleteAgent(agent.id);
    state.agents.delete(agent.id);
    state.runs.delete(agent.id);
    deselect();
    renderAgents();
    showInfo(`Deleted agent ${agent.name} #${agent.id}.`);
  } catch (err) {
    showError(err, 'deleting the agent');
  }
}

// ---- new agent ----------------------------------------------------------------------------

async function loadChoices() {
  try {
    const [nets, maps] = await Promise.all([api.networks(), api.maps()]);
    const netSel = $('new-network');
    netSel.replaceChildren(...nets.items.map((n) => el('option', { value: n.name }, n.name)));
    for (const n of nets.items) state.networks.set(n.name, normaliseNetwork(n.network));
    const mapSel = $('new-map');
    mapSel.replaceChildren(...maps.items.map((m) => el('option', { value: m.name }, m.name)));
    for (const m of maps.items) state.maps.set(m.name, m.map);
    $('new-agent-form').dataset.ready = 'true';
  } catch (err) {
    showError(err, 'loading networks and maps');
  }
}

function worldKindChanged() {
  const kind = $('new-world-kind').value;
  const robot = kind === 'robot';
  $('new-url-label').hidden = !robot;
  // A symbolic world is a domain described beside its network: no map.
  $('new-map-label').hidden = kind === 'symbolic';
  $('new-domain-label').hidden = kind !== 'symbolic';
  if (kind === 'symbolic') domainChanged();
  // A robot world takes its task (target, speeds, time limit) from a map too.
  $('new-map-label').firstChild.textContent = robot ? 'Task map ' : 'Map ';
}

// The built-in domain's network goes with it.
function domainChanged() {
  const domain = $('new-domain').value.trim();
  const networks = $('new-network');
  if ([...networks.options].some((o) => o.value === domain)) networks.value = domain;
}

async function createAgent(ev) {
  ev.preventDefault();
  const name = $('new-name').value.trim();
  const kind = $('new-world-kind').value;
  const worldBody = kind === 'sim'
    ? { kind: 'sim', map: $('new-map').value }
    : kind === 'symbolic'
      ? { kind: 'symbolic', domain: $('new-domain').value.trim() }
      : { kind: 'robot', url: $('new-url').value.trim(), ...($('new-map').value ? { map: $('new-map').value } : {}) };
  const body = { network: $('new-network').value, learner: $('new-learner').value, world: worldBody };
  if (name) body.name = name;
  const button = $('new-agent-create');
  button.disabled = true;
  try {
    const agent = await api.createAgent(body);
    // The newest agent is on the last page: show that one.
    state.agentTotal += 1;
    const lastPage = Math.floor((state.agentTotal - 1) / AGENT_PAGE) * AGENT_PAGE;
    if (lastPage !== state.agentOffset) {
      state.agentOffset = lastPage;
      state.agents.clear();
      refreshAgents();
    }
    state.agents.set(agent.id, agent);
    $('new-name').value = '';
    showInfo(`Created agent ${agent.name} #${agent.id}.`);
    await selectAgent(agent.id);
  } catch (err) {
    showError(err, 'creating an agent');
  } finally {
    button.disabled = false;
  }
  renderAgents();
  pollHealth();
}

// ---- start-up -----------------------------------------------------------------------------

$('run-form').addEventListener('submit', startRun);
$('run-cancel').addEventListener('click', cancelRun);
$('agent-delete').addEventListener('click', deleteAgent);
$('new-agent-form').addEventListener('submit', createAgent);
function turnAgentPage(step) {
  const offset = Math.max(0, state.agentOffset + step * AGENT_PAGE);
  if (offset === state.agentOffset || offset >= Math.max(state.agentTotal, 1)) return;
  state.agentOffset = offset;
  for (const id of [...state.agents.keys()]) if (!state.selected || state.selected.id !== id) state.agents.delete(id);
  renderAgents();
  refreshAgents();
}
$('agent-prev').addEventListener('click', () => turnAgentPage(-1));
$('agent-next').addEventListener('click', () => turnAgentPage(1));
$('new-world-kind').addEventListener('change', worldKindChanged);
$('new-domain').addEventListener('change', domainChanged);
// ---- the two views: the dashboard, and the designer at #designer (or /designer) -----------

let designer = null;
function designerWanted() {
  return location.hash === '#designer' || (location.pathname === '/designer' && location.hash === '');
}
function showView() {
  const wanted = designerWanted();
  $('layout').hidden = wanted;
  $('nav-dashboard').classList.toggle('current', !wanted);
  $('nav-designer').classList.toggle('current', wanted);
  document.body.dataset.view = wanted ? 'designer' : 'dashboard';
  if (wanted) {
    if (!designer) designer = new Designer();
    designer.show();
  } else if (designer) {
    designer.hide();
  }
}

window.addEventListener('hashchange', () => {
  showView();
  if (designerWanted()) return;
  const id = hashAgent();
  if (id && (!state.selected || state.selected.id !== id)) selectAgent(id);
  else if (!id && state.selected) deselect();
});

// A panel enlarged over the dashboard (a large network's graph, a 1,024-row policy), and back.
for (const button of document.querySelectorAll('[data-expand]')) {
  button.addEventListener('click', () => {
    const panel = button.closest('.panel');
    const open = !panel.classList.contains('expanded');
    for (const p of document.querySelectorAll('.panel.expanded')) p.classList.remove('expanded');
    panel.classList.toggle('expanded', open);
  });
}
document.addEventListener('keydown', (e) => {
  if (e.key === 'Escape') for (const p of document.querySelectorAll('.panel.expanded')) p.classList.remove('expanded');
});

async function start() {
  showView();
  renderRun();
  worldKindChanged();
  pollHealth();
  await Promise.all([loadChoices(), refreshAgents()]);
  const id = hashAgent();
  if (id) await selectAgent(id);
  document.body.dataset.ready = 'true';
  setInterval(pollHealth, 5000);
  setInterval(refreshAgents, 3000);
}

start();

// For tests and the curious: the page's view of things, read-only.
window.sanrlDashboard = {
  get selectedId() { return state.selected ? state.selected.id : null; },
  get episodes() { return curve.size; },
  // How often the stream of the selected agent opened and closed (a reconnect shows in both).
  get streamOpens() { return state.stream ? state.stream.opens : 0; },
  get streamCloses() { return state.stream ? (state.stream.closes || 0) : 0; },
  // The most episodes one `episodes` batch brought (how far the curve may trail the store).
  get largestBatch() { return curve.largestBatch; },
  // How long the last frame took from the daemon to the page (ms).
  get streamLagMs() { return state.streamLagMs; },
  get curveRenderMs() { return curve.renderMs; },
  graph: () => network.snapshot(),
  designerGraph: () => (designer ? designer.graphSnapshot() : { nodes: [], edges: [] }),
};
