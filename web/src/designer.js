// The network designer (`/#designer`): a spreading activation network edited in forms beside
// its live graph, checked by the daemon's own validator on every edit
// (POST /v1/networks/validate), seen thinking (POST /v1/networks/spread: the cycles animated;
// POST /v1/networks/policy: the module chosen from rest in every state), saved
// (POST /v1/networks, PUT /v1/networks/{name}) and tried in a symbolic world as an agent that
// trains at once, with its learning curve in the dashboard.
import cytoscape from 'cytoscape';
import { api, request, ApiError } from './api.js';
import { graphElements, graphStyle, hoverLabels, normaliseNetwork } from './network.js';
import { $, el, fmt, debounce, showError, showInfo } from './ui.js';

// The spreading parameters (docs/algorithm.md §2), with the defaults the daemon fills in.
const PARAMS = [
  ['pi', 'π', 20, 'the mean activation that normalisation restores'],
  ['theta', 'θ₀', 45, 'the initial selection threshold'],
  ['phi', 'φ', 20, 'activation from each true precondition'],
  ['zeta', 'ζ', 70, 'activation from each unmet goal (Maes\' γ)'],
  ['delta', 'δ', 50, 'activation taken away by each protected goal'],
  ['omega', 'ω', 20, 'the weight of the learned values (SAN-RL)'],
  ['theta_decay', 'κ', 0.9, 'θ ← κθ after a cycle in which nothing is selected'],
];
const HISTORY = 200;      // undo steps kept
const FRAME_MS = 140;     // one spreading cycle of the animation
const LIST_SEP = /[\s,]+/;

const blank = () => ({ name: 'untitled', conditions: [], modules: [], goals: [], params: {} });
const conditionName = (c) => (typeof c === 'string' ? c : c && c.name);
const parseList = (text) => text.split(LIST_SEP).filter((s) => s !== '');
const listText = (list) => (list || []).join(', ');

// The longest data-path of the fields that is the error's path or a prefix of it at a
// boundary: "modules[1].pre[0]" lands on the field "modules[1].pre".
function fieldFor(root, path) {
  let best = null;
  let bestLen = -1;
  for (const node of root.querySelectorAll('[data-path]')) {
    const p = node.dataset.path;
    const at = path === p || (path.startsWith(p) && (path[p.length] === '.' || path[p.length] === '['));
    if (at && (p.length > bestLen || (p.length === bestLen && node.tagName === 'INPUT'))) {
      best = node;
      bestLen = p.length;
    }
  }
  return best;
}

export class Designer {
  constructor() {
    this.root = $('designer');
    this.doc = blank();
    this.extras = { modules: [] };  // per module, by its place: {duration, success} in the symbolic world
    this.savedName = null;          // the stored network this document is (opened or saved here): Save replaces it
    this.saving = false;
    this.stored = new Map();        // name -> {builtin} of the daemon's networks
    this.history = [];
    this.at = -1;
    this.valid = null;              // the completed network of the last valid edit
    this.validateSeq = 0;
    this.policySeq = 0;
    this.spreadSeq = 0;
    this.cy = null;
    this.trace = null;              // the last spread answer
    this.frame = 0;
    this.timer = null;
    this.commitSoon = debounce(() => this.commit(), 250);
    this.thinkSoon = debounce(() => this.think(), 200);
    this.bind();
    this.reset(blank(), {});
  }

  // ---- the document and its history ---------------------------------------------------

  snapshot() {
    return JSON.stringify({ doc: this.doc, extras: this.extras });
  }

  // A new document: the history starts again from it.
  reset(doc, extras, savedName = null) {
    this.doc = doc;
    this.doc.params = this.doc.params || {};
    this.extras = { modules: (doc.modules || []).map((_, i) => ({ ...((extras.modules || [])[i] || {}) })) };
    this.savedName = savedName;
    this.dirty = false;
    this.history = [this.snapshot()];
    this.at = 0;
    $('d-save-status').textContent = '';
    // A new network starts at rest: no condition true, its own default priorities.
    $('d-state').replaceChildren();
    $('d-sliders').replaceChildren();
    this.trace = null;
    this.valid = null;
    this.renderForms();
    this.afterEdit();
  }

  // An edit made in the forms: kept in the history once the typing pauses.
  commit() {
    this.commitSoon.cancel();
    const now = this.snapshot();
    if (now === this.history[this.at]) return;
    this.history = this.history.slice(0, this.at + 1);
    this.history.push(now);
    if (this.history.length > HISTORY) this.history.shift();
    this.at = this.history.length - 1;
    this.renderUndo();
  }

  edited({ structural = false } = {}) {
    this.dirty = true;
    $('d-save-status').textContent = 'unsaved changes';
    if (structural) {
      this.commit();
      this.renderForms();
    } else {
      this.commitSoon();
    }
    this.afterEdit();
  }

  undo() {
    this.commit();
    if (this.at <= 0) return;
    this.restore(this.history[--this.at]);
  }

  redo() {
    this.commit();  // typing since the undo is a new edit: it ends the redo branch
    if (this.at >= this.history.length - 1) return;
    this.restore(this.history[++this.at]);
  }

