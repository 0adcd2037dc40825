#!/usr/bin/env python3
"""Per-cycle time of `sanrl spread` on chain networks of growing size: linear means a
constant time per module.

A chain of N modules: module i needs c_i, makes c_(i+1) true and c_i false; the goal is c_N;
the state is {c0}. A cycle's time is (t(K2) - t(K1)) / (K2 - K1) for K1 and K2 cycles (the
load and the set-up cancel out), each the fastest of a few runs.

    python3 bench/spread_scaling.py [path/to/sanrl] [--sizes 1000,2000,...] [--cycles K1,K2]
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import time


def chain(n):
    return {
        "name": f"chain-{n}",
        "conditions": [f"c{i}" for i in range(n + 1)],
        "modules": [{"name": f"m{i}", "pre": [f"c{i}"], "add": [f"c{i + 1}"], "del": [f"c{i}"]}
                    for i in range(n)],
        "goals": [{"name": "end", "literal": f"c{n}"}],
    }


def fastest(command, runs):
    best = float("inf")
    for _ in range(runs):
        start = time.perf_counter()
        subprocess.run(command, check=True, stdout=subprocess.DEVNULL)
        best = min(best, time.perf_counter() - start)
    return best


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("sanrl", nargs="?", default="build/release/cli/sanrl")
    parser.add_argument("--sizes", default="1000,2000,4000,8000,16000")
    parser.add_argument("--cycles", default="1,21", help="K1,K2")
    parser.add_argument("--runs", type=int, default=3)
    args = parser.parse_args()
    if not os.access(args.sanrl, os.X_OK):
        sys.exit(f"spread_scaling.py: no sanrl binary at {args.sanrl} "
                 "(build it: cmake --build --preset release --target sanrl)")
    k1, k2 = (int(k) for k in args.cycles.split(","))

    print(f"{'N':>7}  {'ms/cycle':>9}  {'ns/module/cycle':>15}")
    with tempfile.TemporaryDirectory() as tmp:
        for n in (int(s) for s in args.sizes.split(",")):
            path = os.path.join(tmp, f"chain{n}.json")
            with open(path, "w") as f:
                json.dump(chain(n), f)
            base = [args.sanrl, "spread", "--network", path, "--state", "c0", "--cycles"]
            cycle = (fastest(base + [str(k2)], args.runs) - fastest(base + [str(k1)], args.runs)) / (k2 - k1)
            print(f"{n:>7}  {cycle * 1e3:>9.3f}  {cycle * 1e9 / n:>15.1f}")


if __name__ == "__main__":
    main()
