#!/usr/bin/env bash
# P1 of issue 15: `sanrl evaluate` against its peers in the same run, one thread each: the
# vectorised NumPy world (bench/peers/navigation_numpy.py) and the plain Python loop
# (bench/peers/navigation_python.py), the same rules as sim/. Prints episodes/s (CPU time,
# median of the repetitions) and the ratios, and checks that each peer's mean reward and
# death rate agree with sanrl's within sampling noise (|z| of the difference).
#
#   bash bench/sim_ratios.sh [path/to/sanrl] [--episodes N] [--python-episodes N] [--repetitions R]
#
# Debian's python3-numpy at /usr/bin/python3 (PYTHON overrides it). Every run is bounded:
# --max-seconds for the peers, `timeout` for sanrl.
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
sanrl="build/release/cli/sanrl"
if [[ $# -gt 0 && "$1" != --* ]]; then sanrl="$1"; shift; fi
episodes=100000 python_episodes=3000 repetitions=3
while [[ $# -gt 0 ]]; do
  case "$1" in
    --episodes) episodes="$2"; shift 2 ;;
    --python-episodes) python_episodes="$2"; shift 2 ;;
    --repetitions) repetitions="$2"; shift 2 ;;
    *) echo "sim_ratios.sh: unknown argument $1" >&2; exit 2 ;;
  esac
done
if [[ ! -x "$sanrl" ]]; then
  echo "sim_ratios.sh: no sanrl at $sanrl (cmake --build --preset release --target sanrl)" >&2
  exit 1
fi
python="${PYTHON:-/usr/bin/python3}"
"$python" -c "import numpy" 2>/dev/null || { echo "sim_ratios.sh: $python has no numpy (apt install python3-numpy)" >&2; exit 1; }

"$python" - "$sanrl" "$here" "$episodes" "$python_episodes" "$repetitions" <<'PY'
import json, math, os, resource, statistics, subprocess, sys

sanrl, here, episodes, python_episodes, repetitions = sys.argv[1], sys.argv[2], *map(int, sys.argv[3:6])
map_file = os.path.join(here, "..", "examples", "maps", "paper.json")
threads = ["--threads", "1"] if "--threads" in subprocess.run([sanrl, "evaluate", "--help"], capture_output=True,
                                                               text=True).stdout else []

def child_cpu():
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime

def run_sanrl(policy):
    before = child_cpu()
    out = subprocess.run(["timeout", "600", sanrl, "evaluate", "--map", "paper", "--policy", policy,
                          "--episodes", str(episodes), "--seed", "2002", *threads],
                         check=True, capture_output=True, text=True).stdout
    r = json.loads(out)
    r["seconds"] = child_cpu() - before  # the whole process, start-up included
    r["episodes_per_s"] = episodes / r["seconds"]
    return r

def run_peer(script, policy, n):
    out = subprocess.run([sys.executable, os.path.join(here, "peers", script), "--map", map_file, "--policy", policy,
                          "--episodes", str(n), "--max-seconds", "600"], check=True, capture_output=True, text=True).stdout
    return json.loads(out)

def z(a, b, key_mean, key_sd):
    return (a[key_mean] - b[key_mean]) / math.sqrt(a[key_sd] ** 2 / a["episodes"] + b[key_sd] ** 2 / b["episodes"])

def z_rate(a, b):
    p = (a["death_rate"] * a["episodes"] + b["death_rate"] * b["episodes"]) / (a["episodes"] + b["episodes"])
    if p == 0:
        return 0.0
    return (a["death_rate"] - b["death_rate"]) / math.sqrt(p * (1 - p) * (1 / a["episodes"] + 1 / b["episodes"]))

print(f"P1: episodes/s, one thread, CPU time, median of {repetitions}; sanrl {episodes} episodes, "
      f"numpy {episodes}, python {python_episodes} (paper map, seed 2002)")
header = ["policy", "sanrl ep/s", "numpy ep/s", "python ep/s", "sanrl/numpy", "sanrl/python",
          "z reward np|py", "z death np|py"]
rows = []
for policy in ("always-go", "hide-when-enemy"):
    runs = {"sanrl": [], "numpy": [], "python": []}
    for _ in range(repetitions):  # interleaved, so load drifts hit all alike
        runs["sanrl"].append(run_sanrl(policy))
        runs["numpy"].append(run_peer("navigation_numpy.py", policy, episodes))
        runs["python"].append(run_peer("navigation_python.py", policy, python_episodes))
    rate = {k: statistics.median(r["episodes_per_s"] for r in v) for k, v in runs.items()}
    s, npy, py = runs["sanrl"][0], runs["numpy"][0], runs["python"][0]
    rows.append([policy, f"{rate['sanrl']:.0f}", f"{rate['numpy']:.0f}", f"{rate['python']:.0f}",
                 f"{rate['sanrl'] / rate['numpy']:.2f}", f"{rate['sanrl'] / rate['python']:.1f}",
                 f"{z(npy, s, 'mean_reward', 'reward_sd'):+.2f}|{z(py, s, 'mean_reward', 'reward_sd'):+.2f}",
                 f"{z_rate(npy, s):+.2f}|{z_rate(py, s):+.2f}"])
    print(f"  {policy}: mean reward sanrl {s['mean_reward']:.4f}, numpy {npy['mean_reward']:.4f}, "
          f"python {py['mean_reward']:.4f}; death rate {s['death_rate']:.4f}, {npy['death_rate']:.4f}, "
          f"{py['death_rate']:.4f}", flush=True)
widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(header)]
print("  ".join(h.rjust(w) for h, w in zip(header, widths)))
for r in rows:
    print("  ".join(c.rjust(w) for c, w in zip(r, widths)))
print(f"(z: the peer's estimate minus sanrl's over their combined standard error; |z| < 3 is sampling noise. "
      f"load {', '.join(f'{x:.2f}' for x in os.getloadavg())})")
PY
