// The live world on a canvas: the map to scale (target, enemies with their sensor and fire
// circles, start), the robot with its heading and a fading trail, shots and hits. Poses
// are interpolated between `tick` frames so the robot moves smoothly at the stream rate.
import { $, el, fmt, themeColor } from './ui.js';

const TRAIL_MAX = 900;        // points kept of the current episode
const TRAIL_FADE_MS = 6000;   // a point fades out over this long
const SHOT_MS = 350;
const HIT_MS = 700;

const lerp = (a, b, t) => a + (b - a) * t;

// A robot world that binds a network (conditions from topics, modules as the robot's skills),
// rather than running the navigation task: its stored document lists both.
export const isBoundRobot = (agent) => agent?.world?.kind === 'robot' && Array.isArray(agent.world.modules);

// The topic and field a condition or sensor reads, and when a condition is true.
function bindingText(b) {
  const field = b.field && b.field !== 'data' ? `.${b.field}` : '';
  const p = b.predicate ?? {};
  // A Bool read as is (equals true, the default) needs no predicate shown.
  const when = 'above' in p ? ` > ${p.above}` : 'below' in p ? ` < ${p.below}` : 'equals' in p && p.equals !== 1 ? ` = ${p.equals === 0 ? 'false' : p.equals}` : '';
  return `${b.topic}${field}${when}`;
}

// Where a module goes on the robot, by its kind.
function moduleTarget(m) {
  switch (m.kind) {
    case 'service': return m.service;
    case 'topic': return `${m.topic} until ${m.until}`;
    default: return m.action;
  }
}
function lerpAngle(a, b, t) {
  let d = ((b - a + 540) % 360) - 180;
  return a + d * t;
}

export class WorldView {
  constructor() {
    this.canvas = $('world-canvas');
    this.ctx = this.canvas.getContext('2d');
    this.hud = $('world-hud');
    this.banner = $('world-banner');
    this.empty = $('world-empty');
    this.kindLabel = $('world-kind');
    this.bindings = $('world-bindings');
    this.reset(null);
    this.colors = null;
    this.frameCount = 0;
    new ResizeObserver(() => this.resize()).observe(this.canvas.parentElement);
    this.resize();
    const loop = () => {
      try {
        this.draw();
      } finally {
        requestAnimationFrame(loop);  // one bad frame must not stop the view
      }
    };
    requestAnimationFrame(loop);
  }

  // A new agent (or none): forget everything drawn so far.
  reset(agent) {
    this.agent = agent;
    this.map = null;
    this.prev = null;   // {x, y, heading}: where the interpolation starts
    this.cur = null;    // the latest tick frame
    this.t0 = 0;
    this.span = 33;
    this.lastArrival = 0;
    this.trail = [];
    this.effects = [];
    this.bounds = null;
    this.dirty = true;
    if (this.empty) this.empty.hidden = !!agent;
    if (this.hud) this.renderHud();
    if (this.banner) this.banner.hidden = true;
    if (this.bindings) this.renderBindings();
    if (this.kindLabel) {
      if (!agent) this.kindLabel.textContent = '';
      else if (isBoundRobot(agent)) this.kindLabel.textContent = `robot · ${agent.world.url}${agent.world.domain ? ` · domain ${agent.world.domain}` : ''} · its topics and skills`;
      else if (agent.world.kind === 'sim') this.kindLabel.textContent = `sim · map ${agent.world.map}`;
      else if (agent.world.kind === 'symbolic') this.kindLabel.textContent = `symbolic · ${agent.world.domain ?? agent.world.name ?? 'inline'} · conditions and the running module`;
      else this.kindLabel.textContent = `robot · ${agent.world.url}${agent.world.map ? ` · task of map ${agent.world.map}` : ''}`;
    }
  }

  // The robot link changed (agent list or `link` frame).
  setLink(link) {
    if (!this.agent) return;
    this.agent = { ...this.agent, link };
    this.renderHud();
  }