  restore(text) {
    const { doc, extras } = JSON.parse(text);
    // The field being typed in keeps the focus across the forms' redrawing.
    const focused = document.activeElement && document.activeElement.dataset ? document.activeElement.dataset.path : null;
    this.doc = doc;
    this.extras = extras;
    this.dirty = true;
    this.renderForms();
    this.afterEdit();
    const again = focused ? this.root.querySelector(`.d-forms [data-path="${CSS.escape(focused)}"]`) : null;
    if (again && again.tagName === 'INPUT') {
      again.focus();
      if (again.type === 'text') again.setSelectionRange(again.value.length, again.value.length);
    }
  }

  afterEdit() {
    this.renderUndo();
    this.validate();
    this.renderThinkControls();
  }

  renderUndo() {
    $('d-undo').disabled = this.at <= 0 && this.snapshot() === this.history[0];
    $('d-redo').disabled = this.at >= this.history.length - 1;
  }

  // ---- live validation, by the daemon ------------------------------------------------

  async validate() {
    const seq = ++this.validateSeq;
    const doc = JSON.parse(JSON.stringify(this.doc));
    let answer = null;
    let error = null;
    try {
      answer = await request('POST', '/v1/networks/validate', doc);
    } catch (err) {
      error = err;
    }
    if (seq !== this.validateSeq) return;
    this.clearFieldErrors();
    const status = $('d-validity');
    if (answer) {
      const changed = JSON.stringify(answer.network) !== JSON.stringify(this.valid);
      this.valid = answer.network;
      $('d-think-note').textContent = '';
      status.textContent = 'valid: the daemon accepts this network';
      status.dataset.valid = 'true';
      if (changed || !this.cy) this.drawGraph();  // an unchanged network keeps the view's zoom
      this.thinkSoon();
      return;
    }
    status.dataset.valid = 'false';
    if (!(error instanceof ApiError) || !error.status) {
      status.textContent = `not checked: ${error.message}`;
      return;
    }
    status.textContent = error.message;
    const field = error.path !== undefined ? fieldFor(this.root.querySelector('.d-forms'), error.path) : null;
    if (field) {
      field.classList.add('invalid');
      field.setAttribute('aria-invalid', 'true');
      const note = el('div', { class: 'field-error', 'data-testid': 'd-field-error', dataset: { path: error.path } }, error.message);
      // Inside the field's label when it has one, so that the form's grid keeps its shape.
      const label = field.closest('.d-field');
      if (label) label.append(note);
      else field.after(note);
    }
    $('d-graph-note').textContent = this.valid ? 'the graph shows the last valid network' : '';
    $('d-think-note').textContent = this.valid ? 'showing the last valid network' : '';
  }

  clearFieldErrors() {
    for (const n of this.root.querySelectorAll('.invalid')) {
      n.classList.remove('invalid');
      n.removeAttribute('aria-invalid');
    }
    for (const n of this.root.querySelectorAll('.field-error')) n.remove();
    $('d-graph-note').textContent = '';
  }

  // ---- the forms ------------------------------------------------------------------------

  input(path, value, onInput, attrs = {}) {
    return el('input', {
      type: attrs.type || 'text', value: value ?? '', 'data-path': path, 'data-testid': attrs.testid,
      placeholder: attrs.placeholder, step: attrs.step, title: attrs.title, autocomplete: 'off', spellcheck: 'false',
      oninput: (e) => { onInput(e.target.value); this.edited(); },
      onchange: () => this.commit(),
    });
  }

  removeButton(label, onClick) {
    return el('button', { type: 'button', class: 'd-remove', title: `remove ${label}`, 'aria-label': `remove ${label}`, 'data-testid': 'd-remove', onclick: () => { onClick(); this.edited({ structural: true }); } }, '×');
  }

