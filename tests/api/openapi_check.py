#!/usr/bin/env python3
"""Structural check of api/openapi.yaml against the v1 contract (python3 standard library only).

    python3 tests/api/openapi_check.py [path/to/openapi.yaml]

No YAML library is assumed (PyYAML is not installed on the project's machines), so the file
is read by the small block-YAML reader below. It understands exactly the subset the spec is
written in (block mappings and sequences, one-line flow collections, plain and quoted scalars,
`|` literal blocks, comments) and fails loudly on anything else (anchors, aliases, tags,
folded blocks, multi-line plain scalars), so it can never misread the file silently. When
PyYAML happens to be importable, the reader's result is also compared with yaml.safe_load.

What is checked: the OpenAPI version; every path of the contract with exactly its methods and
exactly its status codes; operation ids, path parameters, request bodies (JSON only, with 400,
413, 415), security (state-changing operations carry the optional bearer token and 401, reads
need none), that every 4xx answer is the shared Error schema, that every $ref resolves, that
every example validates against its schema, the stream frames and the metric names.
Prints one line per failure and ends with `openapi_check: N passed, M failed`; exit status 1
on any failure.
"""
from __future__ import annotations

import json
import math
import os
import re
import sys

# --------------------------------------------------------------------------- YAML subset


class YamlError(Exception):
    pass


_INT = re.compile(r"^[-+]?(0|[1-9][0-9]*)$")
_FLOAT = re.compile(r"^[-+]?(\.[0-9]+|[0-9]+(\.[0-9]*)?)([eE][-+]?[0-9]+)?$")


def _plain_scalar(text: str, where: str):
    if text == "" or text in ("~", "null", "Null", "NULL"):
        return None
    if text in ("true", "True", "TRUE"):
        return True
    if text in ("false", "False", "FALSE"):
        return False
    if text.lower() in ("yes", "no", "on", "off"):
        raise YamlError(f"{where}: ambiguous plain scalar {text!r} (YAML 1.1 reads it as a boolean): quote it")
    if text[0] in "&*!%@`|>?":
        raise YamlError(f"{where}: unsupported YAML construct at {text!r}")
    if _INT.match(text):
        return int(text)
    if _FLOAT.match(text) and any(c.isdigit() for c in text):
        if "e" in text.lower():
            raise YamlError(f"{where}: write {text!r} without an exponent (YAML 1.1 and 1.2 read it differently)")
        return float(text)
    if text in (".inf", ".Inf", "-.inf", ".nan", ".NaN"):
        raise YamlError(f"{where}: special float {text!r} not supported")
    return text


def _strip_comment(line: str) -> str:
    """Removes a `#` comment that is outside quotes and preceded by whitespace (or starts the line)."""
    quote = None
    i = 0
    while i < len(line):
        c = line[i]
        if quote == "'":
            if c == "'":
                if i + 1 < len(line) and line[i + 1] == "'":
                    i += 1
                else:
                    quote = None
        elif quote == '"':
            if c == "\\":
                i += 1
            elif c == '"':
                quote = None
        elif c in "'\"" and (i == 0 or line[i - 1] in " \t[{,:-"):
            quote = c
        elif c == "#" and (i == 0 or line[i - 1] in " \t"):
            return line[:i].rstrip()
        i += 1
    if quote:
        raise YamlError(f"unterminated {quote} quote in {line.strip()!r}")
    return line.rstrip()


def _quoted(text: str, i: int, where: str):
    """Reads a quoted scalar starting at text[i]; returns (value, index after it)."""
    q = text[i]
    out = []
    i += 1
    while i < len(text):
        c = text[i]
        if q == "'":
            if c == "'":
                if i + 1 < len(text) and text[i + 1] == "'":
                    out.append("'")
                    i += 2
                    continue
                return "".join(out), i + 1
            out.append(c)
        else:
            if c == '"':
                return "".join(out), i + 1
            if c == "\\":
                i += 1
                esc = text[i] if i < len(text) else ""
                simple = {"n": "\n", "t": "\t", '"': '"', "\\": "\\", "/": "/", "0": "\0", "r": "\r", " ": " "}
                if esc in simple:
                    out.append(simple[esc])
                elif esc == "u":
                    out.append(chr(int(text[i + 1:i + 5], 16)))
                    i += 4
                else:
                    raise YamlError(f"{where}: unsupported escape \\{esc}")
            else:
                out.append(c)
        i += 1
    raise YamlError(f"{where}: unterminated quoted scalar")


def _scalar(text: str, where: str):
    text = text.strip()
    if text and text[0] in "'\"":
        value, end = _quoted(text, 0, where)
        if text[end:].strip():
            raise YamlError(f"{where}: text after a quoted scalar: {text!r}")
        return value
    return _plain_scalar(text, where)


