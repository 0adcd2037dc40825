#!/usr/bin/env bash
# The cluster (docs/cluster.md) measured on one machine, each figure beside its peer in the
# same run, bounded in time (about 3 min; a watchdog ends it at $CLUSTER_LIMIT s, default 540):
#   bash bench/cluster.sh [build dir, default build/release]
# 1. Episodes stored per second by train runs of $EPISODES episodes (2 agents per replica,
#    each created and started through its replica, which runs them) with 1, 2 and 3 replicas
#    on one PostgreSQL 15 (tests/support/postgres.sh: Unix socket, fsync=off), beside one
#    SQLite daemon with 2 agents and one with 6 (the 3 replicas' total), over a
#    $WINDOW s window: per-replica episodes/s and CPU (utime+stime, % of one core), the
#    PostgreSQL server's CPU (all its processes), the machine's idle %.
# 2. One episode transaction: the mean of sanrl_db_write_duration_seconds (sum/count over
#    the window) on PostgreSQL vs SQLite, and the ratio.
# 3. GET /v1/agents/1 through nginx over 3 replicas vs one replica directly (wrk -t2 -c32).
# 4. A stream's latency (receive - wall_time) for a client of the replica running a
#    real-time run vs a client of another replica, which relays it.
# 5. A SIGKILLed replica's train run: the time until another replica stores an episode of it,
#    with --lease 2 and the default 10.
# Everything listens on 127.0.0.1 only; every process started is killed on exit. SQLite is
# in $BENCH_TMP (default ${TMPDIR:-/tmp}), on a disk, at its default synchronous=NORMAL: like
# PostgreSQL with fsync=off, no commit waits for the disk.
set -euo pipefail
build=${1:-build/release}
here=$(cd "$(dirname "$0")/.." && pwd)
sanrld=$build/server/sanrld
ws_load=$build/bench/sanrl_ws_load
episodes=${EPISODES:-100000}
win=${WINDOW:-8}
secs=${SECONDS_EACH:-5}
for c in wrk nginx python3 psql curl; do
  command -v "$c" >/dev/null || { echo "cluster.sh: $c is not installed"; exit 1; }
done
[ -x "$sanrld" ] && [ -x "$ws_load" ] || { echo "cluster.sh: build sanrld and sanrl_ws_load in $build first"; exit 1; }
tmp=${BENCH_TMP:-${TMPDIR:-/tmp}}
dir=$(mktemp -d -p "$tmp" cluster.XXXXXX)
: >"$dir/pids"

cleanup() {
  set +e
  [ -n "${wd:-}" ] && { pkill -KILL -P "$wd" 2>/dev/null; kill -KILL "$wd" 2>/dev/null; }
  [ -f "$dir/nginx.pid" ] && kill "$(cat "$dir/nginx.pid")" 2>/dev/null
  local p
  for p in $(cat "$dir/pids" 2>/dev/null); do kill -KILL "$p" 2>/dev/null; done
  for p in $(cat "$dir/pids" 2>/dev/null); do wait "$p" 2>/dev/null; done
  [ -f "$dir/pg" ] || [ -f "$dir/pg.dir" ] && bash "$here/tests/support/postgres.sh" stop "$dir/pg" >/dev/null 2>&1
  sleep 0.2
  rm -rf "$dir"
}
trap cleanup EXIT
trap 'echo "cluster.sh: interrupted"; exit 130' INT TERM
# The bound in time: whatever hangs, the script ends (and cleans up) at the limit.
( sleep "${CLUSTER_LIMIT:-540}"; echo "cluster.sh: time limit reached" >&2; kill -TERM $$ ) &
wd=$!
disown "$wd"

