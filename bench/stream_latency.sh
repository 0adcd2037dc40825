#!/usr/bin/env bash
# P6 alone: N default-subscription stream clients of a real-time run on a fresh sanrld over
# loopback, frame latency (wall_time to arrival) p50/p99/max and frames/s; the section "500
# default-subscription clients of a real-time run" of load.sh, in about 15 s.
#   bash bench/stream_latency.sh [build dir, default build/release] [clients, default 500] [seconds, default 10]
# Also the CPU the daemon and the load generator spent per frame, steadier than the latency
# on a shared machine. Latency is of the frames after the first WARMUP s (default 1: the
# clients connecting). STREAM_LATENCY_RUNS=3 repeats the measure on the same daemon.
# WS_THREADS (default 2), SANRLD and WS_LOAD (binaries to compare), PIN=1 change what is run.
# PERF=1 records the daemon and the load generator (perf record; PERF_CALLGRAPH, default -g;
# PERF_SECONDS, default 5) during the first measure, into $PERF_DIR (default /tmp/stream_latency_perf).
set -euo pipefail
build=${1:-build/release}
clients=${2:-500}
seconds=${3:-10}
runs=${STREAM_LATENCY_RUNS:-1}
tmp=${BENCH_TMP:-$( [ -d /dev/shm ] && echo /dev/shm || echo /tmp )}
dir=$(mktemp -d -p "$tmp")
trap 'kill $(cat "$dir/pid") 2>/dev/null || true; rm -rf "$dir"' EXIT
# PIN=1: the daemon on CPU 0, the load generator on CPU 1 (how much their sharing costs).
pin_daemon=() pin_load=()
[ "${PIN:-0}" = 1 ] && pin_daemon=(taskset -c 0) pin_load=(taskset -c 1)
timeout 120 "${pin_daemon[@]}" "${SANRLD:-$build/server/sanrld}" --listen 127.0.0.1:0 --db "$dir/sanrl.db" --threads 2 2>"$dir/log" &
echo $! >"$dir/pid"
for _ in $(seq 100); do grep -q 'listening on' "$dir/log" 2>/dev/null && break; sleep 0.05; done
port=$(grep -o 'listening on 127.0.0.1:[0-9]*' "$dir/log" | cut -d: -f2)
base="http://127.0.0.1:$port"
curl -sf -m 10 -XPOST "$base/v1/agents" -H 'Content-Type: application/json' \
  -d '{"network":"navigation","learner":"san-rl","world":{"kind":"sim","map":"paper"},"seed":1}' >/dev/null
curl -sf -m 10 -XPOST "$base/v1/agents/1/runs" -H 'Content-Type: application/json' \
  -d '{"mode":"test","episodes":100,"pace":"realtime"}' >/dev/null
echo "== $clients default-subscription clients of a real-time run (${seconds} s), load $(cut -d' ' -f1-3 /proc/loadavg)"
daemon=$(pgrep -P "$(cat "$dir/pid")")  # sanrld under timeout
cpu() { awk '{print $14 + $15}' "/proc/$1/stat"; }  # user + system, in clock ticks
hz=$(getconf CLK_TCK)
for i in $(seq "$runs"); do
  c0=$(cpu "$daemon")
  timeout $(( ${seconds%.*} + 30 )) "${pin_load[@]}" "${WS_LOAD:-$build/bench/sanrl_ws_load}" --port "$port" --clients "$clients" \
    --seconds "$seconds" --threads "${WS_THREADS:-2}" --warmup "${WARMUP:-1}" >"$dir/ws.json" &
  w=$!
  if [ "${PERF:-0}" = 1 ] && [ "$i" = 1 ]; then
    out=${PERF_DIR:-/tmp/stream_latency_perf}; mkdir -p "$out"; sleep 2
    # (the processes under timeout)
    perf record ${PERF_CALLGRAPH:--g} -o "$out/sanrld.data" -p "$daemon" -- sleep ${PERF_SECONDS:-5} >/dev/null 2>&1 &
    p1=$!
    perf record ${PERF_CALLGRAPH:--g} -o "$out/ws_load.data" -p "$(pgrep -P "$w")" -- sleep ${PERF_SECONDS:-5} >/dev/null 2>&1 &
    p2=$!
  fi
  wait $w
  if [ "${PERF:-0}" = 1 ] && [ "$i" = 1 ]; then wait $p1 $p2 || true; fi
  c1=$(cpu "$daemon")
  python3 -c "
import json,sys
d=json.load(open(sys.argv[1])); cpu=(int(sys.argv[3])-int(sys.argv[2]))/int(sys.argv[4])
print('frames/s', d['frames_per_s'], 'latency ms', d['latency_ms'], 'by type', d['by_type'], 'closed', d['closed_count'])
print(f'  sanrld CPU {cpu:.2f} s, {1e6*cpu/max(d[\"frames\"],1):.1f} us per frame sent' +
      (f'; load generator CPU {d[\"cpu_s\"]:.2f} s, {1e6*d[\"cpu_s\"]/max(d[\"frames\"],1):.1f} us per frame read' if 'cpu_s' in d else ''))
" "$dir/ws.json" "$c0" "$c1" "$hz"
done
pid=$(cat "$dir/pid")
kill -TERM "$pid"
code=0
wait "$pid" || code=$?
echo "SIGTERM: sanrld exited $code"