def _flow(text: str, where: str):
    """Parses a one-line flow collection ([...] or {...}); returns the value."""
    pos = 0

    def skip():
        nonlocal pos
        while pos < len(text) and text[pos] in " \t":
            pos += 1

    def item(stops: str):
        nonlocal pos
        skip()
        if pos >= len(text):
            raise YamlError(f"{where}: unterminated flow collection")
        c = text[pos]
        if c == "[":
            pos += 1
            out = []
            skip()
            if text[pos:pos + 1] == "]":
                pos += 1
                return out
            while True:
                out.append(item(",]"))
                skip()
                c = text[pos:pos + 1]
                pos += 1
                if c == "]":
                    return out
                if c != ",":
                    raise YamlError(f"{where}: expected , or ] in {text!r}")
        if c == "{":
            pos += 1
            out = {}
            skip()
            if text[pos:pos + 1] == "}":
                pos += 1
                return out
            while True:
                key = item(":")
                skip()
                if text[pos:pos + 1] != ":":
                    raise YamlError(f"{where}: expected : in flow mapping {text!r}")
                pos += 1
                if not isinstance(key, str):
                    key = str(key)
                if key in out:
                    raise YamlError(f"{where}: duplicate key {key!r}")
                out[key] = item(",}")
                skip()
                c = text[pos:pos + 1]
                pos += 1
                if c == "}":
                    return out
                if c != ",":
                    raise YamlError(f"{where}: expected , or }} in {text!r}")
        if c in "'\"":
            value, pos = _quoted(text, pos, where)
            return value
        start = pos
        while pos < len(text) and text[pos] not in stops and text[pos] not in "[]{}":
            if text[pos] == ":" and ":" not in stops:
                break
            pos += 1
        return _plain_scalar(text[start:pos].strip(), where)

    value = item("")
    skip()
    if pos != len(text):
        raise YamlError(f"{where}: text after a flow collection: {text!r}")
    return value


def _split_key(content: str, where: str):
    """`key: rest` or `key:` -> (key, rest); None when content is not a mapping entry."""
    if content[0] in "'\"":
        key, end = _quoted(content, 0, where)
        rest = content[end:]
        if rest == ":" or rest.startswith(": "):
            return key, rest[1:].strip()
        return None
    if content[0] in "[{":
        return None
    m = re.match(r"^([^\s:#][^:#]*?|[^\s:#]):(\s+(.*))?$", content)
    if not m:
        return None
    return m.group(1).rstrip(), (m.group(3) or "").strip()


class _Reader:
    def __init__(self, text: str):
        for n, raw in enumerate(text.split("\n"), 1):
            if "\t" in raw[: len(raw) - len(raw.lstrip())]:
                raise YamlError(f"line {n}: tab in indentation")
        self.raw = text.split("\n")
        self.lines = []  # (line number, indent, content) of the significant lines
        self.block = {}  # index into lines -> raw lines of a literal block scalar following it
        i = 0
        while i < len(self.raw):
            raw = self.raw[i]
            n = i + 1
            if raw.strip() in ("---",) and not self.lines:
                i += 1
                continue
            content = _strip_comment(raw)
            if not content.strip():
                i += 1
                continue
            indent = len(content) - len(content.lstrip(" "))
            self.lines.append((n, indent, content.strip()))
            i += 1
            if re.search(r"(^|:\s|^-\s)\|[-+]?$", content.strip()) or re.search(r":\s+\|[-+]?$", content):
                # The literal block: every following line that is blank or indented deeper.
                body = []
                while i < len(self.raw):
                    nxt = self.raw[i]
                    if nxt.strip() and len(nxt) - len(nxt.lstrip(" ")) <= indent:
                        break
                    body.append(nxt)
                    i += 1
                self.block[len(self.lines) - 1] = body
        self.pos = 0

    def where(self, k=None):
        k = self.pos if k is None else k
        return f"line {self.lines[k][0]}" if k < len(self.lines) else "end of file"

    def literal(self, k: int, style: str):
        body = self.block.get(k, [])
        while body and not body[-1].strip():
            body.pop()
        nonblank = [b for b in body if b.strip()]
        if not nonblank:
            return ""
        ind = min(len(b) - len(b.lstrip(" ")) for b in nonblank)
        text = "\n".join(b[ind:] if b.strip() else "" for b in body)
        return text if style == "|-" else text + "\n"

    def value(self, rest: str, k: int, indent: int):
        """The value after `key:` (or `- `) on line k whose key sits at `indent`."""
        where = self.where(k)
        if rest in ("|", "|-"):
            return self.literal(k, rest)
        if rest.startswith(">") or rest in ("|+",):
            raise YamlError(f"{where}: block scalar style {rest!r} not supported (use |)")
        if rest == "":
            if self.pos < len(self.lines):
                _, ind, content = self.lines[self.pos]
                if ind > indent or (ind == indent and (content == "-" or content.startswith("- "))):
                    return self.node(ind)
            return None
        if rest[0] in "[{":
            return _flow(rest, where)
        if rest[0] in "&*!":
            raise YamlError(f"{where}: anchors, aliases and tags are not supported")
        v = _scalar(rest, where)
        if self.pos < len(self.lines) and self.lines[self.pos][1] > indent:
            raise YamlError(f"{self.where()}: unexpected deeper line (multi-line plain scalars are not supported)")
        return v

    def node(self, indent: int):
        _, ind, content = self.lines[self.pos]
        if ind != indent:
            raise YamlError(f"{self.where()}: bad indentation")
        if content == "-" or content.startswith("- "):
            return self.sequence(indent)
        return self.mapping(indent, None)

    def sequence(self, indent: int):
        out = []
        while self.pos < len(self.lines):
            n, ind, content = self.lines[self.pos]
            if ind < indent:
                break
            if ind > indent:
                raise YamlError(f"line {n}: bad indentation in a sequence")
            if not (content == "-" or content.startswith("- ")):
                break
            k = self.pos
            item = content[1:].strip()
            self.pos += 1
            if item == "":
                out.append(self.value("", k, indent))
                continue
            if item == "-" or item.startswith("- "):
                # `- - x`: a nested sequence whose dashes sit two columns in.
                self.lines[k] = (n, indent + 2, item)
                self.pos = k
                out.append(self.sequence(indent + 2))
                continue
            entry = _split_key(item, self.where(k)) if item[0] not in "[{" else None
            if entry is not None:
                # `- key: value` opens a mapping whose keys sit two columns in.
                out.append(self.mapping(indent + 2, (entry, k)))
            else:
                out.append(self.value(item, k, indent))
        return out

    def mapping(self, indent: int, first):
        out = {}

        def put(key, rest, k):
            if key in out:
                raise YamlError(f"{self.where(k)}: duplicate key {key!r}")
            out[key] = self.value(rest, k, indent)

        if first is not None:
            (key, rest), k = first
            put(key, rest, k)
        while self.pos < len(self.lines):
            n, ind, content = self.lines[self.pos]
            if ind < indent:
                break
            if ind > indent:
                raise YamlError(f"line {n}: bad indentation in a mapping")
            if content == "-" or content.startswith("- "):
                break
            entry = _split_key(content, f"line {n}")
            if entry is None:
                raise YamlError(f"line {n}: expected `key: value`, got {content!r}")
            k = self.pos
            self.pos += 1
            put(entry[0], entry[1], k)
        return out