  renderForms() {
    const d = this.doc;
    $('d-name').value = d.name ?? '';
    $('d-name').dataset.path = 'name';

    const conditions = $('d-conditions');
    conditions.replaceChildren(...(d.conditions || []).map((c, i) => this.conditionRow(c, i)));

    const modules = $('d-modules');
    modules.replaceChildren(...(d.modules || []).map((m, i) => {
      // The module's settings in the symbolic world go with its card, whatever its name.
      const extra = this.extras.modules[i] || (this.extras.modules[i] = {});
      const setExtra = (key, v) => {
        if (v === '') delete extra[key];
        else extra[key] = Number(v);
      };
      const list = (key, label) => el('label', { class: 'd-field d-inline' }, el('span', {}, label),
        this.input(`modules[${i}].${key}`, listText(m[key]), (v) => { m[key] = parseList(v); }, { testid: `d-module-${key}`, placeholder: 'literals: C, !C' }));
      return el('div', { class: 'd-card', 'data-testid': 'd-module', 'data-path': `modules[${i}]` },
        el('div', { class: 'd-row' },
          this.input(`modules[${i}].name`, m.name, (v) => { m.name = v; }, { testid: 'd-module-name', placeholder: 'module' }),
          this.removeButton(`module ${m.name}`, () => {
            d.modules.splice(i, 1);
            this.extras.modules.splice(i, 1);
          })),
        list('pre', 'pre'), list('add', 'add'), list('del', 'delete'),
        el('div', { class: 'd-lists d-world-fields', title: 'how the module behaves in the symbolic world the designer creates an agent in' },
          el('label', { class: 'd-field' }, 'duration s',
            this.input(`world.modules[${i}].duration`, extra.duration ?? '', (v) => setExtra('duration', v), { type: 'number', step: '0.1', placeholder: '1', testid: 'd-module-duration' })),
          el('label', { class: 'd-field' }, 'success',
            this.input(`world.modules[${i}].success`, extra.success ?? '', (v) => setExtra('success', v), { type: 'number', step: '0.05', placeholder: '1', testid: 'd-module-success' }))));
    }));

    const goals = $('d-goals');
    goals.replaceChildren(...(d.goals || []).map((g, i) => el('div', { class: 'd-row d-goal', 'data-testid': 'd-goal', 'data-path': `goals[${i}]` },
      this.input(`goals[${i}].name`, g.name, (v) => { g.name = v; }, { testid: 'd-goal-name', placeholder: 'goal' }),
      this.input(`goals[${i}].literal`, g.literal, (v) => { g.literal = v; }, { testid: 'd-goal-literal', placeholder: 'literal' }),
      this.input(`goals[${i}].priority`, g.priority ?? '', (v) => {
        if (v === '') delete g.priority;
        else g.priority = Number(v);
      }, { type: 'number', step: '0.1', placeholder: '1', testid: 'd-goal-priority', title: 'the default priority' }),
      this.removeButton(`goal ${g.name}`, () => d.goals.splice(i, 1)))));

    const params = $('d-params');
    d.params = d.params || {};
    params.replaceChildren(...PARAMS.map(([key, symbol, def, meaning]) => el('label', { class: 'd-field', title: meaning }, `${symbol} ${key}`,
      this.input(`params.${key}`, d.params[key] ?? '', (v) => {
        if (v === '') delete d.params[key];
        else d.params[key] = Number(v);
      }, { type: 'number', step: key === 'theta_decay' ? '0.01' : '1', placeholder: String(def), testid: `d-param-${key}` }))));
    this.renderUndo();
  }

  // A condition: its name, and, when it is sensed (a continuous condition, docs/algorithm.md
  // §6), the sensor it reads and the activator that maps a reading to its truth.
  conditionRow(c, i) {
    const d = this.doc;
    const sensed = typeof c === 'object' && c !== null;
    const path = `conditions[${i}]`;
    const setSensed = (on) => {
      const name = conditionName(d.conditions[i]) ?? '';
      d.conditions[i] = on ? { name, sensor: '', activator: { kind: 'boolean' } } : name;
      this.edited({ structural: true });
    };
    const head = el('div', { class: 'd-row' },
      this.input(sensed ? `${path}.name` : path, conditionName(c), (v) => {
        // A sensed condition is renamed in place: its sensor and activator fields edit the same object.
        if (typeof d.conditions[i] === 'string') d.conditions[i] = v;
        else d.conditions[i].name = v;
      }, { testid: 'd-condition-name', placeholder: 'condition' }),
      el('label', { class: 'd-check', title: 'a continuous condition, its truth in [0, 1] from a sensor\'s reading' },
        el('input', { type: 'checkbox', checked: sensed, 'data-testid': 'd-condition-sensed', onchange: (e) => setSensed(e.target.checked) }), 'sensed'),
      this.removeButton(`condition ${conditionName(c)}`, () => d.conditions.splice(i, 1)));
    if (!sensed) return el('div', { class: 'd-condition', 'data-testid': 'd-condition', 'data-path': path }, head);
    const activator = c.activator || (c.activator = { kind: 'boolean' });
    const number = (key, label) => el('label', { class: 'd-field' }, label,
      this.input(`${path}.activator.${key}`, activator[key] ?? '', (v) => {
        if (v === '') delete activator[key];
        else activator[key] = Number(v);
      }, { type: 'number', step: 'any', testid: `d-activator-${key}` }));
    const kind = el('select', { 'data-path': `${path}.activator.kind`, 'data-testid': 'd-activator-kind',
      onchange: (e) => {
        const inverse = activator.inverse;
        c.activator = { kind: e.target.value, ...(inverse ? { inverse } : {}) };
        this.edited({ structural: true });
      } }, ...['boolean', 'threshold', 'ramp'].map((k) => el('option', { value: k, selected: k === (activator.kind || 'boolean') }, k)));
    const fields = el('div', { class: 'd-sensed-fields' },
      el('label', { class: 'd-field' }, 'sensor', this.input(`${path}.sensor`, c.sensor, (v) => { c.sensor = v; }, { testid: 'd-condition-sensor', placeholder: 'sensor name' })),
      el('label', { class: 'd-field' }, 'activator', kind),
      ...(activator.kind === 'threshold' ? [number('at', 'at')] : []),
      ...(activator.kind === 'ramp' ? [number('from', 'from'), number('to', 'to')] : []),
      el('label', { class: 'd-check', title: 'the truth is 1 − τ(reading): "near" from a distance, "low" from a level' },
        el('input', { type: 'checkbox', checked: !!activator.inverse, 'data-path': `${path}.activator.inverse`, 'data-testid': 'd-activator-inverse',
          onchange: (e) => {
            if (e.target.checked) activator.inverse = true;
            else delete activator.inverse;
            this.edited();
            this.commit();
          } }), 'inverse'));
    return el('div', { class: 'd-condition d-card', 'data-testid': 'd-condition', 'data-path': path }, head, fields);
  }