  setMap(map) {
    this.map = map;
    this.bounds = null;
    this.dirty = true;
  }

  resize() {
    const box = this.canvas.parentElement.getBoundingClientRect();
    const dpr = window.devicePixelRatio || 1;
    this.cssW = Math.max(1, Math.floor(box.width));
    this.cssH = Math.max(1, Math.floor(box.height));
    this.canvas.width = Math.floor(this.cssW * dpr);
    this.canvas.height = Math.floor(this.cssH * dpr);
    this.canvas.style.width = `${this.cssW}px`;
    this.canvas.style.height = `${this.cssH}px`;
    this.dpr = dpr;
    this.dirty = true;
  }

  onTick(frame) {
    const now = performance.now();
    const bound = frame.world === 'robot' && !frame.pose;
    if (frame.world === 'symbolic' || bound) {
      // No space to draw: the state is the conditions, the running module and the goals.
      this.cur = frame;
      this.t0 = now;
      this.frameCount += 1;
      this.canvas.dataset.frames = String(this.frameCount);
      if (bound) {
        this.banner.hidden = !frame.paused;
        if (frame.paused) this.banner.textContent = 'PAUSED: a signal is stale, the running goal is cancelled and the episode clock stopped';
        this.updateBindings(frame);
      }
      this.renderHud();
      this.dirty = true;
      return;
    }
    const newEpisode = !this.cur || this.cur.episode !== frame.episode;
    if (newEpisode) {
      this.prev = { ...frame.pose };
      this.trail = [];
      this.effects = [];
    } else {
      this.prev = this.displayPose(now);
      const shots = (frame.shots ?? 0) - (this.cur.shots ?? 0);
      const hits = (frame.hits ?? 0) - (this.cur.hits ?? 0);
      if (shots > 0) {
        const shooters = (frame.enemies || []).filter((e) => e.in_range);
        for (const e of shooters) this.effects.push({ kind: 'shot', from: { x: e.x, y: e.y }, at: now });
      }
      if (hits > 0) this.effects.push({ kind: 'hit', at: now });
      // A robot's health that drops is a hit too (robots have no shot counts).
      if (frame.world === 'robot' && frame.health < this.cur.health) this.effects.push({ kind: 'hit', at: now });
    }
    // Interpolate over the gap between frames as it is measured (the stream rate).
    const gap = this.lastArrival ? now - this.lastArrival : 33;
    this.span = Math.min(Math.max(gap, 8), 250);
    this.lastArrival = now;
    this.t0 = now;
    this.cur = frame;
    this.trail.push({ x: frame.pose.x, y: frame.pose.y, at: now });
    if (this.trail.length > TRAIL_MAX) this.trail.splice(0, this.trail.length - TRAIL_MAX);
    if (frame.world === 'robot') this.growBounds(frame);
    this.banner.hidden = !frame.paused;
    if (frame.paused) this.banner.textContent = 'PAUSED: odometry is stale, the robot is stopped and the episode clock with it';
    this.frameCount += 1;
    this.canvas.dataset.frames = String(this.frameCount);
    this.renderHud();
    this.dirty = true;
  }

  displayPose(now) {
    if (!this.cur) return null;
    const p = this.cur.pose;
    if (!this.prev) return { ...p };
    const t = Math.min(1, (now - this.t0) / this.span);
    return { x: lerp(this.prev.x, p.x, t), y: lerp(this.prev.y, p.y, t), heading: lerpAngle(this.prev.heading, p.heading, t) };
  }

