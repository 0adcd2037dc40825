#!/usr/bin/env node
// sanrl-simbot as a third-party rosbridge v2 client sees it: roslibjs 2.x (the `roslib` npm
// package), through its public API only (ROSLIB.Ros, ROSLIB.Topic, ROSLIB.Service, ROSLIB.Action).
//
// Usage: node roslib_client.mjs ws://127.0.0.1:PORT [map|office]
// run_roslib_test.py starts the simbot (map `paper`, or `--domain office`) and runs this with
// NODE_PATH at the node_modules that `npm ci` installed in the build tree. Exit 0 when every
// check holds, 1 otherwise.
import fs from 'node:fs';
import path from 'node:path';
import { pathToFileURL } from 'node:url';

// roslib 2 is an ES module, and ES modules do not look in NODE_PATH: import it from there by path.
const roslibPath = (process.env.NODE_PATH || '').split(path.delimiter).filter(Boolean)
  .map((dir) => path.join(dir, 'roslib', 'dist', 'RosLib.js')).find((file) => fs.existsSync(file));
if (!roslibPath) {
  console.error('roslib not found: set NODE_PATH to the node_modules that holds it');
  process.exit(2);
}
const ROSLIB = await import(pathToFileURL(roslibPath).href);

const url = process.argv[2];
const mode = process.argv[3] || 'map';
if (!url || !/^wss?:\/\//.test(url) || !['map', 'office'].includes(mode)) {
  console.error('usage: node roslib_client.mjs ws://HOST:PORT [map|office]');
  process.exit(2);
}

// The built-in map `paper` (sim/builtin.cpp): the robot starts at (0, 0), heading 0.
const START = { x: 0, y: 0 };
const START_TOLERANCE = 0.05;  // m
const MOVED = 0.5;             // m: "the robot moved"
const THROTTLE_MS = 500;       // /sanrl/health is published every 50 ms; throttled to one per 500 ms

const t0 = Date.now();
const log = (...a) => console.log(`[roslib ${((Date.now() - t0) / 1000).toFixed(2)}s]`, ...a);
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));
const fmt = (p) => (p ? `(${p.x.toFixed(3)}, ${p.y.toFixed(3)})` : '(none)');

let failures = 0;
function check(ok, what) {
  log(`${ok ? 'ok  ' : 'FAIL'} ${what}`);
  if (!ok) failures++;
  return ok;
}

// Resolves when pred() holds, polled every 20 ms; rejects after ms with `what`.
async function waitFor(pred, ms, what) {
  const end = Date.now() + ms;
  while (!pred()) {
    if (Date.now() > end) throw new Error(`timed out after ${ms} ms waiting for ${what}`);
    await sleep(20);
  }
}

// A service call as a promise: {ok: true, response} from the callback, {ok: false, error} from
// roslib's failure callback (a service_response with result false); rejects on no answer.
function call(service, args, ms = 5000) {
  return new Promise((resolve, reject) => {
    const timer = setTimeout(() => reject(new Error(`no service_response from ${service.name} in ${ms} ms`)), ms);
    service.callService(
      args,
      (response) => { clearTimeout(timer); resolve({ ok: true, response }); },
      (error) => { clearTimeout(timer); resolve({ ok: false, error }); });
  });
}

// Connects a new ROSLIB.Ros; statuses collects the server's unsolicited status messages.
async function connect(statuses) {
  const ros = new ROSLIB.Ros({ encoding: 'utf8' });
  ros.on('error', (e) => log('ros error:', e && e.message ? e.message : e));
  ros.on('close', () => log('connection closed'));
  // Status messages without an id (roslib emits those as 'status'): the server complaining about something.
  ros.on('status', (s) => { statuses.push(s); log('status from server:', JSON.stringify(s)); });
  const connected = new Promise((resolve, reject) => {
    ros.once('connection', resolve);
    ros.once('error', (e) => reject(new Error(`cannot connect to ${url}: ${e && e.message ? e.message : e}`)));
  });
  ros.connect(url);
  await connected;
  log(`connected to ${url}`);
  return ros;
}