def load_yaml(text: str):
    r = _Reader(text)
    if not r.lines:
        return None
    doc = r.node(r.lines[0][1])
    if r.pos != len(r.lines):
        raise YamlError(f"{r.where()}: unexpected content after the document")
    return doc


# --------------------------------------------------------------------------- the contract

# path -> method -> the exact status codes it documents.
EXPECTED = {
    "/v1/health": {"get": {"200"}},
    "/v1/health/live": {"get": {"200"}},
    "/v1/health/ready": {"get": {"200", "503"}},
    "/v1/networks": {"get": {"200"}, "post": {"201", "400", "401", "409", "413", "415", "422"}},
    "/v1/networks/{name}": {"get": {"200", "404"}, "put": {"200", "400", "401", "404", "409", "413", "415", "422"}},
    "/v1/networks/validate": {"post": {"200", "400", "413", "415", "422"}},
    "/v1/networks/spread": {"post": {"200", "400", "404", "413", "415", "422", "503"}},
    "/v1/networks/policy": {"post": {"200", "400", "404", "413", "415", "422", "503"}},
    "/v1/maps": {"get": {"200"}, "post": {"201", "400", "401", "409", "413", "415", "422"}},
    "/v1/maps/{name}": {"get": {"200", "404"}},
    "/v1/agents": {"get": {"200", "400"}, "post": {"201", "400", "401", "404", "413", "415", "422"}},
    "/v1/agents/{id}": {"get": {"200", "404"}, "delete": {"204", "401", "404", "409"}},
    "/v1/agents/{id}/priorities": {
        "get": {"200", "404"},
        "put": {"200", "400", "401", "404", "413", "415"},
    },
    "/v1/agents/{id}/world": {"put": {"200", "400", "401", "404", "409", "413", "415", "422"}},
    "/v1/agents/{id}/runs": {"get": {"200", "400", "404"}, "post": {"202", "400", "401", "404", "409", "413", "415", "503"}},
    "/v1/agents/{id}/runs/{run}": {"get": {"200", "404"}, "delete": {"202", "401", "404"}},
    "/v1/agents/{id}/episodes": {"get": {"200", "400", "404"}},
    "/v1/agents/{id}/qtable": {"get": {"200", "404"}},
    "/v1/agents/{id}/policy": {"get": {"200", "404", "503"}},
    "/v1/agents/{id}/stream": {"get": {"101", "400", "404", "426"}},
    "/metrics": {"get": {"200"}},
}

# POSTs that compute from their body and store nothing: no token, no 401.
READ_ONLY_POSTS = {("/v1/networks/validate", "post"), ("/v1/networks/spread", "post"), ("/v1/networks/policy", "post")}

# The schema each success answer (and request body) must be.
SUCCESS_SCHEMA = {
    ("/v1/health", "get"): "Health",
    ("/v1/networks", "get"): "NetworkList",
    ("/v1/networks", "post"): "NetworkEntry",
    ("/v1/networks/{name}", "get"): "NetworkEntry",
    ("/v1/networks/{name}", "put"): "NetworkEntry",
    ("/v1/networks/validate", "post"): "NetworkValid",
    ("/v1/networks/spread", "post"): "SpreadTrace",
    ("/v1/networks/policy", "post"): "NetworkPolicy",
    ("/v1/maps", "get"): "MapList",
    ("/v1/maps", "post"): "MapEntry",
    ("/v1/maps/{name}", "get"): "MapEntry",
    ("/v1/agents", "get"): "AgentList",
    ("/v1/agents", "post"): "Agent",
    ("/v1/agents/{id}", "get"): "Agent",
    ("/v1/agents/{id}/priorities", "get"): "Priorities",
    ("/v1/agents/{id}/priorities", "put"): "Priorities",
    ("/v1/agents/{id}/world", "put"): "Agent",
    ("/v1/agents/{id}/runs", "get"): "RunList",
    ("/v1/agents/{id}/runs", "post"): "Run",
    ("/v1/agents/{id}/runs/{run}", "get"): "Run",
    ("/v1/agents/{id}/runs/{run}", "delete"): "Run",
    ("/v1/agents/{id}/episodes", "get"): "EpisodeList",
    ("/v1/agents/{id}/qtable", "get"): "QTable",
    ("/v1/agents/{id}/policy", "get"): "Policy",
}
REQUEST_SCHEMA = {
    ("/v1/networks", "post"): "NetworkDocument",
    ("/v1/networks/{name}", "put"): "NetworkDocument",
    ("/v1/networks/validate", "post"): "NetworkDocument",
    ("/v1/networks/spread", "post"): "SpreadRequest",
    ("/v1/networks/policy", "post"): "NetworkPolicyRequest",
    ("/v1/maps", "post"): "MapDocument",
    ("/v1/agents", "post"): "CreateAgentRequest",
    ("/v1/agents/{id}/priorities", "put"): "Priorities",
    ("/v1/agents/{id}/world", "put"): "World",
    ("/v1/agents/{id}/runs", "post"): "RunRequest",
}

