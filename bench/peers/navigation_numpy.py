#!/usr/bin/python3
"""The navigation world (docs/navigation-world.md) under a fixed policy, vectorised in NumPy:
every episode is a lane of the arrays, stepped together until all have ended. The benchmark
peer of `sanrl evaluate` (bench/sim_ratios.sh); the same rules as sim/, written the way a
NumPy user would write them, with trigonometry on angles.

  /usr/bin/python3 bench/peers/navigation_numpy.py --map examples/maps/paper.json \
      --policy hide-when-enemy --episodes 100000 [--seed 2002] [--max-seconds 120]

Prints one JSON object: mean_reward (equal priorities), death_rate, mean_time, mean_hits,
episodes, seconds (CPU time of the simulation alone, not the start-up), episodes_per_s.
"""
import argparse
import json
import math
import sys
import time

import numpy as np

EPS = 1e-9  # simulated times are multiples of the tick: absorbs their rounding


def wrap(a):
    return a - 2 * np.pi * np.floor((a + np.pi) / (2 * np.pi))  # into [-pi, pi)


def simulate(m, policy, n, seed, max_seconds, with_enemies=True):
    r = m["robot"]
    enemies = m["enemies"] if with_enemies else []
    tick, rate = m["tick"], math.radians(r["max_turn_rate"])
    beta = math.radians(r["hide_beta"])
    ex = np.array([e["position"]["x"] for e in enemies]).reshape(-1, 1)
    ey = np.array([e["position"]["y"] for e in enemies]).reshape(-1, 1)
    fire = np.array([e["fire_range"] for e in enemies]).reshape(-1, 1)
    interval = np.array([e["fire_interval"] for e in enemies]).reshape(-1, 1)
    k = np.array([e["hit_k"] for e in enemies]).reshape(-1, 1)
    pmax = np.array([e["hit_p_max"] for e in enemies]).reshape(-1, 1)
    rng = np.random.default_rng(seed)

    # The live episodes' state, compacted as episodes end; `lane` maps them to their index.
    lane = np.arange(n)
    x = np.full(n, float(m["start"]["x"]))
    y = np.full(n, float(m["start"]["y"]))
    h = np.full(n, math.radians(m["heading"]))
    health, slow, hits = np.ones(n), np.ones(n), np.zeros(n)
    next_shot = np.zeros((len(enemies), n))
    d = np.sqrt((ex - x) ** 2 + (ey - y) ** 2)
    out = {"outcome": np.zeros(n, np.int8), "time": np.zeros(n), "health": np.ones(n), "hits": np.zeros(n)}
    tx, ty = m["target"]["x"], m["target"]["y"]
    started = time.process_time()
    steps = int(round(m["time_limit"] / tick)) + 1
    for step in range(1, steps + 1):  # bounded by the time limit
        if lane.size == 0:
            break
        if time.process_time() - started > max_seconds:
            sys.exit(f"navigation_numpy.py: over --max-seconds {max_seconds}")
        # Command: the fixed policy chooses on the state sensed after the last tick.
        desired = np.arctan2(ty - y, tx - x)
        if policy == "hide-when-enemy" and len(enemies):
            vis = d <= r["sensor_range"]
            seen = vis.any(axis=0)
            if seen.any():
                dn = np.where(vis, d, np.inf)
                inv = np.where(vis & (dn > 0), 1 / np.maximum(dn * dn, 1e-300), 0)
                rx, ry = ((x - ex) * inv).sum(axis=0), ((y - ey) * inv).sum(axis=0)
                near = dn.min(axis=0)
                radius = fire[dn.argmin(axis=0), 0]
                toward = np.where((rx == 0) & (ry == 0), h, np.arctan2(-ry, -rx))
                off = np.arcsin(np.minimum(1, radius / np.maximum(near, 1e-12))) + beta
                left, right = toward + off, toward - off
                hide_h = np.where(np.abs(wrap(left - h)) <= np.abs(wrap(right - h)), left, right)
                desired = np.where(seen, hide_h, desired)
        turn = np.clip(wrap(desired - h) / tick, -rate, rate) * tick
        step_len = r["speed"] * slow * tick
        straight = np.abs(turn) < 1e-12
        radius_t = step_len / np.where(straight, 1, turn)  # v / w
        h2 = h + turn
        x = np.where(straight, x + step_len * np.cos(h), x + radius_t * (np.sin(h2) - np.sin(h)))
        y = np.where(straight, y + step_len * np.sin(h), y - radius_t * (np.cos(h2) - np.cos(h)))
        h = h2
        t = step * tick
        # Sensing, then fire: an enemy with the robot in range and its reload done shoots.
        at_target = (tx - x) ** 2 + (ty - y) ** 2 <= m["target_radius"] ** 2
        if len(enemies):
            d = np.sqrt((ex - x) ** 2 + (ey - y) ** 2)
            shoots = (d <= fire) & (t + EPS >= next_shot)
            if shoots.any():
                p = np.where(d > 0, np.minimum(pmax, k / np.maximum(d, 1e-300)), pmax)
                hit = shoots & (rng.random(shoots.shape) < p)
                next_shot = np.where(shoots, t + interval, next_shot)
                for e in range(len(enemies)):  # in enemy order, as sim/ does
                    health = np.where(hit[e], health - r["hit_damage"], health)
                    slow = np.where(hit[e], slow * r["hit_slowdown"], slow)
                    hits = hits + hit[e]
        ended = np.where(health < 0, 2, np.where(at_target, 1, 3 if t + EPS >= m["time_limit"] else 0))
        done = ended != 0
        if done.any():
            i = lane[done]
            out["outcome"][i], out["time"][i], out["health"][i], out["hits"][i] = ended[done], t, health[done], hits[done]
            keep = ~done
            lane, x, y, h, health, slow, hits = lane[keep], x[keep], y[keep], h[keep], health[keep], slow[keep], hits[keep]
            next_shot, d = next_shot[:, keep], d[:, keep]
    return out["outcome"], out["time"], out["health"], out["hits"], time.process_time() - started


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--map", required=True)
    ap.add_argument("--policy", choices=["always-go", "hide-when-enemy"], required=True)
    ap.add_argument("--episodes", type=int, default=100000)
    ap.add_argument("--seed", type=int, default=2002)
    ap.add_argument("--max-seconds", type=float, default=300)
    a = ap.parse_args()
    if not 0 < a.episodes <= 10_000_000:
        sys.exit("navigation_numpy.py: --episodes from 1 to 10,000,000")
    with open(a.map) as f:
        m = json.load(f)
    # t_min: GoToTarget on the map with its enemies removed, as sim/ measures it.
    _, t_min, _, _, _ = simulate(m, "always-go", 1, 0, a.max_seconds, with_enemies=False)
    t_min = float(t_min[0])
    outcome, t, health, hits, seconds = simulate(m, a.policy, a.episodes, a.seed, a.max_seconds)
    time_c = np.where(outcome == 1, np.clip(1 - t / t_min, -1, 0), -1)
    health_c = np.where(outcome == 2, -1, np.clip(health - 1, -1, 0))
    reward = 0.5 * (time_c + health_c)
    print(json.dumps({"peer": "numpy", "policy": a.policy, "episodes": a.episodes,
                      "mean_reward": float(reward.mean()), "reward_sd": float(reward.std(ddof=1)),
                      "death_rate": float((outcome == 2).mean()), "mean_time": float(t.mean()),
                      "mean_hits": float(hits.mean()), "min_time": t_min, "seconds": seconds,
                      "episodes_per_s": a.episodes / seconds}))


if __name__ == "__main__":
    main()