async function mapChecks() {
  const statuses = [];
  const ros = await connect(statuses);

  // 1. /odom: every position, in order of arrival.
  const odom = [];
  const odomTopic = new ROSLIB.Topic({ ros, name: '/odom', messageType: 'nav_msgs/Odometry' });
  odomTopic.subscribe((msg) => {
    const p = msg && msg.pose && msg.pose.pose && msg.pose.pose.position;
    if (p && typeof p.x === 'number' && typeof p.y === 'number') odom.push({ x: p.x, y: p.y, t: Date.now() });
    else log('odom message without pose.pose.position:', JSON.stringify(msg).slice(0, 200));
  });
  await waitFor(() => odom.length >= 3, 5000, 'the first /odom messages');
  const first = odom[0];
  log(`first odom at ${fmt(first)}`);
  check(Math.hypot(first.x - START.x, first.y - START.y) < START_TOLERANCE,
        `the robot starts at the map's start ${fmt(START)} (first odom ${fmt(first)})`);

  // 2. /cmd_vel every 100 ms (the simbot's watchdog stops the robot after 1 s without one).
  const cmdVel = new ROSLIB.Topic({ ros, name: '/cmd_vel', messageType: 'geometry_msgs/Twist' });
  const forward = { linear: { x: 1.0, y: 0, z: 0 }, angular: { x: 0, y: 0, z: 0 } };
  const halt = { linear: { x: 0, y: 0, z: 0 }, angular: { x: 0, y: 0, z: 0 } };
  let twist = forward;
  cmdVel.publish(twist);
  let sent = 1;
  const driver = setInterval(() => { cmdVel.publish(twist); sent++; }, 100);
  const displacement = () => {
    const last = odom[odom.length - 1];
    return Math.hypot(last.x - first.x, last.y - first.y);
  };
  try {
    await waitFor(() => displacement() > MOVED, 5000, `the robot to move ${MOVED} m on /cmd_vel`);
    check(true, `the robot moved ${displacement().toFixed(3)} m to ${fmt(odom[odom.length - 1])} after ${sent} /cmd_vel messages`);
  } catch (e) {
    check(false, `${e.message} (last odom ${fmt(odom[odom.length - 1])}, ${sent} /cmd_vel sent)`);
  }
  // From now on zero twists, still every 100 ms: the robot holds its place (x = 4 m would bring it
  // into the enemy's fire range at x = 10 m) while the throttled subscription runs beside a publisher.
  twist = halt;
  await sleep(300);

  // 3. throttle_rate: /sanrl/health at most one per 500 ms, while /odom (unthrottled) flows at 20 Hz.
  const health = [];
  const healthTopic = new ROSLIB.Topic({
    ros, name: '/sanrl/health', messageType: 'std_msgs/Float32', throttle_rate: THROTTLE_MS });
  healthTopic.subscribe((msg) => health.push({ data: msg.data, t: Date.now() }));
  try {
    await waitFor(() => health.length >= 1, 5000, 'the first /sanrl/health message');
    const windowStart = Date.now();
    const h0 = health.length, o0 = odom.length;
    const held = odom[odom.length - 1];
    await sleep(2000);
    const now = odom[odom.length - 1];
    check(Math.hypot(now.x - held.x, now.y - held.y) < 0.01,
          `on zero /cmd_vel twists the robot holds its place (${fmt(held)} -> ${fmt(now)})`);
    const secs = (Date.now() - windowStart) / 1000;
    const healthRate = (health.length - h0) / secs, odomRate = (odom.length - o0) / secs;
    log(`over ${secs.toFixed(2)} s: ${health.length - h0} /sanrl/health (throttle_rate ${THROTTLE_MS}) = ` +
        `${healthRate.toFixed(2)}/s, ${odom.length - o0} /odom (unthrottled) = ${odomRate.toFixed(2)}/s; ` +
        `health data ${health[health.length - 1].data}; health intervals ` +
        health.slice(1).map((h, i) => `${h.t - health[i].t} ms`).join(', '));
    check(typeof health[0].data === 'number', `std_msgs/Float32 has a number "data" (${health[0].data})`);
    check(healthRate < 4, `throttled /sanrl/health comes at < 4/s (${healthRate.toFixed(2)}/s)`);
    check(healthRate >= 1, `throttled /sanrl/health still comes, >= 1/s (${healthRate.toFixed(2)}/s)`);
    check(odomRate >= 8, `unthrottled /odom comes at >= 8/s, so the throttle is what limits health (${odomRate.toFixed(2)}/s)`);
  } catch (e) {
    check(false, e.message);
  }
  healthTopic.unsubscribe();

  // 4. /sanrl/reset (std_srvs/Trigger): success, and the robot is back at the start.
  clearInterval(driver);
  cmdVel.unadvertise();
  const before = odom[odom.length - 1];
  const reset = new ROSLIB.Service({ ros, name: '/sanrl/reset', serviceType: 'std_srvs/Trigger' });
  try {
    const r = await call(reset, { seed: 3 });
    log(`/sanrl/reset {seed: 3} (robot was at ${fmt(before)}) ->`, r.ok ? JSON.stringify(r.response) : `failure: ${JSON.stringify(r.error)}`);
    check(r.ok && r.response.success === true, '/sanrl/reset answers success: true');
    check(r.ok && typeof r.response.message === 'string', `/sanrl/reset answers a string message (${r.ok ? r.response.message : '-'})`);
    const n = odom.length;
    await waitFor(() => odom.length >= n + 5, 3000, 'five /odom messages after the reset');
    const after = odom.slice(n, n + 5);
    log('odom after the reset:', after.map(fmt).join(' '));
    check(after.every((p) => Math.hypot(p.x - START.x, p.y - START.y) < START_TOLERANCE),
          `after the reset, /odom is back at the start ${fmt(START)}`);
  } catch (e) {
    check(false, e.message);
  }

  // 5. The same service with {} (a Trigger's empty request) and with a bad argument.
  try {
    const r = await call(reset, {});
    log('/sanrl/reset {} ->', r.ok ? JSON.stringify(r.response) : `failure: ${JSON.stringify(r.error)}`);
    check(r.ok && r.response.success === true, '/sanrl/reset with {} answers success: true');
    const bad = await call(reset, { seed: -1 });
    log('/sanrl/reset {seed: -1} ->', bad.ok ? `success: ${JSON.stringify(bad.response)}` : `failure callback: ${JSON.stringify(bad.error)}`);
    check(!bad.ok, '/sanrl/reset with {seed: -1} reaches the failure callback');
  } catch (e) {
    check(false, e.message);
  }

  // 6. An unknown service: roslib's failure callback (result false), not the success one.
  try {
    const nope = new ROSLIB.Service({ ros, name: '/nope', serviceType: 'std_srvs/Trigger' });
    const r = await call(nope, {});
    log('/nope ->', r.ok ? `success callback: ${JSON.stringify(r.response)}` : `failure callback: ${JSON.stringify(r.error)}`);
    check(!r.ok, 'calling the unknown service /nope reaches the failure callback');
    check(!r.ok && typeof r.error === 'string' && r.error.length > 0, 'the failure carries a message');
  } catch (e) {
    check(false, e.message);
  }

  check(statuses.length === 0, `the server sent no unsolicited status (error) messages (${statuses.length})`);
  odomTopic.unsubscribe();
  ros.close();
  log(`${odom.length} /odom, ${health.length} /sanrl/health messages received, ${sent} /cmd_vel sent`);
}

