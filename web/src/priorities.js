// Goal priorities (a slider per goal, PUT /v1/agents/{id}/priorities when moved) and the
// greedy policy they give (GET /v1/agents/{id}/policy, with the Q-values beside it).
import { api } from './api.js';
import { $, el, fmt, debounce, throttle, showError } from './ui.js';

const SLIDER_MAX = 3;
const SLIDER_STEP = 0.05;

export class PrioritiesView {
  constructor({ onPriorities }) {
    this.box = $('priority-sliders');
    this.table = $('policy-table');
    this.status = $('priorities-status');
    this.empty = $('priorities-empty');
    this.bodyBox = $('priorities-body');
    this.onPriorities = onPriorities;
    this.agent = null;
    this.network = null;
    this.inputs = new Map();
    this.changed = {};
    this.currentState = null;
    this.policySeq = 0;
    this.send = debounce(() => this.flush(), 250);
    this.refreshSoon = throttle(() => this.refreshPolicy(), 1500);
  }

  clear() {
    this.send.cancel();
    this.refreshSoon.cancel();
    this.agent = null;
    this.network = null;
    this.inputs.clear();
    this.changed = {};
    this.box.replaceChildren();
    this.table.tHead.replaceChildren();
    this.table.tBodies[0].replaceChildren();
    this.table.dataset.loaded = 'false';
    this.status.textContent = '';
    this.empty.hidden = false;
    this.bodyBox.hidden = true;
  }

  show(agent, network) {
    this.clear();
    this.agent = agent;
    this.network = network;
    this.empty.hidden = true;
    this.bodyBox.hidden = false;
    if (network.goals.length === 0) {
      this.box.append(el('div', { class: 'empty' }, 'This network has no goals.'));
    }
    for (const g of network.goals) {
      const input = el('input', {
        type: 'range', min: '0', max: String(SLIDER_MAX), step: String(SLIDER_STEP),
        id: `priority-${g.name}`, 'data-goal': g.name, 'data-testid': `priority-slider-${g.name}`,
        'aria-label': `priority of ${g.name}`,
      });
      const value = el('output', { class: 'slider-value', for: input.id, 'data-testid': `priority-value-${g.name}`, dataset: { goal: g.name } });
      const onMove = () => {
        const v = Number(input.value);
        value.textContent = v.toFixed(2);
        this.changed[g.name] = v;
        this.status.textContent = 'sending…';
        this.send();
      };
      input.addEventListener('input', onMove);
      input.addEventListener('change', onMove);
      this.inputs.set(g.name, { input, value });
      this.box.append(el('div', { class: 'slider-row' },
        el('label', { for: input.id, class: 'slider-label' }, el('span', { class: 'goal-name' }, g.name), el('span', { class: 'goal-literal' }, g.literal)),
        input, value));
    }
    this.setValues(agent.priorities);
    this.refreshPolicy();
  }

  // Shows the daemon's priorities, except for a slider the user is moving right now.
  setValues(priorities) {
    for (const [goal, { input, value }] of this.inputs) {
      if (goal in this.changed) continue;
      const p = priorities[goal];
      if (typeof p !== 'number') continue;
      input.value = String(Math.min(SLIDER_MAX, p));
      value.textContent = p.toFixed(2);
      value.title = p > SLIDER_MAX ? `${p} (above the slider's range)` : '';
    }
  }

  async flush() {
    if (!this.agent) return;
    const id = this.agent.id;
    const body = this.changed;
    this.changed = {};
    try {
      const priorities = await api.setPriorities(id, body);
      if (!this.agent || this.agent.id !== id) return;
      this.status.textContent = 'saved';
      this.setValues(priorities);
      this.onPriorities(priorities);
      await this.refreshPolicy();
    } catch (err) {
      if (!this.agent || this.agent.id !== id) return;
      this.status.textContent = 'not saved';
      showError(err, 'changing priorities');
      // Back to what the daemon holds.
      try {
        this.setValues(await api.priorities(id));
      } catch {
        // The error is shown already.
      }
    }
  }

  // A `priorities` frame (ours or another client's).
  onFrame(priorities) {
    this.setValues(priorities);
    this.refreshPolicy();
  }

  async refreshPolicy() {
    if (!this.agent) return;
    const id = this.agent.id;
    const seq = ++this.policySeq;
    let policy, qtable;
    try {
      [policy, qtable] = await Promise.all([api.policy(id), api.qtable(id)]);
    } catch (err) {
      if (this.agent && this.agent.id === id && err.status !== 404) showError(err, 'loading the policy');
      return;
    }
    if (!this.agent || this.agent.id !== id || seq !== this.policySeq) return;
    this.renderPolicy(policy, qtable);
  }

  renderPolicy(policy, qtable) {
    const modules = qtable.modules;
    const q = new Map(qtable.entries.map((e) => [`${e.state.join(',')}|${e.module}`, e.value]));
    const head = el('tr', {}, el('th', {}, 'state'), el('th', {}, 'module'), ...modules.map((m) => el('th', { class: 'num', title: `Q(state, ${m})` }, `Q ${m}`)));
    this.table.tHead.replaceChildren(head);
    const body = this.table.tBodies[0];
    body.replaceChildren();
    for (const entry of policy.policy) {
      const key = entry.state.join(',');
      const state = entry.state.length
        ? el('span', { class: 'state' }, ...entry.state.map((c) => el('span', { class: 'cond' }, c)))
        : el('span', { class: 'state muted', title: 'every condition false' }, 'none true');
      const row = el('tr', { dataset: { state: key }, 'data-testid': 'policy-row' },
        el('td', {}, state),
        el('td', { class: entry.module ? 'module' : 'module muted', 'data-testid': 'policy-module' }, entry.module ?? 'none executable'),
        ...modules.map((m) => {
          const v = q.get(`${key}|${m}`);
          return el('td', { class: 'num' + (v === undefined ? ' muted' : '') }, v === undefined ? '0' : fmt(v, 3));
        }));
      body.append(row);
    }
    this.table.dataset.loaded = 'true';
    this.table.dataset.priorities = JSON.stringify(policy.priorities);
    this.markState(this.currentState);
  }

  // Marks the row of the state the robot is in now (from `tick` conditions).
  markState(conditions) {
    this.currentState = conditions;
    if (!this.network || !conditions) return;
    const key = this.network.conditions.filter((c) => conditions[c]).join(',');
    for (const row of this.table.tBodies[0].rows) row.classList.toggle('current', row.dataset.state === key);
  }
}
