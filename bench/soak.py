#!/usr/bin/env python3
"""bench/soak.sh's load and monitor (stdlib only), against a sanrld already started on loopback.

  soak.py PORT PID SECONDS WARMUP WS_LOAD WRK_LUA OUT.json [--rate N] [--clients N]
          [--stream-timeout S] [--episodes N]

For SECONDS: wrk at about --rate requests/s (a third each GET /v1/agents/1, GET .../policy,
PUT .../priorities: WRK_LUA), --clients stream clients of agent 1 (sanrl_ws_load, default
subscription), a max-pace train run of agent 1 (created first) restarted when it ends, and sanrld's RSS every
10 s. At WARMUP s (the RSS baseline), one client completes the WebSocket handshake and never
reads: its connection is watched with `ss` (when its socket stopped taking data, when sanrld
closed it) and sanrld's RSS every second while it is open. At the end: the train run is
cancelled and waited for, the acknowledged episodes summed (each run's `completed`), and
/v1/health asked. Writes every figure to OUT.json; judging them is soak.sh's.
"""
import argparse
import json
import signal
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request

RSS_EVERY = 10.0


def main():
    ap = argparse.ArgumentParser()
    for name in ("port", "pid"):
        ap.add_argument(name, type=int)
    ap.add_argument("seconds", type=float)
    ap.add_argument("warmup", type=float)
    ap.add_argument("ws_load")
    ap.add_argument("wrk_lua")
    ap.add_argument("out")
    ap.add_argument("--rate", type=int, default=1000)
    ap.add_argument("--clients", type=int, default=100)
    ap.add_argument("--stream-timeout", type=float, default=10.0)
    ap.add_argument("--episodes", type=int, default=20000)
    a = ap.parse_args()
    # soak.sh interrupted: end wrk and the stream clients too (the finally below).
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(1))
    m = Monitor(a)
    try:
        m.run()
    finally:
        m.stop_children()
        json.dump(m.fig, open(a.out, "w"), indent=1)