# schema -> the exact properties it has (required ones marked by the REQUIRED set below).
PROPERTIES = {
    "Health": ["status", "database", "replica", "version", "agents", "active_runs"],
    "NetworkEntry": ["name", "builtin", "network"],
    "NetworkValid": ["valid", "network"],
    "SpreadRequest": ["network", "state", "priorities", "cycles", "seed"],
    "SpreadTrace": ["cycles"],
    "NetworkPolicyRequest": ["network", "priorities", "seed"],
    "NetworkPolicy": ["network", "priorities", "conditions", "complete", "cycle_bound", "policy"],
    "MapEntry": ["name", "builtin", "map"],
    "NetworkDocument": ["name", "conditions", "modules", "goals", "params"],
    "ModuleDocument": ["name", "pre", "add", "del"],
    "GoalDocument": ["name", "literal", "priority"],
    "SpreadingParamsInput": ["pi", "theta", "phi", "zeta", "delta", "omega", "theta_decay", "executability",
                             "truth_step", "decision_period"],
    "SpreadingParams": ["pi", "theta", "phi", "zeta", "delta", "omega", "theta_decay", "executability",
                             "truth_step", "decision_period"],
    "MapDocument": ["name", "start", "heading", "target", "target_radius", "enemies", "robot", "tick",
                    "time_limit", "idle_time"],
    "Map": ["name", "start", "heading", "target", "target_radius", "enemies", "robot", "tick", "time_limit",
            "idle_time"],
    "EnemyDocument": ["position", "fire_range", "fire_interval", "hit_k", "hit_p_max"],
    "RobotParamsDocument": ["speed", "max_turn_rate", "sensor_range", "hit_damage", "hit_slowdown", "hide_beta"],
    "CreateAgentRequest": ["name", "network", "learner", "world", "params", "seed", "priorities"],
    "LearnerParamsInput": ["gamma", "alpha", "epsilon", "alpha_min", "trust", "margin", "confidence", "first_visit",
                           "centre", "fallback", "executable_max", "hold_goals", "reward_to_go", "hold_choice",
                           "balanced_exploration", "values", "pi", "theta", "phi", "zeta", "delta", "omega",
                           "theta_decay", "executability", "truth_step", "decision_period"],
    "AgentParams": ["gamma", "alpha", "epsilon", "pi", "theta", "phi", "zeta", "delta", "omega", "theta_decay",
                    "executability", "truth_step", "decision_period"],
    "Agent": ["id", "name", "network", "learner", "world", "params", "seed", "priorities", "episodes", "run",
              "link", "created_at"],
    "RunRequest": ["mode", "episodes", "pace"],
    "Run": ["id", "agent_id", "mode", "pace", "episodes", "completed", "status", "error", "created_at",
            "finished_at"],
    "Episode": ["index", "run_id", "mode", "reward", "components", "outcome", "duration", "priorities", "decisions",
                "wasted_decisions", "ticks"],
    "EpisodeList": ["total", "offset", "limit", "items"],
    "RunList": ["total", "offset", "limit", "items"],
    "AgentList": ["total", "offset", "limit", "items"],
    "QTable": ["learner", "modules", "goals", "priorities", "values", "weights", "entries"],
    "LinearWeights": ["features", "modules"],
    "PolicySample": ["readings", "truths", "values", "module"],
    "QEntry": ["state", "module", "value", "visits", "values"],
    "Policy": ["priorities", "policy", "samples"],
    "PolicyEntry": ["state", "module"],
    "TickFrame": ["type", "agent_id", "wall_time", "episode", "time", "world", "domain", "achieved", "pose", "health",
                  "speed_factor", "enemies", "conditions", "readings", "behaviour", "shots", "hits", "paused", "ages",
                  "action"],
    "SymbolicWorld": ["kind", "domain", "name", "tick", "horizon", "idle_time", "initial", "quantities", "modules",
                      "events", "rewards", "until"],
    "SymbolicModule": ["name", "duration", "success", "effects", "changes"],
    "SymbolicQuantity": ["name", "initial", "min", "max", "rate"],
    "SymbolicEvent": ["name", "literal", "rate"],
    "SymbolicReward": ["goal", "kind", "target"],
    "DecisionFrame": ["type", "agent_id", "wall_time", "episode", "time", "state", "activation", "module", "explored",
                      "executable", "threshold"],
    "EpisodeFrame": ["type", "agent_id", "wall_time", "episode", "run_id", "mode", "reward", "components", "outcome", "duration",
                     "decisions", "priorities"],
    "PrioritiesFrame": ["type", "agent_id", "wall_time", "priorities"],
    "RunFrame": ["type", "agent_id", "wall_time", "run"],
    "LinkFrame": ["type", "agent_id", "wall_time", "url", "state", "error", "connects", "since"],
    "RobotWorld": ["kind", "url", "domain", "conditions", "modules", "rewards", "tick", "horizon", "until", "clock",
                   "clock_max_age", "map", "topics", "sensors", "control_rate", "throttle_rate", "queue_length",
                   "odom_timeout", "cmd_vel", "reset_service", "reset_seed", "reset_timeout", "reconnect_min", "reconnect_max"],
    "RobotCondition": ["name", "topic", "type", "field", "predicate", "max_age"],
    "RobotModule": ["name", "kind", "action", "action_type", "goal", "service", "request", "topic", "type", "message",
                    "until", "timeout", "repeat", "stop"],
    "RobotSensor": ["name", "topic", "type", "field", "max_age"],
    "RobotLink": ["url", "state", "error", "connects", "since"],
}
# Input schemas whose listed required keys are exactly these (the rest optional).
REQUIRED = {
    "Health": {"status", "database", "version", "agents", "active_runs"},
    "NetworkDocument": {"name", "conditions", "modules", "goals"},
    "NetworkValid": {"valid", "network"},
    "SpreadRequest": {"network"},
    "SpreadTrace": {"cycles"},
    "NetworkPolicyRequest": {"network"},
    "NetworkPolicy": {"network", "priorities", "conditions", "complete", "cycle_bound", "policy"},
    "ModuleDocument": {"name", "pre", "add"},
    "GoalDocument": {"name", "literal"},
    "MapDocument": {"name", "start", "target"},
    "EnemyDocument": {"position"},
    "CreateAgentRequest": {"network", "learner", "world"},
    "RunRequest": {"mode", "episodes"},
    "SpreadingParamsInput": set(),
    "LearnerParamsInput": set(),
    "RobotParamsDocument": set(),
    "RobotWorld": {"kind", "url"},
    "RobotSensor": {"name", "topic", "type"},
    "RobotCondition": {"name"},
    "RobotModule": {"name"},
    # Fields of one world only (sim: speed_factor, shots, hits; robot: paused; both: pose, health,
    # enemies; symbolic: domain, achieved) are optional.
    "TickFrame": {"type", "agent_id", "wall_time", "episode", "time", "world", "conditions", "behaviour"},
    "SymbolicWorld": {"kind"},
    "SymbolicModule": {"name"},
    "SymbolicQuantity": {"name"},
    "SymbolicEvent": {"name", "literal", "rate"},
    "SymbolicReward": {"goal", "kind"},
    # Per-goal values (goals, priorities, values) only for san-rl-vector and san-rl-consistent agents.
    "QTable": {"learner", "modules", "entries"},
    "QEntry": {"state", "module", "value", "visits"},
    # samples only for a continuous network or a linear agent.
    "Policy": {"priorities", "policy"},
}
ENUMS = {
    "Learner": ["san-rl-consistent", "san-rl", "q-learning", "san-rl-vector"],
    "Mode": ["train", "test"],
    "Pace": ["max", "realtime"],
    "Outcome": ["reached", "dead", "timeout", "achieved", "horizon"],
    "RunStatus": ["queued", "running", "completed", "cancelled", "interrupted", "failed"],
}
FRAMES = {"tick": "TickFrame", "decision": "DecisionFrame", "episode": "EpisodeFrame", "episodes": "EpisodesFrame",
          "priorities": "PrioritiesFrame", "run": "RunFrame", "link": "LinkFrame"}
