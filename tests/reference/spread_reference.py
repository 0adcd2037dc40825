#!/usr/bin/env python3
"""Independent reference for `sanrl spread`, written from the algorithm's contract only
(docs/algorithm.md §1-2).

Exact arithmetic with fractions.Fraction; plain loops, no matrices.
Fixed state, epsilon = 0, no value function (step 7 = 0).
Usage: python3 spread_reference.py [network.json]   (default: ../data/four_modules.json)
"""
import json
import os
import sys
from fractions import Fraction as F

DEFAULT_PARAMS = {"pi": 20, "theta": 45, "phi": 20, "zeta": 70, "delta": 50,
                  "omega": 20, "theta_decay": F(9, 10)}


def neg(lit):
    return lit[1:] if lit.startswith("!") else "!" + lit


def dedup(lits):
    out = []
    for l in lits:
        if l not in out:
            out.append(l)
    return out


def load(path):
    with open(path) as f:
        net = json.load(f)
    params = dict(DEFAULT_PARAMS)
    for k, v in net.get("params", {}).items():
        params[k] = F(str(v))
    mods = []
    for m in net["modules"]:
        pre = dedup(m.get("pre", []))
        add = dedup(m.get("add", []))
        dele = dedup(m.get("del", []))
        # completion: adding l implies deleting !l, deleting l implies adding !l
        # (iterate to a fixed point; one pass suffices since !!l = l)
        changed = True
        while changed:
            changed = False
            for l in list(add):
                if neg(l) not in dele:
                    dele.append(neg(l)); changed = True
            for l in list(dele):
                if neg(l) not in add:
                    add.append(neg(l)); changed = True
        mods.append({"name": m["name"], "pre": pre, "add": add, "del": dele})
    goals = [{"name": g["name"], "literal": g["literal"],
              "priority": F(str(g.get("priority", 1.0)))} for g in net["goals"]]
    return net["conditions"], mods, goals, params


def state_literals(conditions, true_set):
    return set(c if c in true_set else "!" + c for c in conditions)


def link_sets(mods):
    M, A, U = {}, {}, {}
    for i, m in enumerate(mods):
        for j in m["pre"]:
            M.setdefault(j, []).append(i)
        for j in m["add"]:
            A.setdefault(j, []).append(i)
        for j in m["del"]:
            U.setdefault(j, []).append(i)
    return M, A, U


def cycle(mods, goals, params, S, alpha, trace=None):
    n = len(mods)
    M, A, U = link_sets(mods)
    phi, zeta, delta, pi = (F(params[k]) for k in ("phi", "zeta", "delta", "pi"))
    G = [(g["literal"], g["priority"]) for g in goals if g["literal"] not in S]
    R = [(g["literal"], g["priority"]) for g in goals if g["literal"] in S]
    exe = [all(j in S for j in m["pre"]) for m in mods]

    in_state = [F(0)] * n
    in_goals = [F(0)] * n
    out_prot = [F(0)] * n
    back_recv = [F(0)] * n
    fwd_recv = [F(0)] * n
    taken = [F(0)] * n
    for x, m in enumerate(mods):
        # 1
        for j in m["pre"]:
            if j in S:
                in_state[x] += phi / len(M[j]) / len(m["pre"])
        # 2
        for j, w in G:
            if j in m["add"]:
                in_goals[x] += w * zeta / len(A[j]) / len(m["add"])
        # 3
        for j, w in R:
            if j in m["del"]:
                out_prot[x] += w * delta / len(U[j]) / len(m["del"])
    for x, mx in enumerate(mods):
        for y, my in enumerate(mods):
            if x == y:
                continue
            # 4 backward: non-executable x gives to y
            if not exe[x]:
                for j in mx["pre"]:
                    if j in my["add"] and j not in S:
                        back_recv[y] += alpha[x] / len(A[j]) / len(my["add"])
            # 5 forward: executable x gives to successor y
            if exe[x]:
                for j in mx["add"]:
                    if j in my["pre"] and j not in S:
                        fwd_recv[y] += alpha[x] * (phi / zeta) / len(M[j]) / len(my["pre"])
            # 6 inhibition: x takes from y
            s = F(0)
            for j in mx["pre"]:
                if j in my["del"] and j in S:
                    s += alpha[x] * (delta / zeta) / len(U[j]) / len(my["del"])
            y_conflicts_x = any(j in mx["del"] and j in S for j in my["pre"])
            if y_conflicts_x and alpha[x] < alpha[y]:
                s = F(0)
            taken[y] += min(s, alpha[y])
    new = []
    for x in range(n):
        a = (alpha[x] + in_state[x] + in_goals[x] - out_prot[x]
             + back_recv[x] + fwd_recv[x] - taken[x] + 0)
        new.append(max(a, F(0)))
    tot = sum(new, F(0))
    clamped = list(new)
    if tot != 0:
        new = [a * n * pi / tot for a in new]
    if trace is not None:
        trace.update(in_state=in_state, in_goals=in_goals, out_prot=out_prot,
                     back_recv=back_recv, fwd_recv=fwd_recv, taken=taken,
                     clamped=clamped, sum=tot, exe=exe)
    return new, exe


