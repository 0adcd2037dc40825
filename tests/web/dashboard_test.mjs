// web.dashboard: the sanrld dashboard in Debian's Chromium (headless, driven by
// playwright-core) against a real sanrld on 127.0.0.1, through the page only; the REST API is
// read beside it to check that the page agrees.
//
//   node dashboard_test.mjs SANRLD DIST_DIR ARTEFACT_DIR [watch|designer]
//
// With `watch`, only the long story: a 100,000-episode training run watched for a minute;
// with `designer`, only the network designer's.
// SANRLD serves the dashboard built into it, which must be DIST_DIR's files byte for byte
// (the bundle this build made); screenshots go to ARTEFACT_DIR. Chromium is
// $SANRL_CHROMIUM or /usr/bin/chromium; playwright-core is found through NODE_PATH.
import { createRequire } from 'node:module';
import { spawn } from 'node:child_process';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import crypto from 'node:crypto';

const require = createRequire(import.meta.url);

const CHROMIUM_FLAGS = [
  '--headless', '--no-sandbox', '--disable-gpu', '--no-first-run',
  '--disable-background-networking', '--disable-component-update', '--disable-sync',
];
const VIEWPORT = { width: 1280, height: 800 };

// ---- plumbing ---------------------------------------------------------------------------

class Failure extends Error {}

function fail(message) {
  throw new Failure(message);
}

function check(condition, message) {
  if (!condition) fail(message);
}

const t0 = Date.now();
function log(message) {
  console.log(`[${((Date.now() - t0) / 1000).toFixed(1).padStart(6)} s] ${message}`);
}

const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

// Polls fn until it returns a truthy value; fails with `what` after `timeout` ms.
async function waitFor(what, fn, timeout = 15000, every = 100) {
  const end = Date.now() + timeout;
  let last;
  for (;;) {
    try {
      last = await fn();
      if (last) return last;
    } catch (err) {
      last = err;
    }
    if (Date.now() > end) fail(`timed out after ${timeout} ms waiting for ${what}${last instanceof Error ? ` (last error: ${last.message})` : ''}`);
    await sleep(every);
  }
}

const tempDirs = [];
function tempDir(prefix) {
  const dir = fs.mkdtempSync(path.join(os.tmpdir(), prefix));
  tempDirs.push(dir);
  return dir;
}

// ---- sanrld -----------------------------------------------------------------------------

const daemons = new Set();

class Daemon {
  // A fresh database on a free port, or (restart) the database and port of an earlier one.
  constructor(binary, webDir, name, extraArgs = [], restart = null) {
    this.name = name;
    this.dir = restart ? restart.dir : tempDir(`sanrl-web-${name}-`);
    this.output = '';
    // Port 0: the daemon picks a free port and logs it (at level info).
    const listen = restart ? restart.base.replace('http://', '') : '127.0.0.1:0';
    const args = ['--listen', listen, '--db', path.join(this.dir, 'sanrl.db'), ...(webDir ? ['--web-dir', webDir] : []), '--log-level', 'info', ...extraArgs];
    this.proc = spawn(binary, args, { stdio: ['ignore', 'pipe', 'pipe'] });
    daemons.add(this);
    this.exited = new Promise((resolve) => this.proc.on('exit', (code, signal) => {
      daemons.delete(this);
      resolve({ code, signal });
    }));
    this.proc.stdout.on('data', (d) => { this.output += d; });
    this.proc.stderr.on('data', (d) => { this.output += d; });
  }

  async ready() {
    const port = await waitFor(`sanrld (${this.name}) to say where it listens`, async () => {
      if (this.proc.exitCode !== null) fail(`sanrld (${this.name}) exited with ${this.proc.exitCode}:\n${this.output}`);
      const m = /listening on (?:http:\/\/)?127\.0\.0\.1:(\d+)/.exec(this.output);
      return m ? Number(m[1]) : null;
    }, 15000, 50);
    this.base = `http://127.0.0.1:${port}`;
    await waitFor(`GET /v1/health of sanrld (${this.name})`, async () => (await fetch(`${this.base}/v1/health`)).ok, 15000, 100);
    log(`sanrld (${this.name}) is up at ${this.base}`);
    return this;
  }

  async rest(method, route, body, token) {
    const headers = {};
    if (body !== undefined) headers['Content-Type'] = 'application/json';
    if (token) headers.Authorization = `Bearer ${token}`;
    const r = await fetch(`${this.base}${route}`, { method, headers, body: body === undefined ? undefined : JSON.stringify(body) });
    const text = await r.text();
    return { status: r.status, body: text ? JSON.parse(text) : null };
  }

  async get(route) {
    const r = await this.rest('GET', route);
    check(r.status === 200, `GET ${route} answered ${r.status}: ${JSON.stringify(r.body)}`);
    return r.body;
  }

  async stop() {
    if (this.proc.exitCode !== null || this.proc.signalCode !== null) return;
    this.proc.kill('SIGTERM');
    const done = await Promise.race([this.exited, sleep(10000).then(() => null)]);
    if (!done) {
      this.proc.kill('SIGKILL');
      await this.exited;
    }
  }
}

function killAll() {
  for (const d of daemons) {
    try {
      d.proc.kill('SIGKILL');
    } catch {
      // gone already
    }
  }
}
process.on('exit', () => {
  killAll();
  for (const dir of tempDirs) fs.rmSync(dir, { recursive: true, force: true });
});
for (const sig of ['SIGINT', 'SIGTERM']) process.on(sig, () => { killAll(); process.exit(1); });

// ---- the browser ------------------------------------------------------------------------

let playwright;
const contexts = [];

async function openBrowser(daemon) {
  const userDataDir = tempDir('sanrl-web-chromium-');
  const context = await playwright.chromium.launchPersistentContext(userDataDir, {
    executablePath: chromiumPath,
    args: CHROMIUM_FLAGS,
    headless: true,
    viewport: VIEWPORT,
  });
  contexts.push(context);
  const page = context.pages()[0] || (await context.newPage());
  watchPage(page, daemon);
  return { context, page };
}

// Every request must go to the daemon (nothing from a CDN, no web fonts), and the page must
// not throw.
const pageErrors = [];
function watchPage(page, daemon) {
  page.on('pageerror', (err) => pageErrors.push(`${err.message}`));
  page.on('request', (req) => {
    const url = req.url();
    if (url.startsWith('data:') || url === 'about:blank') return;
    const origin = new URL(url).origin;
    const wsOrigin = daemon.base.replace(/^http/, 'ws');
    if (origin !== daemon.base && origin !== wsOrigin) pageErrors.push(`request outside the daemon: ${url}`);
  });
  page.on('console', (msg) => {
    // The browser itself logs failed requests (the 4xx this test provokes, and everything while
    // the daemon is stopped); anything else logged as an error is the page's.
    const browserNoise = /Failed to load resource|WebSocket connection to .* failed/;
    if (msg.type() === 'error' && !browserNoise.test(msg.text())) pageErrors.push(`console error: ${msg.text()}`);
  });
}

function checkNoPageErrors() {
  check(pageErrors.length === 0, `the page reported errors:\n  ${pageErrors.join('\n  ')}`);
}

let artefacts;
async function shot(page, name, selector) {
  const file = path.join(artefacts, `${name}.png`);
  if (selector) await page.locator(selector).screenshot({ path: file });
  else await page.screenshot({ path: file, fullPage: true });
  log(`screenshot ${file}`);
}

const tid = (id) => `[data-testid="${id}"]`;

// A hash of the world canvas's pixels.
async function canvasHash(page) {
  return page.evaluate(() => {
    const c = document.querySelector('[data-testid="world-canvas"]');
    const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
    let h = 2166136261;
    for (let i = 0; i < d.length; i += 4) {
      h ^= d[i] | (d[i + 1] << 8) | (d[i + 2] << 16);
      h = Math.imul(h, 16777619);
    }
    return `${c.width}x${c.height}:${(h >>> 0).toString(16)}`;
  });
}

const curvePoints = (page) => page.locator(tid('curve')).getAttribute('data-points').then(Number);
const episodeRows = (page) => page.locator(`${tid('episodes-table')} tbody tr`).count();
const runStatus = (page) => page.locator(tid('run-status')).getAttribute('data-status');
const tokenModalVisible = (page) => page.locator(tid('token-modal')).isVisible();

async function policyModule(page, stateKey) {
  const row = page.locator(`${tid('policy-table')} tbody tr[data-state="${stateKey}"]`);
  check((await row.count()) === 1, `the policy table has ${await row.count()} rows for state "${stateKey}"`);
  return (await row.locator(tid('policy-module')).textContent()).trim();
}

