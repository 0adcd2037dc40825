// The agent's network as a Cytoscape graph: conditions (true/false from `tick` frames),
// competence modules (activation from `decision` frames, the chosen one highlighted),
// goals, and Maes' links between modules (docs/algorithm.md §1): a successor link x→y for each
// literal in x's add list and y's precondition list, a predecessor link y→x for each of
// those, and a conflictor link x→y for each literal in x's precondition list and y's
// delete list. Laid out by Cytoscape's `preset` layout in three columns.
import cytoscape from 'cytoscape';
import { $, fmt, themeColor } from './ui.js';

const COL_X = [0, 160, 320];
const ROW_H = 70;

const conditionOf = (literal) => (literal.startsWith('!') ? literal.slice(1) : literal);

// A continuous condition's truth from its sensor's reading (docs/algorithm.md §6), as
// Activator::truth in agent/network.cpp computes it.
export function activatorTruth(activator, reading) {
  if (typeof reading !== 'number' || Number.isNaN(reading)) return 0;
  const a = activator || { kind: 'boolean' };
  let t = 0;
  if (a.kind === 'threshold') t = reading >= a.at ? 1 : 0;
  else if (a.kind === 'ramp') t = reading >= a.to ? 1 : reading > a.from ? (reading - a.from) / (a.to - a.from) : 0;
  else t = reading !== 0 ? 1 : 0;
  return a.inverse ? 1 - t : t;
}

// A network as the dashboard uses it: conditions by name, and, for the continuous ones, how
// they are sensed (sensing[name] = {sensor, activator}).
export function normaliseNetwork(network) {
  const sensing = {};
  const conditions = network.conditions.map((c) => {
    if (typeof c === 'string') return c;
    sensing[c.name] = { sensor: c.sensor, activator: c.activator };
    return c.name;
  });
  return { ...network, conditions, sensing };
}

// A tick's conditions: the world's booleans, and each sensed condition's truth in [0, 1] from
// the tick's readings; a sensed condition counts as true at 1/2 or more, as the value tables do.
export function tickConditions(network, tick) {
  const out = { ...(tick.conditions || {}) };
  const truths = {};
  for (const [name, s] of Object.entries(network.sensing || {})) {
    if (!tick.readings || !(s.sensor in tick.readings)) continue;
    truths[name] = activatorTruth(s.activator, tick.readings[s.sensor]);
    out[name] = truths[name] >= 0.5;
  }
  return { conditions: out, truths };
}

// The links of a completed network, derived from the modules' lists.
export function networkLinks(network) {
  const links = [];
  for (const x of network.modules) {
    for (const y of network.modules) {
      if (x.name === y.name) continue;
      for (const j of x.add) if (y.pre.includes(j)) {
        links.push({ kind: 'successor', source: x.name, target: y.name, literal: j });
        links.push({ kind: 'predecessor', source: y.name, target: x.name, literal: j });
      }
      for (const j of x.pre) if (y.del.includes(j)) links.push({ kind: 'conflictor', source: x.name, target: y.name, literal: j });
    }
  }
  return links;
}

function literalTrue(literal, conditions) {
  const c = conditionOf(literal);
  if (!(c in conditions)) return null;
  return literal.startsWith('!') ? !conditions[c] : conditions[c];
}