# The measures in Python (stdlib): HTTP on loopback, CPU from /proc.
py() { timeout 120 python3 "$dir/m.py" "$@"; }
cat >"$dir/m.py" <<'PY'
#!/usr/bin/env python3
# bench/cluster.sh's measures (stdlib only): HTTP to the replicas on loopback, CPU from /proc.
#   cluster.py create PORT SEED                 -> the new agent's id
#   cluster.py run PORT AGENT JSON              -> the new run's id
#   cluster.py runs PORT AGENT...               -> each agent's run status, one line
#   cluster.py total PORT AGENT...              -> episodes stored of these agents
#   cluster.py requests PORT...                 -> each replica's HTTP requests so far
#   cluster.py window SECONDS SPEC.json OUT.json   episodes stored per second over a window
#   cluster.py streams A.json B.json            -> p50/p99 of both stream clients, the added latency
#   cluster.py failover PID PORT_B AGENT LEASE  -> SIGKILL PID, time until PORT_B stores an episode
import json
import os
import signal
import sys
import time
import http.client

HZ = os.sysconf("SC_CLK_TCK")


def request(port, method, path, body=None, timeout=10):
    c = http.client.HTTPConnection("127.0.0.1", port, timeout=timeout)
    headers = {"Content-Type": "application/json"} if body is not None else {}
    c.request(method, path, body=None if body is None else json.dumps(body), headers=headers)
    r = c.getresponse()
    data = r.read()
    c.close()
    if r.status >= 300:
        raise SystemExit(f"cluster.py: {method} {path} on :{port}: {r.status} {data[:200]!r}")
    return data


def get_json(port, path):
    return json.loads(request(port, "GET", path))


def total(port, agent, conn=None):
    path = f"/v1/agents/{agent}/episodes?limit=1"
    if conn is None:
        return get_json(port, path)["total"]
    conn.request("GET", path)
    r = conn.getresponse()
    return json.loads(r.read())["total"]


def ticks(pid):  # utime + stime of one process, 0 once it is gone
    try:
        with open(f"/proc/{pid}/stat") as f:
            fields = f.read().rsplit(")", 1)[1].split()
        return int(fields[11]) + int(fields[12])
    except OSError:
        return 0


def children(ppid):
    out = []
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                with open(f"/proc/{d}/stat") as f:
                    if int(f.read().rsplit(")", 1)[1].split()[1]) == ppid:
                        out.append(int(d))
            except OSError:
                pass
    return out


def machine():  # (idle + iowait, all) jiffies of the whole machine
    with open("/proc/stat") as f:
        v = [int(x) for x in f.readline().split()[1:]]
    return v[3] + v[4], sum(v[:8])


def db_write(port):  # (sum, count) of sanrl_db_write_duration_seconds
    s = c = 0.0
    for line in request(port, "GET", "/metrics").decode().splitlines():
        if line.startswith("sanrl_db_write_duration_seconds_sum"):
            s = float(line.split()[-1])
        elif line.startswith("sanrl_db_write_duration_seconds_count"):
            c = float(line.split()[-1])
    return s, c


def episodes_metric(port):  # this replica's own episodes (sanrl_episodes_total)
    n = 0.0
    for line in request(port, "GET", "/metrics").decode().splitlines():
        if line.startswith("sanrl_episodes_total{"):
            n += float(line.split()[-1])
    return n