// Moves a goal's slider the way a user's drag ends: the value, then input and change events.
async function setSlider(page, goal, value) {
  const slider = page.locator(`input[type="range"][data-goal="${goal}"]`);
  check((await slider.count()) === 1, `no slider for goal ${goal}`);
  await slider.fill(String(value));
}

async function lastToast(page) {
  const toast = page.locator(tid('error-toast')).first();
  await toast.waitFor({ state: 'visible', timeout: 10000 });
  const text = async (id) => {
    const l = toast.locator(tid(id));
    return (await l.count()) ? (await l.textContent()).trim() : null;
  };
  return { code: await text('error-code'), message: await text('error-message'), path: await text('error-path') };
}

async function dismissToasts(page) {
  await page.evaluate(() => document.querySelectorAll('[data-testid="error-toast"], [data-testid="info-toast"]').forEach((t) => t.remove()));
}

// ---- the main story ---------------------------------------------------------------------

async function mainStory(binary, dist) {
  const daemon = await new Daemon(binary, '', 'main').ready();
  const { page } = await openBrowser(daemon);

  // The page and its assets come from the daemon, which embeds this build's bundle.
  const index = await fetch(`${daemon.base}/`);
  check(index.ok && /text\/html/.test(index.headers.get('content-type') || ''), `GET / answered ${index.status} ${index.headers.get('content-type')}`);
  for (const [route, file] of [['/', 'index.html'], ['/app.js', 'app.js'], ['/app.css', 'app.css']]) {
    const r = await fetch(`${daemon.base}${route}`);
    check(r.ok, `GET ${route} failed: ${r.status}`);
    const served = Buffer.from(await r.arrayBuffer());
    check(served.equals(fs.readFileSync(path.join(dist, file))), `GET ${route} is not ${path.join(dist, file)}: sanrld embeds another bundle`);
  }

  await page.goto(`${daemon.base}/`);
  await page.waitForSelector('body[data-ready="true"]', { timeout: 15000 });
  check(await page.locator(tid('agent-list-empty')).isVisible(), 'with no agents the list does not say so');
  // The form offers what the daemon has.
  const networks = (await daemon.get('/v1/networks')).items.map((n) => n.name);
  const maps = (await daemon.get('/v1/maps')).items.map((m) => m.name);
  const offered = async (sel) => page.locator(`${sel} option`).evaluateAll((os) => os.map((o) => o.value));
  check(JSON.stringify(await offered(tid('new-agent-network'))) === JSON.stringify(networks), `network choices ${await offered(tid('new-agent-network'))} are not GET /v1/networks ${networks}`);
  check(JSON.stringify(await offered(tid('new-agent-map'))) === JSON.stringify(maps), `map choices are not GET /v1/maps ${maps}`);
  check(maps.includes('paper'), 'the built-in map paper is missing');
  await shot(page, '01-empty');

  // Create an agent from the form: the default (built-in) network, SAN-RL, the paper map.
  const network = networks[0];
  await page.fill(tid('new-agent-name'), 'scout');
  await page.selectOption(tid('new-agent-network'), network);
  await page.selectOption(tid('new-agent-learner'), 'san-rl');
  await page.selectOption(tid('new-agent-world-kind'), 'sim');
  await page.selectOption(tid('new-agent-map'), 'paper');
  await page.click(tid('new-agent-create'));
  const item = page.locator(`${tid('agent-item')}.selected`);
  await item.waitFor({ timeout: 10000 });
  const agentId = Number(await item.getAttribute('data-agent-id'));
  const agents = (await daemon.get('/v1/agents')).items;
  check(agents.length === 1, `the daemon has ${agents.length} agents after one was created`);
  const agent = agents[0];
  check(agent.id === agentId && agent.name === 'scout' && agent.network === network && agent.learner === 'san-rl'
    && agent.world.kind === 'sim' && agent.world.map === 'paper', `the agent created is not the one asked for: ${JSON.stringify(agent)}`);
  check(new URL(page.url()).hash === `#agent=${agentId}`, `the URL hash is ${new URL(page.url()).hash}, not #agent=${agentId}`);
  log(`created agent ${agentId} from the page`);

  // The network graph shows the network's conditions, modules and goals.
  const net = (await daemon.get(`/v1/networks/${network}`)).network;
  await waitFor('the network graph', async () => (await page.locator(tid('network-graph')).getAttribute('data-modules')) === String(net.modules.length));
  const graph = await page.evaluate(() => window.sanrlDashboard.graph());
  for (const c of net.conditions) check(graph.nodes.some((n) => n.id === `c:${c}`), `no graph node for condition ${c}`);
  for (const m of net.modules) check(graph.nodes.some((n) => n.id === `m:${m.name}`), `no graph node for module ${m.name}`);
  for (const g of net.goals) check(graph.nodes.some((n) => n.id === `g:${g.name}`), `no graph node for goal ${g.name}`);

  // Train 200 episodes at pace max: the canvas changes and the curve grows while it runs.
  const before = await canvasHash(page);
  await page.selectOption(tid('run-mode'), 'train');
  await page.fill(tid('run-episodes'), '200');
  await page.selectOption(tid('run-pace'), 'max');
  // Read before the start: an optimized daemon may be well into the run by the first poll.
  const points = [await curvePoints(page)];
  const rows = [await episodeRows(page)];
  await page.click(tid('run-start'));
  const hashes = new Set([before]);
  const end = Date.now() + 120000;
  let status;
  for (;;) {
    hashes.add(await canvasHash(page));
    const p = await curvePoints(page);
    if (p !== points[points.length - 1]) points.push(p);
    const r = await episodeRows(page);
    if (r !== rows[rows.length - 1]) rows.push(r);
    status = await runStatus(page);
    if (status !== 'queued' && status !== 'running' && status !== 'none') break;
    check(Date.now() < end, `the training run did not end within 120 s (status ${status})`);
    await sleep(40);
  }
  check(status === 'completed', `the training run ended ${status}`);
  const frames = Number(await page.locator(tid('world-canvas')).getAttribute('data-frames'));
  check(frames > 0, 'the world canvas received no tick frames during the run');
  // The last frames fade the trail: keep looking a little after the run.
  for (let i = 0; i < 5; i++) { hashes.add(await canvasHash(page)); await sleep(100); }
  // At pace max an episode lasts a few milliseconds, so the throttled ticks show little
  // motion; the canvas must still have changed. Smooth motion is checked at real-time pace.
  check(hashes.size >= 2, `the world canvas did not change over the run (${frames} tick frames)`);
  await waitFor('the curve to hold all 200 episodes', async () => (await curvePoints(page)) === 200 && (await episodeRows(page)) === 200, 10000);
  points.push(200);
  check(points[0] === 0 && points.every((v, i) => i === 0 || v >= points[i - 1]), `the curve did not grow steadily: ${points}`);
  log(`training: ${hashes.size} distinct canvas images from ${frames} tick frames; curve points seen ${[...new Set(points)].join(' → ')}; table rows seen ${rows.join(' → ')}`);
  const stored = await daemon.get(`/v1/agents/${agentId}/episodes?limit=1`);
  check(stored.total === 200, `the daemon stored ${stored.total} episodes, not 200`);
  const latest = page.locator(`${tid('episodes-table')} tbody tr`).first();
  check((await latest.getAttribute('data-index')) === '199', 'the episodes table does not show the latest episode first');
  await shot(page, '02-trained');
  await shot(page, '02a-curve', '#curve-panel');

  // Watch one greedy episode at real-time pace: the robot moves smoothly on the canvas, the
  // network highlights the running module; then cancel it from the page.
  await page.selectOption(tid('run-mode'), 'test');
  await page.fill(tid('run-episodes'), '3');
  await page.selectOption(tid('run-pace'), 'realtime');
  await page.click(tid('run-start'));
  await waitFor('the real-time run to start', async () => (await runStatus(page)) === 'running', 10000);
  await waitFor('a tick of the real-time episode (episode 200)', async () => ((await page.locator(tid('hud-episode')).textContent()) || '').trim() === 'episode 200', 10000);
  const live = new Set();
  const times = [];
  for (let i = 0; i < 8; i++) {
    live.add(await canvasHash(page));
    times.push(Number(/t ([\d.]+)/.exec(await page.locator(tid('hud-time')).textContent())[1]));
    await sleep(250);
  }
  check(live.size >= 6, `the canvas changed only ${live.size} times in 8 looks 250 ms apart during a real-time episode`);
  check(times.every((v, i) => i === 0 || v > times[i - 1]), `the episode time shown did not advance: ${times}`);
  const running = await page.locator(tid('network-graph')).getAttribute('data-running');
  check(net.modules.some((m) => m.name === running), `no module is highlighted as running in the graph (data-running="${running}")`);
  const graphLive = await page.evaluate(() => window.sanrlDashboard.graph());
  check(graphLive.nodes.filter((n) => n.id.startsWith('c:')).every((n) => /\b(true|false)\b/.test(n.classes)), 'condition nodes do not show true/false during an episode');
  await shot(page, '03-realtime');
  await shot(page, '03a-world', '#world-panel');
  await shot(page, '03b-network', '.panel-network');
  await page.click(tid('run-cancel'));
  const cancelled = await waitFor('the real-time run to end', async () => {
    const s = await runStatus(page);
    return s === 'queued' || s === 'running' ? null : s;
  }, 15000);
  check(cancelled === 'cancelled', `the real-time run ended ${cancelled} after Cancel run`);
  const runId = await page.locator(tid('run-status')).getAttribute('data-run-id');
  const restRun = await daemon.get(`/v1/agents/${agentId}/runs/${runId}`);
  check(restRun.status === 'cancelled', `GET the run says ${restRun.status}, the page says cancelled`);
  const afterCancel = (await daemon.get(`/v1/agents/${agentId}/episodes?limit=1`)).total;
  check(afterCancel === 200 + restRun.completed, `${afterCancel} episodes stored after the cancelled run completed ${restRun.completed}: the cancelled episode was stored`);
  log(`real-time episode: ${live.size} distinct canvas images, time ${times[0]} → ${times[times.length - 1]} s, running module ${running}; cancelled`);

  // Priorities: reach_target 1.5 over stay_safe 1.0 makes the agent run past the enemy... (1.5,
  // not the paper's 1.1: the agent's seed is random, and in {Enemy} the goal terms differ by
  // 70·0.5 = 35 against at most ω·|ΔQ| = 20 from what it learnt, where at 1.1 the 7 could be
  // outweighed by values 0.35 apart: the test failed so once.)
  const flip = async (reach, safe, expected) => {
    await setSlider(page, 'stay_safe', safe);
    await setSlider(page, 'reach_target', reach);
    const want = JSON.stringify({ reach_target: reach, stay_safe: safe });
    await waitFor(`the policy under reach_target ${reach}, stay_safe ${safe}`, async () => {
      const p = JSON.parse((await page.locator(tid('policy-table')).getAttribute('data-priorities')) || '{}');
      return JSON.stringify({ reach_target: p.reach_target, stay_safe: p.stay_safe }) === want;
    }, 10000);
    const rest = await daemon.get(`/v1/agents/${agentId}/priorities`);
    check(rest.reach_target === reach && rest.stay_safe === safe, `the daemon holds priorities ${JSON.stringify(rest)}, not ${want}`);
    const restPolicy = await daemon.get(`/v1/agents/${agentId}/policy`);
    const restEnemy = restPolicy.policy.find((e) => e.state.join(',') === 'Enemy');
    const shown = await policyModule(page, 'Enemy');
    check(shown === String(restEnemy.module), `the page's policy for state Enemy says ${shown}, GET /policy says ${restEnemy.module}`);
    for (const e of restPolicy.policy) {
      const m = await policyModule(page, e.state.join(','));
      check(m === (e.module ?? 'none executable'), `the page's policy for state [${e.state}] says ${m}, GET /policy says ${e.module}`);
    }
    check(shown === expected, `at reach_target ${reach}, stay_safe ${safe} the policy for state Enemy is ${shown} (page and REST agree), not ${expected}`);
    const value = async (goal) => (await page.locator(tid(`priority-value-${goal}`)).textContent()).trim();
    check((await value('reach_target')) === reach.toFixed(2) && (await value('stay_safe')) === safe.toFixed(2), 'the sliders do not show their numbers');
    log(`reach_target ${reach}, stay_safe ${safe}: state Enemy -> ${shown} (page and REST agree)`);
  };
  await flip(1.5, 1.0, 'GoToTarget');
  await shot(page, '04-policy-gototarget', '#right');
  // ... and stay_safe 1.5 over reach_target 1.0 makes it hide.
  await flip(1.0, 1.5, 'Hide');
  await shot(page, '05-policy-hide', '#right');

  // Reload: the same agent, sliders, curve, episodes and policy.
  await page.reload();
  await page.waitForSelector('body[data-ready="true"]', { timeout: 15000 });
  await waitFor('the agent to be selected again after a reload', async () => (await page.locator(`${tid('agent-item')}.selected`).getAttribute('data-agent-id')) === String(agentId), 10000);
  await waitFor(`the curve and episodes table (${afterCancel} episodes) after a reload`, async () => (await curvePoints(page)) === afterCancel && (await episodeRows(page)) === afterCancel, 10000);
  await waitFor('the policy table after a reload', async () => (await page.locator(tid('policy-table')).getAttribute('data-loaded')) === 'true', 10000);
  check((await page.locator('input[data-goal="reach_target"]').inputValue()) === '1' && (await page.locator('input[data-goal="stay_safe"]').inputValue()) === '1.5',
    'the sliders do not show the stored priorities after a reload');
  check((await policyModule(page, 'Enemy')) === 'Hide', 'after a reload the policy for state Enemy is not Hide');
  check((await page.locator(tid('world-canvas')).isVisible()), 'no world canvas after a reload');
  await shot(page, '06-reloaded');

  // Errors as the API states them: a name over 128 characters, then a run of 0 episodes.
  const longName = 'n'.repeat(129);
  const expected = await daemon.rest('POST', '/v1/agents', { name: longName, network, learner: 'san-rl', world: { kind: 'sim', map: 'paper' } });
  check(expected.status === 400, `the daemon accepted a 129-character name (${expected.status})`);
  await dismissToasts(page);
  await page.fill(tid('new-agent-name'), longName);
  await page.selectOption(tid('new-agent-map'), 'paper');
  await page.click(tid('new-agent-create'));
  let toast = await lastToast(page);
  check(toast.code === `400 ${expected.body.error.code}` && toast.message === expected.body.error.message && toast.path === (expected.body.error.path ?? null),
    `the page showed ${JSON.stringify(toast)} for the API's ${JSON.stringify(expected.body.error)}`);
  check((await daemon.get('/v1/agents')).items.length === 1, 'a refused agent was created');
  await shot(page, '07-error-toast');
  await dismissToasts(page);
  await page.fill(tid('run-episodes'), '0');
  await page.click(tid('run-start'));
  const runError = (await daemon.rest('POST', `/v1/agents/${agentId}/runs`, { mode: 'test', episodes: 0, pace: 'realtime' })).body.error;
  toast = await lastToast(page);
  check(toast.code === `400 ${runError.code}` && toast.message === runError.message && toast.path === (runError.path ?? null),
    `the page showed ${JSON.stringify(toast)} for the API's ${JSON.stringify(runError)}`);
  log(`API errors shown as stated: "${expected.body.error.message}" (path ${expected.body.error.path}), "${runError.message}" (path ${runError.path})`);
  await dismissToasts(page);

  // A robot world: its link state in the list (nothing listens on the port: never connected).
  const robot = await daemon.rest('POST', '/v1/agents', { name: 'rover', network, learner: 'san-rl', world: { kind: 'robot', url: 'ws://127.0.0.1:9/', map: 'paper' } });
  check(robot.status === 201, `creating a robot agent answered ${robot.status}: ${JSON.stringify(robot.body)}`);
  const rover = page.locator(`${tid('agent-item')}[data-agent-id="${robot.body.id}"]`);
  await rover.waitFor({ timeout: 10000 });
  await rover.click();
  await waitFor('the robot agent selected', async () => new URL(page.url()).hash === `#agent=${robot.body.id}`, 5000);
  const linkState = await waitFor('the robot link state in the list', async () => {
    const l = rover.locator(tid('agent-link'));
    return (await l.count()) ? (await l.textContent()).trim() : null;
  }, 10000);
  check(['connecting', 'disconnected'].includes(linkState), `the robot agent's link shows "${linkState}"`);
  check(/robot/.test(await page.locator(tid('world-kind')).textContent()), 'the world panel does not say it is a robot world');
  await shot(page, '08-robot-world');
  log(`robot agent ${robot.body.id}: link ${linkState}`);

  // A deleted agent: the page lets go of it.
  check((await daemon.rest('DELETE', `/v1/agents/${robot.body.id}`)).status === 204, 'deleting the robot agent failed');
  await waitFor('the page to drop the deleted agent', async () => (await rover.count()) === 0 && new URL(page.url()).hash === '', 10000);
  check(await page.locator('#world-empty').isVisible(), 'after its agent is deleted the world panel does not say so');
  log('a deleted agent leaves the page');

  // The daemon stops: the stream closes and the page says so; it comes back: the stream
  // reopens by itself (with backoff) and the page shows the agent as before.
  await page.click(`${tid('agent-item')}[data-agent-id="${agentId}"]`);
  await waitFor('the stream of agent 1 to be live', async () => (await page.locator(tid('stream-status')).getAttribute('data-state')) === 'live', 10000);
  await daemon.stop();
  await waitFor('the page to see the stream closed', async () => (await page.locator(tid('stream-status')).getAttribute('data-state')) === 'closed', 10000);
  const closedText = (await page.locator(tid('stream-status')).textContent()).trim();
  await waitFor('the page to see the daemon down', async () => (await page.locator(tid('daemon-status')).getAttribute('data-state')) === 'down', 10000);
  await shot(page, '11-daemon-stopped');
  const again = await new Daemon(binary, '', 'main-restarted', [], daemon).ready();
  await waitFor('the stream to reopen after the daemon restarted', async () => (await page.locator(tid('stream-status')).getAttribute('data-state')) === 'live', 20000);
  await waitFor('the agent still shown after the restart', async () => (await curvePoints(page)) === afterCancel
    && (await page.locator(`${tid('agent-item')}.selected`).getAttribute('data-agent-id')) === String(agentId), 10000);
  log(`daemon stopped: the page said "${closedText}"; restarted: the stream is live again`);

  checkNoPageErrors();
  await again.stop();
}