  // The world's extent in metres: the map's start, target and every enemy's circles, and for a
  // robot whatever it has seen and been; it only grows, so the view does not jitter.
  computeBounds() {
    const b = { x0: Infinity, y0: Infinity, x1: -Infinity, y1: -Infinity };
    const add = (x, y, r = 0) => {
      b.x0 = Math.min(b.x0, x - r); b.x1 = Math.max(b.x1, x + r);
      b.y0 = Math.min(b.y0, y - r); b.y1 = Math.max(b.y1, y + r);
    };
    const m = this.map;
    if (m) {
      add(m.start.x, m.start.y, 1);
      add(m.target.x, m.target.y, Math.max(m.target_radius, 1));
      if (!this.agent || this.agent.world.kind === 'sim') {
        for (const e of m.enemies) add(e.position.x, e.position.y, Math.max(e.fire_range, m.robot.sensor_range));
      }
    }
    if (this.cur) add(this.cur.pose.x, this.cur.pose.y, 1);
    if (!Number.isFinite(b.x0)) add(0, 0, 5);
    return b;
  }

  growBounds(frame) {
    if (!this.bounds) return;
    const r = this.map ? this.map.robot.sensor_range : 2;
    const b = this.bounds;
    const pts = [{ x: frame.pose.x, y: frame.pose.y, r: 1 }, ...(frame.enemies || []).map((e) => ({ x: e.x, y: e.y, r }))];
    for (const p of pts) {
      b.x0 = Math.min(b.x0, p.x - p.r); b.x1 = Math.max(b.x1, p.x + p.r);
      b.y0 = Math.min(b.y0, p.y - p.r); b.y1 = Math.max(b.y1, p.y + p.r);
    }
  }

  renderHud() {
    const f = this.cur;
    this.hud.replaceChildren();
    if (!this.agent) return;
    const link = this.agent.link;
    const linkChip = link
      ? el('span', { class: `chip link-chip link-${link.state}`, 'data-testid': 'hud-link', title: link.error ? `last error: ${link.error}` : '' },
        'link ', el('b', {}, link.state), link.error && link.state !== 'connected' ? ` · ${link.error}` : '')
      : null;
    if (!f) {
      const kind = this.agent.world.kind;
      this.hud.append(el('span', { class: 'chip muted' }, kind === 'sim'
        ? 'no episode watched yet: the robot is shown at the map\u2019s start'
        : kind === 'symbolic' ? 'no episode watched yet' : 'no tick from the robot yet'));
      if (linkChip) this.hud.append(linkChip);
      return;
    }
    if (f.world === 'robot' && !f.pose) {
      const horizon = this.agent.world.horizon;
      const a = f.action;
      this.hud.append(
        el('span', { class: 'chip', 'data-testid': 'hud-episode' }, 'episode ', el('b', {}, String(f.episode))),
        el('span', { class: 'chip', 'data-testid': 'hud-time' }, 't ', el('b', {}, fmt(f.time, 1)), horizon ? ` / ${horizon} s` : ' s'),
        el('span', { class: 'chip', 'data-testid': 'hud-behaviour' }, el('b', {}, f.behaviour ?? 'deciding…')),
        a ? el('span', { class: 'chip', 'data-testid': 'hud-action', title: `${a.kind} ${a.action}` },
          `${a.module} · ${a.kind} `, el('b', {}, a.state), a.status ? ` ${a.status}` : '', a.feedbacks ? ` · ${a.feedbacks} feedback` : '')
          : el('span', { class: 'chip muted', 'data-testid': 'hud-action' }, 'no goal yet'),
      );
      if (f.paused) this.hud.append(el('span', { class: 'chip warn' }, 'paused'));
      if (linkChip) this.hud.append(linkChip);
      return;
    }
    if (f.world === 'symbolic') {
      const horizon = this.agent.world.horizon;
      this.hud.append(
        el('span', { class: 'chip', 'data-testid': 'hud-episode' }, 'episode ', el('b', {}, String(f.episode))),
        el('span', { class: 'chip', 'data-testid': 'hud-time' }, 't ', el('b', {}, fmt(f.time, 1)), horizon ? ` / ${horizon} s` : ' s'),
        el('span', { class: 'chip', 'data-testid': 'hud-behaviour' }, el('b', {}, f.behaviour ?? 'deciding…')),
      );
      for (const [goal, at] of Object.entries(f.achieved || {}))
        this.hud.append(el('span', { class: `chip${at === null ? ' muted' : ''}` }, goal, ' ', el('b', {}, at === null ? '–' : `✓ ${fmt(at, 1)} s`)));
      return;
    }
    const limit = this.map ? this.map.time_limit : null;
    const health = Math.max(0, Math.min(1, f.health));
    const healthClass = f.health < 0 ? 'dead' : f.health < 0.5 ? 'low' : 'ok';
    this.hud.append(
      el('span', { class: 'chip', 'data-testid': 'hud-episode' }, 'episode ', el('b', {}, String(f.episode))),
      el('span', { class: 'chip', 'data-testid': 'hud-time' }, 't ', el('b', {}, fmt(f.time, 2)), limit ? ` / ${limit} s` : ' s'),
      el('span', { class: `chip health health-${healthClass}`, 'data-testid': 'hud-health', title: 'health' },
        'health ', el('span', { class: 'bar' }, el('span', { class: 'bar-fill', style: `width:${(health * 100).toFixed(0)}%` })),
        el('b', {}, fmt(f.health, 2))),
      el('span', { class: 'chip', 'data-testid': 'hud-behaviour' }, el('b', {}, f.behaviour ?? 'deciding…')),
    );
    if (f.world === 'sim') {
      this.hud.append(el('span', { class: 'chip', 'data-testid': 'hud-shots' }, 'shots ', el('b', {}, String(f.shots ?? 0)), ' · hits ', el('b', {}, String(f.hits ?? 0))));
      if (typeof f.speed_factor === 'number' && f.speed_factor < 1) this.hud.append(el('span', { class: 'chip' }, 'speed ×', el('b', {}, fmt(f.speed_factor, 2))));
    }
    if (f.paused) this.hud.append(el('span', { class: 'chip warn' }, 'paused'));
    if (linkChip) this.hud.append(linkChip);
  }