def window(seconds, spec_path, out_path):
    spec = json.load(open(spec_path))
    reps = spec["replicas"]
    pg = [spec["postmaster"]] + children(spec["postmaster"]) if spec.get("postmaster") else []

    def snap():
        return {
            "t": time.monotonic(),
            "total": sum(total(r["port"], a) for r in reps for a in r["agents"]),
            "own": [episodes_metric(r["port"]) for r in reps],
            "cpu": [ticks(r["pid"]) for r in reps],
            "pg": sum(ticks(p) for p in pg),
            "machine": machine(),
            "write": [db_write(r["port"]) for r in reps],
        }

    a = snap()
    time.sleep(seconds)
    b = snap()
    dt = b["t"] - a["t"]
    status = [get_json(r["port"], f"/v1/agents/{x}")["run"]["status"] for r in reps for x in r["agents"]]
    ws = sum(w[0] for w in b["write"]) - sum(w[0] for w in a["write"])
    wc = sum(w[1] for w in b["write"]) - sum(w[1] for w in a["write"])
    idle = (b["machine"][0] - a["machine"][0]) / max(1, b["machine"][1] - a["machine"][1])
    res = {
        "label": spec["label"],
        "eps": (b["total"] - a["total"]) / dt,
        "own": [(y - x) / dt for x, y in zip(a["own"], b["own"])],
        "cpu": [100 * (y - x) / HZ / dt for x, y in zip(a["cpu"], b["cpu"])],
        "pg": 100 * (b["pg"] - a["pg"]) / HZ / dt if pg else None,
        "idle": 100 * idle,
        "write_ms": 1000 * ws / wc if wc else float("nan"),
        "all_running": all(s == "running" for s in status),
    }
    json.dump(res, open(out_path, "w"))
    own = "/".join(f"{x:.0f}" for x in res["own"])
    cpu = "/".join(f"{x:.0f}" for x in res["cpu"])
    pgs = f"{res['pg']:5.0f}" if pg else "    -"
    note = "" if res["all_running"] else "  (a run ended or was not running during the window: " + ",".join(status) + ")"
    per = 1e6 * (sum(res["cpu"]) + (res["pg"] or 0)) / 100 / max(res["eps"], 1e-9)
    print(f"{res['label']:<34} {res['eps']:8.0f}  {own:>17}  {cpu:>12}  {pgs}  {res['idle']:5.0f}  {res['write_ms']:8.3f}  {per:7.0f}{note}")


def streams(a_path, b_path):
    out = {}
    for name, p in (("own", a_path), ("relayed", b_path)):
        try:
            out[name] = json.load(open(p))
        except (OSError, ValueError):
            out[name] = None
    a, b = out["own"], out["relayed"]
    if not a or not a.get("frames"):
        print("client of the replica running the run: no frames", a and {k: a.get(k) for k in ("connections", "connect_failures", "closed")})
        return
    print(f"client of the replica running the run:  {a['frames']:6d} frames, {a['frames_per_s']:.0f}/s, "
          f"latency p50 {a['latency_ms']['p50']:.2f} ms, p99 {a['latency_ms']['p99']:.2f} ms, max {a['latency_ms']['max']:.2f} ms")
    if not b or not b.get("frames"):
        info = b and {k: b.get(k) for k in ("connections", "connect_failures", "frames", "closed_count")}
        print("client of another replica (relayed):    NO FRAMES: the relay is not in this binary yet, or failed "
              f"({info}); no added latency to report")
        return
    print(f"client of another replica (relayed):    {b['frames']:6d} frames, {b['frames_per_s']:.0f}/s, "
          f"latency p50 {b['latency_ms']['p50']:.2f} ms, p99 {b['latency_ms']['p99']:.2f} ms, max {b['latency_ms']['max']:.2f} ms")
    print(f"relay adds: p50 {b['latency_ms']['p50'] - a['latency_ms']['p50']:+.2f} ms, "
          f"p99 {b['latency_ms']['p99'] - a['latency_ms']['p99']:+.2f} ms "
          f"(relayed/own p50 {b['latency_ms']['p50'] / max(a['latency_ms']['p50'], 1e-9):.2f}x)")


def propagate(port_from, port_to, agent, n):
    # A priority change through one replica, until another serves it: the agent (its cached
    # text) and its priorities, polled as fast as one connection goes.
    to = http.client.HTTPConnection("127.0.0.1", port_to, timeout=5)
    seen = []
    for i in range(n):
        value = 1 + (i + 1) / 64
        t0 = time.monotonic()
        request(port_from, "PUT", f"/v1/agents/{agent}/priorities", {"stay_safe": value})
        while time.monotonic() - t0 < 5:
            to.request("GET", f"/v1/agents/{agent}")
            doc = json.loads(to.getresponse().read())
            if doc["priorities"].get("stay_safe") == value:
                seen.append((time.monotonic() - t0) * 1000)
                break
        time.sleep(0.05)
    if len(seen) < n:
        print(f"priorities through b, seen on a: only {len(seen)} of {n} within 5 s")
    seen.sort()
    if seen:
        print(f"priorities PUT through b until a serves them (the agent's cached text): {len(seen)} changes, "
              f"p50 {seen[len(seen) // 2]:.1f} ms, max {seen[-1]:.1f} ms (the bound: 100 ms)")


