// The learning curve (uPlot): reward per episode and its moving average over the last 20
// episodes of the same mode, train and test apart; and the episodes table, latest first.
// Episodes come one by one (stored pages, `episode` frames) or as `episodes` batches from the
// stream, each drawn as one point at its mean that stands for its `count` episodes: the curve
// of the batches is the per-episode curve, averaged.
import uPlot from 'uplot';
import { $, el, fmt, themeColor } from './ui.js';

const WINDOW = 20;
const TABLE_ROWS = 300;

export class CurveView {
  constructor() {
    this.container = $('curve');
    this.empty = $('curve-empty');
    this.summary = $('curve-summary');
    this.table = $('episodes-table');
    this.tableEmpty = $('episodes-empty');
    this.tableWrap = $('episodes-wrap');
    this.count = $('episodes-count');
    this.episodes = new Map(); // index -> episode
    this.batches = new Map(); // first index -> {first, last, count, mean, mode}
    this.plot = null;
    this.dirty = false;
    this.timer = null;
    new ResizeObserver(() => this.resize()).observe(this.container.parentElement);
  }

  clear() {
    this.episodes.clear();
    this.batches.clear();
    // A fresh plot for the next agent: no scales left over from this one.
    if (this.plot) this.plot.destroy();
    this.plot = null;
    this.render();
  }

  // Stored episodes (GET .../episodes items) or `episode` frames, in any order. Stored pages
  // are the whole history: batches they cover are dropped.
  add(items) {
    for (const e of items) this.episodes.set(e.index, e);
    for (const [first, b] of this.batches) {
      if (this.episodes.has(b.first) && this.episodes.has(b.last) && (b.count <= 2 || this.episodes.has(b.first + 1))) this.batches.delete(first);
    }
    this.schedule();
  }

  // An `episodes` frame: one point for the range; its last episode goes in the table.
  addBatch(f) {
    if (!(this.episodes.has(f.first) && this.episodes.has(f.last))) {
      this.batches.set(f.first, { first: f.first, last: f.last, count: f.count, mean: f.reward.mean, mode: (Object.keys(f.modes)[0] || 'train') });
    }
    if (f.last_episode) this.episodes.set(f.last, this.fromFrame(f.last_episode));
    this.schedule();
  }

  // The first episode only a batch stands for, if any.
  firstBatched() {
    let first = null;
    for (const b of this.batches.values()) if (first == null || b.first < first) first = b.first;
    return first;
  }

  fromFrame(f) {
    return {
      index: f.episode, run_id: f.run_id, mode: f.mode, reward: f.reward, components: f.components,
      outcome: f.outcome, duration: f.duration, priorities: f.priorities, decisions: f.decisions,
    };
  }

  // How many episodes the curve stands for.
  get size() {
    let n = 0;
    for (const p of this.points()) n += p.count;
    return n;
  }

  // Coalesces bursts of episodes (hundreds a second at pace max) into a few redraws.
  schedule() {
    if (this.timer) return;
    this.timer = setTimeout(() => {
      this.timer = null;
      this.render();
    }, 200);
  }

  // What is drawn: every batch, and every single episode no batch covers, by index.
  points() {
    const covered = new Set();
    for (const b of this.batches.values()) covered.add(b.last);
    const out = [];
    for (const b of this.batches.values()) out.push({ x: b.last, value: b.mean, count: b.count, mode: b.mode });
    for (const e of this.episodes.values()) {
      if (!covered.has(e.index)) out.push({ x: e.index, value: e.reward, count: 1, mode: e.mode });
    }
    return out.sort((a, b) => a.x - b.x);
  }

  data() {
    const points = this.points();
    const x = [], train = [], trainMa = [], test = [], testMa = [];
    // The moving average over the last 20 episodes, a batch counting as its episodes.
    const win = { train: [], test: [] };
    const counts = { train: 0, test: 0 };
    const average = (w) => {
      let left = WINDOW, sum = 0;
      for (let i = w.length - 1; i >= 0 && left > 0; i--) {
        const take = Math.min(left, w[i].count);
        sum += take * w[i].value;
        left -= take;
      }
      return sum / (WINDOW - left);
    };
    const ma = { train: null, test: null };
    for (const p of points) {
      x.push(p.x);
      const w = win[p.mode] || (win[p.mode] = []);
      w.push(p);
      if (w.length > WINDOW) w.shift();
      counts[p.mode] = (counts[p.mode] || 0) + p.count;
      ma[p.mode] = average(w);
      train.push(p.mode === 'train' ? p.value : null);
      trainMa.push(p.mode === 'train' ? ma.train : null);
      test.push(p.mode === 'test' ? p.value : null);
      testMa.push(p.mode === 'test' ? ma.test : null);
    }
    return { points, data: [x, train, trainMa, test, testMa], counts, ma };
  }

