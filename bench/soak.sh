#!/usr/bin/env bash
# A soak: a real sanrld over loopback under steady mixed load for MINUTES, bounded in time, then
# checked (issue 17).
#   bash bench/soak.sh MINUTES [--db sqlite|postgres] [--build DIR] [--pg-uri-file FILE]
#                              [--rate N] [--clients N] [--rss-bound PCT] [--sanrld PATH] [--ws-load PATH]
# (--build DIR: build/release by default; --sanrld and --ws-load name the binaries instead.)
# The load, all of it on agent 1 and for the whole MINUTES:
#   - about --rate (1,000) requests/s from wrk (bench/soak.lua), paced by a clock: of each 10,
#     5 GET /v1/agents/1, 4 GET /v1/agents/1/policy and 1 PUT /v1/agents/1/priorities (each PUT
#     is a `priorities` frame to every stream client, a frame never dropped: at 100/s, 10,000
#     frames/s to the 100 clients, which a loaded 2-core machine still carries);
#   - --clients (100) stream clients (sanrl_ws_load, the default subscription);
#   - a max-pace train run of 20,000 episodes, started again whenever it ends;
#   - from the warm-up on, one client that completes the WebSocket handshake and never reads.
# sanrld's RSS is sampled every 10 s (and once a second for the floors below). The warm-up,
# where the RSS baseline starts, is minute 1 (60 s) when MINUTES is 2 or more, else 40 s:
# sanrld's heap still grows by a megabyte or two (5 to 10 % of its ~20 MiB) over the first
# minute of this load, as its caches fill, and levels off after. The checks, each named when it
# fails (exit 1):
#   errors        no request failed: every wrk response 2xx, no socket error or timeout, and
#                 every request of the soak's own (runs, /metrics) answered;
#   rss_growth    RSS at the end is under --rss-bound (5) % above the baseline, each the floor (the low decile)
#                 of the samples, one a second, of a window: the minute after the warm-up and the
#                 last minute when MINUTES is 3 or more (the suite's run is 3 minutes), else each
#                 half of what follows the warm-up. Under this load RSS is a sawtooth of 1 to
#                 1.5 MiB (5 to 7 %), so a single sample lands anywhere on it; a leak raises the
#                 floor (30 min: each minute's floor 19.9 to 21.0 MiB, no trend;
#                 rss_floor_by_minute_mib). SOAK_KEEP_FIG=FILE keeps the raw samples
#                 (rss_per_second) as JSON. The floor itself wanders without a leak: a minute's
#                 floor moved by -4.8 to +1.3 % against the minute before over a 6-minute soak,
#                 and +5.45 % once in CI (minute 2 to 3, anon RSS falling meanwhile), so the
#                 suite's 3-minute run passes --rss-bound 8 (a leak of 8 % in 2 minutes is 0.8 MiB
#                 a minute, 14 bytes a request), while the 10-minute soak by hand keeps 5;
#   stall_bound   sanrld closed the stalled client within the documented bound: 1.25 times
#                 --stream-timeout (10 s; README "Watching: the stream") after its socket stopped
#                 taking data (neither socket buffer changed for a second; `ss` on both ends),
#                 plus 1 s for the 0.25 s polling;
#   stall_rss     RSS while a client was stalled stayed under 5 % above RSS when it connected,
#                 in the median of the stalled clients after the first 20 s (each one's growth is
#                 the mean of its RSS samples, one a second while it is open: one sample of a
#                 ~20 MiB daemon under this load moves by a megabyte either way, 5 %, while a
#                 stalled client that cost memory would raise every one of them; the highest
#                 single sample is reported too);
#   health        /v1/health answers 200 at the end;
#   exit          SIGTERM: sanrld exits 0 (within 30 s);
#   episodes      the episodes stored (count(*)) equal those acknowledged (the sum of every
#                 run's `completed`, the last run cancelled and waited for first), none stored
#                 twice (count of distinct (agent_id, idx));
#   integrity     SQLite only: `PRAGMA integrity_check` answers ok.
# The req/s reached is reported, never checked: a loaded machine may not give 1,000. --rate 0:
# no REST load (bench/stalled_client.sh is the soak with --rate 0 --clients 1).
# The last line is every figure as one JSON object.
# SQLite: the database in $BENCH_TMP (default /dev/shm when it exists). PostgreSQL: a database
# created for the soak (and dropped after) on the server whose URI is in --pg-uri-file (the
# test suite's fixture), or on a throwaway server of tests/support/postgres.sh.
# Needs wrk, python3, ss (iproute2), and sqlite3 or psql (docker/install-deps.sh installs them). A watchdog ends everything at
# MINUTES + 3 min; every process the soak starts is killed on exit.
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
usage() { echo "usage: soak.sh MINUTES [--db sqlite|postgres] [--build DIR] [--pg-uri-file FILE] [--rate N] [--clients N] [--rss-bound PCT] [--sanrld PATH] [--ws-load PATH]" >&2; exit 2; }
[ $# -ge 1 ] || usage
minutes=$1; shift
[[ $minutes =~ ^[0-9]+([.][0-9]+)?$ ]] || usage
backend=sqlite build=$here/build/release pg_file='' rate=1000 clients=100 rss_bound=5 sanrld='' ws_load=''
while [ $# -gt 0 ]; do
  case $1 in
    --db) backend=${2:?}; shift 2 ;;
    --build) build=${2:?}; shift 2 ;;
    --pg-uri-file) pg_file=${2:?}; shift 2 ;;
    --rate) rate=${2:?}; shift 2 ;;
    --clients) clients=${2:?}; shift 2 ;;
    --rss-bound) rss_bound=${2:?}; shift 2 ;;
    --sanrld) sanrld=${2:?}; shift 2 ;;
    --ws-load) ws_load=${2:?}; shift 2 ;;
    *) usage ;;
  esac