// ---- the token story --------------------------------------------------------------------

async function tokenStory(binary, dist) {
  const token = crypto.randomBytes(18).toString('hex');
  const dir = tempDir('sanrl-web-token-');
  const tokenFile = path.join(dir, 'token');
  fs.writeFileSync(tokenFile, `${token}\n`, { mode: 0o600 });
  const daemon = await new Daemon(binary, '', 'token', ['--token-file', tokenFile]).ready();
  const { context, page } = await openBrowser(daemon);
  await page.goto(`${daemon.base}/`);
  await page.waitForSelector('body[data-ready="true"]', { timeout: 15000 });
  check(!(await tokenModalVisible(page)), 'the token is asked for before anything needs it');

  // The first request that changes state asks for the token; a wrong one is asked again.
  const unauthorized = (await daemon.rest('POST', '/v1/agents', { network: 'navigation', learner: 'san-rl', world: { kind: 'sim', map: 'paper' } })).body.error;
  await page.selectOption(tid('new-agent-map'), 'paper');
  await page.fill(tid('new-agent-name'), 'guarded');
  await page.click(tid('new-agent-create'));
  await page.locator(tid('token-modal')).waitFor({ state: 'visible', timeout: 10000 });
  await shot(page, '09-token-modal');
  await page.fill(tid('token-input'), `${token}-wrong`);
  await page.click(tid('token-submit'));
  await waitFor('the modal to say the token was wrong', async () => (await page.locator(tid('token-error')).isVisible())
    && (await page.locator(tid('token-error')).textContent()).includes(unauthorized.message), 10000);
  await page.fill(tid('token-input'), token);
  await page.click(tid('token-submit'));
  const item = page.locator(`${tid('agent-item')}.selected`);
  await item.waitFor({ timeout: 10000 });
  check(!(await tokenModalVisible(page)), 'the token modal stayed open');
  check((await daemon.get('/v1/agents')).items.length === 1, 'the agent was not created with the token');
  const id = Number(await item.getAttribute('data-agent-id'));

  // It is not asked again in this tab, not even after a reload.
  await page.reload();
  await page.waitForSelector('body[data-ready="true"]', { timeout: 15000 });
  await page.selectOption(tid('run-mode'), 'train');
  await page.fill(tid('run-episodes'), '5');
  await page.selectOption(tid('run-pace'), 'max');
  await page.click(tid('run-start'));
  await waitFor('the run with the token to complete', async () => (await runStatus(page)) === 'completed', 60000);
  await setSlider(page, 'reach_target', 1.25);
  await waitFor('the priority change with the token', async () => (await daemon.get(`/v1/agents/${id}/priorities`)).reach_target === 1.25, 10000);
  check(!(await tokenModalVisible(page)), 'the token was asked for a second time in the same tab');
  log('token: asked once (a wrong one asked again), then create, run and priorities succeed');

  // Another tab does not have it; declining shows the daemon's 401 as stated.
  const other = await context.newPage();
  watchPage(other, daemon);
  await other.goto(`${daemon.base}/#agent=${id}`);
  await other.waitForSelector('body[data-ready="true"]', { timeout: 15000 });
  await other.click(tid('run-start'));
  await other.locator(tid('token-modal')).waitFor({ state: 'visible', timeout: 10000 });
  await other.click(tid('token-cancel'));
  const toast = await lastToast(other);
  check(toast.code === `401 ${unauthorized.code}` && toast.message === unauthorized.message,
    `declining the token showed ${JSON.stringify(toast)}, not the API's ${JSON.stringify(unauthorized)}`);
  await shot(other, '10-unauthorized');
  log(`token declined in a new tab: "${toast.code}: ${toast.message}" shown`);

  checkNoPageErrors();
  await daemon.stop();
}

