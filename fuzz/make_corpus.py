#!/usr/bin/env python3
"""Writes fuzz/corpus/<harness>/, the seed corpora, from examples/, tests/data and inputs
the tests use (rejections in tests/cli/validation_test.cpp, tests/sim/*_test.cpp,
tests/api/router_test.cpp, tests/bridge/rosbridge_test.cpp, tests/cli/spread_test.cpp).
Run from anywhere; it replaces the directories. A few dozen small files per harness."""
import copy
import hashlib
import json
import pathlib
import re
import shutil

root = pathlib.Path(__file__).resolve().parent.parent
out = root / "fuzz" / "corpus"


def write(harness, items):
    d = out / harness
    shutil.rmtree(d, ignore_errors=True)
    d.mkdir(parents=True)
    for name, data in items:
        if isinstance(data, str):
            data = data.encode()
        (d / name).write_bytes(data)


def dumps(doc):
    return json.dumps(doc, separators=(",", ":"))


def patched(doc, patch):
    """The document with the test's change: a key set, or removed when null (a merge patch)."""
    d = copy.deepcopy(doc)
    for k, v in patch.items():
        if v is None:
            d.pop(k, None)
        else:
            d[k] = v
    return d


# ---- networks ----
nets = [("ex_" + p.stem, p.read_text()) for p in sorted((root / "examples/networks").glob("*.json"))]
nets.append(("four_modules", (root / "tests/data/four_modules.json").read_text()))
nav = json.loads((root / "examples/networks/navigation.json").read_text())


def nav_with(f):
    d = copy.deepcopy(nav)
    f(d)
    return dumps(d)


nets += [
    ("dup_module", nav_with(lambda d: d["modules"][1].update(name=d["modules"][0]["name"]))),
    ("dup_condition", nav_with(lambda d: d["conditions"].__setitem__(1, d["conditions"][0]))),
    ("contradiction_pre", nav_with(lambda d: d["modules"][1]["pre"].append("!Enemy"))),
    ("negative_priority", nav_with(lambda d: d["goals"][0].update(priority=-0.5))),
    ("huge_priority", nav_with(lambda d: d["goals"][0].update(priority=1e307))),
    ("string_priority", nav_with(lambda d: d["goals"][0].update(priority="high"))),
    ("empty_name", nav_with(lambda d: d["modules"][0].update(name=""))),
    ("pre_string", nav_with(lambda d: d["modules"][0].update(pre="!AtTarget"))),
    ("no_modules", nav_with(lambda d: d.update(modules=[]))),
    ("no_goals", nav_with(lambda d: d.pop("goals"))),
    ("zero_theta", nav_with(lambda d: d.setdefault("params", {}).update(theta=0))),
    ("theta_decay_one", nav_with(lambda d: d.setdefault("params", {}).update(theta_decay=1.0))),
    ("huge_zeta", nav_with(lambda d: d.setdefault("params", {}).update(zeta=1e300))),
    ("all_params", nav_with(lambda d: d.update(params={"pi": 20, "theta": 45, "phi": 20, "zeta": 70, "delta": 50,
                                                      "omega": 0.1, "theta_decay": 0.1}))),
    ("array", "[1,2]"),
    ("truncated", '{"name": "navigation",\n  "conditions": ['),
    ("yaml", "name: navigation\nconditions: [A]\n"),
    ("empty", ""),
    ("nan", '{"name":"n","conditions":["A"],"modules":[{"name":"M","pre":[],"add":["A"]}],'
            '"goals":[{"name":"g","literal":"A","priority":NaN}]}'),
    ("inf", '{"name":"n","conditions":["A"],"modules":[{"name":"M","pre":[],"add":["A"]}],'
            '"goals":[{"name":"g","literal":"A","priority":1e999}]}'),
    ("minimal", '{"name":"n","conditions":["A"],"modules":[{"name":"M","pre":[],"add":["A"],"del":[]}],'
                '"goals":[{"name":"g","literal":"A"}]}'),
    # Continuous conditions (docs/algorithm.md §6), valid and not.
    ("sensed_threshold", nav_with(lambda d: d["conditions"].__setitem__(
        1, {"name": "Enemy", "sensor": "enemy_distance", "activator": {"kind": "threshold", "at": 5, "inverse": True}}))),
    ("sensed_boolean", nav_with(lambda d: d["conditions"].__setitem__(1, {"name": "Enemy", "sensor": "in_fire_range"}))),
    ("ramp_reversed", nav_with(lambda d: d["conditions"].__setitem__(
        1, {"name": "Enemy", "sensor": "s", "activator": {"kind": "ramp", "from": 8, "to": 3}}))),
    ("ramp_wide", nav_with(lambda d: d["conditions"].__setitem__(
        1, {"name": "Enemy", "sensor": "s", "activator": {"kind": "ramp", "from": -1e308, "to": 1e308}}))),
    ("unknown_activator", nav_with(lambda d: d["conditions"].__setitem__(
        1, {"name": "Enemy", "sensor": "s", "activator": {"kind": "sigmoid"}}))),
    ("executability", nav_with(lambda d: d.setdefault("params", {}).update(executability=0.05))),
]
write("network", nets)