done
[ "$backend" = sqlite ] || [ "$backend" = postgres ] || usage
[[ $rss_bound =~ ^[0-9]+([.][0-9]+)?$ ]] || { echo "soak.sh: --rss-bound: expected a percentage, not \"$rss_bound\"" >&2; exit 2; }
sanrld=${sanrld:-$build/server/sanrld} ws_load=${ws_load:-$build/bench/sanrl_ws_load}
[ -x "$sanrld" ] && [ -x "$ws_load" ] || { echo "soak.sh: build sanrld and sanrl_ws_load first ($sanrld, $ws_load)" >&2; exit 2; }
need=(wrk python3 ss)
if [ "$backend" = sqlite ]; then need+=(sqlite3); else need+=(psql); fi
for c in "${need[@]}"; do command -v "$c" >/dev/null || { echo "soak.sh: $c is not installed (docker/install-deps.sh)" >&2; exit 2; }; done

seconds=$(python3 -c "print(round($minutes * 60))")
warmup=$(python3 -c "print(60 if $minutes >= 2 else 40)")
stream_timeout=10
tmp=${BENCH_TMP:-$( [ -d /dev/shm ] && echo /dev/shm || echo /tmp )}
dir=$(mktemp -d -p "$tmp" soak.XXXXXX)
pid='' admin='' dbname=''
cleanup() {
  set +e
  [ -n "${wd:-}" ] && kill -TERM "$wd" 2>/dev/null
  [ -n "${mon:-}" ] && kill "$mon" 2>/dev/null
  [ -n "$pid" ] && kill -KILL "$pid" 2>/dev/null && wait "$pid" 2>/dev/null
  [ -n "$dbname" ] && psql -q "$admin" -c "DROP DATABASE IF EXISTS $dbname" >/dev/null 2>&1
  [ -f "$dir/pg" ] && bash "$here/tests/support/postgres.sh" stop "$dir/pg" >/dev/null 2>&1
  [ -n "${SOAK_KEEP_FIG:-}" ] && cp "$dir/fig.json" "$SOAK_KEEP_FIG"
  rm -rf "$dir"
}
trap cleanup EXIT
trap 'echo "soak.sh: interrupted" >&2; exit 130' INT TERM
# after SECONDS COMMAND...: in the background, unless killed first (with its sleep) by TERM.
after() {
  local s=$1; shift
  ( trap 'kill $! 2>/dev/null; exit 0' TERM; sleep "$s" & wait $!; "$@" ) &
}
after $((seconds + 180)) sh -c "echo 'soak.sh: time limit reached' >&2; kill -TERM $$"
wd=$!

