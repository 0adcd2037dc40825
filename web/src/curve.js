// The learning curve (uPlot): reward per episode and its moving average over the last 20
// episodes of the same mode, train and test apart; and the episodes table, latest first.
// Episodes come one by one (stored pages, `episode` frames) or as `episodes` batches from the
// stream, each drawn as one point at its mean that stands for its `count` episodes: the curve
// of the batches is the per-episode curve, averaged.
import uPlot from 'uplot';
import { $, el, fmt, themeColor } from './ui.js';

const WINDOW = 20;
const TABLE_ROWS = 300;
const MAX_DRAWN = 4000;

export class CurveView {
  constructor() {
    this.container = $('curve');
    this.empty = $('curve-empty');
    this.summary = $('curve-summary');
    this.table = $('episodes-table');
    this.tableEmpty = $('episodes-empty');
    this.tableWrap = $('episodes-wrap');
    this.count = $('episodes-count');
    this.plot = null;
    this.timer = null;
    this.reset();
    new ResizeObserver(() => this.resize()).observe(this.container.parentElement);
  }

  // The model, kept incrementally: episodes arrive in order almost always, and a curve of a
  // hundred thousand episodes must not be sorted again for every batch.
  reset() {
    this.episodes = new Map(); // index -> stored episode (pages, `episode` frames)
    this.batches = new Map(); // first index -> {first, last, count, mean, mode}
    this.rows = []; // the table: stored episodes and the batches' last ones, by index
    this.rowIndex = new Set();
    this.points = []; // what is drawn, by x: {x, value, count, mode}
    this.data = [[], [], [], [], []];
    this.win = { train: [], test: [] };
    this.counts = { train: 0, test: 0 };
    this.ma = { train: null, test: null };
    this.largestBatch = 0;
  }

  clear() {
    this.reset();
    // A fresh plot for the next agent: no scales left over from this one.
    if (this.plot) this.plot.destroy();
    this.plot = null;
    this.render();
  }

  // Stored episodes (GET .../episodes items) or `episode` frames, in any order. Stored pages
  // are the whole history: batches they cover give way to their episodes.
  add(items) {
    let inOrder = true;
    const ranges = [...this.batches.values()].sort((a, b) => a.first - b.first);
    const inBatch = (index) => {
      let lo = 0, hi = ranges.length;
      while (lo < hi) {
        const mid = (lo + hi) >> 1;
        if (ranges[mid].last < index) lo = mid + 1;
        else hi = mid;
      }
      return lo < ranges.length && ranges[lo].first <= index;
    };
    for (const e of items) {
      const known = this.episodes.has(e.index);
      this.episodes.set(e.index, e);
      this.addRow(e);
      if (known) continue;
      const covered = inBatch(e.index);
      if (covered) inOrder = false;
      else if (inOrder && !this.appendPoint({ x: e.index, value: e.reward, count: 1, mode: e.mode })) inOrder = false;
    }
    if (!inOrder) {
      for (const [first, b] of this.batches) {
        let all = true;
        for (let i = b.first; i <= b.last && all; i++) all = this.episodes.has(i);
        if (all) this.batches.delete(first);
      }
      this.rebuild();
    }
    this.schedule();
  }

  // An `episodes` frame: one point for the range; its last episode goes in the table.
  addBatch(f) {
    this.largestBatch = Math.max(this.largestBatch, f.count);
    if (this.episodes.has(f.first) && this.episodes.has(f.last)) return;
    const b = { first: f.first, last: f.last, count: f.count, mean: f.reward.mean, mode: Object.keys(f.modes)[0] || 'train' };
    this.batches.set(f.first, b);
    if (f.last_episode) this.addRow(this.fromFrame(f.last_episode));
    if (!this.appendPoint({ x: b.last, value: b.mean, count: b.count, mode: b.mode })) this.rebuild();
    this.schedule();
  }

  addRow(e) {
    if (this.rowIndex.has(e.index)) {
      const at = this.rows.findIndex((r) => r.index === e.index);
      if (at >= 0) this.rows[at] = e;
      return;
    }
    this.rowIndex.add(e.index);
    if (!this.rows.length || e.index > this.rows[this.rows.length - 1].index) {
      this.rows.push(e);
      return;
    }
    let lo = 0, hi = this.rows.length;
    while (lo < hi) {
      const mid = (lo + hi) >> 1;
      if (this.rows[mid].index < e.index) lo = mid + 1;
      else hi = mid;
    }
    this.rows.splice(lo, 0, e);
  }

