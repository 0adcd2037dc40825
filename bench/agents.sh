#!/usr/bin/env bash
# P8: a real sanrld hosting many agents, all created through the API, over loopback, bounded
# in count and time: memory per agent at rest (RSS after ÷ agents), the p99 of a list page of
# 100 and of one agent's GET (wrk, one connection, random pages and agents), and the start-up
# time with them in the database.
#   bash bench/agents.sh [build dir, default build/release] [agents, default 10000]
# The database goes in $BENCH_TMP (default /dev/shm when it exists).
set -euo pipefail
build=${1:-build/release}
n=${2:-10000}
tmp=${BENCH_TMP:-$( [ -d /dev/shm ] && echo /dev/shm || echo /tmp )}
dir=$(mktemp -d -p "$tmp")
trap 'kill $(cat "$dir/pid") 2>/dev/null || true; rm -rf "$dir"' EXIT

start() {  # starts sanrld on the database (at most 60 s); sets port, base, and up: the seconds to its first answer
  : >"$dir/log"
  local t0; t0=$(date +%s.%N)
  "$build/server/sanrld" --listen 127.0.0.1:0 --db "$dir/sanrl.db" --threads 2 >/dev/null 2>"$dir/log" &
  echo $! >"$dir/pid"
  for _ in $(seq 6000); do grep -q 'listening on' "$dir/log" 2>/dev/null && break; sleep 0.01; done
  port=$(grep -o 'listening on 127.0.0.1:[0-9]*' "$dir/log" | cut -d: -f2)
  base="http://127.0.0.1:$port"
  curl -sf "$base/v1/health" >/dev/null
  up=$(python3 -c "import sys; print(f'{float(sys.argv[2]) - float(sys.argv[1]):.3f}')" "$t0" "$(date +%s.%N)")
}
stop() {
  local pid; pid=$(cat "$dir/pid")
  kill -TERM "$pid"; wait "$pid" || true
}
rss_kib() { awk '/^VmRSS/ {print $2}' "/proc/$(cat "$dir/pid")/status"; }

start
sleep 0.5
rss0=$(rss_kib)
echo "== creating $n agents through POST /v1/agents (at most 600 s)"
python3 - "$port" "$n" <<'PY'
import http.client, json, sys, time
port, n = int(sys.argv[1]), int(sys.argv[2])
c = http.client.HTTPConnection("127.0.0.1", port, timeout=10)
body = json.dumps({"network": "navigation", "learner": "san-rl", "world": {"kind": "sim", "map": "paper"}, "seed": 1})
t0 = time.monotonic()
for i in range(n):
    if time.monotonic() - t0 > 600: sys.exit(f"only {i} agents in 600 s")
    c.request("POST", "/v1/agents", body, {"Content-Type": "application/json"})
    r = c.getresponse(); r.read()
    if r.status != 201: sys.exit(f"POST answered {r.status}")
dt = time.monotonic() - t0
print(f"created {n} agents in {dt:.1f} s ({n / dt:.0f}/s)")
PY
sleep 1
rss1=$(rss_kib)
python3 -c "import sys; a,b,n=map(int,sys.argv[1:]); print(f'RSS at rest: {a} KiB before, {b} KiB with {n} agents: {(b-a)/n:.1f} KiB per agent')" "$rss0" "$rss1" "$n"

cat >"$dir/page.lua" <<LUA
math.randomseed(1)
request = function()
  return wrk.format("GET", "/v1/agents?offset=" .. math.random(0, $n - 100) .. "&limit=100")
end
LUA
cat >"$dir/one.lua" <<LUA
math.randomseed(2)
request = function() return wrk.format("GET", "/v1/agents/" .. math.random(1, $n)) end
LUA
t=$(curl -s -o /dev/null -w '%{time_total} %{size_download}' "$base/v1/agents")
echo "GET /v1/agents (its default answer): ${t% *} s, ${t#* } bytes"
# The first pass serialises every agent once (its cache); the figures are of the second.
wrk -t1 -c1 -d3s -s "$dir/page.lua" "$base" >/dev/null
echo "== a page of 100 at a random offset (1 connection, 5 s)"
wrk -t1 -c1 -d5s --latency -s "$dir/page.lua" "$base" | grep -E 'Requests/sec|Latency  |50%|99%'
echo "== one agent's GET, a random agent (1 connection, 5 s)"
wrk -t1 -c1 -d5s --latency -s "$dir/one.lua" "$base" | grep -E 'Requests/sec|Latency  |50%|99%'
rss2=$(rss_kib)
echo "RSS after the reads: $rss2 KiB ($(( (rss2 - rss0) / n )) KiB per agent with each serialised)"

stop
echo "== start-up with $n agents in the database"
for i in 1 2 3; do
  start
  echo "start $i: $up s to the first answer"
  [ "$i" = 1 ] && echo "  RSS at rest after the restart: $(( ($(rss_kib) - rss0) / n )) KiB per agent (above an empty daemon's $rss0 KiB)"
  stop
done