// The graph of a network (normaliseNetwork): conditions, modules and goals in three columns,
// precondition and goal edges, and one edge per linked pair of modules and kind, labelled with
// every literal that makes it. links: how many module links. rowHeight: the space between the
// rows of a column (the designer packs large networks closer).
export function graphElements(network, rowHeight = ROW_H) {
  const elements = [];
  // More than four modules go round a ring, so that the links between them are chords that
  // can be told apart (in one column they pile up between neighbours); the conditions stay on
  // its left, the goals on its right.
  const ring = network.modules.length > 4;
  const radius = ring ? Math.max(130, network.modules.length * 24) : 0;
  const colX = ring ? [-radius - 170, 0, radius + 170] : COL_X;
  const column = (items, col, make) => {
    items.forEach((item, i) => {
      const step = col === 2 ? Math.max(rowHeight, 66) : rowHeight;  // a goal's tag is 52 high
      let position = { x: colX[col], y: (i - (items.length - 1) / 2) * step };
      if (ring && col === 1) {
        const angle = -Math.PI / 2 + (2 * Math.PI * i) / items.length;
        position = { x: radius * Math.cos(angle), y: radius * Math.sin(angle) };
      }
      elements.push({ group: 'nodes', position, ...make(item) });
    });
  };
  column(network.conditions, 0, (c) => ({
    data: { id: `c:${c}`, label: `${c}\n–`, kind: 'condition', truth: 0 },
    classes: network.sensing && network.sensing[c] ? 'condition sensed' : 'condition',
  }));
  column(network.modules, 1, (m) => ({ data: { id: `m:${m.name}`, label: m.name, kind: 'module', level: 0 }, classes: 'module' }));
  column(network.goals, 2, (g) => ({ data: { id: `g:${g.name}`, label: '', kind: 'goal' }, classes: 'goal' }));
  for (const m of network.modules) {
    for (const lit of m.pre) {
      // The condition is named by its node; the edge says only when it must be false.
      elements.push({ group: 'edges', data: { id: `pre:${lit}:${m.name}`, source: `c:${conditionOf(lit)}`, target: `m:${m.name}`, label: lit.startsWith('!') ? 'not' : '' }, classes: lit.startsWith('!') ? 'pre negated' : 'pre' });
    }
    for (const g of network.goals) {
      if (m.add.includes(g.literal)) {
        elements.push({ group: 'edges', data: { id: `ach:${m.name}:${g.name}`, source: `m:${m.name}`, target: `g:${g.name}`, label: '' }, classes: 'achieves' });
      }
    }
  }
  // One edge per pair and kind, labelled with every literal that makes it.
  const merged = new Map();
  for (const l of networkLinks(network)) {
    const key = `${l.kind}:${l.source}:${l.target}`;
    if (merged.has(key)) merged.get(key).literals.push(l.literal);
    else merged.set(key, { ...l, literals: [l.literal] });
  }
  // Many links' literals are shown only while the pointer is on the link (hoverLabels).
  const quiet = merged.size > 10;
  for (const [key, l] of merged) {
    const literals = l.literals.join(', ');
    elements.push({ group: 'edges', data: { id: key, source: `m:${l.source}`, target: `m:${l.target}`, label: quiet ? '' : literals, literals, quiet }, classes: `link ${l.kind}${ring ? ' ring' : ''}` });
  }
  return { elements, links: merged.size };
}

// A link's literals while the pointer is on it, for graphs too full to label every link.
export function hoverLabels(cy) {
  cy.on('mouseover', 'edge.link', (e) => e.target.data('label', e.target.data('literals')));
  cy.on('mouseout', 'edge.link', (e) => {
    if (e.target.data('quiet')) e.target.data('label', '');
  });
}