  // Appends a point after the last one, with its moving average; false when it is not after.
  appendPoint(p) {
    const last = this.points[this.points.length - 1];
    if (last && p.x <= last.x) return false;
    this.points.push(p);
    const w = this.win[p.mode] || (this.win[p.mode] = []);
    w.push(p);
    if (w.length > WINDOW) w.shift();
    this.counts[p.mode] = (this.counts[p.mode] || 0) + p.count;
    // The last 20 episodes, a batch counting as its episodes.
    let left = WINDOW, sum = 0;
    for (let i = w.length - 1; i >= 0 && left > 0; i--) {
      const take = Math.min(left, w[i].count);
      sum += take * w[i].value;
      left -= take;
    }
    this.ma[p.mode] = sum / (WINDOW - left);
    const [x, train, trainMa, test, testMa] = this.data;
    x.push(p.x);
    train.push(p.mode === 'train' ? p.value : null);
    trainMa.push(p.mode === 'train' ? this.ma.train : null);
    test.push(p.mode === 'test' ? p.value : null);
    testMa.push(p.mode === 'test' ? this.ma.test : null);
    return true;
  }

  rebuild() {
    const covered = new Set();
    const points = [];
    for (const b of this.batches.values()) {
      points.push({ x: b.last, value: b.mean, count: b.count, mode: b.mode });
      for (let i = b.first; i <= b.last; i++) covered.add(i);
    }
    for (const e of this.episodes.values()) if (!covered.has(e.index)) points.push({ x: e.index, value: e.reward, count: 1, mode: e.mode });
    points.sort((a, b) => a.x - b.x);
    this.points = [];
    this.data = [[], [], [], [], []];
    this.win = { train: [], test: [] };
    this.counts = { train: 0, test: 0 };
    this.ma = { train: null, test: null };
    for (const p of points) this.appendPoint(p);
  }

  // What uPlot draws: every point, or beyond MAX_DRAWN points, consecutive points merged (each
  // mode apart) into one at their mean: the plot has fewer pixels than a long run has episodes.
  drawn() {
    const n = this.points.length;
    if (n <= MAX_DRAWN) return this.data;
    const k = Math.ceil(n / MAX_DRAWN);
    const [x, train, trainMa, test, testMa] = this.data;
    const out = [[], [], [], [], []];
    for (let i = 0; i < n; i += k) {
      const end = Math.min(n, i + k);
      let sumTrain = 0, nTrain = 0, sumTest = 0, nTest = 0, maTrain = null, maTest = null;
      for (let j = i; j < end; j++) {
        const c = this.points[j].count;
        if (train[j] != null) { sumTrain += c * train[j]; nTrain += c; maTrain = trainMa[j]; }
        if (test[j] != null) { sumTest += c * test[j]; nTest += c; maTest = testMa[j]; }
      }
      out[0].push(x[end - 1]);
      out[1].push(nTrain ? sumTrain / nTrain : null);
      out[2].push(maTrain);
      out[3].push(nTest ? sumTest / nTest : null);
      out[4].push(maTest);
    }
    return out;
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
    return this.counts.train + this.counts.test;
  }

  // The count is shown at once; the plot and the table are redrawn at most 10 times a second
  // (the stream's batch rate), and never for more than a fifth of the time, so that a long
  // curve never keeps the page from reading its stream.
  schedule() {
    this.container.dataset.episodes = String(this.size);
    if (this.timer) return;
    this.timer = setTimeout(() => {
      this.timer = null;
      const t = performance.now();
      this.render();
      this.renderMs = performance.now() - t;
    }, Math.max(100, 4 * (this.renderMs || 0)));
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
    const total = this.size;
    this.container.dataset.points = String(this.points.length);
    this.container.dataset.episodes = String(total);
    this.empty.hidden = this.points.length > 0;
    if (!this.plot) {
      const { width, height } = this.size2d();
      this.plot = this.makePlot(width, height);
    }
    this.plot.setData(this.drawn());
    const parts = [];
    for (const mode of ['train', 'test']) {
      if (this.counts[mode]) parts.push(`${mode} ${this.counts[mode]} · last-${Math.min(WINDOW, this.counts[mode])} avg ${fmt(this.ma[mode], 3)}`);
    }
    this.summary.textContent = parts.join('   ');
    this.renderTable(this.rows, total);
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