// ---- main -------------------------------------------------------------------------------

// ---- a symbolic world (the built-in office domain) with the recommended learner --------------

async function symbolicStory(binary) {
  const daemon = await new Daemon(binary, '', 'symbolic').ready();
  const { page } = await openBrowser(daemon);
  await page.goto(`${daemon.base}/`);
  await page.waitForSelector('body[data-ready="true"]', { timeout: 15000 });
  await page.waitForSelector('[data-testid="new-agent-form"][data-ready="true"]', { timeout: 15000 });
  await page.fill(tid('new-agent-name'), 'courier');
  await page.selectOption(tid('new-agent-learner'), 'san-rl-consistent');
  await page.selectOption(tid('new-agent-world-kind'), 'symbolic');
  check(await page.locator(tid('new-agent-domain')).isVisible(), 'a symbolic world asks for no domain');
  check(!(await page.locator(tid('new-agent-map')).isVisible()), 'a symbolic world still asks for a map');
  await page.fill(tid('new-agent-domain'), 'office');
  await page.dispatchEvent(tid('new-agent-domain'), 'change');
  check((await page.inputValue(tid('new-agent-network'))) === 'office', 'the office domain did not pick the office network');
  await page.click(tid('new-agent-create'));
  const item = page.locator(`${tid('agent-item')}.selected`);
  await item.waitFor({ timeout: 10000 });
  const agents = (await daemon.get('/v1/agents')).items;
  check(agents.length === 1 && agents[0].learner === 'san-rl-consistent' && agents[0].network === 'office'
    && agents[0].world.kind === 'symbolic' && agents[0].world.domain === 'office', `the agent created is not the one asked for: ${JSON.stringify(agents)}`);
  const net = (await daemon.get('/v1/networks/office')).network;
  await waitFor('the office network graph', async () => (await page.locator(tid('network-graph')).getAttribute('data-modules')) === String(net.modules.length));

  const before = await canvasHash(page);
  await page.selectOption(tid('run-mode'), 'train');
  await page.fill(tid('run-episodes'), '40');
  await page.selectOption(tid('run-pace'), 'max');
  await page.click(tid('run-start'));
  await waitFor('the office training run to complete', async () => (await runStatus(page)) === 'completed', 120000, 100);
  await waitFor('the curve to hold the 40 episodes', async () => (await curvePoints(page)) === 40 && (await episodeRows(page)) === 40, 10000);
  const frames = Number(await page.locator(tid('world-canvas')).getAttribute('data-frames'));
  check(frames > 0, 'the world canvas received no tick frames from the symbolic world');
  check((await canvasHash(page)) !== before, 'the symbolic world view did not change over the run');
  const hud = await page.locator(tid('hud-behaviour')).textContent();
  check(net.modules.some((m) => m.name === hud.trim()) || hud.includes('deciding'), `the HUD names no module of the network: "${hud}"`);
  await shot(page, '12-symbolic-office');
  // The office's graph and its 1,024-row policy are cramped in their panels: enlarged, they read.
  await dismissToasts(page);
  await page.click(tid('network-expand'));
  await sleep(300);
  await shot(page, '12c-office-network-enlarged');
  await page.keyboard.press('Escape');
  await page.click(tid('priorities-expand'));
  await sleep(300);
  check(await page.locator(`${tid('policy-table')} th`).last().isVisible(), 'the enlarged policy table still hides its last column');
  await shot(page, '12d-office-policy-enlarged');
  await page.keyboard.press('Escape');
  log(`symbolic office world: ${frames} tick frames, HUD "${hud.trim()}"`);
  checkNoPageErrors();
  await daemon.stop();
}