if [ "$backend" = sqlite ]; then
  db=$dir/sanrl.db
else
  if [ -z "$pg_file" ]; then
    bash "$here/tests/support/postgres.sh" start "$dir/pg" >/dev/null
    pg_file=$dir/pg
  fi
  admin=$(cat "$pg_file")
  dbname=soak_$$_$RANDOM
  psql -q "$admin" -c "CREATE DATABASE $dbname" >/dev/null
  # The admin URI with the soak's database in its path (postgresql:///postgres?host=... too).
  db=$(python3 -c "import re, sys; print(re.sub(r'^(postgres(?:ql)?://[^/?]*)(/[^?]*)?', lambda m: m.group(1) + '/' + sys.argv[2], sys.argv[1], count=1))" "$admin" "$dbname")
fi

echo "== soak: $minutes min on $backend, $(nproc) cores, load $(cut -d' ' -f1-3 /proc/loadavg), $(date -u +%FT%TZ)"
"$sanrld" --listen 127.0.0.1:0 --db "$db" --threads 2 --stream-timeout "$stream_timeout" 2>"$dir/log" &
pid=$!
for _ in $(seq 200); do grep -q 'listening on' "$dir/log" 2>/dev/null && break; sleep 0.05; done
port=$(grep -o 'listening on 127.0.0.1:[0-9]*' "$dir/log" | cut -d: -f2 || true)
[ -n "$port" ] || { echo "soak.sh: sanrld did not start:" >&2; cat "$dir/log" >&2; exit 1; }

echo "sanrld $pid on 127.0.0.1:$port; ${seconds} s of load, warm-up ${warmup} s, stream timeout ${stream_timeout} s"
python3 "$here/bench/soak.py" "$port" "$pid" "$seconds" "$warmup" "$ws_load" "$here/bench/soak.lua" "$dir/fig.json" \
  --rate "$rate" --clients "$clients" --stream-timeout "$stream_timeout" &
mon=$!
wait "$mon" || { echo "soak.sh: the monitor failed" >&2; exit 1; }
mon=''

# SOAK_MALLOC=1 (needs gdb and ptrace): with the load over, what glibc's malloc holds (in use,
# and taken from the system) and RSS after malloc_trim(0): RSS that malloc_trim gives back was
# freed memory kept by the allocator, not memory still held.
if [ "${SOAK_MALLOC:-0}" = 1 ] && command -v gdb >/dev/null; then
  grep VmRSS "/proc/$pid/status"
  timeout 60 gdb -p "$pid" -batch -ex 'call (void)malloc_stats()' -ex 'call (int)malloc_trim(0)' >/dev/null 2>&1 || true
  sleep 0.5
  grep -A2 -E '^(Arena|Total)' "$dir/log" | grep -v '^--' | tr '\n' ' ' | sed 's/Arena/\nArena/g; s/Total/\nTotal/'; echo
  echo "after malloc_trim(0): $(grep VmRSS "/proc/$pid/status")"
fi

# SIGTERM, bounded: a daemon that does not exit within 30 s is killed (and the check fails).
kill -TERM "$pid"
after 30 kill -KILL "$pid"
killer=$!
code=0
wait "$pid" || code=$?
kill -TERM "$killer" 2>/dev/null || true
pid=''

count_sql='SELECT count(*), (SELECT count(*) FROM (SELECT DISTINCT agent_id, idx FROM episodes) AS d) FROM episodes'
if [ "$backend" = sqlite ]; then
  stored=$(sqlite3 "$db" "$count_sql" | tr '|' ' ')
  integrity=$(sqlite3 "$db" 'PRAGMA integrity_check' | tr '\n' ' ' | sed 's/ $//')
else
  stored=$(psql -Atq "$db" -c "$count_sql" | tr '|' ' ')
  integrity=''