METRICS = ["sanrl_http_requests_total", "sanrl_http_request_duration_seconds", "sanrl_episodes_total",
           "sanrl_websocket_clients", "sanrl_stream_frames_total", "sanrl_stream_clients_closed_total",
           "sanrl_db_write_duration_seconds",
           "sanrl_bridge_frames_refused_total", "sanrl_bridge_connects_total", "sanrl_bridge_command_latency_seconds"]
METHODS = {"get", "put", "post", "delete", "options", "head", "patch", "trace"}
BODY_STATUSES = {"400", "413", "415"}
# The error codes each status may carry.
STATUS_CODES = {"400": {"invalid_json", "bad_request"}, "401": {"unauthorized"}, "404": {"not_found"},
                "409": {"conflict"}, "413": {"payload_too_large"}, "415": {"unsupported_media_type"},
                "422": {"invalid_document"}, "426": {"upgrade_required"}, "503": {"unavailable"}}

# --------------------------------------------------------------------------- helpers


class Check:
    def __init__(self):
        self.passed = 0
        self.failures = []

    def __call__(self, ok: bool, what: str):
        if ok:
            self.passed += 1
        else:
            self.failures.append(what)
        return ok


def pointer(doc, ref: str):
    if not ref.startswith("#/"):
        raise KeyError(ref)
    node = doc
    for part in ref[2:].split("/"):
        part = part.replace("~1", "/").replace("~0", "~")
        if isinstance(node, list):
            node = node[int(part)]
        else:
            node = node[part]
    return node


def deref(doc, node, depth=0):
    """Follows $refs; an unresolvable one (reported by the $ref check) gives {}."""
    while isinstance(node, dict) and "$ref" in node:
        if depth > 50:
            return {}
        try:
            node = pointer(doc, node["$ref"])
        except (KeyError, IndexError, ValueError, TypeError):
            return {}
        depth += 1
    return node


def walk_refs(node, where="#"):
    if isinstance(node, dict):
        for k, v in node.items():
            if k == "$ref":
                yield where, v
            else:
                yield from walk_refs(v, f"{where}/{k}")
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from walk_refs(v, f"{where}/{i}")


SCHEMA_KEYWORDS = {
    "type", "properties", "required", "additionalProperties", "items", "enum", "minimum", "maximum",
    "exclusiveMinimum", "exclusiveMaximum", "minLength", "maxLength", "pattern", "minItems", "maxItems",
    "nullable", "allOf", "oneOf", "anyOf", "discriminator", "description", "default", "example", "format",
    "$ref", "title", "readOnly", "writeOnly", "deprecated",
}
RFC3339 = re.compile(r"^\d{4}-\d{2}-\d{2}T\d{2}:\d{2}:\d{2}(\.\d+)?(Z|[+-]\d{2}:\d{2})$")