  // ---- the graph --------------------------------------------------------------------------

  drawGraph() {
    const net = normaliseNetwork(this.valid);
    // Packed closer as the columns grow, so that an office-sized network stays readable.
    const rows = Math.max(net.conditions.length, net.modules.length, net.goals.length);
    const { elements, links } = graphElements(net, rows > 6 ? 54 : 70);
    const box = $('d-graph');
    box.dataset.modules = String(net.modules.length);
    box.dataset.links = String(links);
    if (this.cy) this.cy.destroy();
    this.cy = cytoscape({
      container: box, elements, layout: { name: 'preset', fit: true, padding: 24 }, minZoom: 0.2, maxZoom: 2.5,
      boxSelectionEnabled: false, autounselectify: true, style: graphStyle(),
    });
    this.cy.nodes().ungrabify();
    hoverLabels(this.cy);
    for (const g of net.goals) this.cy.getElementById(`g:${g.name}`).data('label', `${g.name}\n${g.literal}`);
    this.paintFrame();
  }

  // What the graph shows, for tests: its nodes and edges with their classes.
  graphSnapshot() {
    if (!this.cy) return { nodes: [], edges: [] };
    return {
      nodes: this.cy.nodes().map((n) => ({ id: n.id(), label: n.data('label'), classes: n.classes().join(' ') })),
      edges: this.cy.edges().map((e) => ({ id: e.id(), source: e.source().id(), target: e.target().id(), label: e.data('label'), classes: e.classes().join(' ') })),
    };
  }

  // ---- see it think -------------------------------------------------------------------------

  // The state toggles and the priority sliders follow the network's conditions and goals.
  renderThinkControls() {
    const box = $('d-state');
    const was = new Map([...box.querySelectorAll('input')].map((i) => [i.dataset.condition || i.value, i.type === 'checkbox' ? i.checked : i.value]));
    box.replaceChildren(...(this.doc.conditions || []).filter((c) => conditionName(c)).map((c) => {
      const name = conditionName(c);
      if (typeof c === 'string')
        return el('label', { class: 'd-toggle', 'data-testid': 'd-state-toggle' },
          el('input', { type: 'checkbox', value: name, checked: was.get(name) === true, 'data-testid': `d-state-${name}`, onchange: () => this.think() }), name);
      // A sensed condition is given a truth in [0, 1].
      const value = typeof was.get(name) === 'string' ? was.get(name) : '0';
      const shown = el('output', { class: 'd-truth-value' }, fmt(Number(value), 2));
      return el('label', { class: 'd-toggle d-truth', 'data-testid': 'd-state-toggle', title: 'the condition\'s truth' }, name,
        el('input', { type: 'range', min: '0', max: '1', step: '0.05', value, 'data-condition': name, 'data-testid': `d-state-${name}`,
          oninput: (e) => { shown.textContent = fmt(Number(e.target.value), 2); this.thinkSoon(); } }), shown);
    }));
    const sliders = $('d-sliders');
    // A slider keeps where the user moved it, until the goal's own priority is changed.
    const old = new Map([...sliders.querySelectorAll('input[type=range]')].map((i) => [i.dataset.goal, i]));
    sliders.replaceChildren(...(this.doc.goals || []).filter((g) => g.name).map((g) => {
      const base = String(Number.isFinite(g.priority) ? g.priority : 1);
      const before = old.get(g.name);
      const value = before && before.dataset.base === base ? before.value : base;
      const max = String(Math.max(3, Math.ceil(Number(value))));
      const shown = el('output', { class: 'slider-value', 'data-testid': `d-priority-value-${g.name}` }, fmt(Number(value), 2));
      const range = el('input', { type: 'range', min: '0', max, step: '0.05', value, 'data-goal': g.name, 'data-base': base, 'data-testid': `d-priority-${g.name}`, 'aria-label': `priority of ${g.name}`,
        oninput: (e) => { shown.textContent = fmt(Number(e.target.value), 2); this.thinkSoon(); } });
      return el('div', { class: 'slider-row' }, el('label', { class: 'slider-label' }, el('span', { class: 'goal-name' }, g.name), el('span', { class: 'goal-literal' }, g.literal)), range, shown);
    }));
  }

  situation() {
    const state = [...$('d-state').querySelectorAll('input[type=checkbox]:checked')].map((i) => i.value);
    // A truth of 0 is the condition unlisted; any other is given as "C=0.7" (truth-valued spreading).
    for (const r of $('d-state').querySelectorAll('input[type=range]'))
      if (Number(r.value) > 0) state.push(`${r.dataset.condition}=${Number(r.value)}`);
    const priorities = {};
    for (const r of $('d-sliders').querySelectorAll('input[type=range]')) priorities[r.dataset.goal] = Number(r.value);
    return { state, priorities };
  }