  draw() {
    const now = performance.now();
    const animating = this.cur && now - this.t0 < this.span + 20;
    const fx = this.effects.length > 0 || (this.trail.length > 0 && now - this.trail[0].at < TRAIL_FADE_MS + 100);
    if (!this.dirty && !animating && !fx) return;
    this.dirty = false;
    if (!this.colors) {
      this.colors = {
        bg: themeColor('--canvas-bg'), grid: themeColor('--grid'), grid5: themeColor('--grid-strong'), text: themeColor('--text-dim'),
        target: themeColor('--ok'), enemy: themeColor('--danger'), sensor: themeColor('--warn'), robot: themeColor('--accent'),
        trail: themeColor('--accent'), shot: themeColor('--shot'),
      };
    }
    const c = this.colors;
    const ctx = this.ctx;
    const W = this.cssW, H = this.cssH;
    ctx.setTransform(this.dpr, 0, 0, this.dpr, 0, 0);
    ctx.fillStyle = c.bg;
    ctx.fillRect(0, 0, W, H);
    if (!this.agent) return;
    // By the frame too: a world changed under the page sends frames of its new shape.
    if (this.agent.world.kind === 'symbolic' || isBoundRobot(this.agent) || (this.cur && !this.cur.pose)) return this.drawSymbolic(ctx, W, H, c);
    if (!this.bounds) this.bounds = this.computeBounds();
    const b = this.bounds;
    // Room at the top for the HUD chips, at the bottom for the scale bar.
    const padX = 24, padTop = 44, padBottom = 30;
    const bw = b.x1 - b.x0, bh = b.y1 - b.y0;
    const s = Math.max(1e-6, Math.min((W - 2 * padX) / bw, (H - padTop - padBottom) / bh));
    const ox = (W - bw * s) / 2 - b.x0 * s;
    const oy = padTop + (H - padTop - padBottom + bh * s) / 2 + b.y0 * s;
    const X = (x) => ox + x * s;
    const Y = (y) => oy - y * s;
    this.drawGrid(ctx, W, H, s, X, Y, c);

    const m = this.map;
    const tick = this.cur;
    // Enemies: the map's (sim) or the ones the robot detects (robot).
    const enemies = [];
    if (tick) {
      for (const e of tick.enemies || []) enemies.push({ x: e.x, y: e.y, fire: e.fire_range, inRange: !!e.in_range });
    } else if (m && this.agent.world.kind === 'sim') {
      for (const e of m.enemies) enemies.push({ x: e.position.x, y: e.position.y, fire: e.fire_range, inRange: false });
    }
    if (m && this.agent.world.kind === 'robot') {
      // A robot's detections lend the map's fire range (Hide steers by it).
      const fire = m.enemies.length ? m.enemies[0].fire_range : null;
      for (const e of enemies) if (e.fire === undefined && fire) e.fire = fire;
    }
    const sensor = m ? m.robot.sensor_range : null;

    // Start and target.
    if (m) {
      ctx.strokeStyle = c.text; ctx.lineWidth = 1; ctx.setLineDash([]);
      const sx = X(m.start.x), sy = Y(m.start.y);
      ctx.strokeRect(sx - 5, sy - 5, 10, 10);
      this.label(ctx, 'start', sx + 8, sy + 14, c.text);
      const tx = X(m.target.x), ty = Y(m.target.y);
      ctx.fillStyle = withAlpha(c.target, 0.25);
      ctx.beginPath(); ctx.arc(tx, ty, Math.max(m.target_radius * s, 4), 0, Math.PI * 2); ctx.fill();
      ctx.strokeStyle = c.target; ctx.lineWidth = 2;
      ctx.beginPath(); ctx.arc(tx, ty, Math.max(m.target_radius * s, 4), 0, Math.PI * 2); ctx.stroke();
      ctx.beginPath(); ctx.moveTo(tx - 7, ty); ctx.lineTo(tx + 7, ty); ctx.moveTo(tx, ty - 7); ctx.lineTo(tx, ty + 7); ctx.stroke();
      this.label(ctx, 'target', tx - 16, ty + Math.max(m.target_radius * s, 4) + 14, c.target);
    }

    // Enemies with their fire circles (filled, brighter while the robot is in range) and
    // sensor circles (dashed: the robot senses Enemy inside it).
    enemies.forEach((e, i) => {
      const ex = X(e.x), ey = Y(e.y);
      if (e.fire) {
        ctx.fillStyle = withAlpha(c.enemy, e.inRange ? 0.28 : 0.12);
        ctx.beginPath(); ctx.arc(ex, ey, e.fire * s, 0, Math.PI * 2); ctx.fill();
        ctx.strokeStyle = withAlpha(c.enemy, e.inRange ? 1 : 0.7); ctx.lineWidth = e.inRange ? 2 : 1.25; ctx.setLineDash([]);
        ctx.beginPath(); ctx.arc(ex, ey, e.fire * s, 0, Math.PI * 2); ctx.stroke();
      }
      if (sensor) {
        ctx.strokeStyle = withAlpha(c.sensor, 0.8); ctx.lineWidth = 1.25; ctx.setLineDash([6, 5]);
        ctx.beginPath(); ctx.arc(ex, ey, sensor * s, 0, Math.PI * 2); ctx.stroke();
        ctx.setLineDash([]);
      }
      ctx.fillStyle = c.enemy;
      ctx.beginPath(); ctx.moveTo(ex, ey - 7); ctx.lineTo(ex + 7, ey); ctx.lineTo(ex, ey + 7); ctx.lineTo(ex - 7, ey); ctx.closePath(); ctx.fill();
      this.label(ctx, `enemy ${i + 1}`, ex + 10, ey - 8, c.enemy);
      // Ranges written where each circle crosses below its enemy.
      if (e.fire) this.label(ctx, `fire ${e.fire} m`, ex + 4, ey + e.fire * s - 5, withAlpha(c.enemy, 0.9));
      if (sensor) this.label(ctx, `sensor ${sensor} m`, ex + 4, ey + sensor * s + 13, withAlpha(c.sensor, 0.9));
    });

    // Trail of the current episode, fading with age.
    ctx.lineWidth = 2; ctx.lineCap = 'round'; ctx.setLineDash([]);
    const pose = this.displayPose(now);
    for (let i = 1; i < this.trail.length; i++) {
      const a = this.trail[i - 1], p = this.trail[i];
      const age = now - p.at;
      const alpha = Math.max(0.08, 1 - age / TRAIL_FADE_MS) * 0.85;
      ctx.strokeStyle = withAlpha(c.trail, alpha);
      ctx.beginPath(); ctx.moveTo(X(a.x), Y(a.y)); ctx.lineTo(X(p.x), Y(p.y)); ctx.stroke();
    }
    if (pose && this.trail.length) {
      const last = this.trail[this.trail.length - 1];
      ctx.strokeStyle = withAlpha(c.trail, 0.85);
      ctx.beginPath(); ctx.moveTo(X(last.x), Y(last.y)); ctx.lineTo(X(pose.x), Y(pose.y)); ctx.stroke();
    }

    // Shots (tracers from the enemy that fired) and hits (a ring on the robot).
    const keep = [];
    for (const f of this.effects) {
      const age = now - f.at;
      if (f.kind === 'shot' && age < SHOT_MS && pose) {
        ctx.strokeStyle = withAlpha(c.shot, 1 - age / SHOT_MS); ctx.lineWidth = 2;
        ctx.beginPath(); ctx.moveTo(X(f.from.x), Y(f.from.y)); ctx.lineTo(X(pose.x), Y(pose.y)); ctx.stroke();
        keep.push(f);
      } else if (f.kind === 'hit' && age < HIT_MS && pose) {
        const r = 10 + (age / HIT_MS) * 22;
        ctx.strokeStyle = withAlpha(c.enemy, 1 - age / HIT_MS); ctx.lineWidth = 3;
        ctx.beginPath(); ctx.arc(X(pose.x), Y(pose.y), r, 0, Math.PI * 2); ctx.stroke();
        this.label(ctx, 'hit', X(pose.x) + r + 2, Y(pose.y) - r, withAlpha(c.enemy, 1 - age / HIT_MS));
        keep.push(f);
      }
    }
    this.effects = keep;

    // The robot: where it is now (interpolated), or at the map's start before any tick.
    const robot = pose || (m && this.agent.world.kind === 'sim' ? { x: m.start.x, y: m.start.y, heading: m.heading } : null);
    if (robot) {
      const rx = X(robot.x), ry = Y(robot.y);
      const size = Math.max(9, 0.45 * s);
      const h = (-robot.heading * Math.PI) / 180;
      ctx.save();
      ctx.translate(rx, ry); ctx.rotate(h);
      ctx.fillStyle = tick ? c.robot : withAlpha(c.robot, 0.45);
      ctx.strokeStyle = '#0b0b0f'; ctx.lineWidth = 1.5;
      ctx.beginPath(); ctx.moveTo(size, 0); ctx.lineTo(-size * 0.7, size * 0.62); ctx.lineTo(-size * 0.35, 0); ctx.lineTo(-size * 0.7, -size * 0.62); ctx.closePath();
      ctx.fill(); ctx.stroke();
      ctx.restore();
    }
    this.drawScale(ctx, W, H, s, c);
  }