def validate(doc, schema, value, path="$"):
    """A JSON Schema (OpenAPI 3.0 dialect) validator for the keywords this spec uses; returns errors."""
    if "$ref" in schema:
        return validate(doc, deref(doc, schema), value, path)
    unknown = set(schema) - SCHEMA_KEYWORDS
    if unknown:
        return [f"{path}: schema uses keywords the check does not know: {sorted(unknown)}"]
    if value is None:
        return [] if schema.get("nullable") else [f"{path}: null is not allowed"]
    errors = []
    for sub in schema.get("allOf", []):
        errors += validate(doc, sub, value, path)
    if "oneOf" in schema:
        matches = [s for s in schema["oneOf"] if not validate(doc, s, value, path)]
        if len(matches) != 1:
            errors.append(f"{path}: matches {len(matches)} of the oneOf schemas, not exactly 1")
    t = schema.get("type")
    types = {
        "object": lambda v: isinstance(v, dict),
        "array": lambda v: isinstance(v, list),
        "string": lambda v: isinstance(v, str),
        "boolean": lambda v: isinstance(v, bool),
        "integer": lambda v: isinstance(v, int) and not isinstance(v, bool),
        "number": lambda v: isinstance(v, (int, float)) and not isinstance(v, bool),
    }
    if t is not None and not types[t](value):
        return errors + [f"{path}: expected {t}, got {type(value).__name__}"]
    if "enum" in schema and value not in schema["enum"]:
        errors.append(f"{path}: {value!r} not in {schema['enum']}")
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        if not math.isfinite(value):
            errors.append(f"{path}: not finite")
        if "minimum" in schema:
            lo = schema["minimum"]
            if value < lo or (schema.get("exclusiveMinimum") and value == lo):
                errors.append(f"{path}: {value} below the minimum {lo}")
        if "maximum" in schema:
            hi = schema["maximum"]
            if value > hi or (schema.get("exclusiveMaximum") and value == hi):
                errors.append(f"{path}: {value} above the maximum {hi}")
    if isinstance(value, str):
        if len(value) < schema.get("minLength", 0) or len(value) > schema.get("maxLength", 1 << 62):
            errors.append(f"{path}: length {len(value)} out of range")
        if "pattern" in schema and not re.search(schema["pattern"], value):
            errors.append(f"{path}: {value!r} does not match {schema['pattern']}")
        if schema.get("format") == "date-time" and not RFC3339.match(value):
            errors.append(f"{path}: {value!r} is not an RFC 3339 date-time")
    if isinstance(value, list):
        if len(value) < schema.get("minItems", 0):
            errors.append(f"{path}: fewer than {schema['minItems']} items")
        if "items" in schema:
            for i, v in enumerate(value):
                errors += validate(doc, schema["items"], v, f"{path}[{i}]")
    if isinstance(value, dict):
        props = schema.get("properties", {})
        for key in schema.get("required", []):
            if key not in value:
                errors.append(f"{path}: missing required {key!r}")
        extra = schema.get("additionalProperties", True)
        for key, v in value.items():
            if key in props:
                errors += validate(doc, props[key], v, f"{path}.{key}")
            elif extra is False:
                # allOf members may declare the key.
                declared = any(key in deref(doc, s).get("properties", {}) for s in schema.get("allOf", []))
                if not declared:
                    errors.append(f"{path}: unknown key {key!r}")
            elif isinstance(extra, dict):
                errors += validate(doc, extra, v, f"{path}.{key}")
    return errors


def examples(node, where="#"):
    """Yields (where, schema, example) for every schema or media type object with an `example`."""
    if isinstance(node, dict):
        if "example" in node and "schema" in node:
            yield where, node["schema"], node["example"]
        elif "example" in node and ("type" in node or "properties" in node) and "in" not in node:
            schema = {k: v for k, v in node.items() if k != "example"}
            yield where, schema, node["example"]
        for k, v in node.items():
            if k != "example":
                yield from examples(v, f"{where}/{k}")
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from examples(v, f"{where}/{i}")


def schema_name(node):
    ref = node.get("$ref", "") if isinstance(node, dict) else ""
    return ref.rsplit("/", 1)[-1] if ref.startswith("#/components/schemas/") else None


# --------------------------------------------------------------------------- the checks