fi
warnings=$(grep -v -E '^(Arena|Total|system bytes|in use bytes|max mmap)' "$dir/log" | grep -c -i 'error\|warn' || true)

python3 - "$dir/fig.json" "$backend" "$minutes" "$code" "$stored" "$integrity" "$stream_timeout" "$rate" "$warnings" "$rss_bound" <<'PY'
import json, sys
f = json.load(open(sys.argv[1]))
backend, minutes, code, stored, integrity, timeout, rate, warnings, rss_bound = sys.argv[2:]
code, timeout, rate, rss_bound = int(code), float(timeout), int(rate), float(rss_bound)
stored_count, stored_distinct = (int(x) for x in stored.split()) if len(stored.split()) == 2 else (None, None)
w = f.get("wrk", {})
ws = f.get("ws", {})
stalls = [x for x in f.get("stalls", []) if x.get("closed_at_s") is not None]
for x in stalls:
    x["after"] = x["closed_at_s"] - x["full_at_s"]
    mean = x["rss_sum_kib"] / x["rss_samples"] if x.get("rss_samples") else x["rss_max_kib"]
    x["growth"] = 100 * (mean - x["rss_at_open_kib"]) / x["rss_at_open_kib"]
    x["growth_max"] = 100 * (x["rss_max_kib"] - x["rss_at_open_kib"]) / x["rss_at_open_kib"]