class Monitor:
    def __init__(self, a):
        self.a = a
        self.base = f"http://127.0.0.1:{a.port}"
        self.fig = {"monitor_errors": [], "runs_started": 0, "rss_samples": []}
        self.children = []

    # --- HTTP and /proc -------------------------------------------------------------------
    def rest(self, method, path, body=None, timeout=10):
        req = urllib.request.Request(self.base + path, method=method,
                                     data=None if body is None else json.dumps(body).encode(),
                                     headers={"Content-Type": "application/json"})
        try:
            with urllib.request.urlopen(req, timeout=timeout) as r:
                t = r.read()
                return json.loads(t) if t else None
        except (urllib.error.URLError, OSError, ValueError) as e:  # an HTTPError is a URLError
            self.fig["monitor_errors"].append(f"{round(self.t(), 1)} s {method} {path}: {e}")
            return None

    def rss_kib(self):
        try:
            for line in open(f"/proc/{self.a.pid}/status"):
                if line.startswith("VmRSS:"):
                    return int(line.split()[1])
        except OSError:
            return None

    def t(self):
        return time.monotonic() - self.start

    def rss_parts(self):
        """RssAnon, RssFile, RssShmem (KiB): what a step in RSS is made of."""
        parts = {}
        try:
            for line in open(f"/proc/{self.a.pid}/status"):
                if line.startswith(("RssAnon:", "RssFile:", "RssShmem:")):
                    parts[line.split(":")[0][3:].lower()] = int(line.split()[1])
        except OSError:
            pass
        return parts

    def sample(self):
        r = self.rss_kib()
        self.fig["rss_samples"].append([round(self.t(), 1), r, self.rss_parts()])
        return r

    # --- the train run, restarted when it ends ---------------------------------------------
    def keep_training(self):
        agent = self.rest("GET", "/v1/agents/1")
        if agent is not None and agent.get("run") is None:
            if self.rest("POST", "/v1/agents/1/runs",
                         {"mode": "train", "episodes": self.a.episodes, "pace": "max"}) is not None:
                self.fig["runs_started"] += 1

    # --- the client that never reads --------------------------------------------------------
    def open_stalled(self):
        s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1024)  # before connect: a small window
        s.connect(("127.0.0.1", self.a.port))
        s.sendall(b"GET /v1/agents/1/stream?tick_hz=60&decision_hz=60 HTTP/1.1\r\nHost: 127.0.0.1\r\n"
                  b"Upgrade: websocket\r\nConnection: Upgrade\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n"
                  b"Sec-WebSocket-Version: 13\r\n\r\n")
        self.stalled = s
        self.stalled_port = s.getsockname()[1]
        self.stall = {"n": len(self.stalls) + 1, "opened_at_s": round(self.t(), 2), "rss_at_open_kib": self.rss_kib(),
                      "rss_max_kib": 0, "rss_sum_kib": 0, "rss_samples": 0, "full_at_s": None, "closed_at_s": None, "queued_max_bytes": 0}
        self.stalls.append(self.stall)
        self.last_queued = -1
        self.last_rss_at = -1.0

    def server_side(self):
        """(state, Send-Q) of sanrld's end of the stalled connection, None when it is gone."""
        out = subprocess.run(["ss", "-tnH", "state", "all",
                              f"( sport = :{self.a.port} and dport = :{self.stalled_port} )"],
                             capture_output=True, text=True, timeout=10).stdout.split()
        if len(out) < 3:
            return None
        return out[0], int(out[2])

    def client_queued(self):
        out = subprocess.run(["ss", "-tnH", "state", "all",
                              f"( sport = :{self.stalled_port} and dport = :{self.a.port} )"],
                             capture_output=True, text=True, timeout=10).stdout.split()
        return int(out[1]) if len(out) >= 3 else 0

    def watch_stalled(self):
        st = self.stall
        if st["closed_at_s"] is not None:
            return
        now = self.t()
        if now - self.last_rss_at >= 1.0:
            self.last_rss_at = now
            rss = self.rss_kib() or 0
            st["rss_max_kib"] = max(st["rss_max_kib"], rss)
            st["rss_sum_kib"] += rss
            st["rss_samples"] += 1
        server = self.server_side()
        if server is None or server[0] != "ESTAB":
            st["closed_at_s"] = round(now, 2)
            st["server_state_after"] = server[0] if server else "gone"
            if st["full_at_s"] is None:
                st["full_at_s"] = st["last_change_s"]
            self.stalled.close()
            return
        queued = server[1] + self.client_queued()  # what the two socket buffers hold
        st["queued_max_bytes"] = max(st["queued_max_bytes"], queued)
        if queued != self.last_queued:
            self.last_queued = queued
            st["last_change_s"] = round(now, 2)  # the socket still took data
        elif now - st["last_change_s"] >= 1.0 and st["full_at_s"] is None:
            st["full_at_s"] = st["last_change_s"]  # nothing taken for a second: it is full

    # --- the whole soak ---------------------------------------------------------------------
    def run(self):
        a = self.a
        self.start = time.monotonic()
        if self.rest("POST", "/v1/agents", {"network": "navigation", "learner": "san-rl",
                                            "world": {"kind": "sim", "map": "paper"}, "seed": 1}) is None:
            raise SystemExit("soak.py: could not create the agent")
        self.keep_training()
        self.children.append(subprocess.Popen(
            [a.ws_load, "--port", str(a.port), "--clients", str(a.clients), "--seconds", str(a.seconds), "--threads", "2"],
            stdout=subprocess.PIPE, text=True))
        threads = 2
        if a.rate > 0:  # --rate 0: no REST load (bench/stalled_client.sh)
            self.children.append(subprocess.Popen(
                ["wrk", f"-t{threads}", "-c32", f"-d{int(a.seconds)}s", "--timeout", "10s", "-s", a.wrk_lua,
                 f"http://127.0.0.1:{a.port}", "--", str(a.rate / threads), "1"],
                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True))
        self.stall = None
        self.stalls = []
        next_rss = 0.0
        next_run = 0.0
        next_second = 0.0
        second_samples = []  # (t, RSS kiB) once a second: the baseline and the end are floors of a window
        # The window: a minute when the soak is 3 minutes or longer (the suite's run is 3 minutes),
        # else half of what follows the warm-up. Under this load RSS is a sawtooth: it climbs by 1
        # to 1.5 MiB over 10 to 20 s and drops back, at moments that match neither the stalled
        # clients' closes nor the runs' ends, and trimming every second instead of every 10 s left
        # it as it was (so it is not memory glibc keeps). A leak raises every sample; the floor of a
        # minute does not move with the sawtooth (30 minutes: each minute's floor 19.9 to 21.0 MiB,
        # no trend), while the 25 s windows of the 90 s soak the suite ran before met the heap
        # still filling after a 40 s warm-up and failed at +5 to +6 % (2 runs in 5).
        window_s = 60.0 if a.seconds >= a.warmup + 120 else max(10.0, (a.seconds - a.warmup) / 2)
        # A window's floor is its low decile, not its minimum: a single low sample would set a
        # minimum alone.
        low = lambda samples: sorted(samples)[len(samples) // 10]
        self.fig["rss_window_s"] = window_s
        while self.t() < a.seconds:
            now = self.t()
            if now >= next_second:
                next_second = now + 1.0
                second_samples.append((now, self.rss_kib() or 0))
            if now >= next_rss:
                r = self.sample()
                next_rss += RSS_EVERY
                parts = self.fig["rss_samples"][-1][2]
                print(f"{now:6.0f} s  RSS {(r or 0) / 1024:7.1f} MiB (anon {parts.get('anon', 0) / 1024:.1f}, "
                      f"file {parts.get('file', 0) / 1024:.1f})  runs started {self.fig['runs_started']}"
                      + (f"  stalled clients {len(self.stalls)}" if self.stalls else ""), flush=True)
            if now >= next_run:
                self.keep_training()
                next_run = now + 1.0
            # The baseline: the lowest RSS of the window after the warm-up, one sample a second.
            # sanrld gives freed memory back every 10 s, so a single sample lands anywhere on that
            # sawtooth (a megabyte, 5 %, under this load); its floor is what sanrld keeps.
            if "rss_baseline" not in self.fig and now >= a.warmup + window_s:
                window = [r for t, r in second_samples if a.warmup <= t < a.warmup + window_s]
                self.fig["rss_baseline"] = [round(a.warmup, 1), low(window), self.rss_parts()]
            # One stalled client at a time, for the whole soak: when sanrld closes one, the
            # next connects (a leak per stalled client would show as RSS growing stall by stall).
            if self.stall is None or self.stall["closed_at_s"] is not None:
                self.open_stalled()
            self.watch_stalled()
            time.sleep(0.25)
        end_window = [r for t, r in second_samples if t >= self.t() - window_s]
        # Reported, not checked: the floor of each minute's samples, to tell a trend from the noise.
        floors = {}
        for t, r in second_samples:
            floors[int(t // 60)] = min(r, floors.get(int(t // 60), r))
        self.fig["rss_floor_by_minute_mib"] = [round(floors[m] / 1024, 2) for m in sorted(floors)]
        self.fig["rss_per_second"] = [[round(t, 1), r] for t, r in second_samples]
        self.fig["rss_end"] = [round(self.t(), 1), low(end_window), self.rss_parts()]
        self.fig["rss_samples"].append([round(self.t(), 1), self.rss_kib(), self.rss_parts()])
        if self.stall["closed_at_s"] is None:  # still open at the end: not judged
            self.stall["open_at_end"] = True
            self.stalled.close()
        self.fig["stalls"] = self.stalls
        self.fig["metrics_closed"] = self.metrics_closed()

        # The clients end by themselves at SECONDS.
        ws, wrk = (self.children + [None])[:2]
        try:
            if wrk is not None:
                self.fig["wrk_output"] = wrk.communicate(timeout=60)[0]
                self.fig["wrk_exit"] = wrk.returncode
            else:
                self.fig["wrk"] = {"requests": 0, "duration_s": a.seconds, "non2xx": 0}
            self.fig["ws"] = json.loads(ws.communicate(timeout=60)[0])
        except (subprocess.TimeoutExpired, ValueError) as e:
            self.fig["monitor_errors"].append(f"the load clients did not end: {e}")
        for line in self.fig.get("wrk_output", "").splitlines():
            if line.startswith("SOAK "):
                self.fig["wrk"] = json.loads(line[5:])

        # The end: no run in flight, the acknowledged episodes, health.
        run = (self.rest("GET", "/v1/agents/1") or {}).get("run")
        if run is not None:
            self.rest("DELETE", f"/v1/agents/1/runs/{run['id']}")
            for _ in range(120):
                if (self.rest("GET", f"/v1/agents/1/runs/{run['id']}") or {}).get("status") not in ("running", "queued"):
                    break
                time.sleep(0.25)
        acknowledged, offset = 0, 0
        statuses = {}
        while True:
            page = self.rest("GET", f"/v1/agents/1/runs?offset={offset}&limit=1000")
            if not page:
                acknowledged = None
                break
            for r in page["items"]:
                acknowledged += r["completed"]
                statuses[r["status"]] = statuses.get(r["status"], 0) + 1
            offset += len(page["items"])
            if not page["items"] or offset >= page["total"]:
                break
        self.fig["episodes_acknowledged"] = acknowledged
        self.fig["run_statuses"] = statuses
        try:
            with urllib.request.urlopen(self.base + "/v1/health", timeout=10) as r:
                self.fig["health"] = r.status
        except (urllib.error.URLError, OSError) as e:
            self.fig["health"] = str(e)

    def metrics_closed(self):
        """sanrl_stream_clients_closed_total by reason."""
        out = {}
        try:
            with urllib.request.urlopen(self.base + "/metrics", timeout=10) as r:
                for line in r.read().decode().splitlines():
                    if line.startswith("sanrl_stream_clients_closed_total{"):
                        out[line.split('"')[1]] = float(line.split()[-1])
        except (urllib.error.URLError, OSError) as e:
            self.fig["monitor_errors"].append(f"/metrics: {e}")
        return out

    def stop_children(self):
        for c in self.children:
            if c.poll() is None:
                c.kill()
                c.wait()


if __name__ == "__main__":
    sys.exit(main())
