#!/usr/bin/env bash
# One stream client that completes the WebSocket handshake and never reads again, beside a
# max-pace training run (restarted when it ends) and one client that reads: sanrld's RSS
# every 10 s, and when the stalled client was closed (it must be, within the stream timeout of
# its socket taking no more data), bounded in time.
#   bash bench/stalled_client.sh [MINUTES, default 10] [build dir, default build/release]
set -euo pipefail
minutes=${1:-10}
build=${2:-build/release}
tmp=${BENCH_TMP:-$( [ -d /dev/shm ] && echo /dev/shm || echo /tmp )}
dir=$(mktemp -d -p "$tmp")
trap 'kill $(cat "$dir/pid") 2>/dev/null || true; kill $(jobs -p) 2>/dev/null || true; rm -rf "$dir"' EXIT
"$build/server/sanrld" --listen 127.0.0.1:0 --db "$dir/sanrl.db" --threads 2 2>"$dir/log" &
echo $! >"$dir/pid"
for _ in $(seq 100); do grep -q 'listening on' "$dir/log" 2>/dev/null && break; sleep 0.05; done
port=$(grep -o 'listening on 127.0.0.1:[0-9]*' "$dir/log" | cut -d: -f2)
base="http://127.0.0.1:$port"
curl -sf -XPOST "$base/v1/agents" -H 'Content-Type: application/json' \
  -d '{"network":"navigation","learner":"san-rl","world":{"kind":"sim","map":"paper"},"seed":1}' >/dev/null
python3 - "$port" "$minutes" "$(cat "$dir/pid")" "$build/bench/sanrl_ws_load" <<'PY'
import json, socket, subprocess, sys, time, urllib.request
port, minutes, pid, ws_load = int(sys.argv[1]), float(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
base = f"http://127.0.0.1:{port}"
def rest(method, path, body=None):
    req = urllib.request.Request(base + path, method=method, data=None if body is None else json.dumps(body).encode(),
                                 headers={"Content-Type": "application/json"})
    with urllib.request.urlopen(req, timeout=10) as r:
        t = r.read()
        return json.loads(t) if t else None
def rss_kib():
    for line in open(f"/proc/{pid}/status"):
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
def metric(name):
    with urllib.request.urlopen(base + "/metrics", timeout=10) as r:
        for line in r.read().decode().splitlines():
            if line.startswith(name + " "):
                return float(line.split()[-1])
    return 0.0
stalled = socket.create_connection(("127.0.0.1", port))
stalled.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1024)
stalled.sendall(f"GET /v1/agents/1/stream?tick_hz=60&decision_hz=60 HTTP/1.1\r\nHost: 127.0.0.1\r\nUpgrade: websocket\r\n"
                "Connection: Upgrade\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\r\n".encode())
reader = subprocess.Popen([ws_load, "--port", str(port), "--clients", "1", "--seconds", str(minutes * 60 + 5)],
                          stdout=subprocess.PIPE, text=True)
start = time.time()
closed_at = None
samples = []
while time.time() - start < minutes * 60:
    run = rest("GET", "/v1/agents/1")["run"]
    if run is None:
        rest("POST", "/v1/agents/1/runs", {"mode": "train", "episodes": 100000})
    stalled_closed = metric('sanrl_stream_clients_closed_total{reason="stalled"}') + metric('sanrl_stream_clients_closed_total{reason="slow"}')
    if stalled_closed and closed_at is None:
        closed_at = time.time() - start
    samples.append((round(time.time() - start), rss_kib()))
    print(f"{samples[-1][0]:5d} s  RSS {samples[-1][1] / 1024:7.1f} MiB  stalled client {'closed' if closed_at is not None else 'open'}", flush=True)
    time.sleep(10)
reader.wait()
out = json.loads(reader.stdout.read())
after_1min = [r for t, r in samples if t >= 60] or [samples[-1][1]]
print(f"the stalled client was closed after {closed_at} s" if closed_at is not None else "the stalled client was NEVER closed")
print(f"RSS from minute 1: min {min(after_1min) / 1024:.1f} MiB, max {max(after_1min) / 1024:.1f} MiB, "
      f"growth {100 * (after_1min[-1] - after_1min[0]) / after_1min[0]:+.1f} %")
print(f"the reading client: {out['frames']} frames, closed {out['closed_count']}")
PY