  // Spreads from rest in the chosen state (animated), and the policy at rest beside it.
  async think() {
    this.thinkSoon.cancel();
    if (!this.valid) return;
    const { state, priorities } = this.situation();
    // Only the goals of the validated network (a slider may belong to a goal being renamed).
    const known = new Set(this.valid.goals.map((g) => g.name));
    for (const g of Object.keys(priorities)) if (!known.has(g)) delete priorities[g];
    const cycles = Math.max(1, Math.min(10000, Math.round(Number($('d-cycles').value) || 20)));
    $('d-cycles').value = String(cycles);
    // The state of the network being shown (a condition just added is not in it yet).
    const conditionsKnown = new Set(this.valid.conditions.map(conditionName));
    state.splice(0, state.length, ...state.filter((l) => conditionsKnown.has(l.split('=')[0])));
    const network = this.valid;
    const seq = ++this.spreadSeq;
    this.refreshPolicy(network, priorities);
    try {
      const trace = await request('POST', '/v1/networks/spread', { network, state, priorities, cycles });
      if (seq !== this.spreadSeq) return;
      this.trace = { ...trace, state, priorities, modules: network.modules.map((m) => m.name) };
      $('d-scrub').max = String(trace.cycles.length - 1);
      this.play();
    } catch (err) {
      if (seq === this.spreadSeq) showError(err, 'spreading');
    }
  }

  play() {
    clearInterval(this.timer);
    this.frame = 0;
    this.paintFrame();
    const bars = $('d-bars');
    bars.dataset.playing = 'true';
    this.timer = setInterval(() => {
      if (!this.trace || this.frame >= this.trace.cycles.length - 1) {
        clearInterval(this.timer);
        bars.dataset.playing = 'false';
        return;
      }
      this.frame += 1;
      this.paintFrame();
    }, FRAME_MS);
  }

  // One cycle of the trace: the bars, θ on the line, the chosen module.
  paintFrame() {
    const t = this.trace;
    const bars = $('d-bars');
    if (!t) {
      bars.replaceChildren(el('div', { class: 'empty' }, 'Pick a state and priorities to see the network spread activation.'));
      return;
    }
    const cycle = t.cycles[this.frame];
    const top = Math.max(1e-9, ...t.cycles.flatMap((c) => [c.theta, ...Object.values(c.activation)]));
    const values = t.modules.map((m) => cycle.activation[m]);
    const best = Math.max(...values);
    const leaders = t.modules.filter((m) => Math.abs(cycle.activation[m] - best) <= 1e-9 * Math.max(1, Math.abs(best)));
    // The cycle at which a module is chosen, if any, up to this one.
    const chosenAt = t.cycles.findIndex((c) => c.selected !== null);
    const chosen = chosenAt >= 0 && chosenAt <= this.frame ? t.cycles[chosenAt].selected : null;
    bars.replaceChildren(...t.modules.map((m) => {
      const a = cycle.activation[m];
      return el('div', { class: `d-bar-row${m === chosen ? ' chosen' : ''}`, 'data-testid': 'd-bar', dataset: { module: m, activation: String(a) } },
        el('span', { class: 'd-bar-name', title: m }, m),
        el('span', { class: 'd-bar-track' },
          el('span', { class: 'd-bar-fill', style: `width:${Math.max(0, (100 * a) / top).toFixed(2)}%` }),
          el('span', { class: 'd-bar-theta', style: `left:${Math.min(100, (100 * cycle.theta) / top).toFixed(2)}%`, title: `θ ${fmt(cycle.theta, 2)}` })),
        el('span', { class: 'num d-bar-value' }, fmt(a, 2)));
    }));
    bars.dataset.cycle = String(this.frame + 1);
    bars.dataset.chosen = chosen ?? '';
    $('d-scrub').value = String(this.frame);
    const note = $('d-spread-note');
    const tie = leaders.length > 1 ? `tie: ${leaders.join(' = ')} · ` : '';
    note.textContent = `cycle ${this.frame + 1} of ${t.cycles.length} · θ ${fmt(cycle.theta, 2)} · ${tie}${chosen ? `chose ${chosen} at cycle ${chosenAt + 1}` : 'nothing chosen yet'}`;
    note.dataset.tie = leaders.length > 1 ? leaders.join(',') : '';
    this.drawTheta(t, top);
    if (this.cy) {
      const lo = Math.min(0, ...values), hi = Math.max(...values, lo + 1e-9);
      this.cy.batch(() => {
        for (const m of t.modules) {
          const n = this.cy.getElementById(`m:${m}`);
          if (n.empty()) continue;
          n.data('label', `${m}\nα ${fmt(cycle.activation[m], 1)}`);
          n.data('level', (cycle.activation[m] - lo) / (hi - lo));
          n.toggleClass('running', m === chosen);
        }
        const truth = new Map(t.state.map((l) => {
          const [name, value] = l.split('=');
          return [name, value === undefined ? 1 : Number(value)];
        }));
        for (const c of this.valid.conditions.map(conditionName)) {
          const n = this.cy.getElementById(`c:${c}`);
          const v = truth.get(c) ?? 0;
          n.removeClass('true false shaded');
          if (n.hasClass('sensed')) {
            n.addClass('shaded');
            n.data('truth', v);
            n.data('label', `${c}\n${fmt(v, 2)}`);
          } else {
            n.addClass(v >= 1 ? 'true' : 'false');
            n.data('label', `${c}\n${v >= 1}`);
          }
        }
      });
    }
  }