  // A bound robot world's bindings, as a table under the canvas: each condition's topic and
  // predicate, each sensor's topic, the clock, each with its signal's age (stale past its
  // max_age), and each module's kind and target, the running one with its goal's state.
  renderBindings() {
    const box = this.bindings;
    box.replaceChildren();
    this.ageCells = new Map();
    this.moduleRows = new Map();
    box.hidden = !isBoundRobot(this.agent);
    if (box.hidden) return;
    const w = this.agent.world;
    const signals = el('tbody');
    const signal = (name, binding, maxAge) => {
      const age = el('td', { class: 'age muted', 'data-testid': 'binding-age' }, '–');
      this.ageCells.set(name, { cell: age, maxAge });
      signals.append(el('tr', { 'data-testid': 'binding-signal', 'data-name': name }, el('td', {}, name), el('td', { class: 'mono' }, binding), age));
    };
    for (const c of w.conditions ?? []) signal(c.name, bindingText(c), c.max_age);
    for (const s of w.sensors ?? []) signal(s.name, bindingText(s), s.max_age);
    if (w.clock) signal('clock.sec', `${w.clock} (the robot's time)`, w.clock_max_age);
    const modules = el('tbody');
    for (const m of w.modules ?? []) {
      const state = el('td', { class: 'muted', 'data-testid': 'binding-state' }, '');
      const row = el('tr', { 'data-testid': 'binding-module', 'data-name': m.name }, el('td', {}, m.name), el('td', { class: 'mono' }, `${m.kind ?? 'action'} ${moduleTarget(m)}`), state);
      this.moduleRows.set(m.name, { row, state });
      modules.append(row);
    }
    box.append(
      el('table', { class: 'bindings' }, el('thead', {}, el('tr', {}, el('th', {}, 'signal'), el('th', {}, 'topic'), el('th', {}, 'age'))), signals),
      el('table', { class: 'bindings' }, el('thead', {}, el('tr', {}, el('th', {}, 'module'), el('th', {}, 'skill'), el('th', {}, 'goal'))), modules),
    );
  }

