#!/usr/bin/env bash
# Load on a real sanrld over loopback, bounded in time: GET and PUT-priorities throughput and
# p99 with wrk; then the stream: 500 clients of a max-pace training run (the run's episodes/s
# beside the same run with no watchers, in alternating phases), 500 clients of a real-time run
# (frame latency), and client churn with REST load and training (the daemon must keep
# answering and exit 0 on SIGTERM).
#   bash bench/load.sh [build dir, default build/release]
# (bench/stream_latency.sh runs the real-time section alone: the P6 figure, in about 15 s.)
# The database goes in $BENCH_TMP (default /dev/shm when it exists): on a disk, the run's own
# writes vary more than what the stream costs.
set -euo pipefail
build=${1:-build/release}
command -v wrk >/dev/null || { echo "load.sh: installing wrk"; apt-get install -y -q wrk >/dev/null; }
tmp=${BENCH_TMP:-$( [ -d /dev/shm ] && echo /dev/shm || echo /tmp )}
dir=$(mktemp -d -p "$tmp")
trap 'kill $(cat "$dir/pid") 2>/dev/null || true; rm -rf "$dir"' EXIT
"$build/server/sanrld" --listen 127.0.0.1:0 --db "$dir/sanrl.db" --threads 2 2>"$dir/log" &
echo $! >"$dir/pid"
for _ in $(seq 100); do grep -q 'listening on' "$dir/log" 2>/dev/null && break; sleep 0.05; done
port=$(grep -o 'listening on 127.0.0.1:[0-9]*' "$dir/log" | cut -d: -f2)
base="http://127.0.0.1:$port"
ws="$build/bench/sanrl_ws_load"
curl -sf -XPOST "$base/v1/agents" -H 'Content-Type: application/json' \
  -d '{"network":"navigation","learner":"san-rl","world":{"kind":"sim","map":"paper"},"seed":1}' >/dev/null
json() { python3 -c "import json,sys; d=json.load(sys.stdin); print($1)"; }
run=0
start_run() {  # MODE EPISODES PACE
  run=$((run + 1))
  curl -sf -XPOST "$base/v1/agents/1/runs" -H 'Content-Type: application/json' \
    -d "{\"mode\":\"$1\",\"episodes\":$2,\"pace\":\"$3\"}" >/dev/null
}
stop_run() { curl -sf -XDELETE "$base/v1/agents/1/runs/$run" >/dev/null; sleep 0.3; }
completed() { curl -sf "$base/v1/agents/1/runs/$run" | json 'd["completed"]'; }
closed() { curl -s "$base/metrics" | grep -E '^sanrl_stream_clients_closed_total' | awk '{s+=$2} END {print s+0}'; }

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

echo "== 500 default-subscription clients of a max-pace training run: 4 phases of 4 s each way"
none=() with=()
for _ in 1 2 3 4; do
  start_run train 100000 max; sleep 0.8
  a=$(completed); sleep 4; b=$(completed); none+=($(( (b - a) / 4 ))); stop_run
  start_run train 100000 max
  "$ws" --port "$port" --clients 500 --seconds 5.5 >"$dir/ws.json" &
  w=$!; sleep 1; a=$(completed); sleep 4; b=$(completed); with+=($(( (b - a) / 4 ))); wait $w; stop_run
done
python3 - "${none[*]}" "${with[*]}" "$dir/ws.json" <<'PY'
import json, statistics, sys
none = [int(x) for x in sys.argv[1].split()]; watched = [int(x) for x in sys.argv[2].split()]
w = json.load(open(sys.argv[3]))
print(f"episodes/s, no watchers: {none} (median {statistics.median(none):.0f}); 500 watchers: {watched} "
      f"(median {statistics.median(watched):.0f}); ratio {statistics.median(watched) / statistics.median(none):.3f}")
print(f"last phase: {w['frames_per_s']} frames/s to the clients, by type {w['by_type']}, closed {w['closed_count']}")
PY
echo "stream clients closed so far: $(closed)"

echo "== 500 default-subscription clients of a real-time run (10 s; latency after the first second)"
start_run test 100 realtime
"$ws" --port "$port" --clients 500 --seconds 10 --threads 2 --warmup 1 | tee "$dir/ws.json" | json '"frames/s", d["frames_per_s"], "latency ms", d["latency_ms"], "closed", d["closed_count"]'
stop_run

echo "== churn, 60 s: 100 clients dropping and reconnecting, REST load (wrk, 1,000/s), max-pace training"
start_run train 100000 max
"$ws" --port "$port" --clients 100 --seconds 60 --churn 1000 --reconnect >"$dir/churn.json" &
w=$!
printf 'function delay() return 8 end\n' >"$dir/paced.lua"  # 8 connections, one request each 8 ms: 1,000/s
wrk -t2 -c8 -d60s -s "$dir/paced.lua" "$base/v1/agents/1" >"$dir/wrk.txt"
wait $w
json '"connections", d["connections"], "connect failures", d["connect_failures"], "frames", d["frames"], "closed by the server", d["closed_count"]' <"$dir/churn.json"
grep -E 'Requests/sec|requests in|Non-2xx|Socket errors' "$dir/wrk.txt" || true
curl -sf "$base/v1/health" >/dev/null && echo "health: answers"
pid=$(cat "$dir/pid")
kill -TERM "$pid"
code=0
wait "$pid" || code=$?
echo "SIGTERM: sanrld exited $code"