def failover(pid, port_b, agent, lease):
    conn = http.client.HTTPConnection("127.0.0.1", port_b, timeout=5)
    os.kill(pid, signal.SIGKILL)
    t0 = time.monotonic()
    try:
        os.waitpid(pid, 0)  # not our child when started by the shell: then it is reaped there
    except ChildProcessError:
        pass
    before = total(port_b, agent, conn)
    deadline = t0 + 3 * lease + 15
    while time.monotonic() < deadline:
        now = total(port_b, agent, conn)
        if now > before:
            t = time.monotonic() - t0
            print(f"--lease {lease:>2}: resumed after {t:6.2f} s (total {before} -> {now}; "
                  f"measured/lease {t / lease:.2f})")
            return
        time.sleep(0.02)
    print(f"--lease {lease:>2}: NOT resumed within {3 * lease + 15} s (total stays {before})")


def main():
    cmd, args = sys.argv[1], sys.argv[2:]
    if cmd == "create":
        body = {"network": "navigation", "learner": "san-rl", "world": {"kind": "sim", "map": "paper"}, "seed": int(args[1])}
        print(json.loads(request(int(args[0]), "POST", "/v1/agents", body))["id"])
    elif cmd == "run":
        print(json.loads(request(int(args[0]), "POST", f"/v1/agents/{args[1]}/runs", json.loads(args[2])))["id"])
    elif cmd == "runs":
        print(" ".join(str(get_json(int(args[0]), f"/v1/agents/{a}")["run"]["status"]) for a in args[1:]))
    elif cmd == "requests":  # each replica's sanrl_http_requests_total, summed over routes
        out = []
        for port in args:
            n = 0.0
            for line in request(int(port), "GET", "/metrics").decode().splitlines():
                if line.startswith("sanrl_http_requests_total{"):
                    n += float(line.split()[-1])
            out.append(f"{n:.0f}")
        print(" ".join(out))
    elif cmd == "total":
        print(sum(total(int(args[0]), a) for a in args[1:]))
    elif cmd == "window":
        window(float(args[0]), args[1], args[2])
    elif cmd == "streams":
        streams(args[0], args[1])
    elif cmd == "propagate":
        propagate(int(args[0]), int(args[1]), args[2], int(args[3]))
    elif cmd == "failover":
        failover(int(args[0]), int(args[1]), args[2], int(args[3]))
    else:
        raise SystemExit(f"cluster.py: unknown command {cmd}")


if __name__ == "__main__":
    main()
PY

# start NAME DB [sanrld options...]: a daemon on 127.0.0.1:0; sets port[NAME], pid[NAME].
declare -A port pid
start() {
  local name=$1 db=$2; shift 2
  "$sanrld" --listen 127.0.0.1:0 --db "$db" "$@" 2>"$dir/$name.log" &
  pid[$name]=$!
  disown "${pid[$name]}"  # killed on purpose: no "Killed" from bash
  echo "${pid[$name]}" >>"$dir/pids"
  for _ in $(seq 200); do grep -q 'listening on' "$dir/$name.log" 2>/dev/null && break; sleep 0.05; done
  port[$name]=$(grep -o 'listening on 127.0.0.1:[0-9]*' "$dir/$name.log" | cut -d: -f2)
  [ -n "${port[$name]}" ] || { echo "cluster.sh: $name did not start:"; cat "$dir/$name.log"; exit 1; }
}
stop() {  # SIGKILL the daemons NAME..., and wait until they are gone
  local n
  for n in "$@"; do kill -KILL "${pid[$n]}" 2>/dev/null || true; done
  for n in "$@"; do for _ in $(seq 100); do kill -0 "${pid[$n]}" 2>/dev/null || break; sleep 0.02; done; done
}
pgdb() {  # a fresh database on the server: its URI
  psql -q "$admin" -c "CREATE DATABASE $1" >/dev/null
  echo "postgresql:///$1?host=$pghost&user=sanrl"
}