  updateBindings(f) {
    for (const [name, { cell, maxAge }] of this.ageCells ?? []) {
      const age = f.ages?.[name];
      cell.textContent = age === null || age === undefined ? 'none' : `${fmt(age, 2)} s`;
      const stale = age === null || age === undefined || (maxAge !== undefined && age > maxAge);
      cell.className = `age${stale ? ' stale' : ''}`;
    }
    for (const [name, { row, state }] of this.moduleRows ?? []) {
      const a = f.action && f.action.module === name ? f.action : null;
      row.classList.toggle('running', f.behaviour === name);
      state.textContent = a ? `${a.state}${a.status ? ` ${a.status}` : ''}${a.feedbacks ? ` · ${a.feedbacks} feedback` : ''}` : '';
    }
  }

  // A symbolic world: one tile per condition (lit while true), the running module beneath.
  drawSymbolic(ctx, W, H, c) {
    const f = this.cur;
    const conditions = f ? Object.entries(f.conditions || {}) : [];
    const padX = 24, top = 52, gap = 8;
    const cols = Math.max(1, Math.min(conditions.length, Math.floor((W - 2 * padX + gap) / (150 + gap))));
    const tileW = (W - 2 * padX - (cols - 1) * gap) / cols, tileH = 34;
    ctx.font = '13px ui-monospace, SFMono-Regular, Menlo, monospace';
    ctx.textBaseline = 'middle';
    conditions.forEach(([name, on], i) => {
      const x = padX + (i % cols) * (tileW + gap), y = top + Math.floor(i / cols) * (tileH + gap);
      ctx.fillStyle = on ? withAlpha(c.target, 0.28) : withAlpha(c.grid, 0.6);
      ctx.fillRect(x, y, tileW, tileH);
      ctx.strokeStyle = on ? c.target : c.grid5; ctx.lineWidth = on ? 2 : 1; ctx.setLineDash([]);
      ctx.strokeRect(x + 0.5, y + 0.5, tileW - 1, tileH - 1);
      ctx.fillStyle = on ? c.target : c.text;
      ctx.fillText(`${on ? '●' : '○'} ${name}`, x + 10, y + tileH / 2);
    });
    const rows = Math.ceil(conditions.length / cols);
    const y = top + rows * (tileH + gap) + 24;
    ctx.fillStyle = c.text;
    ctx.fillText(f ? 'running' : 'waiting for the first tick of an episode', padX, y);
    if (f) {
      ctx.font = 'bold 20px ui-sans-serif, system-ui, sans-serif';
      ctx.fillStyle = c.robot;
      ctx.fillText(f.behaviour ?? 'deciding…', padX, y + 28);
    }
    ctx.textBaseline = 'alphabetic';
  }