// A robot binding the office network, served by sanrl-simbot --domain office: the world panel
// lists every binding (each condition's topic, the clock, each module's skill), and while a test
// episode runs it shows each signal's age and the running goal's kind and state, in the HUD and
// on the module's row.
async function boundRobotStory(binary) {
  const simbotBinary = process.env.SANRL_SIMBOT;
  check(simbotBinary && fs.existsSync(simbotBinary), `no sanrl-simbot (SANRL_SIMBOT=${simbotBinary || ''})`);
  const bot = { name: 'simbot', output: '', proc: spawn(simbotBinary, ['--port', '0', '--domain', 'office', '--time-scale', '10'], { stdio: ['ignore', 'pipe', 'pipe'] }) };
  bot.exited = new Promise((resolve) => bot.proc.on('exit', () => { daemons.delete(bot); resolve(); }));
  bot.stop = async () => {
    if (bot.proc.exitCode !== null || bot.proc.signalCode !== null) return;
    bot.proc.kill('SIGTERM');
    await Promise.race([bot.exited, sleep(5000)]);
  };
  daemons.add(bot);
  bot.proc.stdout.on('data', (d) => { bot.output += d; });
  bot.proc.stderr.on('data', (d) => { bot.output += d; });
  const url = await waitFor('sanrl-simbot to say where it serves', async () => {
    if (bot.proc.exitCode !== null) fail(`sanrl-simbot exited with ${bot.proc.exitCode}:\n${bot.output}`);
    const m = /(ws:\/\/127\.0\.0\.1:\d+)/.exec(bot.output);
    return m ? m[1] : null;
  }, 15000, 50);
  const daemon = await new Daemon(binary, '', 'robot').ready();
  const { page } = await openBrowser(daemon);
  await page.goto(`${daemon.base}/`);
  await page.waitForSelector('body[data-ready="true"]', { timeout: 15000 });
  const created = await daemon.rest('POST', '/v1/agents', { name: 'courier-robot', network: 'office', learner: 'san-rl', world: { kind: 'robot', url, domain: 'office' } });
  check(created.status === 201, `creating the office robot agent answered ${created.status}: ${JSON.stringify(created.body)}`);
  const world = created.body.world;
  const item = page.locator(`${tid('agent-item')}[data-agent-id="${created.body.id}"]`);
  await item.waitFor({ timeout: 10000 });
  await item.click();
  await waitFor('the link to the simbot', async () => ((await item.locator(tid('agent-link')).textContent()) || '').trim() === 'connected', 15000);
  check(/its topics and skills/.test(await page.locator(tid('world-kind')).textContent()), 'the world panel does not say it binds a network');
  const signals = page.locator(tid('binding-signal'));
  const modules = page.locator(tid('binding-module'));
  check((await signals.count()) === world.conditions.length + (world.sensors?.length ?? 0) + 1,
    `${await signals.count()} signals listed for ${world.conditions.length} conditions and the clock`);
  check((await modules.count()) === world.modules.length, `${await modules.count()} modules listed of ${world.modules.length}`);
  const firstTopic = await signals.first().locator('td').nth(1).textContent();
  check(firstTopic.includes(world.conditions[0].topic), `the first condition's binding reads "${firstTopic}"`);

  const run = await daemon.rest('POST', `/v1/agents/${created.body.id}/runs`, { mode: 'test', episodes: 1 });
  check(run.status === 202, `the robot's test run answered ${run.status}`);
  const action = await waitFor('the running goal in the HUD', async () => {
    const t = ((await page.locator(tid('hud-action')).textContent()) || '').trim();
    return / action (sent|accepted|finished)/.test(t) ? t : null;
  }, 20000);
  const age = await waitFor('a signal age', async () => {
    const t = ((await signals.first().locator(tid('binding-age')).textContent()) || '').trim();
    return /^[0-9.]+ s$/.test(t) ? t : null;
  }, 10000);
  const running = await waitFor('the running module\'s row', async () => {
    const rows = page.locator(`${tid('binding-module')}.running`);
    if ((await rows.count()) !== 1) return null;
    const state = ((await rows.first().locator(tid('binding-state')).textContent()) || '').trim();
    return state ? `${await rows.first().getAttribute('data-name')}: ${state}` : null;
  }, 10000);
  await shot(page, '12e-robot-bindings');
  log(`office robot: HUD "${action}", ${world.conditions[0].name} ${age} old, running ${running}`);
  check((await daemon.rest('DELETE', `/v1/agents/${created.body.id}/runs/${run.body.id}`)).status === 202, 'cancelling the robot run failed');
  checkNoPageErrors();
  await daemon.stop();
  await bot.stop();
}