  // θ over the cycles as a line, the activations faint beside it, a cursor at this cycle.
  drawTheta(t, top) {
    const svg = $('d-theta');
    const w = 300, h = 90, n = Math.max(1, t.cycles.length - 1);
    const x = (k) => ((k / n) * (w - 8) + 4).toFixed(1);
    const y = (v) => (h - 4 - (Math.max(0, v) / top) * (h - 8)).toFixed(1);
    const line = (values, cls) => `<polyline class="${cls}" points="${values.map((v, k) => `${x(k)},${y(v)}`).join(' ')}"/>`;
    const parts = t.modules.map((m) => line(t.cycles.map((c) => c.activation[m]), 'd-line-module'));
    parts.push(line(t.cycles.map((c) => c.theta), 'd-line-theta'));
    parts.push(`<line class="d-line-cursor" x1="${x(this.frame)}" x2="${x(this.frame)}" y1="0" y2="${h}"/>`);
    svg.setAttribute('viewBox', `0 0 ${w} ${h}`);
    svg.innerHTML = parts.join('');
  }

  // ---- the policy at rest ------------------------------------------------------------------

  async refreshPolicy(network, priorities) {
    const seq = ++this.policySeq;
    let answer;
    try {
      answer = await request('POST', '/v1/networks/policy', { network, priorities });
    } catch (err) {
      if (seq === this.policySeq) showError(err, 'the policy at rest');
      return;
    }
    if (seq !== this.policySeq) return;
    const rows = answer.policy;
    const stalled = rows.filter((r) => r.selected === null && r.executable.length > 0);
    const n = answer.conditions.length;
    const total = n <= 52 ? String(2 ** n) : `2^${n}`;
    const listed = answer.complete ? `all ${rows.length} states` : `the first ${rows.length} of ${total} states${rows.length < 1024 && n <= 10 ? ' (the time budget ended the list)' : ''}`;
    const verdict = stalled.length ? `${stalled.length} with no choice` : `a choice wherever a module can run${answer.complete ? '' : ' in these'}`;
    $('d-policy-summary').textContent = `${listed} · ${verdict}`;
    const warnings = $('d-policy-warnings');
    warnings.dataset.count = String(stalled.length);
    warnings.replaceChildren(...stalled.slice(0, 20).map((r) => el('div', { class: 'd-warning', 'data-testid': 'd-policy-warning' },
      `⚠ in {${r.state.join(', ')}} ${r.executable.join(', ')} can run, but none is chosen within ${answer.cycle_bound} cycles`)));
    if (stalled.length > 20) warnings.append(el('div', { class: 'd-warning' }, `… and ${stalled.length - 20} more states`));
    const body = $('d-policy').tBodies[0];
    body.replaceChildren(...rows.map((r) => {
      const warn = r.selected === null && r.executable.length > 0;
      const state = r.state.length ? el('span', { class: 'state' }, ...r.state.map((c) => el('span', { class: 'cond' }, c))) : el('span', { class: 'muted' }, 'none true');
      return el('tr', { class: warn ? 'warn' : '', 'data-testid': 'd-policy-row', dataset: { state: r.state.join(',') } },
        el('td', {}, state),
        el('td', { class: r.selected ? 'module' : 'module muted', 'data-testid': 'd-policy-module' }, r.selected ?? (warn ? 'none chosen' : 'nothing can run')),
        el('td', { class: 'num' }, r.executable.length ? String(r.cycles) : ''));
    }));
    $('d-policy').dataset.loaded = 'true';
  }

  // ---- open, import, export, save -----------------------------------------------------------

  async loadList() {
    let list;
    try {
      list = await api.networks();
    } catch (err) {
      showError(err, 'listing networks');
      return;
    }
    this.stored = new Map(list.items.map((n) => [n.name, { builtin: n.builtin, document: n.network }]));
    const select = $('d-open');
    select.replaceChildren(el('option', { value: '' }, 'Open…'),
      ...list.items.map((n) => el('option', { value: n.name }, `${n.name}${n.builtin ? ' (built-in: opens as a copy)' : ''}`)));
  }

  // Replacing the document in the forms loses what was not saved: asked first.
  discardOk() {
    return !this.dirty || window.confirm('Discard the unsaved changes to this network?');
  }

  open(name) {
    const n = this.stored.get(name);
    if (!n || !this.discardOk()) return;
    const doc = JSON.parse(JSON.stringify(n.document));
    if (n.builtin) {
      let copy = `${name}-copy`;
      for (let k = 2; this.stored.has(copy); k += 1) copy = `${name}-copy-${k}`;
      doc.name = copy;
    }
    this.reset(doc, {}, n.builtin ? null : name);
    showInfo(n.builtin ? `Opened a copy of the built-in "${name}" as "${doc.name}".` : `Opened "${name}": Save replaces it.`);
  }