// The graph's look, from the theme's colours.
export function graphStyle() {
  const col = (n) => themeColor(n);
  return [
    { selector: 'node', style: {
      label: 'data(label)', 'text-wrap': 'wrap', 'text-valign': 'center', 'text-halign': 'center',
      color: col('--text'), 'font-size': 12, 'font-family': 'system-ui, sans-serif',
      'border-width': 1.5, 'border-color': col('--border-strong'), 'background-color': col('--panel-2'),
    } },
    { selector: 'node.condition', style: { shape: 'round-rectangle', width: 86, height: 36 } },
    { selector: 'node.condition.true', style: { 'background-color': col('--ok-bg'), 'border-color': col('--ok') } },
    { selector: 'node.condition.false', style: { 'background-color': col('--panel-2'), 'border-color': col('--text-dim') } },
    // A continuous condition's tile is shaded by its truth, from the panel's colour at 0 to
    // the true colour at 1.
    { selector: 'node.condition.sensed', style: { 'border-style': 'double', 'border-width': 3 } },
    { selector: 'node.condition.sensed.shaded', style: { 'background-color': `mapData(truth, 0, 1, ${col('--panel-2')}, ${col('--ok-bg')})` } },
    { selector: 'node.module', style: {
      shape: 'round-rectangle', width: 104, height: 44, 'border-width': 2,
      'background-color': `mapData(level, 0, 1, ${col('--panel-2')}, ${col('--accent-strong')})`,
    } },
    { selector: 'node.module.not-executable', style: { 'border-style': 'dashed', color: col('--text-dim') } },
    { selector: 'node.module.running', style: { 'border-width': 4, 'border-color': col('--running'), 'underlay-color': col('--running'), 'underlay-opacity': 0.25, 'underlay-padding': 6 } },
    { selector: 'node.goal', style: { shape: 'round-tag', width: 104, height: 52, 'font-size': 11, 'background-color': col('--panel-2'), 'border-color': col('--goal') } },
    { selector: 'node.goal.satisfied', style: { 'background-color': col('--goal-bg') } },
    { selector: 'edge', style: {
      width: 1.5, 'curve-style': 'bezier', 'target-arrow-shape': 'triangle', 'arrow-scale': 0.9,
      label: 'data(label)', 'font-size': 10, color: col('--text-dim'), 'text-background-color': col('--panel'),
      'text-background-opacity': 0.9, 'text-background-padding': 2, 'font-family': 'ui-monospace, monospace',
    } },
    { selector: 'edge.pre', style: { 'line-color': col('--edge-pre'), 'target-arrow-color': col('--edge-pre'), 'line-style': 'dotted' } },
    { selector: 'edge.pre.negated', style: { color: col('--warn') } },
    { selector: 'edge.achieves', style: { 'line-color': col('--goal'), 'target-arrow-color': col('--goal'), 'line-style': 'solid', width: 1.25 } },
    { selector: 'edge.link', style: { 'curve-style': 'unbundled-bezier', 'control-point-distances': 46, 'control-point-weights': 0.5, width: 2.25 } },
    { selector: 'edge.successor', style: { 'line-color': col('--edge-succ'), 'target-arrow-color': col('--edge-succ'), 'line-style': 'solid' } },
    { selector: 'edge.predecessor', style: { 'line-color': col('--edge-pred'), 'target-arrow-color': col('--edge-pred'), 'line-style': 'dashed', 'line-dash-pattern': [7, 4] } },
    // Round the ring, a link is a gentle curve between its modules.
    { selector: 'edge.link.ring', style: { 'curve-style': 'bezier', 'control-point-step-size': 24 } },
    { selector: 'edge.conflictor', style: { 'line-color': col('--edge-conf'), 'target-arrow-color': col('--edge-conf'), 'target-arrow-shape': 'tee', 'line-style': 'dashed', 'line-dash-pattern': [2, 4], 'control-point-distances': 80 } },
  ];
}

export class NetworkView {
  constructor() {
    this.container = $('network-graph');
    this.empty = $('network-empty');
    this.nameLabel = $('network-name');
    this.thresholdLabel = $('network-threshold');
    this.decisionLabel = $('network-decision');
    this.cy = null;
    this.network = null;
    this.agent = null;
    this.conditions = {};
    this.lastDecision = null;
    new ResizeObserver(() => {
      if (this.cy) {
        this.cy.resize();
        this.cy.fit(undefined, 18);
      }
    }).observe(this.container);
  }

  clear() {
    if (this.cy) this.cy.destroy();
    this.cy = null;
    this.network = null;
    this.agent = null;
    this.conditions = {};
    this.lastDecision = null;
    this.empty.hidden = false;
    this.empty.textContent = 'No agent selected.';
    this.nameLabel.textContent = '';
    this.thresholdLabel.textContent = '';
    this.decisionLabel.textContent = '';
    this.container.dataset.modules = '0';
  }

  show(agent, network) {
    this.clear();
    this.agent = agent;
    this.network = network;
    this.empty.hidden = true;
    this.nameLabel.textContent = network.name;
    const { elements, links } = graphElements(network);
    this.container.dataset.modules = String(network.modules.length);
    this.container.dataset.links = String(links);

    this.cy = cytoscape({
      container: this.container,
      elements,
      layout: { name: 'preset', fit: true, padding: 18 },
      minZoom: 0.3,
      maxZoom: 2.5,
      boxSelectionEnabled: false,
      autounselectify: true,
      style: graphStyle(),
    });
    this.cy.nodes().ungrabify();
    hoverLabels(this.cy);
    this.updatePriorities(agent.priorities);
    this.updateConditions({});
    this.updateActivation(null);
    this.showThreshold(null);
  }