// ---- the network designer -----------------------------------------------------------------
//
// The paper's navigation network built from blank through the designer's forms alone: a typo
// shown on its field by the daemon's validator, undo and redo, the tie in {Enemy} at 1:1 and
// the flip at reach_target 1.1 in the animation and the policy at rest, saved, then one click
// to an agent in a symbolic world that trains 100 episodes and draws its curve. Then the
// built-in office network, opened as a copy, with its 1,024-state policy at rest.
async function designerStory(binary) {
  const daemon = await new Daemon(binary, '', 'designer').ready();
  const { page } = await openBrowser(daemon);
  // New, Open and Import ask before they drop unsaved changes: the user says yes.
  const dialogs = [];
  page.on('dialog', (dialog) => {
    dialogs.push(dialog.message());
    dialog.accept();
  });
  await page.goto(`${daemon.base}/designer`);
  await page.waitForSelector('body[data-ready="true"]', { timeout: 15000 });
  await page.locator(tid('designer')).waitFor({ state: 'visible', timeout: 10000 });
  check(!(await page.locator('#layout').isVisible()), '/designer still shows the dashboard');
  await page.click(tid('d-new'));
  await page.fill(tid('d-name'), 'paper-nav');

  const nth = (id, i) => page.locator(tid(id)).nth(i);
  for (const name of ['AtTarget', 'Enemy']) {
    const i = await page.locator(tid('d-condition-name')).count();
    await page.click(tid('d-add-condition'));
    await nth('d-condition-name', i).fill(name);
  }
  const modules = [['GoToTarget', '!AtTarget', 'AtTarget'], ['Hide', 'Enemi', '!Enemy']];
  for (const [i, [name, pre, add]] of modules.entries()) {
    await page.click(tid('d-add-module'));
    await nth('d-module-name', i).fill(name);
    await nth('d-module-pre', i).fill(pre);
    await nth('d-module-add', i).fill(add);
  }
  for (const [i, [name, literal]] of [['reach_target', 'AtTarget'], ['stay_safe', '!Enemy']].entries()) {
    await page.click(tid('d-add-goal'));
    await nth('d-goal-name', i).fill(name);
    await nth('d-goal-literal', i).fill(literal);
    await nth('d-goal-priority', i).fill('1');
  }
  // The daemon's validator finds the typo and the page shows it on Hide's preconditions.
  const fieldError = page.locator(tid('d-field-error'));
  await fieldError.waitFor({ state: 'visible', timeout: 10000 });
  check((await fieldError.getAttribute('data-path')) === 'modules[1].pre[0]', `the error is at ${await fieldError.getAttribute('data-path')}, not modules[1].pre[0]`);
  check((await fieldError.textContent()).includes('Enemi'), `the error does not name the unknown condition: ${await fieldError.textContent()}`);
  check(await nth('d-module-pre', 1).evaluate((n) => n.classList.contains('invalid')), 'Hide\'s preconditions are not marked invalid');
  await shot(page, '20-designer-typo');
  await nth('d-module-pre', 1).fill('Enemy');
  for (const [key, value] of [['pi', 20], ['theta', 45], ['phi', 20], ['zeta', 70], ['delta', 50], ['omega', 20], ['theta_decay', 0.9]])
    await page.fill(tid(`d-param-${key}`), String(value));
  await waitFor('the network to be valid', async () => (await page.locator(tid('d-validity')).getAttribute('data-valid')) === 'true');
  check((await fieldError.count()) === 0, 'the fixed typo is still shown');

  // Undo and redo: a third condition added and named, taken back, brought back, taken back.
  const conditions = () => page.locator(tid('d-condition-name')).count();
  await page.click(tid('d-add-condition'));
  await nth('d-condition-name', 2).fill('Extra');
  await sleep(400);  // the edit is kept once the typing pauses
  await page.click(tid('d-undo'));
  await page.click(tid('d-undo'));
  check((await conditions()) === 2, `two undos leave ${await conditions()} conditions, not 2`);
  await page.click(tid('d-redo'));
  await page.click(tid('d-redo'));
  check((await conditions()) === 3 && (await nth('d-condition-name', 2).inputValue()) === 'Extra', 'redo did not bring the named condition back');
  await page.click(tid('d-undo'));
  await page.click(tid('d-undo'));
  check((await conditions()) === 2, 'undo after redo did not take the condition back');
  await waitFor('the network to be valid again', async () => (await page.locator(tid('d-validity')).getAttribute('data-valid')) === 'true');

  // The graph the edits imply: two modules, each achieving its goal.
  await waitFor('the graph of two modules', async () => (await page.locator(tid('d-graph')).getAttribute('data-modules')) === '2');
  const graph = await page.evaluate(() => window.sanrlDashboard.designerGraph());
  for (const id of ['ach:GoToTarget:reach_target', 'ach:Hide:stay_safe', 'pre:!AtTarget:GoToTarget', 'pre:Enemy:Hide'])
    check(graph.edges.some((e) => e.id === id), `the graph has no edge ${id}: ${JSON.stringify(graph.edges.map((e) => e.id))}`);

  // See it think: {Enemy} at 1:1 is a tie, at reach_target 1.1 GoToTarget wins.
  const bars = page.locator(tid('d-bars'));
  const settled = async (what) => {
    await sleep(250);
    await waitFor(what, async () => (await bars.getAttribute('data-playing')) === 'false' && Number(await bars.getAttribute('data-cycle')) > 1, 15000);
  };
  const activation = async (module) => Number(await page.locator(`${tid('d-bar')}[data-module="${module}"]`).getAttribute('data-activation'));
  await page.check(tid('d-state-Enemy'));
  await settled('the animation of {Enemy} at 1:1');
  await page.locator(tid('d-scrub')).fill('0');
  check((await page.locator(tid('d-spread-note')).getAttribute('data-tie')) === 'GoToTarget,Hide', `no tie shown in {Enemy} at 1:1: ${await page.locator(tid('d-spread-note')).textContent()}`);
  check(await activation('GoToTarget') === await activation('Hide'), 'the bars differ at 1:1');
  const policyRow = (key) => page.locator(`${tid('d-policy-row')}[data-state="${key}"] ${tid('d-policy-module')}`);
  await waitFor('the policy at rest', async () => (await page.locator(`${tid('d-policy')}[data-loaded="true"] ${tid('d-policy-row')}`).count()) === 4);
  await shot(page, '21-designer-tie');
  await setSlider(page, 'reach_target', 1.1);
  await waitFor('the flip in the animation', async () => (await bars.getAttribute('data-playing')) === 'false' && (await bars.getAttribute('data-chosen')) === 'GoToTarget', 15000);
  await page.locator(tid('d-scrub')).fill('0');
  check((await page.locator(tid('d-spread-note')).getAttribute('data-tie')) === '', 'still a tie at reach_target 1.1');
  check(await activation('GoToTarget') > await activation('Hide'), 'GoToTarget is not ahead at reach_target 1.1');
  await waitFor('the policy at rest to choose GoToTarget in {Enemy}', async () => (await policyRow('Enemy').textContent()) === 'GoToTarget');
  check((await policyRow('AtTarget').textContent()) === 'nothing can run', 'the policy at rest offers a module in {AtTarget}');
  check((await policyRow('AtTarget,Enemy').textContent()) === 'Hide', 'the policy at rest does not hide in {AtTarget, Enemy}');
  await shot(page, '22-designer-flip');

  // Save, then one click from the network to a learning curve.
  await page.click(tid('d-save'));
  await waitFor('the network saved', async () => (await page.locator(tid('d-save-status')).textContent()).includes('paper-nav'));
  const saved = (await daemon.get('/v1/networks/paper-nav')).network;
  const paper = (await daemon.get('/v1/networks/navigation')).network;
  check(JSON.stringify({ ...saved, name: 'navigation' }) === JSON.stringify(paper), `the network built in the forms is not the paper's: ${JSON.stringify(saved)}`);
  // Export writes the document as the forms hold it.
  const [download] = await Promise.all([page.waitForEvent('download'), page.click(tid('d-export'))]);
  check(download.suggestedFilename() === 'paper-nav.json', `the export is named ${download.suggestedFilename()}`);
  const exportedFile = path.join(tempDir('sanrl-web-export-'), 'paper-nav.json');
  await download.saveAs(exportedFile);
  const exported = JSON.parse(fs.readFileSync(exportedFile, 'utf8'));
  check(exported.name === 'paper-nav' && exported.modules.length === 2 && exported.modules[1].pre[0] === 'Enemy', `the exported file is not the network: ${JSON.stringify(exported)}`);
  // A name another network has is not overwritten unasked: Save of a new document is a POST.
  check((await daemon.rest('POST', '/v1/networks', { ...paper, name: 'taken' })).status === 201, 'could not store "taken"');
  await page.fill(tid('d-name'), 'taken');
  await page.click(tid('d-save'));
  const taken = await lastToast(page);
  check(taken.code === '409 conflict' && taken.message.includes('exists'), `saving under a taken name was not refused: ${JSON.stringify(taken)}`);
  check(JSON.stringify((await daemon.get('/v1/networks/taken')).network) === JSON.stringify({ ...paper, name: 'taken' }), 'the stored "taken" was changed');
  await dismissToasts(page);
  await page.fill(tid('d-name'), 'paper-nav');
  // Try it checks its settings before it makes anything.
  const agentsBefore = (await daemon.get('/v1/agents')).total;
  await page.fill(tid('d-episodes'), '-3');
  await page.click(tid('d-try'));
  const badEpisodes = await lastToast(page);
  check(badEpisodes.path === 'episodes', `a bad episode count was not refused on its field: ${JSON.stringify(badEpisodes)}`);
  check(await page.locator(tid('d-episodes')).evaluate((n) => n.classList.contains('invalid')), 'the episodes field is not marked');
  await page.fill(tid('d-events'), 'Enemy=abc');
  await page.fill(tid('d-episodes'), '100');
  await dismissToasts(page);
  await page.click(tid('d-try'));
  const badEvent = await lastToast(page);
  check(badEvent.message.includes('events[0]'), `a bad event was not refused: ${JSON.stringify(badEvent)}`);
  await dismissToasts(page);
  await nth('d-module-success', 1).fill('2');
  await page.fill(tid('d-events'), 'Enemy=0.2');
  await page.click(tid('d-try'));
  const badSuccess = await lastToast(page);
  check(badSuccess.path === 'world.modules[1].success', `a success rate of 2 was not refused at its module: ${JSON.stringify(badSuccess)}`);
  check(await nth('d-module-success', 1).evaluate((n) => n.classList.contains('invalid')), 'Hide\'s success field is not marked');
  check((await daemon.get('/v1/agents')).total === agentsBefore, 'a refused Try it left an agent behind');
  await dismissToasts(page);
  await nth('d-module-duration', 0).fill('5');
  await nth('d-module-duration', 1).fill('2');
  await nth('d-module-success', 1).fill('0.9');
  await page.fill(tid('d-events'), 'Enemy=0.2');
  await page.fill(tid('d-episodes'), '100');
  await page.fill(tid('d-agent-name'), 'from-the-designer');
  await page.click(tid('d-try'));
  await waitFor('the dashboard showing the new agent', async () => /#agent=\d+/.test(new URL(page.url()).hash) && (await page.evaluate(() => document.body.dataset.view)) === 'dashboard', 15000);
  const agentId = Number(/#agent=(\d+)/.exec(new URL(page.url()).hash)[1]);
  const agent = await daemon.get(`/v1/agents/${agentId}`);
  check(agent.network === 'paper-nav' && agent.world.kind === 'symbolic', `the agent is not on paper-nav in a symbolic world: ${JSON.stringify(agent)}`);
  const world = agent.world;
  check(world.modules.find((m) => m.name === 'GoToTarget').duration === 5 && world.modules.find((m) => m.name === 'Hide').success === 0.9, `the module settings did not reach the world: ${JSON.stringify(world.modules)}`);
  check(world.events.length === 1 && world.events[0].literal === 'Enemy' && world.events[0].rate === 0.2, `the events did not reach the world: ${JSON.stringify(world.events)}`);
  await waitFor('the training run to complete', async () => (await runStatus(page)) === 'completed', 120000, 100);
  await waitFor('the curve to hold the 100 episodes', async () => (await curvePoints(page)) === 100, 15000);
  await shot(page, '23-designer-curve');

  // A network an agent uses stays as it is: saving a change is refused, and says why.
  await page.click(tid('nav-designer'));
  await page.locator(tid('designer')).waitFor({ state: 'visible', timeout: 10000 });
  await nth('d-goal-priority', 0).fill('1.5');
  await waitFor('the slider to follow the goal\'s priority', async () => (await page.inputValue(`${tid('d-sliders')} input[type="range"][data-goal="reach_target"]`)) === '1.5');
  await page.click(tid('d-save'));
  const refused = await lastToast(page);
  check(refused.code === '409 conflict' && refused.message.includes(`agent ${agentId}`), `saving a network in use was not refused naming the agent: ${JSON.stringify(refused)}`);
  await dismissToasts(page);

  // Import reads a network file back into the forms, as a new document (nothing to undo).
  await page.click(tid('d-new'));
  check((await conditions()) === 0, 'New did not start from blank');
  await page.setInputFiles(tid('d-import-file'), exportedFile);
  await waitFor('the imported network', async () => (await page.inputValue(tid('d-name'))) === 'paper-nav' && (await conditions()) === 2);
  check(await page.locator(tid('d-undo')).isDisabled(), 'an imported network has something to undo');
  await waitFor('the imported network valid', async () => (await page.locator(tid('d-validity')).getAttribute('data-valid')) === 'true');

  // A continuous network: its sensed conditions are edited in their own fields, a bad ramp is
  // shown on its bound, and a truth given in the state is the truth-valued spreading the API
  // answers for "EnemyNear=0.7".
  await waitFor('the list of networks', async () => (await page.locator(`${tid('d-open')} option[value="navigation-continuous"]`).count()) === 1);
  await page.selectOption(tid('d-open'), 'navigation-continuous');
  await waitFor('the copy of navigation-continuous', async () => (await page.inputValue(tid('d-name'))) === 'navigation-continuous-copy');
  const sensedRow = page.locator(tid('d-condition')).nth(2);
  check(await sensedRow.locator(tid('d-condition-sensed')).isChecked(), 'EnemyNear is not shown as sensed');
  check((await sensedRow.locator(tid('d-condition-sensor')).inputValue()) === 'enemy_distance', 'EnemyNear\'s sensor is not shown');
  check((await sensedRow.locator(tid('d-activator-kind')).inputValue()) === 'ramp', 'EnemyNear\'s activator is not a ramp');
  await sensedRow.locator(tid('d-activator-to')).fill('2');
  await waitFor('the bad ramp shown on its bound', async () => (await page.locator(tid('d-field-error')).getAttribute('data-path')) === 'conditions[2].activator.to', 10000);
  await sensedRow.locator(tid('d-activator-to')).fill('8');
  await waitFor('the network valid again', async () => (await page.locator(tid('d-validity')).getAttribute('data-valid')) === 'true');
  await page.check(tid('d-state-Enemy'));
  const asked = page.waitForRequest((r) => r.url().endsWith('/v1/networks/spread') && JSON.parse(r.postData()).state.includes('EnemyNear=0.7'), { timeout: 10000 });
  await page.locator(tid('d-state-EnemyNear')).fill('0.7');
  const body = JSON.parse((await asked).postData());
  check(JSON.stringify(body.state) === JSON.stringify(['Enemy', 'EnemyNear=0.7']), `the page asked to spread in ${JSON.stringify(body.state)}`);
  const want = await daemon.rest('POST', '/v1/networks/spread', { network: body.network, state: body.state, priorities: body.priorities, cycles: body.cycles });
  check(want.status === 200, `the API's spread answered ${want.status}`);
  await waitFor('the truth on the graph and the answer in the bars', async () => {
    const node = (await page.evaluate(() => window.sanrlDashboard.designerGraph())).nodes.find((n) => n.id === 'c:EnemyNear');
    const last = want.body.cycles.length - 1;
    await page.locator(tid('d-scrub')).fill(String(last));
    return node && node.label.endsWith('0.70') && Math.abs((await activation('Hide')) - want.body.cycles[last].activation.Hide) < 1e-9;
  }, 15000);
  await shot(page, '24a-designer-continuous');
  // Renamed, a sensed condition keeps the edits of its sensor that follow.
  await sensedRow.locator(tid('d-condition-name')).fill('EnemyClose');
  await sensedRow.locator(tid('d-condition-sensor')).fill('enemy_range');
  await page.click(tid('d-save'));
  await waitFor('the continuous copy saved', async () => (await page.locator(tid('d-save-status')).textContent()).includes('navigation-continuous-copy'));
  const close = (await daemon.get('/v1/networks/navigation-continuous-copy')).network.conditions[2];
  check(close.name === 'EnemyClose' && close.sensor === 'enemy_range' && close.activator.kind === 'ramp', `the renamed sensed condition lost its edits: ${JSON.stringify(close)}`);

  // The office, a built-in: opened as a copy, its 1,024 states in the policy at rest.
  await waitFor('the list of networks', async () => (await page.locator(`${tid('d-open')} option[value="office"]`).count()) === 1);
  await page.selectOption(tid('d-open'), 'office');
  await waitFor('the copy of office', async () => (await page.inputValue(tid('d-name'))) === 'office-copy');
  check(dialogs.some((m) => m.includes('unsaved')), `opening over unsaved changes did not ask: ${JSON.stringify(dialogs)}`);
  await waitFor('the office graph', async () => (await page.locator(tid('d-graph')).getAttribute('data-modules')) === '8');
  await waitFor('the 1,024-state policy at rest', async () => (await page.locator(tid('d-policy-row')).count()) === 1024, 20000);
  await shot(page, '24-designer-office');
  // Enlarged, the office graph reads at full size.
  await page.click(tid('d-graph-expand'));
  await sleep(300);
  await shot(page, '25-designer-office-graph');
  await page.keyboard.press('Escape');
  checkNoPageErrors();
  await daemon.stop();
}

// ---- continuous conditions: shaded tiles ----------------------------------------------------
//
// An agent on navigation-continuous in the simulator, made through the API and watched at
// real-time pace: its sensed conditions are tiles marked as sensed whose truth is the tick's
// reading through the condition's activator, shown as a number and a shade, and the booleans
// stay true/false (docs/algorithm.md §6).
async function continuousStory(binary) {
  const daemon = await new Daemon(binary, '', 'continuous').ready();
  const made = await daemon.rest('POST', '/v1/agents', { name: 'wary', network: 'navigation-continuous', learner: 'san-rl', world: { kind: 'sim', map: 'paper' }, seed: 3 });
  check(made.status === 201, `the continuous agent was not created: ${JSON.stringify(made.body)}`);
  const id = made.body.id;
  const { page } = await openBrowser(daemon);
  await page.goto(`${daemon.base}/#agent=${id}`);
  await page.waitForSelector('body[data-ready="true"]', { timeout: 15000 });
  await waitFor('the continuous network graph', async () => (await page.locator(tid('network-graph')).getAttribute('data-modules')) === '2');
  const started = await daemon.rest('POST', `/v1/agents/${id}/runs`, { mode: 'test', episodes: 2, pace: 'realtime' });
  check(started.status === 202, `the real-time run was not started: ${JSON.stringify(started.body)}`);
  // Half-way to the enemy (10 m ahead) EnemyNear is between 0 and 1: wait for a shade in between.
  let seen = null;
  await waitFor('a sensed tile shaded between 0 and 1', async () => {
    const nodes = (await page.evaluate(() => window.sanrlDashboard.graph())).nodes;
    const near = nodes.find((n) => n.id === 'c:EnemyNear');
    const low = nodes.find((n) => n.id === 'c:HealthLow');
    const enemy = nodes.find((n) => n.id === 'c:Enemy');
    if (!near || !low || !enemy || !near.classes.includes('sensed') || !near.classes.includes('shaded')) return false;
    const t = Number(near.label.split('\n')[1]);
    if (!(t > 0 && t < 1)) return false;
    seen = { near: t, low: low.label.split('\n')[1], enemy: enemy.label.split('\n')[1] };
    return true;
  }, 20000, 50);
  check(seen.low === '0.00', `HealthLow at full health shows ${seen.low}, not 0.00`);
  check(seen.enemy === 'true' || seen.enemy === 'false', `the boolean Enemy shows ${seen.enemy}`);
  await shot(page, '12b-continuous-network', '.panel-network');
  await daemon.rest('DELETE', `/v1/agents/${id}/runs/${started.body.id}`);
  log(`continuous agent: EnemyNear shaded at ${seen.near}, HealthLow ${seen.low}, Enemy ${seen.enemy}`);
  checkNoPageErrors();
  await daemon.stop();
}

// ---- many agents: the list pages ------------------------------------------------------------
//
// 150 agents made through the API: the list shows the first 100 and the total, the pager
// turns to the other 50 and back, and an agent of the second page can be selected there.
async function pagingStory(binary) {
  const daemon = await new Daemon(binary, '', 'paging').ready();
  const ids = [];
  for (let i = 0; i < 150; i++) {
    const r = await daemon.rest('POST', '/v1/agents', { name: `a${i}`, network: 'navigation', learner: 'san-rl', world: { kind: 'sim', map: 'paper' }, seed: i + 1 });
    check(r.status === 201, `creating agent ${i} answered ${r.status}`);
    ids.push(r.body.id);
  }
  const { page } = await openBrowser(daemon);
  await page.goto(`${daemon.base}/`);
  await page.waitForSelector('body[data-ready="true"]', { timeout: 15000 });
  const shown = async () => page.locator(tid('agent-item')).evaluateAll((els) => els.map((e) => Number(e.dataset.agentId)));
  await waitFor('the first page of 100 agents', async () => (await shown()).length === 100);
  check(JSON.stringify(await shown()) === JSON.stringify(ids.slice(0, 100)), 'the first page is not the first 100 agents by id');
  check((await page.locator(tid('agent-range')).textContent()) === '1–100 of 150', `the pager says "${await page.locator(tid('agent-range')).textContent()}"`);
  check(await page.locator(tid('agent-prev')).isDisabled(), 'the first page can go back');
  await page.click(tid('agent-next'));
  await waitFor('the second page of 50 agents', async () => JSON.stringify(await shown()) === JSON.stringify(ids.slice(100)));
  check((await page.locator(tid('agent-range')).textContent()) === '101–150 of 150', 'the pager does not show the second page');
  check(await page.locator(tid('agent-next')).isDisabled(), 'the last page can go on');
  await page.click(`${tid('agent-item')}[data-agent-id="${ids[120]}"]`);
  await waitFor('an agent of the second page selected', async () => (await page.locator(`${tid('agent-item')}.selected`).getAttribute('data-agent-id')) === String(ids[120]));
  await page.waitForTimeout(3500);  // a refresh of the list keeps the page
  check(JSON.stringify(await shown()) === JSON.stringify(ids.slice(100)), 'a refresh of the list left the second page');
  await page.click(tid('agent-prev'));
  await waitFor('back to the first page (with the selected agent)', async () => (await shown()).length === 101);
  await shot(page, '13-agent-pages');
  log('150 agents: pages of 100 and 50');
  checkNoPageErrors();
  await daemon.stop();
}

// ---- a long training run, watched ----------------------------------------------------------
//
// 100,000-episode training runs at pace max, watched for 60 s (a new run is started from the
// page whenever one ends): the page's stream is never closed or reopened, the curve grows
// with every sample, and the episodes the page counts trail the stored ones by at most one
// batch; when a run ends the page holds every episode, one by one in the table.
async function watchStory(binary) {
  const daemon = await new Daemon(binary, '', 'watch').ready();
  const created = await daemon.rest('POST', '/v1/agents', { name: 'long', network: 'navigation', learner: 'san-rl', world: { kind: 'sim', map: 'paper' }, seed: 3 });
  check(created.status === 201, `creating the agent answered ${created.status}`);
  const agentId = created.body.id;
  const { page } = await openBrowser(daemon);
  await page.goto(`${daemon.base}/#agent=${agentId}`);
  await page.waitForSelector('body[data-ready="true"]', { timeout: 15000 });
  await waitFor('the stream to open', async () => page.evaluate(() => window.sanrlDashboard.streamOpens === 1));
  const stored = async () => (await daemon.get(`/v1/agents/${agentId}`)).episodes;
  const startRun = async () => {
    await page.selectOption(tid('run-mode'), 'train');
    await page.fill(tid('run-episodes'), '100000');
    await page.selectOption(tid('run-pace'), 'max');
    await page.click(tid('run-start'));
    await waitFor('the run to start', async () => (await runStatus(page)) === 'running' || (await runStatus(page)) === 'queued', 10000, 50);
  };
  await startRun();
  const start = Date.now();
  const samples = [];
  let runs = 1;
  while (Date.now() - start < 60000) {
    await sleep(3000);
    const before = await stored();
    const [count, batch, opens, closes, status, lag, renderMs] = await page.evaluate(() => [
      Number(document.querySelector('[data-testid="curve"]').dataset.episodes),
      window.sanrlDashboard.largestBatch, window.sanrlDashboard.streamOpens, window.sanrlDashboard.streamCloses,
      document.querySelector('[data-testid="run-status"]').dataset.status, window.sanrlDashboard.streamLagMs,
      window.sanrlDashboard.curveRenderMs]);
    const after = await stored();
    samples.push({ t: Math.round((Date.now() - start) / 1000), before, count, after, batch, status, lag: Math.round(lag), renderMs: Math.round(renderMs) });
    check(opens === 1 && closes === 0, `the stream was closed ${closes} and opened ${opens} times while watching`);
    if (status === 'completed') {
      // Every episode, one by one: the latest rows of the table are consecutive.
      const total = after;
      await waitFor(`the page to hold all ${total} episodes`, async () => (await page.locator(tid('curve')).getAttribute('data-episodes')) === String(total), 30000, 200);
      await waitFor('the table to list the stored episodes one by one', async () => {
        const rows = await page.locator(`${tid('episodes-table')} tbody tr`).evaluateAll((rs) => rs.slice(0, 3).map((r) => Number(r.dataset.index)));
        return rows.length === 3 && rows[0] === total - 1 && rows[1] === total - 2 && rows[2] === total - 3;
      }, 30000, 200);
      log(`run ${runs} ended at ${samples[samples.length - 1].t} s: the page holds all ${total} episodes`);
      if (Date.now() - start < 50000) {
        await startRun();
        runs += 1;
      } else {
        break;
      }
      continue;
    }
    // Behind by the batch the daemon is gathering and the one on its way, no more; and the
    // page reads its frames as they come.
    check(count <= after && count >= before - 2 * batch, `the page shows ${count} episodes, the daemon stored ${before}..${after}, a batch is at most ${batch}; samples ${JSON.stringify(samples)}`);
    check(lag < 1000, `a frame took ${Math.round(lag)} ms to reach the page; samples ${JSON.stringify(samples)}`);
    const previous = samples.length > 1 ? samples[samples.length - 2] : null;
    if (previous && previous.status !== 'completed') check(count > previous.count, `the curve did not grow: ${JSON.stringify(samples.slice(-2))}`);
  }
  log(`watched ${runs} run(s): ${samples.map((x) => `${x.t}s ${x.count}/${x.before} (lag ${x.lag} ms)`).join(', ')}`);
  check(samples.filter((x) => x.status !== 'completed').length >= 4, 'fewer than four samples while a run was going');
  await shot(page, '13-watch-long-run');
  const final = await page.evaluate(() => [window.sanrlDashboard.streamOpens, window.sanrlDashboard.streamCloses]);
  check(final[0] === 1 && final[1] === 0, `the stream was reopened (${final})`);
  const metrics = await (await fetch(`${daemon.base}/metrics`)).text();
  check(/sanrl_stream_clients_closed_total\{reason="slow"\} 0/.test(metrics) && /sanrl_stream_clients_closed_total\{reason="stalled"\} 0/.test(metrics),
    'the daemon closed a stream client while the page watched');
  checkNoPageErrors();
  await daemon.stop();
}

let chromiumPath;

async function main() {
  const [binary, dist, artefactDir, story] = process.argv.slice(2);
  if (!binary || !dist || !artefactDir || (story && story !== 'watch' && story !== 'designer')) {
    console.error('usage: node dashboard_test.mjs SANRLD DIST_DIR ARTEFACT_DIR [watch|designer]');
    process.exit(2);
  }
  chromiumPath = process.env.SANRL_CHROMIUM || '/usr/bin/chromium';
  check(fs.existsSync(binary), `no sanrld at ${binary}`);
  for (const f of ['index.html', 'app.js', 'app.css']) check(fs.existsSync(path.join(dist, f)), `the dashboard is not built: no ${path.join(dist, f)}`);
  check(fs.existsSync(chromiumPath), `no Chromium at ${chromiumPath} (apt-get install chromium, or set SANRL_CHROMIUM)`);
  try {
    playwright = require('playwright-core');
  } catch (err) {
    fail(`playwright-core is not installed (NODE_PATH=${process.env.NODE_PATH || ''}): ${err.message}`);
  }
  artefacts = path.resolve(artefactDir);
  fs.mkdirSync(artefacts, { recursive: true });
  log(`sanrld ${binary}, dashboard ${path.resolve(dist)}, Chromium ${chromiumPath}, screenshots in ${artefacts}`);

  if (story === 'watch') {
    await watchStory(path.resolve(binary));
    return;
  }
  if (story === 'designer') {  // the designer's story alone, for work on the page
    await designerStory(path.resolve(binary));
    return;
  }
  await mainStory(path.resolve(binary), path.resolve(dist));
  await tokenStory(path.resolve(binary), '');
  await symbolicStory(path.resolve(binary));
  await boundRobotStory(path.resolve(binary));
  await designerStory(path.resolve(binary));
  await continuousStory(path.resolve(binary));
  await pagingStory(path.resolve(binary));
}

let code = 0;
try {
  await main();
  log(`PASS: web.${process.argv[5] || 'dashboard'}`);
} catch (err) {
  code = 1;
  console.error(err instanceof Failure ? `FAIL: ${err.message}` : `FAIL: ${err.stack || err}`);
  for (const d of daemons) if (d.output) console.error(`--- sanrld (${d.name}) output ---\n${d.output.slice(-4000)}`);
} finally {
  for (const c of contexts) await c.close().catch(() => {});
  for (const d of [...daemons]) await d.stop().catch(() => {});
  killAll();
}
process.exit(code);