echo "== cluster bench: $(nproc) cores, load $(cut -d' ' -f1-3 /proc/loadavg), $(date -u +%FT%TZ)"
bash "$here/tests/support/postgres.sh" start "$dir/pg" >/dev/null
admin=$(cat "$dir/pg")
pghost=$(cat "$dir/pg.dir")
postmaster=$(head -1 "$pghost/data/postmaster.pid")
echo "PostgreSQL $(psql -Atq "$admin" -c 'SHOW server_version') on a Unix socket (fsync $(psql -Atq "$admin" -c 'SHOW fsync')); SQLite in $tmp"

# ---------------------------------------------------------------------------------------------
echo
echo "== 1. episodes stored per second: train runs of $episodes episodes, 2 agents per replica, ${win} s window"
printf '%-34s %8s  %17s  %12s  %5s  %5s  %8s  %7s\n' configuration "eps/s" "per replica eps/s" "CPU %core" "PG %" "idle%" "write ms" "CPU us/ep"
measure() {  # LABEL OUT POSTMASTER|"" NAME... : agents already running; one line, OUT.json
  local label=$1 out=$2 pm=$3; shift 3
  python3 - "$label" "$pm" "$@" >"$dir/spec.json" <<EOF
import json, sys
label, pm, names = sys.argv[1], sys.argv[2], sys.argv[3:]
ports = dict(x.split("=") for x in """$(for n in "$@"; do echo "$n=${port[$n]}"; done)""".split())
pids = dict(x.split("=") for x in """$(for n in "$@"; do echo "$n=${pid[$n]}"; done)""".split())
agents = dict(x.split("=") for x in """$(for n in "$@"; do echo "$n=${agents[$n]}"; done)""".split())
print(json.dumps({"label": label, "postmaster": int(pm) if pm else None,
                  "replicas": [{"name": n, "port": int(ports[n]), "pid": int(pids[n]),
                                "agents": agents[n].split(",")} for n in names]}))
EOF
  sleep 2  # the runs under way
  py window "$win" "$dir/spec.json" "$dir/$out.json"
}
declare -A agents
train() {  # NAME COUNT FIRST_SEED: COUNT agents created and started through NAME
  local name=$1 n=$2 seed=$3 ids=() a
  for i in $(seq "$n"); do
    a=$(py create "${port[$name]}" $((seed + i)))
    py run "${port[$name]}" "$a" "{\"mode\":\"train\",\"episodes\":$episodes}" >/dev/null
    ids+=("$a")
  done
  agents[$name]=$(IFS=,; echo "${ids[*]}")
}

start s2 "$dir/s2.db" --threads 2
train s2 2 0
measure "SQLite, 1 daemon, 2 agents" sqlite2 "" s2
stop s2
start s6 "$dir/s6.db" --threads 6
train s6 6 0
measure "SQLite, 1 daemon, 6 agents" sqlite6 "" s6
stop s6
for n in 1 2 3; do
  db=$(pgdb "train$n")
  names=()
  for r in $(seq "$n"); do
    start "p$n-$r" "$db" --replica "p$n-$r" --threads 2
    names+=("p$n-$r")
  done
  for r in $(seq "$n"); do train "p$n-$r" 2 $((10 * r)); done
  measure "PostgreSQL, $n replica(s), $((2 * n)) agents" "pg$n" "$postmaster" "${names[@]}"
  stop "${names[@]}"
