// The agent's live stream (GET /v1/agents/{id}/stream, a WebSocket of JSON frames), reopened
// with exponential backoff whenever it closes, until stop(). The dashboard asks for what it
// draws: ticks at 30 Hz for the world, decisions at 10 Hz for the network, and episodes in
// batches at most 10 times a second for the curve, so that a training run at pace max (thousands
// of episodes a second) is watched without the daemon ever having to close the page's stream.
export class AgentStream {
  constructor(agentId, { onFrame, onState, onReopen, tickHz = 30, decisionHz = 10, episodeHz = 10 }) {
    this.agentId = agentId;
    this.onFrame = onFrame;
    this.onState = onState;
    this.onReopen = onReopen;
    this.tickHz = tickHz;
    this.decisionHz = decisionHz;
    this.episodeHz = episodeHz;
    this.ws = null;
    this.stopped = false;
    this.delay = 500;
    this.timer = null;
    this.opens = 0;
    this.connect();
  }

  url() {
    const scheme = location.protocol === 'https:' ? 'wss' : 'ws';
    return `${scheme}://${location.host}/v1/agents/${this.agentId}/stream?tick_hz=${this.tickHz}&decision_hz=${this.decisionHz}&episode_hz=${this.episodeHz}`;
  }

  connect() {
    if (this.stopped) return;
    this.onState('connecting', '');
    let ws;
    try {
      ws = new WebSocket(this.url());
    } catch (err) {
      this.retry(String(err.message || err));
      return;
    }
    this.ws = ws;
    ws.onopen = () => {
      this.delay = 500;
      this.opens += 1;
      this.onState('live', '');
      if (this.opens > 1 && this.onReopen) this.onReopen();
    };
    ws.onmessage = (ev) => {
      let frame;
      try {
        frame = JSON.parse(ev.data);
      } catch {
        return;
      }
      if (frame && typeof frame.type === 'string') this.onFrame(frame);
    };
    ws.onclose = (ev) => {
      if (this.ws !== ws) return;
      this.ws = null;
      this.closes = (this.closes || 0) + 1;
      const why = ev.code === 1001 ? 'the daemon is stopping' : ev.code === 1006 ? 'connection lost'
        : ev.code === 1013 ? `too slow: ${ev.reason}` : `closed (${ev.code})`;
      this.retry(why);
    };
  }

  retry(why) {
    if (this.stopped) return;
    const wait = this.delay;
    this.delay = Math.min(this.delay * 2, 10000);
    this.onState('closed', `${why}; retrying in ${(wait / 1000).toFixed(1)} s`);
    this.timer = setTimeout(() => this.connect(), wait);
  }

  stop() {
    this.stopped = true;
    clearTimeout(this.timer);
    if (this.ws) {
      const ws = this.ws;
      this.ws = null;
      ws.onclose = null;
      ws.onmessage = null;
      ws.close();
    }
  }
}