# ---- maps ----
maps = [("ex_" + p.stem, p.read_text()) for p in sorted((root / "examples/maps").glob("*.json"))]
valid = {"name": "test", "start": {"x": 0, "y": 0}, "target": {"x": 20, "y": 0},
         "enemies": [{"position": {"x": 10, "y": 0}}]}
maps.append(("valid", dumps(valid)))
maps.append(("bare", '{"name": "bare", "start": {"x": 1, "y": 2}, "target": {"x": 5, "y": 2}}'))
map_test = (root / "tests/sim/map_test.cpp").read_text()
for i, m in enumerate(re.findall(r'BadMap\{R"\((.*?)\)"', map_test)):
    try:
        maps.append((f"bad_{i:02d}", dumps(patched(valid, json.loads(m)))))
    except json.JSONDecodeError:
        pass
maps.append(("inf_tick", '{"name":"m","start":{"x":0,"y":0},"target":{"x":9,"y":0},"tick":1e999}'))
maps.append(("neg_tick", '{"name":"m","start":{"x":0,"y":0},"target":{"x":9,"y":0},"tick":-1}'))
write("map", maps)

# ---- symbolic worlds ----
worlds = [("ex_" + p.stem, p.read_text()) for p in sorted((root / "examples/worlds").glob("*.json"))]
door = {"kind": "symbolic", "name": "door", "tick": 0.5, "horizon": 10, "idle_time": 1,
        "modules": [{"name": "Walk", "duration": 2, "success": 1}, {"name": "OpenDoor", "duration": 1, "success": 1}],
        "rewards": [{"goal": "open", "kind": "time"}, {"goal": "bells", "kind": "count", "target": 2}],
        "until": "horizon"}
worlds.append(("door", dumps(door)))
worlds.append(("door_events", dumps(patched(door, {"events": [{"name": "ring", "literal": "Bell", "rate": 1}]}))))
# Quantities (the world's sensors) and a module's changes; a world for navigation-continuous's
# sensed HealthLow, and one that tries to set it.
quantities = [{"name": "health", "initial": 1, "min": 0, "max": 1, "rate": -0.01}, {"name": "stock", "rate": 0.5}]
worlds.append(("door_quantities", dumps(patched(door, {
    "quantities": quantities,
    "modules": [{"name": "Walk", "duration": 2, "changes": {"health": -0.3, "stock": -1}}, {"name": "OpenDoor"}]}))))
worlds.append(("nav_quantities", dumps({"name": "nav", "horizon": 20, "quantities": quantities[:1],
                                        "modules": [{"name": "Hide", "changes": {"health": 0.2}}]})))
worlds.append(("nav_sets_sensed", dumps({"name": "nav", "horizon": 20, "quantities": quantities[:1],
                                         "initial": ["HealthLow"]})))
for i, patch in enumerate([{"modules": [{"name": "Walk"}, {"name": "Fly"}]}, {"tick": 20}, {"kind": "sim"},
                           {"until": 3}, {"horizon": None}, {"initial": ["Open", "!Open"]},
                           {"rewards": [{"goal": "open", "kind": "money"}]},
                           {"events": [{"name": "ring", "literal": "Bell", "rate": -1}]}]):
    worlds.append((f"bad_{i:02d}", dumps(patched(door, patch))))
worlds.append(("inf_horizon", '{"name": "door", "horizon": 1e999}'))
worlds.append(("array", "[]"))
write("world", worlds)

# ---- requests (fuzz/request_fuzz.cpp's format) ----
JSON = "Content-Type: application/json\n"
agent = {"name": "scout", "network": "navigation", "learner": "san-rl", "world": {"kind": "sim", "map": "paper"},
         "seed": 2002}
create = "POST /v1/agents\n" + JSON + "\n" + dumps(agent)


def then(*requests):
    return "\n===\n".join((create,) + requests)