done
python3 - "$dir" <<'EOF'
import json, sys
d = sys.argv[1]
r = {k: json.load(open(f"{d}/{k}.json")) for k in ("sqlite2", "sqlite6", "pg1", "pg2", "pg3")}
e = {k: v["eps"] for k, v in r.items()}
print(f"PostgreSQL / SQLite, the same load: 2 agents {e['pg1'] / e['sqlite2']:.2f}, 6 agents {e['pg3'] / e['sqlite6']:.2f}")
print(f"scaling on PostgreSQL: 2 replicas {e['pg2'] / e['pg1']:.2f}x of 1, 3 replicas {e['pg3'] / e['pg1']:.2f}x of 1"
      f" (SQLite, 6 agents in one daemon: {e['sqlite6'] / e['sqlite2']:.2f}x of 2)")
for n in (1, 2, 3):
    v = r[f"pg{n}"]
    rep = sum(v["cpu"])
    print(f"  {n} replica(s): replicas {rep:.0f}% + PostgreSQL {v['pg']:.0f}% of one core "
          f"(PostgreSQL {100 * v['pg'] / max(rep + v['pg'], 1e-9):.0f}% of the CPU spent), "
          f"{1e6 * v['pg'] / 100 / max(v['eps'], 1e-9):.0f} us of PostgreSQL CPU per episode, machine idle {v['idle']:.0f}%")
cost = {k: (sum(v["cpu"]) + (v["pg"] or 0)) / 100 / max(v["eps"], 1e-9) for k, v in r.items()}  # CPU s per episode
print(f"  SQLite: the daemon {1e6 * cost['sqlite2']:.0f} us CPU per episode (2 agents), {1e6 * cost['sqlite6']:.0f} (6 agents), "
      f"machine idle {r['sqlite2']['idle']:.0f}%, {r['sqlite6']['idle']:.0f}%")
stop = next((n for n in (2, 3) if e[f"pg{n}"] < 1.2 * e[f"pg{n - 1}"]), None)
v1 = r["pg1"]
share = 100 * v1["pg"] / max(sum(v1["cpu"]) + v1["pg"], 1e-9)
verdict = (f"PostgreSQL spends {share:.0f}% of the CPU an episode costs ({1e6 * v1['pg'] / 100 / v1['eps']:.0f} us vs the replica's "
           f"{1e6 * sum(v1['cpu']) / 100 / v1['eps']:.0f} us), so on {__import__('os').cpu_count()} cores the database is the larger "
           f"cost from 1 replica on: at most ~{__import__('os').cpu_count() / cost['pg1']:.0f} episodes/s if this machine did nothing else; ")
if stop:
    v = r[f"pg{stop}"]
    verdict += (f"throughput stops growing at {stop} replicas ({e[f'pg{stop}']:.0f} vs {e[f'pg{stop - 1}']:.0f} eps/s), "
                f"idle {v['idle']:.0f}%, a transaction {v['write_ms']:.2f} ms vs {r[f'pg{stop - 1}']['write_ms']:.2f}: "
                + ("the cores are full" if v["idle"] < 10 else "with cores to spare: the database (commits, locks)"))
else:
    verdict += "throughput still grows (>= 1.2x) at each replica up to 3"
print("bottleneck:", verdict)
EOF

# ---------------------------------------------------------------------------------------------
echo
echo "== 2. one episode transaction (mean of sanrl_db_write_duration_seconds over the window)"
python3 - "$dir" <<'EOF'
import json, sys
d = sys.argv[1]
r = {k: json.load(open(f"{d}/{k}.json")) for k in ("sqlite2", "sqlite6", "pg1", "pg2", "pg3")}
w = {k: v["write_ms"] for k, v in r.items()}
print(f"SQLite     2 agents: {w['sqlite2']:.3f} ms    6 agents: {w['sqlite6']:.3f} ms")
print(f"PostgreSQL 2 agents: {w['pg1']:.3f} ms    4: {w['pg2']:.3f} ms    6: {w['pg3']:.3f} ms")
print(f"PostgreSQL / SQLite: {w['pg1'] / w['sqlite2']:.2f} (2 agents), {w['pg3'] / w['sqlite6']:.2f} (6 agents)")
EOF