def run(conditions, mods, goals, params, true_set, K, out):
    S = state_literals(conditions, true_set)
    theta0 = F(params["theta"])
    theta = theta0
    decay = F(params["theta_decay"])
    alpha = [F(0)] * len(mods)
    rows = []
    for k in range(1, K + 1):
        tr = {}
        alpha, exe = cycle(mods, goals, params, S, alpha, trace=tr if k == 1 else None)
        if k == 1:
            out("  cycle 1 breakdown (exact):")
            for key in ("in_state", "in_goals", "out_prot", "back_recv", "fwd_recv",
                        "taken", "clamped"):
                out("    %-9s " % key + "  ".join("%s=%s" % (m["name"], v)
                                                  for m, v in zip(mods, tr[key])))
            out("    sum before scaling = %s ; after = %s" % (
                tr["sum"], "  ".join("%s=%s" % (m["name"], v) for m, v in zip(mods, alpha))))
        recorded = list(alpha)
        cands = [i for i in range(len(mods)) if exe[i] and alpha[i] >= theta]
        checked = theta
        sel = None
        if not cands:
            theta = theta * decay
        else:
            best = max(alpha[i] for i in cands)
            tied = [i for i in cands if alpha[i] == best]
            if len(tied) > 1:
                out("  WARNING: exact tie at cycle %d among %s; picking first in file order"
                    % (k, [mods[i]["name"] for i in tied]))
            sel = tied[0]
            alpha[sel] = F(0)
            theta = theta0
        rows.append((recorded, checked, None if sel is None else mods[sel]["name"]))
        out("  k=%2d  %s  theta=%r  selected=%s" % (
            k, "  ".join("%s=%r" % (m["name"], float(a)) for m, a in zip(mods, recorded)),
            float(checked), None if sel is None else mods[sel]["name"]))
    return rows


def main():
    here = os.path.dirname(os.path.abspath(__file__))
    path = sys.argv[1] if len(sys.argv) > 1 else os.path.join(here, "..", "data", "four_modules.json")
    conditions, mods, goals, params = load(path)
    lines = []
    def out(s):
        print(s)
        lines.append(s)
    out("completed modules:")
    for m in mods:
        out("  %s pre=%s add=%s del=%s" % (m["name"], m["pre"], m["add"], m["del"]))
    cases = [
        ("case 1: state {A}, file priorities", {"A"}, None),
        ("case 2: state {A,B}, file priorities", {"A", "B"}, None),
        ("case 3: state {A}, deliver 0.2 guard 2.0 keep_a 3.0", {"A"},
         {"deliver": F("0.2"), "guard": F("2.0"), "keep_a": F("3.0")}),
    ]
    tables = []
    for title, true_set, prios in cases:
        g = [dict(x) for x in goals]
        if prios:
            for x in g:
                x["priority"] = prios[x["name"]]
        out(title + "  (priorities: %s)" % ", ".join("%s=%s" % (x["name"], x["priority"]) for x in g))
        tables.append((title, run(conditions, mods, g, params, true_set, 12, out)))
    out("")
    out("C++ table form: {{%s}, theta, selected}" % ", ".join("a_" + m["name"] for m in mods))
    for title, rows in tables:
        out("// " + title)
        for recorded, checked, sel in rows:
            out("{{%s}, %r, %s}," % (", ".join(repr(float(a)) for a in recorded), float(checked),
                                     "nullptr" if sel is None else '"%s"' % sel))


if __name__ == "__main__":
    main()