// The built-in office domain (examples/worlds/office.json) served by `sanrl-simbot --domain office
// --time-scale 10`: conditions on /sanrl/conditions/C (std_msgs/Bool), modules as the ROS 2
// actions /sanrl/modules/M (sanrl_msgs/action/RunModule), the world's time on /clock.
const OFFICE_CONDITIONS = ['AtMailroom', 'AtOffice', 'AtTrashBin', 'HasMail', 'HasTrash', 'MailWaiting',
  'TrashInOffice', 'MailDelivered', 'TrashCollected', 'HandsFree'];
const RUN_MODULE = 'sanrl_msgs/action/RunModule';
const TIME_SCALE = 10;

// One goal through ROSLIB.Action, as a promise of how it ended: {ok: true, result} from the result
// callback (status succeeded), {ok: false, error} from the failure callback, with the feedback seen
// and the goal's id. onFeedback(id, values) runs on each feedback (to cancel, say).
function runGoal(action, goal, { onFeedback, ms = 10000 } = {}) {
  return new Promise((resolve, reject) => {
    const feedback = [];
    let id;
    const timer = setTimeout(() => reject(new Error(`no action_result from ${action.name} in ${ms} ms`)), ms);
    id = action.sendGoal(
      goal,
      (result) => { clearTimeout(timer); resolve({ ok: true, result, feedback, id }); },
      (values) => { feedback.push(values); if (onFeedback) onFeedback(id, values); },
      (error) => { clearTimeout(timer); resolve({ ok: false, error, feedback, id }); });
  });
}