  drawGrid(ctx, W, H, s, X, Y, c) {
    // Grid lines every metre (every 5 m when a metre is too small to see), labelled every 5 m.
    const step = s >= 8 ? 1 : 5;
    const x0 = Math.floor((0 - X(0)) / s / step) * step;
    const x1 = Math.ceil((W - X(0)) / s / step) * step;
    const y0 = Math.floor((Y(0) - H) / s / step) * step;
    const y1 = Math.ceil(Y(0) / s / step) * step;
    ctx.lineWidth = 1; ctx.setLineDash([]);
    ctx.font = '10px ui-monospace, "DejaVu Sans Mono", monospace';
    for (let x = x0; x <= x1; x += step) {
      const major = x % 5 === 0;
      ctx.strokeStyle = major ? c.grid5 : c.grid;
      ctx.beginPath(); ctx.moveTo(Math.round(X(x)) + 0.5, 0); ctx.lineTo(Math.round(X(x)) + 0.5, H); ctx.stroke();
      if (major) { ctx.fillStyle = c.text; ctx.fillText(`${x}`, X(x) + 3, H - 4); }
    }
    for (let y = y0; y <= y1; y += step) {
      const major = y % 5 === 0;
      ctx.strokeStyle = major ? c.grid5 : c.grid;
      ctx.beginPath(); ctx.moveTo(0, Math.round(Y(y)) + 0.5); ctx.lineTo(W, Math.round(Y(y)) + 0.5); ctx.stroke();
      if (major) { ctx.fillStyle = c.text; ctx.fillText(`${y}`, 3, Y(y) - 3); }
    }
  }

