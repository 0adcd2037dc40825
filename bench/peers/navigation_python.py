#!/usr/bin/python3
"""The navigation world (docs/navigation-world.md) under a fixed policy, as a plain Python
loop: one episode after another, tick by tick, with the math module. The second benchmark
peer of `sanrl evaluate` (bench/sim_ratios.sh); the same rules as sim/ and as
navigation_numpy.py.

  /usr/bin/python3 bench/peers/navigation_python.py --map examples/maps/paper.json \
      --policy hide-when-enemy --episodes 5000 [--seed 2002] [--max-seconds 120]

Prints one JSON object like navigation_numpy.py's; seconds is CPU time of the simulation.
"""
import argparse
import json
import math
import random
import sys
import time

EPS = 1e-9  # simulated times are multiples of the tick: absorbs their rounding


def wrap(a):
    while a > math.pi:
        a -= 2 * math.pi
    while a <= -math.pi:
        a += 2 * math.pi
    return a


def episode(m, policy, rng, enemies):
    r = m["robot"]
    tick, rate, beta = m["tick"], math.radians(r["max_turn_rate"]), math.radians(r["hide_beta"])
    tx, ty = m["target"]["x"], m["target"]["y"]
    x, y, h = float(m["start"]["x"]), float(m["start"]["y"]), math.radians(m["heading"])
    health, slow, hits = 1.0, 1.0, 0
    next_shot = [0.0] * len(enemies)
    d = [math.hypot(e["position"]["x"] - x, e["position"]["y"] - y) for e in enemies]
    steps = int(round(m["time_limit"] / tick)) + 1
    for step in range(1, steps + 1):  # bounded by the time limit
        # The fixed policy chooses on the state sensed after the last tick.
        seen = [i for i, di in enumerate(d) if di <= r["sensor_range"]]
        if policy == "hide-when-enemy" and seen:
            rx = ry = 0.0
            near, radius = math.inf, 0.0
            for i in seen:
                e = enemies[i]["position"]
                if d[i] > 0:
                    rx += (x - e["x"]) / (d[i] * d[i])
                    ry += (y - e["y"]) / (d[i] * d[i])
                if d[i] < near:
                    near, radius = d[i], enemies[i]["fire_range"]
            toward = h if rx == 0 and ry == 0 else math.atan2(-ry, -rx)
            off = math.asin(min(1.0, radius / max(near, 1e-12))) + beta
            left, right = toward + off, toward - off
            desired = left if abs(wrap(left - h)) <= abs(wrap(right - h)) else right
        else:
            desired = math.atan2(ty - y, tx - x)
        turn = max(-rate, min(rate, wrap(desired - h) / tick)) * tick
        step_len = r["speed"] * slow * tick
        if abs(turn) < 1e-12:
            x, y = x + step_len * math.cos(h), y + step_len * math.sin(h)
        else:
            radius_t = step_len / turn
            x, y = x + radius_t * (math.sin(h + turn) - math.sin(h)), y - radius_t * (math.cos(h + turn) - math.cos(h))
        h = wrap(h + turn)
        t = step * tick
        # Sensing, then fire: an enemy with the robot in range and its reload done shoots.
        at_target = math.hypot(tx - x, ty - y) <= m["target_radius"]
        d = [math.hypot(e["position"]["x"] - x, e["position"]["y"] - y) for e in enemies]
        for i, e in enumerate(enemies):
            if d[i] <= e["fire_range"] and t + EPS >= next_shot[i]:
                p = min(e["hit_p_max"], e["hit_k"] / d[i]) if d[i] > 0 else e["hit_p_max"]
                next_shot[i] = t + e["fire_interval"]
                if rng.random() < p:
                    hits += 1
                    health -= r["hit_damage"]
                    slow *= r["hit_slowdown"]
        if health < 0:
            return "dead", t, health, hits
        if at_target:
            return "reached", t, health, hits
        if t + EPS >= m["time_limit"]:
            return "timeout", t, health, hits
    return "timeout", t, health, hits


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--map", required=True)
    ap.add_argument("--policy", choices=["always-go", "hide-when-enemy"], required=True)
    ap.add_argument("--episodes", type=int, default=5000)
    ap.add_argument("--seed", type=int, default=2002)
    ap.add_argument("--max-seconds", type=float, default=300)
    a = ap.parse_args()
    if not 0 < a.episodes <= 10_000_000:
        sys.exit("navigation_python.py: --episodes from 1 to 10,000,000")
    with open(a.map) as f:
        m = json.load(f)
    # t_min: GoToTarget on the map with its enemies removed, as sim/ measures it.
    _, t_min, _, _ = episode(m, "always-go", random.Random(0), [])
    rng = random.Random(a.seed)
    rewards, dead, total_time, total_hits = [], 0, 0.0, 0
    started = time.process_time()
    for _ in range(a.episodes):
        if time.process_time() - started > a.max_seconds:
            sys.exit(f"navigation_python.py: over --max-seconds {a.max_seconds}")
        outcome, t, health, hits = episode(m, a.policy, rng, m["enemies"])
        time_c = max(-1.0, min(0.0, 1 - t / t_min)) if outcome == "reached" else -1.0
        health_c = -1.0 if outcome == "dead" else max(-1.0, min(0.0, health - 1))
        rewards.append(0.5 * (time_c + health_c))
        dead += outcome == "dead"
        total_time += t
        total_hits += hits
    seconds = time.process_time() - started
    n = a.episodes
    mean = sum(rewards) / n
    sd = math.sqrt(sum((v - mean) ** 2 for v in rewards) / max(1, n - 1))
    print(json.dumps({"peer": "python", "policy": a.policy, "episodes": n, "mean_reward": mean, "reward_sd": sd,
                      "death_rate": dead / n, "mean_time": total_time / n, "mean_hits": total_hits / n,
                      "min_time": t_min, "seconds": seconds, "episodes_per_s": n / seconds}))


if __name__ == "__main__":
    main()
