#!/usr/bin/env bash
# P4 and P5 on a real sanrld over loopback, each beside its peer in the same run, bounded in
# time:
# - P4: GET /v1/agents/1 and nginx serving the same JSON as a static file (one worker per
#   core, keep-alive), both with the same wrk (2 threads, 32 connections, $SECONDS_EACH s);
#   prints sanrl req/s ÷ nginx req/s.
# - P5: PUT /v1/agents/1/priorities paced at about 1,000/s (8 connections, one request each
#   8 ms), durable at the default synchronous=NORMAL, the p99 latency; and unpaced throughput.
#   bash bench/http_peer.sh [build dir, default build/release] [sanrld options...]
# The database goes in $BENCH_TMP, by default ${TMPDIR:-/tmp}: on a disk, as a user runs it
# (in /dev/shm a commit would be durable against nothing, and P5 would measure memory).
set -euo pipefail
build=${1:-build/release}
shift || true
secs=${SECONDS_EACH:-10}
command -v wrk >/dev/null || { echo "http_peer.sh: wrk is not installed"; exit 1; }
command -v nginx >/dev/null || { echo "http_peer.sh: nginx is not installed"; exit 1; }
tmp=${BENCH_TMP:-${TMPDIR:-/tmp}}
dir=$(mktemp -d -p "$tmp")
cleanup() {
  kill "$(cat "$dir/pid" 2>/dev/null)" 2>/dev/null || true
  [ -f "$dir/nginx.pid" ] && kill "$(cat "$dir/nginx.pid")" 2>/dev/null || true
  sleep 0.2
  rm -rf "$dir"
}
trap cleanup EXIT
"$build/server/sanrld" --listen 127.0.0.1:0 --db "$dir/sanrl.db" --threads 2 "$@" 2>"$dir/log" &
echo $! >"$dir/pid"
for _ in $(seq 200); do grep -q 'listening on' "$dir/log" 2>/dev/null && break; sleep 0.05; done
port=$(grep -o 'listening on 127.0.0.1:[0-9]*' "$dir/log" | cut -d: -f2)
base="http://127.0.0.1:$port"
curl -sf -XPOST "$base/v1/agents" -H 'Content-Type: application/json' \
  -d '{"network":"navigation","learner":"san-rl","world":{"kind":"sim","map":"paper"},"seed":1}' >/dev/null

# The peer: nginx with the agent's JSON as a file, on another loopback port.
mkdir -p "$dir/www/v1/agents" "$dir/nginx"
curl -sf "$base/v1/agents/1" >"$dir/www/v1/agents/1"
chmod -R a+rX "$dir"  # nginx's workers may run as another user
nport=$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])')
cat >"$dir/nginx.conf" <<CONF
daemon off;
worker_processes auto;
pid $dir/nginx.pid;
error_log $dir/nginx/error.log;
events { worker_connections 1024; }
http {
  access_log off;
  keepalive_requests 100000;
  default_type application/json;
  client_body_temp_path $dir/nginx;
  proxy_temp_path $dir/nginx;
  fastcgi_temp_path $dir/nginx;
  uwsgi_temp_path $dir/nginx;
  scgi_temp_path $dir/nginx;
  server {
    listen 127.0.0.1:$nport;
    root $dir/www;
  }
}
CONF
nginx -c "$dir/nginx.conf" -p "$dir/nginx" 2>"$dir/nginx/stderr" &
for _ in $(seq 100); do curl -sf "http://127.0.0.1:$nport/v1/agents/1" >/dev/null 2>&1 && break; sleep 0.05; done
cmp -s <(curl -sf "http://127.0.0.1:$nport/v1/agents/1") <(curl -sf "$base/v1/agents/1") ||
  { echo "nginx does not serve the same body"; exit 1; }

rps() { grep -E 'Requests/sec' | awk '{print $2}'; }
reqs() { grep -E 'requests in' | awk '{print $1}'; }
# CPU time (clock ticks) of processes: what a request costs the server, which the other
# processes on a shared machine change less than they change its throughput.
ticks() { for p in "$@"; do awk '{print $14 + $15}' "/proc/$p/stat"; done | awk '{s+=$1} END {print s}'; }
nginx_pids() { echo "$(cat "$dir/nginx.pid") $(pgrep -P "$(cat "$dir/nginx.pid")" | tr '\n' ' ')"; }
per_request() {  # TICKS_BEFORE TICKS_AFTER REQUESTS -> µs of CPU per request
  python3 -c "import os,sys; a,b,n=map(float,sys.argv[1:]); print(f'{(b-a)/os.sysconf(\"SC_CLK_TCK\")*1e6/n:.1f}')" "$@"
}
echo "== P4: GET /v1/agents/1 vs nginx, the same JSON ($(wc -c <"$dir/www/v1/agents/1") bytes), wrk -t2 -c32 -d${secs}s"
t0=$(ticks "$(cat "$dir/pid")")
wrk -t2 -c32 -d"${secs}s" --latency "$base/v1/agents/1" >"$dir/sanrl.txt"
t1=$(ticks "$(cat "$dir/pid")")
n0=$(ticks $(nginx_pids))
wrk -t2 -c32 -d"${secs}s" --latency "http://127.0.0.1:$nport/v1/agents/1" >"$dir/nginx.txt"
n1=$(ticks $(nginx_pids))
wrk -t2 -c32 -d"${secs}s" "$base/v1/health" >"$dir/health.txt"
s=$(rps <"$dir/sanrl.txt"); g=$(rps <"$dir/nginx.txt"); h=$(rps <"$dir/health.txt")
echo "sanrld GET agent: $s req/s (p99 $(awk '/ 99%/ {print $2}' "$dir/sanrl.txt"), $(per_request "$t0" "$t1" "$(reqs <"$dir/sanrl.txt")") µs CPU each); /v1/health: $h req/s"
echo "nginx  static:    $g req/s (p99 $(awk '/ 99%/ {print $2}' "$dir/nginx.txt"), $(per_request "$n0" "$n1" "$(reqs <"$dir/nginx.txt")") µs CPU each)"
python3 -c "import sys; print(f'P4 = {float(sys.argv[1]) / float(sys.argv[2]):.2f}')" "$s" "$g"
kill "$(cat "$dir/nginx.pid")"; rm -f "$dir/nginx.pid"

cat >"$dir/put.lua" <<'LUA'
wrk.method = "PUT"
wrk.headers["Content-Type"] = "application/json"
local i = 0
request = function()
  i = i + 1
  return wrk.format(nil, nil, nil, string.format('{"reach_target":%.2f}', 1 + (i % 10) / 10))
end
LUA
cp "$dir/put.lua" "$dir/paced.lua"
echo 'function delay() return 8 end' >>"$dir/paced.lua"  # 8 connections, one request each 8 ms
echo "== P5: PUT /v1/agents/1/priorities paced at ~1,000/s (wrk -t2 -c8, ${secs}s)"
wrk -t2 -c8 -d"${secs}s" --latency -s "$dir/paced.lua" "$base/v1/agents/1/priorities" |
  grep -E 'Requests/sec|Latency  | 50%| 99%|Non-2xx'
echo "== PUT unpaced (wrk -t2 -c32, ${secs}s)"
wrk -t2 -c32 -d"${secs}s" --latency -s "$dir/put.lua" "$base/v1/agents/1/priorities" |
  grep -E 'Requests/sec| 99%|Non-2xx'
curl -sf "$base/v1/agents/1/priorities"; echo