  drawScale(ctx, W, H, s, c) {
    const metres = [1, 2, 5, 10, 20, 50].find((m) => m * s >= 60) || 50;
    const x = W - 20 - metres * s, y = H - 18;
    ctx.strokeStyle = c.text; ctx.lineWidth = 2; ctx.setLineDash([]);
    ctx.beginPath(); ctx.moveTo(x, y - 4); ctx.lineTo(x, y); ctx.lineTo(x + metres * s, y); ctx.lineTo(x + metres * s, y - 4); ctx.stroke();
    this.label(ctx, `${metres} m`, x + (metres * s) / 2 - 10, y - 6, c.text);
  }

  // A label that flips to the left of its anchor when it would leave the canvas.
  label(ctx, text, x, y, color) {
    ctx.font = '11px system-ui, sans-serif';
    const w = ctx.measureText(text).width;
    if (x + w > this.cssW - 4) x = Math.max(4, x - w - 20);
    ctx.lineWidth = 3; ctx.strokeStyle = withAlpha(this.colors.bg, 0.85); ctx.setLineDash([]);
    ctx.strokeText(text, x, y);
    ctx.fillStyle = color; ctx.fillText(text, x, y);
  }
}

// '#rrggbb' (or 'rgb(r, g, b)') with an alpha, for the canvas.
function withAlpha(color, alpha) {
  const a = Math.max(0, Math.min(1, alpha));
  if (color.startsWith('#') && color.length === 7) {
    const r = parseInt(color.slice(1, 3), 16), g = parseInt(color.slice(3, 5), 16), b = parseInt(color.slice(5, 7), 16);
    return `rgba(${r},${g},${b},${a})`;
  }
  const m = color.match(/rgba?\(([^)]+)\)/);
  if (m) {
    const [r, g, b] = m[1].split(',').map((v) => v.trim());
    return `rgba(${r},${g},${b},${a})`;
  }
  return color;
}