# ---------------------------------------------------------------------------------------------
# 3 replicas serving one database, for 3, 4 and 5.
db=$(pgdb serve)
for r in a b c; do start "$r" "$db" --replica "$r" --threads 2; done
agent=$(py create "${port[a]}" 1)
mkdir -p "$dir/nginx"
chmod 777 "$dir/nginx"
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
  client_body_temp_path $dir/nginx;
  proxy_temp_path $dir/nginx;
  fastcgi_temp_path $dir/nginx;
  uwsgi_temp_path $dir/nginx;
  scgi_temp_path $dir/nginx;
  upstream sanrld {
    server 127.0.0.1:${port[a]};
    server 127.0.0.1:${port[b]};
    server 127.0.0.1:${port[c]};
    keepalive 64;
  }
  server {
    listen 127.0.0.1:$nport;
    location / {
      proxy_pass http://sanrld;
      proxy_http_version 1.1;
      proxy_set_header Connection "";
      proxy_next_upstream error timeout http_502 http_503 http_504;
    }
  }
}
CONF
nginx -c "$dir/nginx.conf" -p "$dir/nginx" 2>"$dir/nginx/stderr" &
echo $! >>"$dir/pids"
for _ in $(seq 100); do curl -sf -m 2 "http://127.0.0.1:$nport/v1/agents/$agent" >/dev/null 2>&1 && break; sleep 0.05; done
echo
echo "== 3. GET /v1/agents/$agent: one replica directly vs nginx over 3 replicas (wrk -t2 -c32 -d${secs}s)"
# CPU time (clock ticks) of processes: steadier than req/s on a shared machine.
ticks() { for p in "$@"; do awk '{print $14 + $15}' "/proc/$p/stat" 2>/dev/null || echo 0; done | awk '{s+=$1} END {print s+0}'; }
nginx_pids() { echo "$(cat "$dir/nginx.pid") $(pgrep -P "$(cat "$dir/nginx.pid")" | tr '\n' ' ')"; }
per_request() {  # TICKS_BEFORE TICKS_AFTER WRK_OUTPUT -> us of CPU per request
  python3 -c "import os,sys; a,b,n=float(sys.argv[1]),float(sys.argv[2]),float(sys.argv[3]); print(f'{(b-a)/os.sysconf(\"SC_CLK_TCK\")*1e6/max(n,1):.0f}')" \
    "$1" "$2" "$(awk '/requests in/ {print $1}' "$3")"
}
d0=$(ticks "${pid[a]}")
timeout $((secs + 20)) wrk -t2 -c32 -d"${secs}s" --latency "http://127.0.0.1:${port[a]}/v1/agents/$agent" >"$dir/direct.txt"
d1=$(ticks "${pid[a]}")
g0=$(ticks "${pid[a]}" "${pid[b]}" "${pid[c]}" $(nginx_pids))
read -r -a q0 <<<"$(py requests "${port[a]}" "${port[b]}" "${port[c]}")"
timeout $((secs + 20)) wrk -t2 -c32 -d"${secs}s" --latency "http://127.0.0.1:$nport/v1/agents/$agent" >"$dir/nginx.txt"
g1=$(ticks "${pid[a]}" "${pid[b]}" "${pid[c]}" $(nginx_pids))
read -r -a q1 <<<"$(py requests "${port[a]}" "${port[b]}" "${port[c]}")"
rps() { awk '/Requests\/sec/ {print $2}' "$1"; }
p99() { awk '/ 99%/ {print $2}' "$1"; }
errs() { grep -E 'Non-2xx|Socket errors' "$1" | tr -s ' ' | paste -sd';' || true; }
echo "one replica directly:      $(rps "$dir/direct.txt") req/s, p99 $(p99 "$dir/direct.txt"), $(per_request "$d0" "$d1" "$dir/direct.txt") us CPU each (the replica) $(errs "$dir/direct.txt")"
echo "nginx over 3 replicas:     $(rps "$dir/nginx.txt") req/s, p99 $(p99 "$dir/nginx.txt"), $(per_request "$g0" "$g1" "$dir/nginx.txt") us CPU each (replicas + nginx) $(errs "$dir/nginx.txt")" \
  "(served by a/b/c: $((q1[0] - q0[0]))/$((q1[1] - q0[1]))/$((q1[2] - q0[2])))"
