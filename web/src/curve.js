// The learning curve (uPlot): reward per episode and its moving average over the last 20
// episodes of the same mode, train and test apart; and the episodes table, latest first.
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
    this.plot = null;
    this.dirty = false;
    this.timer = null;
    new ResizeObserver(() => this.resize()).observe(this.container.parentElement);
  }

  clear() {
    this.episodes.clear();
    // A fresh plot for the next agent: no scales left over from this one.
    if (this.plot) this.plot.destroy();
    this.plot = null;
    this.render();
  }

  // Stored episodes (GET .../episodes items) or `episode` frames, in any order.
  add(items) {
    for (const e of items) this.episodes.set(e.index, e);
    this.schedule();
  }

  fromFrame(f) {
    return {
      index: f.episode, run_id: f.run_id, mode: f.mode, reward: f.reward, components: f.components,
      outcome: f.outcome, duration: f.duration, priorities: f.priorities, decisions: f.decisions,
    };
  }

  get size() {
    return this.episodes.size;
  }

  // Coalesces bursts of episodes (hundreds a second at pace max) into a few redraws.
  schedule() {
    if (this.timer) return;
    this.timer = setTimeout(() => {
      this.timer = null;
      this.render();
    }, 200);
  }

  data() {
    const sorted = [...this.episodes.values()].sort((a, b) => a.index - b.index);
    const x = [], train = [], trainMa = [], test = [], testMa = [];
    const win = { train: [], test: [] };
    const sum = { train: 0, test: 0 };
    for (const e of sorted) {
      x.push(e.index);
      const w = win[e.mode];
      w.push(e.reward);
      sum[e.mode] += e.reward;
      if (w.length > WINDOW) sum[e.mode] -= w.shift();
      const ma = sum[e.mode] / w.length;
      train.push(e.mode === 'train' ? e.reward : null);
      trainMa.push(e.mode === 'train' ? ma : null);
      test.push(e.mode === 'test' ? e.reward : null);
      testMa.push(e.mode === 'test' ? ma : null);
    }
    return { sorted, data: [x, train, trainMa, test, testMa], win, sum };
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
    const { sorted, data, win, sum } = this.data();
    const n = sorted.length;
    this.container.dataset.points = String(n);
    this.empty.hidden = n > 0;
    if (!this.plot) {
      const { width, height } = this.size2d();
      this.plot = this.makePlot(width, height);
    }
    this.plot.setData(data);
    const parts = [];
    for (const mode of ['train', 'test']) {
      const count = sorted.filter((e) => e.mode === mode).length;
      if (count) parts.push(`${mode} ${count} · last-${Math.min(WINDOW, win[mode].length)} avg ${fmt(sum[mode] / win[mode].length, 3)}`);
    }
    this.summary.textContent = parts.join('   ');
    this.renderTable(sorted);
  }

  renderTable(sorted) {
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
    this.count.textContent = sorted.length
      ? sorted.length > TABLE_ROWS ? `latest ${TABLE_ROWS} of ${sorted.length}` : `${sorted.length}`
      : '';
  }
}