  // What the graph shows, for tests and debugging: nodes and edges with their classes.
  snapshot() {
    if (!this.cy) return { nodes: [], edges: [] };
    return {
      nodes: this.cy.nodes().map((n) => ({ id: n.id(), label: n.data('label'), classes: n.classes().join(' ') })),
      edges: this.cy.edges().map((e) => ({ id: e.id(), source: e.source().id(), target: e.target().id(), label: e.data('label'), classes: e.classes().join(' ') })),
    };
  }

  // conditions: name -> true/false; truths: name -> [0, 1] for the continuous ones.
  updateConditions(conditions, truths = {}) {
    if (!this.cy) return;
    this.conditions = conditions || {};
    const known = Object.keys(this.conditions).length > 0;
    this.cy.batch(() => {
      for (const c of this.network.conditions) {
        const n = this.cy.getElementById(`c:${c}`);
        const v = this.conditions[c];
        const t = truths[c];
        n.removeClass('true false shaded');
        if (typeof t === 'number') {
          n.addClass('shaded');
          n.data('truth', t);
          n.data('label', `${c}\n${fmt(t, 2)}`);
          continue;
        }
        if (typeof v === 'boolean') n.addClass(v ? 'true' : 'false');
        n.data('label', `${c}\n${typeof v === 'boolean' ? String(v) : 'unknown'}`);
      }
      for (const m of this.network.modules) {
        const n = this.cy.getElementById(`m:${m.name}`);
        const exec = known ? m.pre.every((l) => literalTrue(l, this.conditions) === true) : true;
        n.toggleClass('not-executable', !exec);
      }
      for (const g of this.network.goals) {
        const sat = known ? literalTrue(g.literal, this.conditions) === true : false;
        this.cy.getElementById(`g:${g.name}`).toggleClass('satisfied', sat);
      }
    });
  }

  updatePriorities(priorities) {
    if (!this.cy) return;
    this.priorities = priorities || {};
    this.cy.batch(() => {
      for (const g of this.network.goals) {
        const p = this.priorities[g.name];
        this.cy.getElementById(`g:${g.name}`).data('label', `${g.name}\n${g.literal}\npriority ${fmt(p ?? g.priority, 2)}`);
      }
    });
  }

  // A decision frame (or null at rest): every module's activation (Q-values for the
  // Q-learning baseline) and the chosen module.
  updateActivation(frame) {
    if (!this.cy) return;
    this.lastDecision = frame;
    const q = this.agent.learner === 'q-learning';
    const act = frame ? frame.activation || {} : {};
    const values = Object.values(act).filter(Number.isFinite);
    const lo = Math.min(0, ...values), hi = Math.max(...values, lo + 1e-9);
    this.cy.batch(() => {
      for (const m of this.network.modules) {
        const n = this.cy.getElementById(`m:${m.name}`);
        const v = act[m.name];
        const shown = Number.isFinite(v) ? `${q ? 'Q' : 'α'} ${fmt(v, q ? 3 : 1)}` : q ? 'Q –' : 'α –';
        n.data('label', `${m.name}\n${shown}`);
        n.data('level', Number.isFinite(v) && values.length ? (v - lo) / (hi - lo) : 0);
        n.toggleClass('running', !!frame && frame.module === m.name);
      }
    });
    this.container.dataset.running = frame ? frame.module : '';
    if (frame) this.showThreshold(frame);
  }

  showThreshold(frame) {
    if (!this.agent) return;
    const parts = [];
    const spreads = this.agent.learner !== 'q-learning';  // every SAN-RL learner has a threshold
    if (spreads) {
      if (frame && typeof frame.threshold === 'number') parts.push(`θ ${fmt(frame.threshold, 2)}`);
      else parts.push(`θ₀ ${fmt(this.agent.params.theta, 1)}`);
    }
    this.thresholdLabel.textContent = parts.join(' · ');
    this.decisionLabel.textContent = frame
      ? `episode ${frame.episode}, t ${fmt(frame.time, 2)} s: chose ${frame.module}${frame.explored ? ' (exploring)' : ''}${frame.executable === false ? ' (not executable)' : ''}`
      : 'at rest: no decision seen yet';
    this.thresholdLabel.title = spreads
      ? 'θ: the activation a module needs to be chosen (θ₀ is its initial value; it decays while nothing can be chosen)'
      : 'the Q-learning baseline has no threshold';
  }
}