def run(path: str) -> int:
    check = Check()
    with open(path, encoding="utf-8") as f:
        text = f.read()
    try:
        doc = load_yaml(text)
    except YamlError as e:
        print(f"FAIL cannot read {path}: {e}")
        print("openapi_check: 0 passed, 1 failed")
        return 1
    check(isinstance(doc, dict), "the document is a mapping")

    try:
        import yaml  # noqa: F401  (only to cross-check the reader when it happens to exist)
    except ImportError:
        yaml = None
    if yaml is not None:
        check(json.dumps(yaml.safe_load(text), sort_keys=True, default=str) == json.dumps(doc, sort_keys=True),
              "the built-in YAML reader agrees with PyYAML")

    check(doc.get("openapi") == "3.0.3", "openapi is 3.0.3")
    info = doc.get("info", {})
    check(bool(info.get("title")) and isinstance(info.get("version"), str), "info has a title and a version string")
    check({k for k in doc if not k.startswith("x-")}
          <= {"openapi", "info", "servers", "paths", "components", "security", "tags", "externalDocs"},
          "only OpenAPI top-level keys")

    # Every $ref resolves (extensions included).
    for where, ref in walk_refs(doc):
        try:
            pointer(doc, ref)
            check(True, "")
        except (KeyError, IndexError, ValueError, TypeError):
            check(False, f"{where}: $ref {ref!r} does not resolve")

    comps = doc.get("components", {})
    schemas = comps.get("schemas", {})
    check("bearerAuth" in comps.get("securitySchemes", {})
          and comps["securitySchemes"]["bearerAuth"].get("type") == "http"
          and comps["securitySchemes"]["bearerAuth"].get("scheme") == "bearer", "bearerAuth is an http bearer scheme")
    top_security = doc.get("security", [])
    check({} in top_security and {"bearerAuth": []} in top_security,
          "the default security makes the bearer token optional ([{}, {bearerAuth: []}])")

    # Error schema.
    err = schemas.get("Error", {})
    inner = err.get("properties", {}).get("error", {})
    check(err.get("required") == ["error"] and set(inner.get("required", [])) == {"code", "message"}
          and set(inner.get("properties", {})) == {"code", "message", "path"},
          "Error is {error:{code,message,path?}}")
    codes = set(inner.get("properties", {}).get("code", {}).get("enum", []))
    check({"invalid_json", "bad_request", "unauthorized", "not_found", "conflict", "payload_too_large",
           "unsupported_media_type", "invalid_document"} <= codes, "Error.code lists the codes of 400..422")

    paths = doc.get("paths", {})
    check(set(paths) == set(EXPECTED), f"paths are exactly the contract's (extra: {sorted(set(paths) - set(EXPECTED))},"
          f" missing: {sorted(set(EXPECTED) - set(paths))})")
    check(all(p.startswith("/v1/") or p == "/metrics" for p in paths), "every path is under /v1 except /metrics")

    op_ids = []
    for p, methods in EXPECTED.items():
        item = paths.get(p)
        if not check(isinstance(item, dict), f"{p}: present"):
            continue
        present = {m for m in item if m in METHODS}
        check(present == set(methods), f"{p}: methods {sorted(present)} are {sorted(methods)}")
        template = set(re.findall(r"{([^}]+)}", p))
        for m, statuses in methods.items():
            op = item.get(m)
            name = f"{m.upper()} {p}"
            if not check(isinstance(op, dict), f"{name}: present"):
                continue
            op_ids.append(op.get("operationId"))
            check(bool(op.get("operationId")), f"{name}: has an operationId")
            responses = op.get("responses") or {}
            check(bool(responses), f"{name}: has responses")
            check(set(responses) == statuses,
                  f"{name}: status codes {sorted(responses)} are {sorted(statuses)}")
            for code, resp in responses.items():
                r = deref(doc, resp)
                check(isinstance(r, dict) and bool(r.get("description")), f"{name} {code}: has a description")
                content = r.get("content", {}) if isinstance(r, dict) else {}
                if code[0] in "45":
                    js = content.get("application/json", {}).get("schema", {})
                    check(schema_name(js) == "Error", f"{name} {code}: answers the Error schema")
                    ex = content.get("application/json", {}).get("example", {})
                    got = ex.get("error", {}).get("code") if isinstance(ex, dict) else None
                    check(got in STATUS_CODES.get(code, set()), f"{name} {code}: the example's code {got!r} fits"
                          f" the status")
                if code in ("204", "101"):
                    check(not content, f"{name} {code}: has no body")
            # Path parameters: declared exactly for the template's names.
            params = [deref(doc, x) for x in item.get("parameters", []) + op.get("parameters", [])]
            declared = {x.get("name") for x in params if x.get("in") == "path"}
            check(declared == template, f"{name}: path parameters {sorted(declared)} are {sorted(template)}")
            check(all(x.get("required") for x in params if x.get("in") == "path"),
                  f"{name}: path parameters are required")
            # Security and bodies.
            # The designer's tools are POSTs that store nothing: reads, as far as the token goes.
            mutating = m in ("post", "put", "delete") and (p, m) not in READ_ONLY_POSTS
            if mutating:
                check("security" not in op or {"bearerAuth": []} in op["security"],
                      f"{name}: accepts the bearer token")
                check("401" in responses, f"{name}: documents 401")
            else:
                check(op.get("security") == [], f"{name}: needs no token (security: [])")
            body = op.get("requestBody")
            if (p, m) in REQUEST_SCHEMA:
                if check(isinstance(body, dict), f"{name}: has a request body"):
                    body = deref(doc, body)
                    check(body.get("required") is True, f"{name}: the request body is required")
                    check(set(body.get("content", {})) == {"application/json"}, f"{name}: the body is JSON only")
                    js = body.get("content", {}).get("application/json", {}).get("schema", {})
                    check(schema_name(js) == REQUEST_SCHEMA[(p, m)],
                          f"{name}: the body is {REQUEST_SCHEMA[(p, m)]}")
                    check(BODY_STATUSES <= set(responses), f"{name}: documents 400, 413 and 415")
            else:
                check(body is None, f"{name}: has no request body")
            if (p, m) in SUCCESS_SCHEMA:
                ok = [c for c in responses if c.startswith("2")]
                good = False
                for c in ok:
                    r = deref(doc, responses[c])
                    js = r.get("content", {}).get("application/json", {}).get("schema", {})
                    good = good or schema_name(js) == SUCCESS_SCHEMA[(p, m)]
                check(good, f"{name}: answers {SUCCESS_SCHEMA[(p, m)]}")
    check(len(op_ids) == len(set(op_ids)), "operationIds are unique")

    # Schemas: properties, required, enums.
    for sname, props in PROPERTIES.items():
        s = schemas.get(sname)
        if not check(isinstance(s, dict), f"schema {sname}: present"):
            continue
        check(list(s.get("properties", {})) == props,
              f"schema {sname}: properties {list(s.get('properties', {}))} are {props}")
        want = REQUIRED.get(sname, set(props))
        check(set(s.get("required", [])) == want, f"schema {sname}: required {sorted(s.get('required', []))}"
              f" are {sorted(want)}")
        if sname in REQUIRED:
            check(s.get("additionalProperties") is False, f"schema {sname}: rejects unknown keys")
    for sname, values in ENUMS.items():
        check(schemas.get(sname, {}).get("enum") == values, f"schema {sname}: enum is {values}")
    run_req = schemas.get("RunRequest", {}).get("properties", {}).get("episodes", {})
    check(run_req.get("minimum") == 1 and run_req.get("maximum") == 100000, "RunRequest.episodes is 1..100000")
    lp = schemas.get("LearnerParamsInput", {}).get("properties", {})
    check(all(lp.get(k, {}).get("minimum") == 0 and lp.get(k, {}).get("maximum") == 1
              for k in ("gamma", "alpha", "epsilon")), "gamma, alpha and epsilon are in [0, 1]")
    pr = schemas.get("Priorities", {}).get("additionalProperties", {})
    check(pr.get("type") == "number" and pr.get("minimum") == 0, "priorities are numbers >= 0")
    world = schemas.get("World", {})
    check({schema_name(x) for x in world.get("oneOf", [])} == {"SimWorld", "RobotWorld", "SymbolicWorld"}
          and world.get("discriminator", {}).get("propertyName") == "kind", "World is sim | robot | symbolic by kind")
    params = {x["name"]: x for x in (deref(doc, y) for y in paths.get("/v1/agents/{id}/episodes", {})
                                     .get("get", {}).get("parameters", []))}
    check(set(params) == {"mode", "offset", "limit"}, "episodes takes mode, offset and limit")
    lim = params.get("limit", {}).get("schema", {})
    check(lim.get("minimum") == 1 and lim.get("maximum") == 1000 and lim.get("default") == 100, "limit is 1..1000,"
          " default 100")
    check(params.get("offset", {}).get("schema", {}).get("default") == 0, "offset defaults to 0")
    for path in ("/v1/agents", "/v1/agents/{id}/runs"):
        pparams = {x.get("name") for x in (deref(doc, y) for y in paths.get(path, {}).get("get", {}).get("parameters", []))}
        check(pparams == {"offset", "limit"}, f"GET {path} takes offset and limit")
    stream = paths.get("/v1/agents/{id}/stream", {}).get("get", {})
    sparams = {x.get("name"): x for x in (deref(doc, y) for y in stream.get("parameters", [])) if x.get("in") == "query"}
    check(set(sparams) == {"types", "tick_hz", "decision_hz", "episode_hz"},
          "stream takes the queries types, tick_hz, decision_hz and episode_hz")
    for name, default in (("tick_hz", 30), ("episode_hz", 10)):
        sch = sparams.get(name, {}).get("schema", {})
        check(sch.get("minimum") == 0 and sch.get("maximum") == 60 and sch.get("default") == default,
              f"stream's {name} is 0..60, default {default}")
    dsch = sparams.get("decision_hz", {}).get("schema", {})
    check(dsch.get("default") == 10 and len(dsch.get("oneOf", [])) == 2, "decision_hz is 0..60 or all, default 10")

    # Frames.
    frames = schemas.get("StreamFrame", {})
    check(frames.get("discriminator", {}).get("mapping", {}) ==
          {k: f"#/components/schemas/{v}" for k, v in FRAMES.items()}, "StreamFrame maps every frame type")
    check({schema_name(x) for x in stream.get("x-websocket-frames", [])} == set(FRAMES.values()),
          "the stream lists its frames in x-websocket-frames")
    for ftype, sname in FRAMES.items():
        s = schemas.get(sname, {})
        check(s.get("properties", {}).get("type", {}).get("enum") == [ftype], f"{sname}: type is {ftype!r}")
        check({"type", "agent_id"} <= set(s.get("required", [])), f"{sname}: requires type and agent_id")
        check(ftype in stream.get("description", ""), f"the stream's description explains {ftype} frames")

    # Metrics.
    metrics = paths.get("/metrics", {}).get("get", {})
    check("text/plain" in "".join(metrics.get("responses", {}).get("200", {}).get("content", {})),
          "/metrics answers text/plain")
    for name in METRICS:
        check(name in metrics.get("description", "") and
              name in [x.get("name") for x in metrics.get("x-metrics", [])], f"/metrics documents {name}")

    # Examples match their schemas.
    for where, schema, example in examples(doc):
        if isinstance(schema, dict) and schema.get("type") == "string" and isinstance(example, str):
            check(True, "")
            continue
        errors = validate(doc, schema, example)
        check(not errors, f"{where}: example does not match its schema: {'; '.join(errors[:3])}")

    for f in check.failures:
        print(f"FAIL {f}")
    print(f"openapi_check: {check.passed} passed, {len(check.failures)} failed")
    return 1 if check.failures else 0


if __name__ == "__main__":
    here = os.path.dirname(os.path.abspath(__file__))
    default = os.path.join(here, "..", "..", "api", "openapi.yaml")
    sys.exit(run(sys.argv[1] if len(sys.argv) > 1 else default))