reqs = [
    ("health", "GET /v1/health\n\n"),
    ("ready", "GET /v1/health/ready\n\n"),
    ("networks", "GET /v1/networks\n\n"),
    ("maps", "GET /v1/maps/paper\n\n"),
    ("create", create),
    ("token", "token\n" + "POST /v1/agents\n" + JSON + "Authorization: Bearer s3cret-token\n\n" + dumps(agent)),
    ("token_wrong", "token\n" + "POST /v1/agents\n" + JSON + "Authorization: Basic s3cret-token\n\n" + dumps(agent)),
    ("priorities", then("PUT /v1/agents/1/priorities\n" + JSON + '\n{"stay_safe":1.5}', "GET /v1/agents/1\n\n")),
    ("priorities_bad", then("PUT /v1/agents/1/priorities\n" + JSON + '\n{"stay_safe": ')),
    ("priorities_nan", then("PUT /v1/agents/1/priorities\n" + JSON + '\n{"stay_safe":NaN}')),
    ("priorities_utf8", then(b"PUT /v1/agents/1/priorities\n".decode() + JSON + '\n{"stay_safe\udcff":1}')),
    ("run_train", then("POST /v1/agents/1/runs\n" + JSON + '\n{"mode":"train","episodes":2}',
                       "GET /v1/agents/1/episodes?limit=5\n\n", "GET /v1/agents/1/qtable\n\n")),
    ("run_test", then("POST /v1/agents/1/runs\n" + JSON + '\n{"mode":"test","episodes":2,"pace":"max"}',
                      "GET /v1/agents/1/runs/1\n\n", "GET /v1/agents/1/policy\n\n")),
    ("run_bad", then("POST /v1/agents/1/runs?episodes=5\n" + JSON + '\n{"mode":"play","episodes":1}')),
    ("world_put", then("PUT /v1/agents/1/world\n" + JSON + '\n{"kind":"sim","map":"fig6"}')),
    ("world_bad", then("PUT /v1/agents/1/world\n" + JSON + '\n{"kind":"sim","map":"paper","tick":-1}')),
    ("delete", then("DELETE /v1/agents/1\n\n", "GET /v1/agents\n\n")),
    ("paging", then("GET /v1/agents/1/runs?offset=-1\n\n", "GET /v1/agents/1/episodes?limit=1&limit=2\n\n")),
    ("method", then("PATCH /v1/agents/1\n" + JSON + "\n{}")),
    ("stream", then("GET /v1/agents/1/stream?types=tick&tick_hz=5\n\n")),
    ("etag", "GET /\nIf-None-Match: *\n\n"),
    ("bad_target", "GET /v1/agents/1 2\n\n"),
    ("utf8_target", "GET /v1/networks/%ff\n\n"),
    ("media", then("PUT /v1/agents/1/priorities\nContent-Type: text/plain\n\n{\"stay_safe\":1.2}")),
    ("symbolic", "POST /v1/agents\n" + JSON + '\n{"network":"office","learner":"san-rl",'
                 '"world":{"kind":"symbolic","domain":"office"}}'),
    ("symbolic_inline", "POST /v1/agents\n" + JSON + '\n' + dumps(
        {"network": "office", "learner": "q-learning", "world": json.loads((root / "examples/worlds/office.json").read_text())})),
    ("mismatch", "POST /v1/agents\n" + JSON + '\n{"network":"navigation","learner":"san-rl",'
                 '"world":{"kind":"symbolic","domain":"office"}}'),
    ("robot", "POST /v1/agents\n" + JSON + '\n{"network":"navigation","learner":"san-rl","world":{"kind":"robot"}}'),
    ("put_network", "POST /v1/networks\n" + JSON + "\n" + (root / "tests/data/four_modules.json").read_text()),
    ("put_map", "POST /v1/maps\n" + JSON + '\n{"name":"m","start":{"x":0,"y":0},"target":{"x":9,"y":0}}'),
    ("put_map_bad", "POST /v1/maps\n" + JSON + '\n{"name":"m","start":{"x":0,"y":0},"target":{"x":9,"y":0},"tick":-1}'),
    ("params", "POST /v1/agents\n" + JSON + "\n" + dumps(dict(agent, params={"theta_decay": 1.5}))),
    ("seed", "POST /v1/agents\n" + JSON + "\n" + dumps(dict(agent, seed=18446744073709551615))),
    ("metrics", "GET /metrics\n\n"),
]
write("request", [(n, r.encode("utf-8", "surrogateescape")) for n, r in reqs])

# ---- rosbridge frames ----
odom1 = {"header": {"stamp": {"secs": 5, "nsecs": 500}},
         "pose": {"pose": {"position": {"x": 1, "y": 2, "z": 0}, "orientation": {"x": 0, "y": 0, "z": 0.7071, "w": 0.7071}}},
         "twist": {"twist": {"linear": {"x": 0.5, "y": 0, "z": 0}, "angular": {"x": 0, "y": 0, "z": 0.1}}}}