  // A file's network, its missing lists filled in and what the format does not have left out
  // (said so), or an error that leaves the forms as they are.
  static normalise(doc) {
    if (!doc || typeof doc !== 'object' || Array.isArray(doc)) throw new Error('the file is not a network document (a JSON object)');
    const dropped = [];
    const only = (object, keys, path) => {
      for (const k of Object.keys(object)) {
        if (!keys.includes(k)) {
          dropped.push(path ? `${path}.${k}` : k);
          delete object[k];
        }
      }
    };
    only(doc, ['name', 'conditions', 'modules', 'goals', 'params'], '');
    for (const key of ['conditions', 'modules', 'goals']) {
      if (doc[key] === undefined) doc[key] = [];
      if (!Array.isArray(doc[key])) throw new Error(`${key}: expected an array`);
    }
    doc.conditions.forEach((c, i) => {
      if (typeof c === 'object' && c !== null && !Array.isArray(c)) only(c, ['name', 'sensor', 'activator'], `conditions[${i}]`);
      else if (typeof c !== 'string') throw new Error(`conditions[${i}]: expected a name or a sensed condition`);
    });
    doc.modules.forEach((m, i) => {
      if (!m || typeof m !== 'object' || Array.isArray(m)) throw new Error(`modules[${i}]: expected an object`);
      only(m, ['name', 'pre', 'add', 'del'], `modules[${i}]`);
      for (const key of ['pre', 'add', 'del']) {
        if (m[key] === undefined) m[key] = [];
        if (!Array.isArray(m[key])) throw new Error(`modules[${i}].${key}: expected an array of literals`);
      }
    });
    doc.goals.forEach((g, i) => {
      if (!g || typeof g !== 'object' || Array.isArray(g)) throw new Error(`goals[${i}]: expected an object`);
      only(g, ['name', 'literal', 'priority'], `goals[${i}]`);
    });
    if (doc.params === undefined) doc.params = {};
    if (!doc.params || typeof doc.params !== 'object' || Array.isArray(doc.params)) throw new Error('params: expected an object');
    if (typeof doc.name !== 'string') doc.name = doc.name === undefined ? 'untitled' : String(doc.name);
    return dropped;
  }

  importFile(file) {
    if (!this.discardOk()) return;
    const reader = new FileReader();
    reader.onload = () => {
      try {
        const doc = JSON.parse(String(reader.result));
        const dropped = Designer.normalise(doc);
        this.reset(doc, {});
        showInfo(`Imported ${file.name}.${dropped.length ? ` Left out what a network does not have: ${dropped.join(', ')}.` : ''}`);
      } catch (err) {
        showError(err, `importing ${file.name}`);
      }
    };
    reader.readAsText(file);
  }

  // The network file (the world's settings of Try it are not part of it).
  exportFile() {
    const blob = new Blob([`${JSON.stringify(this.doc, null, 2)}\n`], { type: 'application/json' });
    const a = el('a', { href: URL.createObjectURL(blob), download: `${this.doc.name || 'network'}.json` });
    document.body.append(a);
    a.click();
    a.remove();
    setTimeout(() => URL.revokeObjectURL(a.href), 1000);
  }

  // Stores the network under its name: replaced (PUT) when it is the stored network this
  // document was opened from or saved as here, else created (POST: a name another network has
  // is a 409, never overwritten unasked). The daemon refuses to replace one an agent uses.
  // Resolves to its name.
  async save() {
    if (this.saving) throw new ApiError(0, 'busy', 'the network is being saved already');
    this.commit();
    this.saving = true;
    $('d-save').disabled = true;
    try {
      const doc = JSON.parse(JSON.stringify(this.doc));
      const name = doc.name;
      let saved;
      try {
        saved = this.savedName === name
          ? await request('PUT', `/v1/networks/${encodeURIComponent(name)}`, doc)
          : await request('POST', '/v1/networks', doc);
      } catch (err) {
        if (err instanceof ApiError && err.status === 409 && this.savedName !== name && this.stored.has(name))
          err.message += ` (to replace it, open "${name}" and save there, or choose another name)`;
        throw err;
      }
      this.savedName = name;
      this.dirty = false;
      this.stored.set(name, { builtin: false, document: saved.network });
      $('d-save-status').textContent = `saved as "${name}"`;
      await this.loadList();
      return name;
    } finally {
      this.saving = false;
      $('d-save').disabled = false;
    }
  }

  // ---- try it ---------------------------------------------------------------------------------

  // The symbolic world of the Try it settings, or the first field that is wrong (marked).
  world() {
    const d = this.doc;
    const wrong = (id, message) => {
      $(id).classList.add('invalid');
      throw new ApiError(400, 'bad_request', message, `world.${id.replace('d-', '')}`);
    };
    for (const id of ['d-horizon', 'd-tick', 'd-episodes', 'd-events']) $(id).classList.remove('invalid');
    const positive = (id, what) => {
      const v = Number($(id).value);
      if ($(id).value.trim() === '' || !Number.isFinite(v) || v <= 0) wrong(id, `${what}: expected a number above 0`);
      return v;
    };
    const horizon = positive('d-horizon', 'horizon');
    const tick = positive('d-tick', 'tick');
    // Events "Enemy=0.2, !AtTarget=0.05": a literal and its rate per second each.
    const events = $('d-events').value.split(',').map((t) => t.trim()).filter((t) => t !== '').map((item, i) => {
      const [literal, rate, extra] = item.split('=').map((t) => t.trim());
      const r = Number(rate);
      if (!literal || rate === undefined || extra !== undefined || rate === '' || !Number.isFinite(r) || r < 0)
        wrong('d-events', `events[${i}]: expected LITERAL=RATE with a rate per second of 0 or more, got "${item}"`);
      return { name: `${literal.replace(/^!/, 'not-')}-event-${i + 1}`, literal, rate: r };
    });
    return {
      kind: 'symbolic',
      name: d.name,
      horizon,
      tick,
      initial: parseList($('d-initial').value),
      modules: (d.modules || []).map((m, i) => ({ name: m.name, ...(this.extras.modules[i] || {}) })),
      events,
    };
  }

