#!/usr/bin/env bash
# Runs sanrl_bench and prints, per network size N, the cost of one spreading cycle and of
# one decision against the sparse matrix-vector floor (medians of 3 repetitions, CPU time).
# The simulator against its NumPy and Python peers (P1) is bench/sim_ratios.sh.
#
#   bash bench/ratios.sh [path/to/sanrl_bench] [extra benchmark flags...]
set -euo pipefail

bench="${1:-build/release/bench/sanrl_bench}"
shift $(( $# > 0 ? 1 : 0 ))
if [[ ! -x "$bench" ]]; then
  echo "ratios.sh: no benchmark binary at $bench (build it: cmake --build --preset release --target sanrl_bench)" >&2
  exit 1
fi

out="$(mktemp "${TMPDIR:-/tmp}/sanrl_bench.XXXXXX.json")"
trap 'rm -f "$out"' EXIT

"$bench" --benchmark_format=json --benchmark_repetitions=3 --benchmark_report_aggregates_only=true "$@" >"$out"

python3 - "$out" <<'PY'
import json
import sys

NS_PER = {"ns": 1.0, "us": 1e3, "ms": 1e6, "s": 1e9}

with open(sys.argv[1]) as f:
    report = json.load(f)

# run_name "BM_SpreadCycle/1000" -> medians[1000]["BM_SpreadCycle"] = the median entry
medians = {}
for b in report["benchmarks"]:
    if b.get("aggregate_name") != "median":
        continue
    if b.get("error_occurred"):
        sys.exit(f"ratios.sh: {b['run_name']} failed: {b.get('error_message', '')}")
    name, n = b["run_name"].rsplit("/", 1)
    medians.setdefault(int(n), {})[name] = b

def ns(entry):
    return entry["cpu_time"] * NS_PER[entry.get("time_unit", "ns")]

header = ["N", "links/module", "cycle ns", "decision ns", "cycles/decision",
          "floor ns", "cycle/floor", "decision/floor"]
rows = []
for n in sorted(medians):
    m = medians[n]
    if not all(k in m for k in ("BM_SpreadCycle", "BM_Decision", "BM_SparseMatVecFloor")):
        continue
    cycle, decision, floor = m["BM_SpreadCycle"], m["BM_Decision"], m["BM_SparseMatVecFloor"]
    rows.append([
        str(n),
        f"{cycle['links_per_module']:.2f}",
        f"{ns(cycle):.0f}",
        f"{ns(decision):.0f}",
        f"{decision['cycles_per_decision']:.2f}",
        f"{ns(floor):.0f}",
        f"{ns(cycle) / ns(floor):.2f}",
        f"{ns(decision) / ns(floor):.2f}",
    ])

if not rows:
    sys.exit("ratios.sh: the report has no complete set of benchmarks")
widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(header)]
print("  ".join(h.rjust(w) for h, w in zip(header, widths)))
for r in rows:
    print("  ".join(c.rjust(w) for c, w in zip(r, widths)))
ctx = report.get("context", {})
print(f"(medians of 3 repetitions, CPU time; {ctx.get('num_cpus', '?')} CPUs at {ctx.get('mhz_per_cpu', '?')} MHz, "
      f"load {', '.join(f'{x:.2f}' for x in ctx.get('load_avg', []))})")
PY