odom2 = copy.deepcopy(odom1)
odom2["header"]["stamp"] = {"sec": 5, "nanosec": 999999999}
poses = {"header": {"stamp": {"sec": 1, "nanosec": 0}}, "poses": [{"position": {"x": 3, "y": 4, "z": 0},
                                                                  "orientation": {"x": 0, "y": 0, "z": 0, "w": 1}}]}
frames = [
    ("publish_empty", {"op": "publish", "topic": "/a", "msg": {}}),
    ("odom_ros1", {"op": "publish", "topic": "/odom", "msg": odom1}),
    ("odom_ros2", {"op": "publish", "topic": "/odom", "msg": odom2}),
    ("odom_bad", {"op": "publish", "topic": "/odom", "msg": {"pose": {"pose": {"position": {"x": "1"}}}}}),
    ("poses", {"op": "publish", "topic": "/enemies", "msg": poses}),
    ("health", {"op": "publish", "topic": "/health", "msg": {"data": 0.75}}),
    ("twist", {"op": "publish", "topic": "/cmd_vel", "msg": {"linear": {"x": 0.5, "y": 0, "z": 0},
                                                             "angular": {"x": 0, "y": 0, "z": -0.3}}}),
    ("advertise", {"op": "advertise", "topic": "/cmd_vel", "type": "geometry_msgs/Twist", "id": "a1"}),
    ("advertise_ros2", {"op": "advertise", "topic": "/cmd_vel", "type": "geometry_msgs/msg/Twist"}),
    ("subscribe", {"op": "subscribe", "topic": "/odom", "type": "nav_msgs/Odometry", "throttle_rate": 50,
                   "queue_length": 1, "id": "s1"}),
    ("unsubscribe", {"op": "unsubscribe", "topic": "/odom", "id": "s1"}),
    ("unadvertise", {"op": "unadvertise", "topic": "/cmd_vel"}),
    ("call_service", {"op": "call_service", "service": "/reset", "args": {"seed": 7}, "id": "c1"}),
    ("service_response", {"op": "service_response", "service": "/reset", "id": "c1", "values": {}, "result": True}),
    ("service_failed", {"op": "service_response", "service": "/reset", "id": "c1", "values": "no", "result": False}),
    ("status", {"op": "status", "level": "error", "msg": "Unknown operation", "id": "x"}),
    ("fragment", {"op": "fragment", "id": "f", "data": "{", "num": 0, "total": 2}),
    ("no_op", {"topic": "/a"}),
    ("op_number", {"op": 3}),
]
raw = [("not_json", "publish /odom"), ("array", "[1]"), ("empty", ""), ("nan", '{"op":"publish","msg":{"data":NaN}}'),
       ("huge", '{"op":"publish","topic":"/health","msg":{"data":1e999}}')]
write("rosbridge", [(n, dumps(f)) for n, f in frames] + raw)

# ---- sanrl spread --state, --priorities and --readings: "STATE\nPRIORITIES\nREADINGS" ----
spread = [
    ("enemy", "Enemy\n"), ("none", "\n"), ("enemy_priority", "Enemy\nreach_target=1.1"),
    ("safe", "Enemy\nstay_safe=1.1"), ("negated", "Enemy,!AtTarget\n"), ("four", "A\n"), ("four_ab", "A,B\n"),
    ("four_priorities", "A\ndeliver=0.2,guard=2,keep_a=3"), ("unknown", "Enemi\n"), ("contradiction", "Enemy,!Enemy\n"),
    ("unknown_goal", "Enemy\nspeed=2"), ("negative", "Enemy\nstay_safe=-1"), ("nan", "Enemy\nstay_safe=nan"),
    ("inf", "Enemy\nreach_target=inf"), ("huge", "Enemy\nreach_target=1e308,stay_safe=1e308"),
    ("word", "Enemy\nstay_safe=high"), ("no_value", "Enemy\nstay_safe"), ("office", "AtOffice,HandsFree\n"),
    ("office_priorities", "AtOffice\ndeliver_mail=2,empty_trash=0.5"), ("spaces", " Enemy , AtTarget \n stay_safe = 1 "),
    ("empty_item", "Enemy,,\nstay_safe=1,,"), ("c0", "c0\n"),
    ("truths", "Enemy=0.6,AtTarget=0\nreach_target=1.1"), ("truth_negated", "!Enemy=0.3\n"),
    ("truth_range", "Enemy=1.5\n"), ("truth_twice", "Enemy=0.5,Enemy\n"),
    ("readings", "\n\nenemy_distance=5.5,health=0.2,in_fire_range=1"), ("reading_word", "\n\nhealth=low"),
    ("reading_unknown", "Enemy\n\nbattery=0.5"),
]
write("spread", spread)
for h in sorted(p.name for p in out.iterdir()):
    print(h, len(list((out / h).iterdir())))