async function officeChecks() {
  const statuses = [];
  const ros = await connect(statuses);
  const module = (name, actionType = RUN_MODULE) =>
    new ROSLIB.Action({ ros, name: `/sanrl/modules/${name}`, actionType });

  // Every condition's latest value, and the clock with the wall time it arrived.
  const state = {};
  const topics = OFFICE_CONDITIONS.map((c) => {
    const t = new ROSLIB.Topic({ ros, name: `/sanrl/conditions/${c}`, messageType: 'std_msgs/Bool' });
    t.subscribe((msg) => {
      if (typeof msg.data !== 'boolean') log(`/sanrl/conditions/${c}: data is not a boolean:`, JSON.stringify(msg));
      state[c] = msg.data;
    });
    return t;
  });
  const clock = [];
  const clockTopic = new ROSLIB.Topic({ ros, name: '/clock', messageType: 'rosgraph_msgs/msg/Clock' });
  clockTopic.subscribe((msg) => clock.push({ t: msg.clock.sec + msg.clock.nanosec * 1e-9, wall: Date.now() }));

  // 1. A reset: the world's initial state on the condition topics.
  const reset = new ROSLIB.Service({ ros, name: '/sanrl/reset', serviceType: 'std_srvs/Trigger' });
  const r = await call(reset, { seed: 1 });
  check(r.ok && r.response.success === true, `/sanrl/reset {seed: 1} answers success (${JSON.stringify(r.ok ? r.response : r.error)})`);
  await waitFor(() => OFFICE_CONDITIONS.every((c) => c in state) && clock.length > 0, 5000, 'every condition topic and /clock');
  await sleep(100);
  log('state after the reset:', JSON.stringify(state));
  check(state.AtOffice === true && state.HandsFree === true && state.TrashInOffice === true && state.AtMailroom === false &&
        state.HasMail === false, 'the condition topics show the initial state (AtOffice, HandsFree, TrashInOffice)');

  // 2. /clock runs TIME_SCALE times faster than the wall.
  const c0 = clock[clock.length - 1];
  await sleep(1000);
  const c1 = clock[clock.length - 1];
  const scale = (c1.t - c0.t) / ((c1.wall - c0.wall) / 1000);
  check(scale > TIME_SCALE * 0.6 && scale < TIME_SCALE * 1.4, `/clock runs about ${TIME_SCALE}x real time (${scale.toFixed(2)}x)`);

  // 3. GoToMailroom: accepted (a first feedback), feedback with elapsed time, then the result:
  // succeeded with {success: true} and AtMailroom on its topic, or aborted (its success rate is 0.9).
  let moved = null;
  for (let attempt = 1; attempt <= 6 && !moved; attempt++) {
    const g = await runGoal(module('GoToMailroom'), {});
    log(`GoToMailroom #${attempt}:`, g.ok ? JSON.stringify(g.result) : g.error, `feedback ${JSON.stringify(g.feedback)}`);
    check(g.feedback.length >= 1 && g.feedback.every((f) => typeof f.elapsed === 'number'),
          `GoToMailroom sends feedback {elapsed} (${g.feedback.length} messages)`);
    check(typeof g.id === 'string' && g.id.startsWith('send_action_goal:/sanrl/modules/GoToMailroom:'), `the goal id is roslib's (${g.id})`);
    if (g.ok) moved = g;
    else check(/^GoalError: Action was aborted/.test(String(g.error)), `a failed run is aborted (${g.error})`);
  }
  if (check(moved !== null, 'GoToMailroom succeeds within six tries')) {
    check(moved.result.success === true && typeof moved.result.message === 'string',
          `its result is {success: true, message} (${JSON.stringify(moved.result)})`);
    check(moved.feedback.length >= 2 && moved.feedback[moved.feedback.length - 1].elapsed > 0,
          `feedback grew while it ran (${moved.feedback.map((f) => f.elapsed).join(', ')})`);
    await sleep(200);
    check(state.AtMailroom === true && state.AtOffice === false, 'after it, AtMailroom is true and AtOffice false on their topics');
  }

  // 4. A cancel (ROSLIB.Action.cancelGoal) stops GoToOffice before its effects: status canceled.
  const goToOffice = module('GoToOffice');
  const canceled = await runGoal(goToOffice, {}, { onFeedback: (id) => goToOffice.cancelGoal(id) });
  log('GoToOffice, cancelled at its first feedback:', canceled.ok ? JSON.stringify(canceled.result) : canceled.error);
  check(!canceled.ok && /^GoalError: Action was canceled/.test(String(canceled.error)), `the cancelled goal ends canceled (${canceled.error})`);
  await sleep(1000);  // 10 s of the world's time: GoToOffice (4 s) would have arrived
  check(state.AtOffice === false, 'the cancelled GoToOffice never arrived (AtOffice false)');

  // 5. One body: a goal of another module aborts the running one.
  const first = runGoal(goToOffice, {});
  await sleep(50);
  const second = runGoal(module('WaitForMail'), {});
  const [a, b] = await Promise.all([first, second]);
  log('GoToOffice then WaitForMail:', a.ok ? JSON.stringify(a.result) : a.error, '|', b.ok ? JSON.stringify(b.result) : b.error);
  check(!a.ok && /aborted.*preempted by a goal of WaitForMail/.test(String(a.error)), `the first goal is aborted, preempted (${a.error})`);

  // 6. Goals the server cannot run reach the failure callback: an unknown action, the wrong type,
  // a goal with fields RunModule does not have.
  const nope = await runGoal(module('Nope'), {});
  check(!nope.ok && /does not exist/.test(String(nope.error)), `an unknown action fails (${nope.error})`);
  const wrong = await runGoal(module('GoToOffice', 'nav2_msgs/action/NavigateToPose'), {});
  check(!wrong.ok && /has type sanrl_msgs\/action\/RunModule/.test(String(wrong.error)), `the wrong action type fails (${wrong.error})`);
  const fields = await runGoal(goToOffice, { pose: 1 });
  check(!fields.ok && /has no fields/.test(String(fields.error)), `a goal with fields fails (${fields.error})`);

  // 7. A client that goes away with a goal running: the robot stops it (GoToOffice never arrives).
  const other = await connect(statuses);
  new ROSLIB.Action({ ros: other, name: '/sanrl/modules/GoToOffice', actionType: RUN_MODULE })
    .sendGoal({}, () => log('the orphaned goal succeeded'), undefined, () => {});
  await sleep(50);
  other.close();
  await sleep(1000);
  check(state.AtOffice === false, 'a goal whose client went away is cancelled (AtOffice still false)');

  check(statuses.length === 0, `the server sent no unsolicited status (error) messages (${statuses.length})`);
  for (const t of topics) t.unsubscribe();
  clockTopic.unsubscribe();
  ros.close();
}

const deadline = setTimeout(() => {
  console.error('[roslib] FAIL: the client did not finish in 45 s');
  process.exit(1);
}, 45000);

(mode === 'office' ? officeChecks() : mapChecks()).then(
  () => {
    clearTimeout(deadline);
    if (failures) console.error(`[roslib] FAIL: ${failures} check(s) failed`);
    else console.log('[roslib] PASS: every check held');
    process.exit(failures ? 1 : 0);
  },
  (e) => {
    clearTimeout(deadline);
    console.error(`[roslib] FAIL: ${e && e.stack ? e.stack : e}`);
    process.exit(1);
  });