python3 -c "import sys; print(f'nginx over 3 / one replica = {float(sys.argv[1]) / float(sys.argv[2]):.2f}')" \
  "$(rps "$dir/nginx.txt")" "$(rps "$dir/direct.txt")"
kill "$(cat "$dir/nginx.pid")" 2>/dev/null || true
rm -f "$dir/nginx.pid"

# ---------------------------------------------------------------------------------------------
echo
echo "== 4. stream latency (receive - wall_time): a real-time run on replica a; 5 clients of a vs 5 of b (relayed), at once, ${win} s;"
echo "   then priorities changed through b until a serves them"
run=$(py run "${port[a]}" "$agent" '{"mode":"test","episodes":100,"pace":"realtime"}')
sleep 0.5
timeout $((win + 30)) "$ws_load" --port "${port[a]}" --agent "$agent" --clients 5 --seconds "$win" --warmup 1 >"$dir/ws_a.json" 2>"$dir/ws_a.err" &
wa=$!
echo "$wa" >>"$dir/pids"
timeout $((win + 30)) "$ws_load" --port "${port[b]}" --agent "$agent" --clients 5 --seconds "$win" --warmup 1 >"$dir/ws_b.json" 2>"$dir/ws_b.err" &
wb=$!
echo "$wb" >>"$dir/pids"
wait "$wa" || true
wait "$wb" || true
py streams "$dir/ws_a.json" "$dir/ws_b.json"
# The same run on a: its priorities changed through b (the PUT returns once b stored them).
py propagate "${port[b]}" "${port[a]}" "$agent" 20
grep -h 'claimed' "$dir/b.log" "$dir/c.log" | grep -q "run $run " &&
  echo "  (warning: run $run was claimed by another replica than a)"
curl -s -m 5 -XDELETE "http://127.0.0.1:${port[a]}/v1/agents/$agent/runs/$run" >/dev/null || true
stop a b c

# ---------------------------------------------------------------------------------------------
echo
echo "== 5. a SIGKILLed replica's train run resumed on another (polling GET .../episodes?limit=1 every 20 ms)"
for lease in 2 10; do
  db=$(pgdb "lease$lease")
  start "k$lease-a" "$db" --replica "k$lease-a" --lease "$lease" --threads 2
  start "k$lease-b" "$db" --replica "k$lease-b" --lease "$lease" --threads 2
  a=$(py create "${port[k$lease-a]}" 1)
  py run "${port[k$lease-a]}" "$a" "{\"mode\":\"train\",\"episodes\":$episodes}" >/dev/null
  for _ in $(seq 100); do [ "$(py total "${port[k$lease-a]}" "$a")" -gt 100 ] && break; sleep 0.05; done
  sleep 0.5
  py failover "${pid[k$lease-a]}" "${port[k$lease-b]}" "$a" "$lease"
  stop "k$lease-a" "k$lease-b"
done
echo "(a lease is renewed every lease/3 and expired leases are looked for every min(1 s, lease/4): a run"
echo " resumes between 2/3 of a lease and a lease + min(1 s, lease/4) after its replica died)"
echo
echo "== done in $SECONDS s, load $(cut -d' ' -f1-3 /proc/loadavg)"