# Judged: the stalled clients that connected after the first 20 s (the first ones meet the
# stream's queues and buffers still being made; 20 s, not the warm-up, so that the 60 s run
# judges two or three).
judged = [x for x in stalls if x["opened_at_s"] >= 20]
mib = lambda k: None if k is None else round(k / 1024, 1)
base, end = f.get("rss_baseline", [None, None, {}]), f.get("rss_end", [None, None, {}])
growth = None if not base[1] or not end[1] else 100 * (end[1] - base[1]) / base[1]
req_errors = sum(w.get(k, 0) for k in ("non2xx", "connect", "read", "write", "timeout")) if w else None
closed_after = max((x["after"] for x in stalls), default=None)
bound = 1.25 * timeout + 1.0
growths = sorted(x["growth"] for x in judged)
stall_growth = growths[len(growths) // 2] if growths else None  # the median (the upper one of an even count)
ack = f.get("episodes_acknowledged")
checks = {
    "errors": req_errors == 0 and not f["monitor_errors"],
    "rss_growth": growth is not None and growth < rss_bound,
    "stall_bound": closed_after is not None and closed_after <= bound,
    "stall_rss": stall_growth is not None and stall_growth < 5,
    "health": f.get("health") == 200,
    "exit": code == 0,
    "episodes": ack is not None and ack == stored_count == stored_distinct and ack > 0,
}
if backend == "sqlite":
    checks["integrity"] = integrity == "ok"
figures = {
    "backend": backend, "minutes": float(minutes),
    "requests": w.get("requests"), "req_per_s": round(w["requests"] / w["duration_s"], 1) if w else None,
    "req_per_s_target": rate, "request_errors": req_errors,
    "non2xx": w.get("non2xx"), "non2xx_by_status": w.get("non2xx_by_status"),
    "socket_errors": {k: w.get(k) for k in ("connect", "read", "write", "timeout")},
    "monitor_errors": f["monitor_errors"][:5],
    "latency_ms": {k: w.get("latency_" + k + "_ms") for k in ("p50", "p99", "max")},
    "stream_clients": ws.get("clients", None) or None, "stream_frames": ws.get("frames"),
    "stream_frames_per_s": ws.get("frames_per_s"), "stream_closed_by_server": ws.get("closed_count"),
    "stream_connect_failures": ws.get("connect_failures"),
    "rss_baseline_mib": mib(base[1]), "rss_baseline_at_s": base[0], "rss_end_mib": mib(end[1]),
    "rss_window_s": f.get("rss_window_s"),
    "rss_max_mib": mib(max((x[1] for x in f["rss_samples"] if x[1]), default=None)),
    "rss_anon_baseline_mib": mib(base[2].get("anon")), "rss_anon_end_mib": mib(end[2].get("anon")),
    "rss_file_baseline_mib": mib(base[2].get("file")), "rss_file_end_mib": mib(end[2].get("file")),
    "rss_growth_pct": None if growth is None else round(growth, 2), "rss_growth_bound_pct": rss_bound,
    "rss_floor_by_minute_mib": f.get("rss_floor_by_minute_mib"),
    "stalled_clients": len(f.get("stalls", [])), "stalled_closed": len(stalls),
    "stalled_closed_after_s": [round(x["after"], 2) for x in stalls],
    "stall_closed_after_max_s": None if closed_after is None else round(closed_after, 2), "stall_bound_s": bound,
    "stall_queued_max_bytes": max((x["queued_max_bytes"] for x in stalls), default=None),
    "stall_server_state_after": sorted({x["server_state_after"] for x in stalls}),
    "stall_rss_growth_pct": [round(x["growth"], 2) for x in judged],
    "stall_rss_growth_median_pct": None if stall_growth is None else round(stall_growth, 2),
    "stall_rss_growth_max_pct": max((round(x["growth_max"], 2) for x in judged), default=None),
    "stream_closed_by_reason": f.get("metrics_closed"),
    "runs_started": f["runs_started"], "run_statuses": f.get("run_statuses"),
    "episodes_acknowledged": ack, "episodes_stored": stored_count, "episodes_distinct": stored_distinct,
    "integrity": integrity or None, "health": f.get("health"), "exit_code": code,
    "log_warnings": int(warnings),
    "failed": [k for k, ok in checks.items() if not ok],
}
print(f"requests    {figures['requests']} in {w.get('duration_s')} s: {figures['req_per_s']}/s (target {rate}), "
      f"errors {req_errors} (non-2xx {w.get('non2xx')}, socket {figures['socket_errors']}), "
      f"latency p50 {w.get('latency_p50_ms')} ms p99 {w.get('latency_p99_ms')} ms max {w.get('latency_max_ms')} ms")
print(f"streams     {figures['stream_frames']} frames ({figures['stream_frames_per_s']}/s), closed by the server "
      f"{figures['stream_closed_by_server']}, connect failures {figures['stream_connect_failures']}")
print(f"RSS         {figures['rss_baseline_mib']} MiB at {base[0]} s, {figures['rss_end_mib']} MiB at the end "
      f"({figures['rss_growth_pct']:+} %), max {figures['rss_max_mib']} MiB; anon {figures['rss_anon_baseline_mib']} -> "
      f"{figures['rss_anon_end_mib']}, file {figures['rss_file_baseline_mib']} -> {figures['rss_file_end_mib']}" if growth is not None else "RSS         no samples")
print(f"            floor of each minute (MiB): {figures['rss_floor_by_minute_mib']}")
print(f"stalled     {len(f.get('stalls', []))} clients one after another, {len(stalls)} closed by sanrld, each "
      f"{figures['stalled_closed_after_s']} s after its socket stopped taking data (bound {bound} s; "
      f"at most {figures['stall_queued_max_bytes']} bytes in the socket buffers; closed by reason {f.get('metrics_closed')})")
print(f"            RSS growth while stalled (the {len(judged)} after the first 20 s): {figures['stall_rss_growth_pct']} %"
      + "".join(f"\n            #{x['n']}: at {x['opened_at_s']} s RSS {mib(x['rss_at_open_kib'])} MiB, max {mib(x['rss_max_kib'])} MiB"
                for x in stalls[:3]))
print(f"episodes    acknowledged {ack}, stored {stored_count}, distinct {stored_distinct} "
      f"({f['runs_started']} runs started: {f.get('run_statuses')})")
print(f"end         health {f.get('health')}, SIGTERM exit {code}" + (f", integrity_check {integrity}" if integrity else "")
      + f", {warnings} warning/error lines in the log")
for k, ok in checks.items():
    print(f"check {k:12s} {'ok' if ok else 'FAILED'}")
if f["monitor_errors"]:
    print("monitor errors:", *f["monitor_errors"][:5], sep="\n  ")
print(json.dumps(figures))
sys.exit(1 if figures["failed"] else 0)
PY
