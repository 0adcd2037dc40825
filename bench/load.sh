#!/usr/bin/env bash
# Load on a real sanrld over loopback, bounded in time: GET and PUT-priorities throughput
# and p99 latency with wrk, then frame latency with 100 stream clients during a run.
#   bash bench/load.sh [build dir, default build/release]
set -euo pipefail
build=${1:-build/release}
command -v wrk >/dev/null || { echo "load.sh: installing wrk"; apt-get install -y -q wrk >/dev/null; }
dir=$(mktemp -d)
trap 'kill $(cat "$dir/pid") 2>/dev/null || true; rm -rf "$dir"' EXIT
"$build/server/sanrld" --listen 127.0.0.1:0 --db "$dir/sanrl.db" --threads 2 2>"$dir/log" &
echo $! >"$dir/pid"
for _ in $(seq 100); do grep -q 'listening on' "$dir/log" 2>/dev/null && break; sleep 0.05; done
port=$(grep -o 'listening on 127.0.0.1:[0-9]*' "$dir/log" | cut -d: -f2)
base="http://127.0.0.1:$port"
curl -sf -XPOST "$base/v1/agents" -H 'Content-Type: application/json' \
  -d '{"network":"navigation","learner":"san-rl","world":{"kind":"sim","map":"paper"},"seed":1}' >/dev/null
cat >"$dir/put.lua" <<'LUA'
wrk.method = "PUT"
wrk.headers["Content-Type"] = "application/json"
local i = 0
request = function()
  i = i + 1
  return wrk.format(nil, nil, nil, string.format('{"reach_target":%.2f}', 1 + (i % 10) / 10))
end
LUA
echo "== GET /v1/agents/1 (2 threads, 32 connections, 10 s)"
wrk -t2 -c32 -d10s --latency "$base/v1/agents/1" | grep -E 'Requests/sec|Latency|99%'
echo "== PUT /v1/agents/1/priorities (2 threads, 32 connections, 10 s)"
wrk -t2 -c32 -d10s --latency -s "$dir/put.lua" "$base/v1/agents/1/priorities" | grep -E 'Requests/sec|Latency|99%|Non-2xx'
echo "== 100 stream clients watching a real-time run (10 s)"
curl -sf -XPOST "$base/v1/agents/1/runs" -H 'Content-Type: application/json' \
  -d '{"mode":"test","episodes":100,"pace":"realtime"}' >/dev/null
"$build/bench/sanrl_ws_load" "$port" 1 100 10
curl -s "$base/metrics" | grep -E '^sanrl_(frames_dropped_total|websocket_clients)'
curl -sf -XDELETE "$base/v1/agents/1/runs/1" >/dev/null
sleep 0.5
echo "== 100 stream clients of a max-pace training run (10 s): slow clients are dropped, the run is not slowed"
curl -sf -XPOST "$base/v1/agents/1/runs" -H 'Content-Type: application/json' \
  -d '{"mode":"train","episodes":100000}' >/dev/null
start=$(date +%s.%N)
"$build/bench/sanrl_ws_load" "$port" 1 100 10
curl -s "$base/metrics" | grep -E '^sanrl_(frames_dropped_total|websocket_clients)'
done=$(curl -s "$base/v1/agents/1/runs/2" | python3 -c 'import json,sys; print(json.load(sys.stdin)["completed"])')
echo "episodes stored in $(python3 -c "print(round($(date +%s.%N) - $start, 1))") s with 100 clients attached: $done"