  // An error of the world the daemon names by its path, shown on its field too.
  markWorldError(err) {
    if (!(err instanceof ApiError) || !err.path) return;
    const module = /^world\.modules\[(\d+)\]\.(duration|success)/.exec(err.path);
    const field = module
      ? this.root.querySelector(`.d-forms [data-path="world.modules[${module[1]}].${module[2]}"]`)
      : err.path.startsWith('world.events') ? $('d-events')
        : err.path.startsWith('world.initial') ? $('d-initial')
          : err.path === 'world.horizon' ? $('d-horizon') : err.path === 'world.tick' ? $('d-tick') : null;
    if (field) {
      field.classList.add('invalid');
      field.scrollIntoView({ block: 'nearest' });
    }
  }

  // One click from a network to a learning curve: saved, an agent created on it in the
  // symbolic world, a training run started, and the dashboard showing the agent. Everything
  // is checked before anything is made, and an agent whose run is refused is deleted again.
  async tryIt() {
    const button = $('d-try');
    button.disabled = true;
    for (const n of this.root.querySelectorAll('.d-try .invalid, .d-world-fields .invalid')) n.classList.remove('invalid');
    let agent = null;
    try {
      const episodes = Number($('d-episodes').value);
      if (!Number.isInteger(episodes) || episodes < 1 || episodes > 100000) {
        $('d-episodes').classList.add('invalid');
        throw new ApiError(400, 'bad_request', 'episodes: expected an integer from 1 to 100000', 'episodes');
      }
      const world = this.world();
      const name = this.dirty || this.savedName !== this.doc.name ? await this.save() : this.doc.name;
      agent = await api.createAgent({ name: $('d-agent-name').value.trim() || name, network: name, learner: $('d-learner').value, world, seed: 1 });
      await api.startRun(agent.id, { mode: 'train', episodes });
      location.hash = `#agent=${agent.id}`;
    } catch (err) {
      if (agent) await api.deleteAgent(agent.id).catch(() => {});
      this.markWorldError(err);
      showError(err, 'trying the network');
    } finally {
      button.disabled = false;
    }
  }

  // ---- wiring -----------------------------------------------------------------------------------

  bind() {
    $('d-new').addEventListener('click', () => {
      if (this.discardOk()) this.reset(blank(), {});
    });
    $('d-open').addEventListener('change', (e) => {
      if (e.target.value) this.open(e.target.value);
      e.target.value = '';
    });
    $('d-undo').addEventListener('click', () => this.undo());
    $('d-redo').addEventListener('click', () => this.redo());
    $('d-import').addEventListener('click', () => $('d-import-file').click());
    $('d-import-file').addEventListener('change', (e) => {
      if (e.target.files[0]) this.importFile(e.target.files[0]);
      e.target.value = '';
    });
    $('d-export').addEventListener('click', () => this.exportFile());
    $('d-save').addEventListener('click', () => this.save().catch((err) => showError(err, 'saving the network')));
    $('d-try').addEventListener('click', () => this.tryIt());
    $('d-name').addEventListener('input', (e) => { this.doc.name = e.target.value; this.edited(); });
    $('d-name').addEventListener('change', () => this.commit());
    const add = (id, make) => $(id).addEventListener('click', () => { make(); this.edited({ structural: true }); });
    add('d-add-condition', () => this.doc.conditions.push(''));
    add('d-add-module', () => {
      this.doc.modules.push({ name: '', pre: [], add: [], del: [] });
      this.extras.modules[this.doc.modules.length - 1] = {};
    });
    add('d-add-goal', () => this.doc.goals.push({ name: '', literal: '', priority: 1 }));
    $('d-cycles').addEventListener('change', () => this.think());
    $('d-replay').addEventListener('click', () => this.think());
    $('d-scrub').addEventListener('input', (e) => {
      clearInterval(this.timer);
      $('d-bars').dataset.playing = 'false';
      this.frame = Number(e.target.value);
      this.paintFrame();
    });
    // Ctrl+Z / Ctrl+Y step through the network's edits, except in the fields that are not the
    // network (the world's settings, the cycles), where the browser's own undo applies.
    document.addEventListener('keydown', (e) => {
      if (this.root.hidden || !(e.ctrlKey || e.metaKey) || e.altKey) return;
      const t = e.target;
      if (t && (t.tagName === 'INPUT' || t.tagName === 'TEXTAREA' || t.tagName === 'SELECT') && !t.closest('.d-forms')) return;
      const key = e.key.toLowerCase();
      if (key === 'z' && !e.shiftKey) {
        e.preventDefault();
        this.undo();
      } else if (key === 'y' || (key === 'z' && e.shiftKey)) {
        e.preventDefault();
        this.redo();
      }
    });
    new ResizeObserver(() => {
      if (this.cy) {
        this.cy.resize();
        this.cy.fit(undefined, 24);
      }
    }).observe($('d-graph'));
  }

  show() {
    this.root.hidden = false;
    this.loadList();
    if (this.cy) {
      this.cy.resize();
      this.cy.fit(undefined, 24);
    }
  }

  hide() {
    this.root.hidden = true;
    clearInterval(this.timer);
  }
}
