#!/usr/bin/env bash
# A test run split over the workers (docs/runs.md): episodes per second of one agent's test
# run at pace max on the paper map, with sanrld --threads 1 and then with more, over loopback,
# and whether the stored episodes are the same (a digest of GET .../episodes?mode=test).
#   bash bench/split_run.sh [build dir, default build/release] [episodes, default 20000] [threads..., default 1 2]
# Each daemon gets a fresh database in $BENCH_TMP (default /dev/shm when it exists); the agent
# trains 200 episodes first (sequential, as every training run), so the test run is of learnt
# values. Bounded: 600 s a run at most.
set -euo pipefail
build=${1:-build/release}
episodes=${2:-20000}
shift $(( $# > 2 ? 2 : $# ))
threads=("$@")
[ ${#threads[@]} -gt 0 ] || threads=(1 2)
tmp=${BENCH_TMP:-$( [ -d /dev/shm ] && echo /dev/shm || echo /tmp )}
dir=$(mktemp -d -p "$tmp")
trap 'kill $(cat "$dir/pid" 2>/dev/null) 2>/dev/null || true; rm -rf "$dir"' EXIT

for n in "${threads[@]}"; do
  rm -f "$dir"/sanrl.db*
  : >"$dir/log"
  "$build/server/sanrld" --listen 127.0.0.1:0 --db "$dir/sanrl.db" --threads "$n" >/dev/null 2>"$dir/log" &
  echo $! >"$dir/pid"
  for _ in $(seq 6000); do grep -q 'listening on' "$dir/log" 2>/dev/null && break; sleep 0.01; done
  port=$(grep -o 'listening on 127.0.0.1:[0-9]*' "$dir/log" | cut -d: -f2)
  python3 - "$port" "$n" "$episodes" <<'PY'
import hashlib, http.client, json, sys, time
port, threads, episodes = int(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3])
c = http.client.HTTPConnection("127.0.0.1", port, timeout=30)
def call(method, path, body=None):
    c.request(method, path, json.dumps(body) if body is not None else None,
              {"Content-Type": "application/json"} if body is not None else {})
    r = c.getresponse(); data = r.read()
    if r.status >= 300: sys.exit(f"{method} {path}: {r.status} {data!r}")
    return json.loads(data)
agent = call("POST", "/v1/agents", {"network": "navigation", "learner": "san-rl",
                                    "world": {"kind": "sim", "map": "paper"}, "seed": 1})["id"]
def run(mode, n):
    r = call("POST", f"/v1/agents/{agent}/runs", {"mode": mode, "episodes": n, "pace": "max"})["id"]
    t0 = time.monotonic()
    while True:
        got = call("GET", f"/v1/agents/{agent}/runs/{r}")
        if got["status"] not in ("queued", "running"): return got, time.monotonic() - t0
        if time.monotonic() - t0 > 600:
            call("DELETE", f"/v1/agents/{agent}/runs/{r}")
            sys.exit("a run took more than 600 s: cancelled")
        time.sleep(0.02)
run("train", 200)
got, dt = run("test", episodes)
if got["status"] != "completed": sys.exit(f"the test run ended {got['status']}")
digest, offset = hashlib.sha256(), 0
while True:
    items = call("GET", f"/v1/agents/{agent}/episodes?mode=test&limit=1000&offset={offset}")["items"]
    if not items: break
    for e in items:
        e.pop("run_id", None)
        digest.update(json.dumps(e, sort_keys=True).encode())
    offset += len(items)
c.request("GET", "/metrics"); metrics = c.getresponse().read().decode()
def metric(name):
    for line in metrics.splitlines():
        if line.startswith(name + " ") or line.startswith(name + "{}"): return float(line.split()[-1])
    return 0.0
writes, written = metric("sanrl_db_write_duration_seconds_count"), metric("sanrl_db_write_duration_seconds_sum")
print(f"--threads {threads}: {episodes} test episodes in {dt:.2f} s = {episodes / dt:.0f} episodes/s; "
      f"{offset} stored, digest {digest.hexdigest()[:16]}; "
      f"database {written:.2f} s in {writes:.0f} episode transactions ({1e6 * written / max(writes, 1):.0f} us each)")
PY
  kill -TERM "$(cat "$dir/pid")"; wait "$(cat "$dir/pid")" || true
done