  makePlot(width, height) {
    const c = (n) => themeColor(n);
    const axis = { stroke: c('--text-dim'), grid: { stroke: c('--grid'), width: 1 }, ticks: { stroke: c('--grid-strong'), width: 1 }, font: '11px system-ui, sans-serif' };
    const dots = (color) => ({ show: true, size: 4, fill: color, stroke: color, width: 0 });
    return new uPlot({
      width, height,
      legend: { show: true, live: true },
      cursor: { drag: { x: true, y: false } },
      scales: {
        x: { time: false },
        // Rewards are in [-1, 0] in the simulator: keep that frame, widen it if a world goes past.
        y: { range: (u, min, max) => [Math.min(-1, min ?? -1) - 0.05, Math.max(0, max ?? 0) + 0.05] },
      },
      axes: [
        { ...axis, label: 'episode', labelSize: 16, labelFont: '11px system-ui, sans-serif', size: 32, incrs: [1, 2, 5, 10, 20, 25, 50, 100, 200, 250, 500, 1000, 2000, 2500, 5000, 10000, 20000, 50000, 100000] },
        { ...axis, label: 'reward', labelSize: 16, labelFont: '11px system-ui, sans-serif', size: 48, values: (u, v) => v.map((n) => n.toFixed(2)) },
      ],
      series: [
        { label: 'episode', value: (u, v) => (v == null ? '–' : String(v)) },
        { label: 'train', stroke: c('--train'), paths: () => null, points: dots(c('--train-dim')), value: (u, v) => (v == null ? '–' : v.toFixed(3)) },
        { label: 'train avg 20', stroke: c('--train'), width: 2, spanGaps: true, points: { show: false }, value: (u, v) => (v == null ? '–' : v.toFixed(3)) },
        { label: 'test', stroke: c('--test'), paths: () => null, points: dots(c('--test-dim')), value: (u, v) => (v == null ? '–' : v.toFixed(3)) },
        { label: 'test avg 20', stroke: c('--test'), width: 2, spanGaps: true, points: { show: false }, value: (u, v) => (v == null ? '–' : v.toFixed(3)) },
      ],
    }, [[], [], [], [], []], this.container);
  }

  size2d() {
    const box = this.container.parentElement.getBoundingClientRect();
    // uPlot's legend sits below the plot inside the container.
    return { width: Math.max(200, Math.floor(box.width) - 8), height: Math.max(80, Math.floor(box.height) - 44) };
  }

  resize() {
    if (!this.plot) return;
    this.plot.setSize(this.size2d());
  }

  render() {
    const { points, data, counts, ma } = this.data();
    const total = counts.train + counts.test;
    this.container.dataset.points = String(points.length);
    this.container.dataset.episodes = String(total);
    this.empty.hidden = points.length > 0;
    if (!this.plot) {
      const { width, height } = this.size2d();
      this.plot = this.makePlot(width, height);
    }
    this.plot.setData(data);
    const parts = [];
    for (const mode of ['train', 'test']) {
      if (counts[mode]) parts.push(`${mode} ${counts[mode]} · last-${Math.min(WINDOW, counts[mode])} avg ${fmt(ma[mode], 3)}`);
    }
    this.summary.textContent = parts.join('   ');
    this.renderTable([...this.episodes.values()].sort((a, b) => a.index - b.index), total);
  }

  renderTable(sorted, total) {
    const body = this.table.tBodies[0];
    const rows = [];
    for (let i = sorted.length - 1; i >= 0 && rows.length < TABLE_ROWS; i--) {
      const e = sorted[i];
      const comps = Object.entries(e.components || {}).map(([g, v]) => `${g} ${fmt(v, 3)}`).join(', ');
      const pr = Object.entries(e.priorities || {}).map(([g, v]) => `${g} ${fmt(v, 2)}`).join(', ');
      rows.push(el('tr', { dataset: { index: String(e.index), mode: e.mode }, 'data-testid': 'episode-row', title: `components: ${comps}\npriorities: ${pr}${e.run_id != null ? `\nrun ${e.run_id}` : ''}` },
        el('td', { class: 'num' }, String(e.index)),
        el('td', {}, el('span', { class: `mode mode-${e.mode}` }, e.mode)),
        el('td', {}, el('span', { class: `outcome outcome-${e.outcome}` }, e.outcome)),
        el('td', { class: 'num' }, fmt(e.reward, 3)),
        el('td', { class: 'num' }, fmt(e.duration, 1)),
        el('td', { class: 'num' }, String(e.decisions))));
    }
    body.replaceChildren(...rows);
    this.tableEmpty.hidden = sorted.length > 0;
    this.tableWrap.hidden = sorted.length === 0;
    // Batches bring only their last episode into the table.
    this.count.textContent = sorted.length
      ? rows.length < total ? `latest ${rows.length} shown of ${total}` : `${sorted.length}`
      : '';
  }
}
