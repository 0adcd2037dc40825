#include "robot_bridge/bound_world.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <thread>

#include "robot_bridge/robot_names.hpp"
#include "robot_bridge/settings_checker.hpp"

namespace sanrl::robot_bridge {

using nlohmann::json;
namespace {

using Checker = SettingsChecker;

Clock::duration seconds(double s) {
  return std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(s));
}

// The index of the entry named name, if listed.
template <class T>
std::optional<std::size_t> named(const std::vector<T>& list, const std::string& name) {
  for (std::size_t i = 0; i < list.size(); ++i)
    if (list[i].name == name) return i;
  return std::nullopt;
}

bool read_predicate(Checker& c, const json& j, const std::string& path, Predicate& p) {
  if (!c.object(j, path, {"equals", "above", "below"}, {})) return false;
  if (j.size() != 1) return c.fail(path, "expected one of \"equals\", \"above\" or \"below\"");
  const auto item = j.items().begin();
  const std::string key = item.key();
  const json& value = item.value();
  const auto at = Checker::child(path, key);
  if (key == "equals" && value.is_boolean()) {
    p = {Predicate::Kind::equals, value.get<bool>() ? 1.0 : 0.0};
    return true;
  }
  if (!value.is_number()) return c.fail(at, "expected a number" + std::string(key == "equals" ? " or a boolean" : "") +
                                                ", got " + Checker::describe(value));
  const double v = value.get<double>();
  if (!std::isfinite(v)) return c.fail(at, "must be finite");
  p = {key == "equals" ? Predicate::Kind::equals : key == "above" ? Predicate::Kind::above : Predicate::Kind::below, v};
  return true;
}

json predicate_json(const Predicate& p) {
  switch (p.kind) {
    case Predicate::Kind::above: return {{"above", p.value}};
    case Predicate::Kind::below: return {{"below", p.value}};
    case Predicate::Kind::equals: break;
  }
  return {{"equals", p.value}};
}

// A condition or module name the domain's naming puts into a ROS name.
std::optional<agent::Error> unnamable(const std::string& path, const std::string& what, const std::string& name) {
  if (auto problem = ros_name_problem(name); !problem.empty())
    return agent::Error{path, what + " \"" + name + "\" cannot be named as a ROS topic or action: " + problem +
                                  "; bind it explicitly"};
  return std::nullopt;
}

}  // namespace

const char* to_string(ModuleKind k) {
  switch (k) {
    case ModuleKind::action: return "action";
    case ModuleKind::actionlib: return "actionlib";
    case ModuleKind::service: return "service";
    case ModuleKind::topic: return "topic";
  }
  return "?";
}

bool Predicate::holds(double reading) const {
  switch (kind) {
    case Kind::above: return reading > value;
    case Kind::below: return reading < value;
    case Kind::equals: break;
  }
  return reading == value;
}

bool is_bound_robot_world(const json& doc) {
  return doc.is_object() && (doc.contains("domain") || doc.contains("conditions") || doc.contains("modules"));
}

agent::Result<BoundWorldSettings> parse_bound_robot_world(const json& doc, const std::string& path,
                                                          const agent::Network* network) {
  Checker c;
  BoundWorldSettings s;
  s.link.odom = s.link.enemies = s.link.health = s.link.cmd_vel = {};
  const auto at = [&](std::string_view key) { return Checker::child(path, key); };
  if (!c.object(doc, path,
                {"kind", "url", "domain", "conditions", "modules", "sensors", "rewards", "tick", "horizon", "until",
                 "clock", "clock_max_age", "cmd_vel", "reset_service", "reset_seed", "reset_timeout", "throttle_rate",
                 "queue_length", "reconnect_min", "reconnect_max"},
                {"kind", "url"}))
    return *c.error;
  if (!doc["kind"].is_string() || doc["kind"] != "robot") return agent::Error{at("kind"), "expected \"robot\""};
  if (!c.string(doc["url"], at("url"))) return *c.error;
  s.link.url = doc["url"].get<std::string>();
  if (auto e = parse_ws_url(s.link.url); !e) return agent::Error{at("url"), e.error().message};

  std::optional<sim::SymbolicDomain> domain;
  if (doc.contains("domain")) {
    if (!c.string(doc["domain"], at("domain"))) return *c.error;
    s.domain = doc["domain"].get<std::string>();
    domain = sim::builtin_symbolic_domain(s.domain);
    if (!domain) {
      std::string names;
      for (const auto& n : sim::builtin_symbolic_names()) names += (names.empty() ? "" : ", ") + n;
      return agent::Error{at("domain"), "unknown domain \"" + s.domain + "\" (built in: " + names + ")"};
    }
    s.tick = domain->tick;
    s.horizon = domain->horizon;
    s.until = domain->until;
    s.clock = "/clock";
  }

  // Conditions: each a field of a topic with a predicate.
  if (doc.contains("conditions")) {
    const auto cp = at("conditions");
    if (!c.array(doc["conditions"], cp)) return *c.error;
    for (std::size_t i = 0; i < doc["conditions"].size(); ++i) {
      const auto& j = doc["conditions"][i];
      const auto p = Checker::index(cp, i);
      ConditionBinding b;
      if (!c.object(j, p, {"name", "topic", "type", "field", "predicate", "max_age"}, {"name"}) ||
          !c.string(j["name"], Checker::child(p, "name")))
        return *c.error;
      b.name = j["name"].get<std::string>();
      if (network) {
        const auto& conds = network->conditions;
        const auto it = std::find(conds.begin(), conds.end(), b.name);
        if (it == conds.end())
          return agent::Error{Checker::child(p, "name"), "the network \"" + network->name + "\" has no condition \"" + b.name + "\""};
        if (network->sensed(static_cast<std::size_t>(it - conds.begin())))
          return agent::Error{Checker::child(p, "name"), "\"" + b.name + "\" is sensed: bind its sensor in \"sensors\""};
      }
      if (named(s.conditions, b.name)) return agent::Error{Checker::child(p, "name"), "condition \"" + b.name + "\" is bound twice"};
      const bool defaults = domain.has_value();
      if (!defaults && (!j.contains("topic") || !j.contains("type")))
        return agent::Error{Checker::child(p, j.contains("topic") ? "type" : "topic"), "missing required key (or give a \"domain\")"};
      b.topic = {condition_topic(b.name), std::string(k_bool_type)};
      if (j.contains("topic") && !c.ros_name(j["topic"], Checker::child(p, "topic"), b.topic.topic)) return *c.error;
      if (j.contains("type") && !c.ros_type(j["type"], Checker::child(p, "type"), b.topic.type)) return *c.error;
      if (!j.contains("topic"))
        if (auto e = unnamable(Checker::child(p, "name"), "condition", b.name)) return *e;
      if (j.contains("field")) {
        if (!c.string(j["field"], Checker::child(p, "field"))) return *c.error;
        b.field = j["field"].get<std::string>();
        if (!valid_field_path(b.field))
          return agent::Error{Checker::child(p, "field"), "expected a field path such as \"data\" or \"pose.pose.position.x\""};
      }
      if (j.contains("predicate") && !read_predicate(c, j["predicate"], Checker::child(p, "predicate"), b.predicate))
        return *c.error;
      if (j.contains("max_age") && !c.number_in(j["max_age"], Checker::child(p, "max_age"), 0.01, 600, b.max_age))
        return *c.error;
      s.conditions.push_back(std::move(b));
    }
  }

  // Modules: each a ROS 2 action, a ROS 1 actionlib action, a service or a topic publish.
  if (doc.contains("modules")) {
    const auto mp = at("modules");
    if (!c.array(doc["modules"], mp)) return *c.error;
    for (std::size_t i = 0; i < doc["modules"].size(); ++i) {
      const auto& j = doc["modules"][i];
      const auto p = Checker::index(mp, i);
      const auto key = [&](std::string_view k) { return Checker::child(p, k); };
      ModuleBinding b;
      if (!c.object(j, p, {"name", "kind", "action", "action_type", "goal", "service", "request", "topic", "type",
                           "message", "until", "timeout", "repeat", "stop"},
                    {"name"}) ||
          !c.string(j["name"], key("name")))
        return *c.error;
      b.name = j["name"].get<std::string>();
      if (network && !network->find_module(b.name))
        return agent::Error{key("name"), "the network \"" + network->name + "\" has no module \"" + b.name + "\""};
      if (named(s.modules, b.name)) return agent::Error{key("name"), "module \"" + b.name + "\" is bound twice"};
      if (j.contains("kind")) {
        const auto& k = j["kind"];
        if (!k.is_string() || (k != "action" && k != "actionlib" && k != "service" && k != "topic"))
          return agent::Error{key("kind"), "expected \"action\", \"actionlib\", \"service\" or \"topic\""};
        b.kind = k == "actionlib" ? ModuleKind::actionlib : k == "service" ? ModuleKind::service
                 : k == "topic"   ? ModuleKind::topic : ModuleKind::action;
      }
      // The keys each kind takes; another kind's key is a mistake worth naming.
      const std::vector<std::string> own =
          b.kind == ModuleKind::service ? std::vector<std::string>{"service", "request"}
          : b.kind == ModuleKind::topic ? std::vector<std::string>{"topic", "type", "message", "until", "timeout", "repeat", "stop"}
                                        : std::vector<std::string>{"action", "action_type", "goal"};
      for (const auto& [k, v] : j.items())
        if (k != "name" && k != "kind" && std::find(own.begin(), own.end(), k) == own.end())
          return agent::Error{key(k), std::string("not a key of a module of kind \"") + to_string(b.kind) + "\""};
      const auto message = [&](std::string_view k, const char* what) -> std::optional<agent::Error> {
        if (!j[k].is_object())
          return agent::Error{key(k), std::string("expected an object (") + what + "), got " + Checker::describe(j[k])};
        return std::nullopt;
      };
      switch (b.kind) {
        case ModuleKind::action:
        case ModuleKind::actionlib: {
          // Only a ROS 2 action has the domain's naming to fall back on.
          if ((!domain || b.kind == ModuleKind::actionlib) && (!j.contains("action") || !j.contains("action_type")))
            return agent::Error{key(j.contains("action") ? "action_type" : "action"),
                                b.kind == ModuleKind::action ? "missing required key (or give a \"domain\")"
                                                             : "missing required key"};
          b.action = module_action(b.name);
          b.action_type = std::string(k_run_module_type);
          if (j.contains("action") && !c.ros_name(j["action"], key("action"), b.action)) return *c.error;
          if (j.contains("action_type") && !c.ros_type(j["action_type"], key("action_type"), b.action_type))
            return *c.error;
          if (!j.contains("action"))
            if (auto e = unnamable(key("name"), "module", b.name)) return *e;
          if (j.contains("goal")) {
            if (auto e = message("goal", "the action's goal message")) return *e;
            b.goal = j["goal"];
          }
          break;
        }
        case ModuleKind::service:
          if (!j.contains("service")) return agent::Error{key("service"), "missing required key"};
          if (!c.ros_name(j["service"], key("service"), b.action)) return *c.error;
          if (j.contains("request")) {
            if (auto e = message("request", "the service's request")) return *e;
            b.goal = j["request"];
          }
          break;
        case ModuleKind::topic: {
          for (const char* k : {"topic", "type", "message", "until"})
            if (!j.contains(k)) return agent::Error{key(k), "missing required key"};
          if (!c.ros_name(j["topic"], key("topic"), b.topic.topic) || !c.ros_type(j["type"], key("type"), b.topic.type))
            return *c.error;
          if (auto e = message("message", "the message published when the module starts")) return *e;
          b.goal = j["message"];
          if (!c.string(j["until"], key("until"))) return *c.error;
          b.until = j["until"].get<std::string>();
          if (network && !network->parse_literal(b.until))
            return agent::Error{key("until"), "the network \"" + network->name + "\" has no condition \"" +
                                                  b.until + "\" (a literal: \"AtDesk\" or \"!AtDesk\")"};
          if (j.contains("timeout") && !c.number_in(j["timeout"], key("timeout"), 0, 1e7, b.timeout)) return *c.error;
          if (j.contains("repeat")) {
            if (!j["repeat"].is_boolean()) return agent::Error{key("repeat"), "expected true or false"};
            b.repeat = j["repeat"].get<bool>();
          }
          if (j.contains("stop")) {
            if (auto e = message("stop", "the message published at each stop")) return *e;
            b.stop = j["stop"];
          }
          break;
        }
      }
      s.modules.push_back(std::move(b));
    }
  }

  // Sensors: what sensed conditions read, as a robot world's sensors are declared.
  if (doc.contains("sensors")) {
    const auto sp = at("sensors");
    if (!c.array(doc["sensors"], sp)) return *c.error;
    for (std::size_t i = 0; i < doc["sensors"].size(); ++i) {
      const auto& j = doc["sensors"][i];
      const auto p = Checker::index(sp, i);
      SensorTopic sensor;
      if (!c.object(j, p, {"name", "topic", "type", "field", "max_age"}, {"name", "topic", "type"}) ||
          !c.string(j["name"], Checker::child(p, "name")))
        return *c.error;
      sensor.name = j["name"].get<std::string>();
      if (!agent::is_valid_name(sensor.name))
        return agent::Error{Checker::child(p, "name"), "invalid sensor name \"" + sensor.name + "\""};
      if (named(s.sensors, sensor.name)) return agent::Error{Checker::child(p, "name"), "sensor \"" + sensor.name + "\" is listed twice"};
      if (!c.ros_name(j["topic"], Checker::child(p, "topic"), sensor.topic.topic) ||
          !c.ros_type(j["type"], Checker::child(p, "type"), sensor.topic.type))
        return *c.error;
      if (j.contains("field")) {
        if (!c.string(j["field"], Checker::child(p, "field"))) return *c.error;
        sensor.field = j["field"].get<std::string>();
        if (!valid_field_path(sensor.field))
          return agent::Error{Checker::child(p, "field"), "expected a field path such as \"data\" or \"pose.pose.position.x\""};
      }
      if (j.contains("max_age") && !c.number_in(j["max_age"], Checker::child(p, "max_age"), 0.01, 600, sensor.max_age))
        return *c.error;
      s.sensors.push_back(std::move(sensor));
    }
  }

  if (doc.contains("tick") && !c.number_in(doc["tick"], at("tick"), 0.001, 3600, s.tick)) return *c.error;
  if (doc.contains("horizon") && !c.number_in(doc["horizon"], at("horizon"), 0.001, 1e7, s.horizon)) return *c.error;
  if (s.horizon < s.tick) return agent::Error{at("horizon"), "must be at least one tick"};
  if (s.horizon / s.tick > 1e6)
    return agent::Error{at("horizon"), "at most 1000000 ticks an episode (horizon / tick)"};
  if (doc.contains("until")) {
    if (!doc["until"].is_string() || (doc["until"] != "achieved" && doc["until"] != "horizon"))
      return agent::Error{at("until"), "expected \"achieved\" or \"horizon\""};
    s.until = doc["until"] == "achieved" ? sim::Until::achieved : sim::Until::horizon;
  }
  if (doc.contains("clock")) {
    if (!c.string(doc["clock"], at("clock"))) return *c.error;
    if (doc["clock"] == "") s.clock.clear();
    else if (!c.ros_name(doc["clock"], at("clock"), s.clock)) return *c.error;
  }
  if (doc.contains("clock_max_age") && !c.number_in(doc["clock_max_age"], at("clock_max_age"), 0.01, 600, s.clock_max_age))
    return *c.error;
  if (doc.contains("cmd_vel")) {
    if (!c.string(doc["cmd_vel"], at("cmd_vel"))) return *c.error;
    if (doc["cmd_vel"] != "" && !c.ros_name(doc["cmd_vel"], at("cmd_vel"), s.cmd_vel)) return *c.error;
  }
  if (!c.reset_and_link(doc, path, s.reset_service, s.reset_seed, s.reset_timeout, s.link)) return *c.error;

  // Rewards, by goal name: listed, else the domain's, else the time to achieve it.
  std::vector<std::pair<std::string, sim::GoalReward>> listed;
  if (doc.contains("rewards")) {
    const auto rp = at("rewards");
    if (!c.array(doc["rewards"], rp)) return *c.error;
    for (std::size_t i = 0; i < doc["rewards"].size(); ++i) {
      const auto& j = doc["rewards"][i];
      const auto p = Checker::index(rp, i);
      if (!c.object(j, p, {"goal", "kind", "target"}, {"goal"}) || !c.string(j["goal"], Checker::child(p, "goal")))
        return *c.error;
      const auto goal = j["goal"].get<std::string>();
      if (network && !network->find_goal(goal))
        return agent::Error{Checker::child(p, "goal"), "the network \"" + network->name + "\" has no goal \"" + goal + "\""};
      for (const auto& [g, r] : listed)
        if (g == goal) return agent::Error{Checker::child(p, "goal"), "goal \"" + goal + "\" is listed twice"};
      sim::GoalReward r;
      if (j.contains("kind")) {
        if (!j["kind"].is_string() || (j["kind"] != "time" && j["kind"] != "count"))
          return agent::Error{Checker::child(p, "kind"), "expected \"time\" or \"count\""};
        r.kind = j["kind"] == "count" ? sim::RewardKind::count : sim::RewardKind::time;
      }
      if (j.contains("target")) {
        if (r.kind != sim::RewardKind::count) return agent::Error{Checker::child(p, "target"), "only a count has a target"};
        if (!c.number_in(j["target"], Checker::child(p, "target"), 1, 1e9, r.target)) return *c.error;
      }
      listed.emplace_back(goal, r);
    }
  }

  if (!network) {  // a stored document, written out whole
    for (const auto& [goal, r] : listed) {
      s.goals.push_back(goal);
      s.rewards.push_back(r);
    }
  } else {
    const auto& net = *network;
    for (std::size_t i = 0; i < s.sensors.size(); ++i) {
      const auto& conds = net.conditions;
      const auto same = std::find(conds.begin(), conds.end(), s.sensors[i].name);
      if (same != conds.end() && !net.sensed(static_cast<std::size_t>(same - conds.begin())))
        return agent::Error{Checker::child(Checker::index(at("sensors"), i), "name"),
                            "\"" + s.sensors[i].name + "\" is a condition of the network; name its sensor otherwise"};
    }
    // What the lists leave out: the domain's naming, or an error naming it.
    for (std::size_t k = 0; k < net.conditions.size(); ++k) {
      const auto& name = net.conditions[k];
      if (const auto* sensed = net.sensed(k)) {
        if (named(s.sensors, sensed->sensor)) continue;
        if (!domain)
          return agent::Error{at("sensors"), "the sensor \"" + sensed->sensor + "\" of condition \"" + name +
                                                 "\" is not bound (bind it, or give a \"domain\")"};
        if (auto e = unnamable(at("domain"), "sensor", sensed->sensor)) return *e;
        SensorTopic t;
        t.name = sensed->sensor;
        t.topic = {quantity_topic(sensed->sensor), std::string(k_float64_type)};
        s.sensors.push_back(std::move(t));
        continue;
      }
      if (named(s.conditions, name)) continue;
      if (!domain)
        return agent::Error{at("conditions"), "the network's condition \"" + name + "\" is not bound (bind it, or give a \"domain\")"};
      if (auto e = unnamable(at("domain"), "condition", name)) return *e;
      ConditionBinding b;
      b.name = name;
      b.topic = {condition_topic(name), std::string(k_bool_type)};
      s.conditions.push_back(std::move(b));
    }
    // In the network's order, so the world's names read as the network's.
    std::vector<ConditionBinding> conditions;
    for (std::size_t k = 0; k < net.conditions.size(); ++k)
      if (!net.sensed(k)) conditions.push_back(s.conditions[*named(s.conditions, net.conditions[k])]);
    s.conditions = std::move(conditions);
    std::vector<ModuleBinding> modules;
    for (const auto& m : net.modules) {
      if (auto i = named(s.modules, m.name)) {
        modules.push_back(s.modules[*i]);
        continue;
      }
      if (!domain)
        return agent::Error{at("modules"), "the network's module \"" + m.name + "\" is not bound (bind it, or give a \"domain\")"};
      if (auto e = unnamable(at("domain"), "module", m.name)) return *e;
      ModuleBinding b;
      b.name = m.name;
      b.action = module_action(m.name);
      b.action_type = std::string(k_run_module_type);
      modules.push_back(std::move(b));
    }
    s.modules = std::move(modules);
    const auto term_of = [&](agent::LiteralIndex literal) {
      GoalTerm term;
      term.literal = net.literal_name(literal);
      term.negated = agent::is_negated(literal);
      const auto cond = agent::condition_of(literal);
      if (const auto* sensed = net.sensed(cond)) {
        term.sensor = named(s.sensors, sensed->sensor);
        term.activator = sensed->activator;
      } else {
        term.condition = named(s.conditions, net.conditions[cond]);
      }
      return term;
    };
    for (const auto& g : net.goals) {
      sim::GoalReward r;
      bool found = false;
      for (const auto& [goal, listed_reward] : listed)
        if (goal == g.name) {
          r = listed_reward;
          found = true;
        }
      if (!found && domain)
        if (auto dg = domain->network.find_goal(g.name)) r = domain->rewards[*dg];
      s.goals.push_back(g.name);
      s.rewards.push_back(r);
      GoalTerm term = term_of(g.literal);
      term.goal = g.name;
      s.terms.push_back(std::move(term));
    }
    for (auto& m : s.modules)
      if (m.kind == ModuleKind::topic) m.until_term = term_of(*net.parse_literal(m.until));
  }

  // The link reads every binding: conditions, then sensors, then the clock's two fields.
  for (const auto& b : s.conditions) s.link.sensors.push_back({b.name, b.topic, b.field, b.max_age, ""});
  for (const auto& sensor : s.sensors) s.link.sensors.push_back(sensor);
  if (!s.clock.empty()) {
    const TopicSetting clock{s.clock, std::string(k_clock_type)};
    // rosgraph_msgs/Clock's time in ROS 2's spelling, or ROS 1's (secs, nsecs).
    s.link.sensors.push_back({"clock.sec", clock, "clock.sec", s.clock_max_age, "clock.secs"});
    s.link.sensors.push_back({"clock.nanosec", clock, "clock.nanosec", s.clock_max_age, "clock.nsecs"});
  }
  // What the link advertises and talks to: the modules' topics and actionlib servers, cmd_vel.
  std::vector<TopicSetting> topics;  // every topic read or written, for the check below
  for (const auto& sensor : s.link.sensors) topics.push_back(sensor.topic);
  if (!s.cmd_vel.empty()) {
    s.link.cmd_vel = {s.cmd_vel, "geometry_msgs/Twist"};
    topics.push_back(s.link.cmd_vel);
  }
  for (std::size_t i = 0; i < s.modules.size(); ++i) {
    const auto& m = s.modules[i];
    if (m.kind == ModuleKind::topic) {
      if (m.topic.topic != s.cmd_vel &&
          std::none_of(s.link.publishes.begin(), s.link.publishes.end(),
                       [&](const TopicSetting& t) { return t.topic == m.topic.topic; }))
        s.link.publishes.push_back(m.topic);
      topics.push_back(m.topic);
    } else if (m.kind == ModuleKind::actionlib) {
      auto same = std::find_if(s.link.actionlib.begin(), s.link.actionlib.end(),
                               [&](const ActionlibServer& a) { return a.ns == m.action; });
      if (same == s.link.actionlib.end()) s.link.actionlib.push_back({m.action, m.action_type});
      else if (actionlib_message_type(same->action_type, "") != actionlib_message_type(m.action_type, ""))
        return agent::Error{Checker::child(Checker::index(at("modules"), i), "action_type"),
                            "the actionlib server \"" + m.action + "\" is bound with two types, " + same->action_type +
                                " and " + m.action_type};
      for (const char* part : {"/goal", "/cancel", "/status", "/feedback", "/result"})
        topics.push_back({m.action + part, part == std::string("/cancel") ? std::string(k_goal_id_type)
                                           : part == std::string("/status")
                                               ? std::string(k_goal_status_array_type)
                                               : actionlib_message_type(m.action_type, part == std::string("/goal") ? "Goal"
                                                                        : part == std::string("/feedback") ? "Feedback"
                                                                                                           : "Result")});
    }
  }
  // One type per topic, in either spelling.
  for (std::size_t i = 0; i < topics.size(); ++i)
    for (std::size_t k = 0; k < i; ++k) {
      const auto& a = topics[i];
      const auto& b = topics[k];
      if (a.topic == b.topic && !same_ros_type(a.type, b.type))
        return agent::Error{path, "the topic \"" + a.topic + "\" is bound with two types, " + b.type + " and " + a.type};
    }
  return s;
}

json to_json(const BoundWorldSettings& s) {
  json conditions = json::array(), modules = json::array(), sensors = json::array(), rewards = json::array();
  for (const auto& b : s.conditions)
    conditions.push_back({{"name", b.name}, {"topic", b.topic.topic}, {"type", b.topic.type}, {"field", b.field},
                          {"predicate", predicate_json(b.predicate)}, {"max_age", b.max_age}});
  for (const auto& b : s.modules) {
    json m = {{"name", b.name}, {"kind", to_string(b.kind)}};
    switch (b.kind) {
      case ModuleKind::action:
      case ModuleKind::actionlib:
        m["action"] = b.action;
        m["action_type"] = b.action_type;
        m["goal"] = b.goal;
        break;
      case ModuleKind::service:
        m["service"] = b.action;
        m["request"] = b.goal;
        break;
      case ModuleKind::topic:
        m["topic"] = b.topic.topic;
        m["type"] = b.topic.type;
        m["message"] = b.goal;
        m["until"] = b.until;
        m["timeout"] = b.timeout;
        m["repeat"] = b.repeat;
        if (b.stop) m["stop"] = *b.stop;
        break;
    }
    modules.push_back(std::move(m));
  }
  for (const auto& t : s.sensors)
    sensors.push_back({{"name", t.name}, {"topic", t.topic.topic}, {"type", t.topic.type}, {"field", t.field},
                       {"max_age", t.max_age}});
  for (std::size_t g = 0; g < s.goals.size(); ++g) {
    json r = {{"goal", s.goals[g]}, {"kind", s.rewards[g].kind == sim::RewardKind::count ? "count" : "time"}};
    if (s.rewards[g].kind == sim::RewardKind::count) r["target"] = s.rewards[g].target;
    rewards.push_back(std::move(r));
  }
  json out = {{"kind", "robot"}, {"url", s.link.url}};
  if (!s.domain.empty()) out["domain"] = s.domain;
  out["conditions"] = std::move(conditions);
  out["modules"] = std::move(modules);
  if (!sensors.empty()) out["sensors"] = std::move(sensors);
  out["rewards"] = std::move(rewards);
  out["tick"] = s.tick;
  out["horizon"] = s.horizon;
  out["until"] = s.until == sim::Until::achieved ? "achieved" : "horizon";
  out["clock"] = s.clock;
  out["clock_max_age"] = s.clock_max_age;
  if (!s.cmd_vel.empty()) out["cmd_vel"] = s.cmd_vel;
  out["reset_service"] = s.reset_service;
  out["reset_seed"] = s.reset_seed;
  out["reset_timeout"] = s.reset_timeout;
  out["throttle_rate"] = s.link.throttle_rate;
  out["queue_length"] = s.link.queue_length;
  out["reconnect_min"] = s.link.reconnect_min;
  out["reconnect_max"] = s.link.reconnect_max;
  return out;
}

// ---- the world ----

BoundRobotWorld::BoundRobotWorld(RobotLink& link, BoundWorldSettings settings, std::function<bool()> cancelled)
    : link_(link), settings_(std::move(settings)), cancelled_(std::move(cancelled)) {
  truths_.assign(settings_.conditions.size(), false);
  readings_.assign(settings_.sensors.size(), 0.0);
  ages_.assign(settings_.link.sensors.size(), -1.0);
  held_.assign(settings_.terms.size(), false);
  first_achieved_.assign(settings_.terms.size(), std::nullopt);
  achievements_.assign(settings_.terms.size(), 0);
}

BoundRobotWorld::~BoundRobotWorld() { cancel_goal(); }

std::vector<std::string> BoundRobotWorld::condition_names() const {
  std::vector<std::string> names;
  for (const auto& b : settings_.conditions) names.push_back(b.name);
  return names;
}

std::vector<std::string> BoundRobotWorld::behaviour_names() const {
  std::vector<std::string> names;
  for (const auto& b : settings_.modules) names.push_back(b.name);
  return names;
}

std::vector<std::string> BoundRobotWorld::reward_literals() const {
  std::vector<std::string> literals;
  for (const auto& t : settings_.terms) literals.push_back(t.literal);
  return literals;
}

std::vector<std::string> BoundRobotWorld::sensor_names() const {
  std::vector<std::string> names;
  for (const auto& t : settings_.sensors) names.push_back(t.name);
  return names;
}

std::optional<GoalProgress> BoundRobotWorld::goal() const {
  if (topic_goal_) return topic_goal_;
  if (goal_id_.empty()) return std::nullopt;
  return link_.goal(goal_id_);
}

// A topic module's end, whatever ended it: its stop message goes out.
void BoundRobotWorld::finish_topic(GoalStatus status, GoalState state) {
  if (!topic_goal_ || !topic_goal_->active()) return;
  topic_goal_->state = state;
  topic_goal_->status = status;
  topic_goal_->updated_at = Clock::now();
  ++topic_goal_->updates;
  const auto& m = settings_.modules[*goal_module_];
  if (m.stop) link_.publish_or_keep(m.topic.topic, *m.stop);
}

void BoundRobotWorld::cancel_goal() {
  const bool ran = running_.has_value();
  if (!goal_id_.empty()) link_.cancel_goal(goal_id_);  // nothing if it is over already
  finish_topic(GoalStatus::canceled);
  if (ran && !settings_.cmd_vel.empty()) link_.command({});  // the zero Twist, at every stop
  running_.reset();
}

std::optional<double> BoundRobotWorld::clock_of(const RobotSnapshot& s) const {
  if (settings_.clock.empty()) return std::nullopt;
  const auto n = s.sensors.size();
  if (n < 2 || !s.sensors[n - 2] || !s.sensors[n - 1]) return std::nullopt;
  return *s.sensors[n - 2] + *s.sensors[n - 1] * 1e-9;
}

std::optional<std::size_t> BoundRobotWorld::stale(const RobotSnapshot& s, Clock::time_point now) {
  std::optional<std::size_t> first;
  for (std::size_t i = 0; i < settings_.link.sensors.size(); ++i) {
    const bool have = i < s.sensors.size() && s.sensors[i].has_value();
    const double age = have ? std::chrono::duration<double>(now - s.sensors_received[i]).count() : -1;
    ages_[i] = age;
    if (!first && (!have || age > settings_.link.sensors[i].max_age)) first = i;
  }
  return first;
}

void BoundRobotWorld::sense(const RobotSnapshot& s) {
  for (std::size_t i = 0; i < settings_.conditions.size(); ++i)
    truths_[i] = s.sensors[i] && settings_.conditions[i].predicate.holds(*s.sensors[i]);
  const auto first_sensor = settings_.conditions.size();
  for (std::size_t i = 0; i < settings_.sensors.size(); ++i)
    if (const auto& r = s.sensors[first_sensor + i]) readings_[i] = *r;
}

void BoundRobotWorld::reset(std::uint64_t episode_seed) {
  cancel_goal();
  goal_id_.clear();
  topic_goal_.reset();
  goal_module_.reset();
  time_ = 0;
  halted_ = over_ = paused_ = cancelled_by_pause_ = false;
  pauses_ = 0;
  held_.assign(settings_.terms.size(), false);
  first_achieved_.assign(settings_.terms.size(), std::nullopt);
  achievements_.assign(settings_.terms.size(), 0);
  // Wait for the robot, reset it, and take the readings that arrive after the reset.
  for (;;) {
    const auto reset = reset_robot(link_, settings_.reset_service,
                                   settings_.reset_seed ? std::optional(episode_seed) : std::nullopt,
                                   settings_.reset_timeout, cancelled_);
    if (!reset) return;
    const auto asked = reset->asked;
    const auto deadline = Clock::now() + seconds(settings_.reset_timeout);
    RobotSnapshot s = link_.snapshot();
    const auto fresh = [&] {
      for (std::size_t i = 0; i < settings_.link.sensors.size(); ++i)
        if (!s.sensors[i] || s.sensors_received[i] < asked) return false;
      return true;
    };
    while (!fresh() && Clock::now() < deadline && !cancelled_())
      s = link_.wait_for_sensors(s.sensor_seq, std::min(deadline, Clock::now() + std::chrono::milliseconds(100)));
    if (cancelled_()) return;
    if (!fresh()) {
      if (link_.status().state != LinkState::connected) continue;
      std::string missing;
      for (std::size_t i = 0; i < settings_.link.sensors.size() && missing.empty(); ++i)
        if (!s.sensors[i] || s.sensors_received[i] < asked)
          missing = settings_.link.sensors[i].name + " (" + settings_.link.sensors[i].topic.topic + ")";
      throw std::runtime_error("no reading of " + missing + " within " + std::to_string(settings_.reset_timeout) +
                               " s of the episode's start");
    }
    stale(s, Clock::now());
    sense(s);
    last_clock_ = clock_of(s);
    last_tick_ = Clock::now();
    score();
    return;
  }
}

void BoundRobotWorld::start(std::size_t behaviour) {
  if (behaviour >= settings_.modules.size()) throw std::out_of_range("no behaviour " + std::to_string(behaviour));
  halted_ = false;
  if (running_ == behaviour) {
    const auto g = goal();
    if (g && g->active()) return;  // it keeps running
  }
  cancel_goal();
  const auto& m = settings_.modules[behaviour];
  goal_module_ = behaviour;
  goal_id_.clear();
  topic_goal_.reset();
  started_at_ = time_;
  // The link down: nothing starts, and the next tick finds the signals stale and pauses.
  if (m.kind == ModuleKind::topic) {
    GoalProgress g;
    g.kind = GoalKind::topic;
    g.action = m.topic.topic;
    g.sent_at = g.updated_at = Clock::now();
    if (m.until_term && holds(*m.until_term)) {
      // Complete already: nothing is published, and the next tick halts it.
      g.state = GoalState::finished;
      g.status = GoalStatus::succeeded;
      topic_goal_ = std::move(g);
      running_ = behaviour;
      return;
    }
    // The connection it runs on, read first: a link that comes back meanwhile counts as lost.
    const auto link = link_.status();
    if (link.state != LinkState::connected || !link_.publish(m.topic.topic, m.goal)) return;
    g.state = GoalState::accepted;  // published: it runs until its completion holds
    topic_connects_ = link.connects;
    topic_goal_ = std::move(g);
    running_ = behaviour;
    return;
  }
  auto id = m.kind == ModuleKind::actionlib ? link_.send_actionlib_goal(m.action, m.goal)
            : m.kind == ModuleKind::service ? link_.start_service_call(m.action, m.goal)
                                            : link_.send_goal(m.action, m.action_type, m.goal);
  if (!id) return;
  goal_id_ = id.value();
  running_ = behaviour;
}

void BoundRobotWorld::stop() {
  cancel_goal();
  halted_ = false;
}

void BoundRobotWorld::tick() {
  if (over_) return;
  // The next look: a tick of the robot's clock, or of the wall's.
  if (!settings_.clock.empty() && last_clock_) {
    const double due = *last_clock_ + settings_.tick;
    const auto give_up = Clock::now() + seconds(settings_.clock_max_age);
    RobotSnapshot s = link_.snapshot();
    while (!cancelled_() && Clock::now() < give_up) {
      const auto t = clock_of(s);
      if (t && *t >= due - 1e-9) break;
      s = link_.wait_for_sensors(s.sensor_seq, std::min(give_up, Clock::now() + std::chrono::milliseconds(50)));
    }
  } else {
    const auto due = last_tick_ + seconds(settings_.tick);
    while (!cancelled_() && Clock::now() < due)
      std::this_thread::sleep_for(std::min<Clock::duration>(due - Clock::now(), std::chrono::milliseconds(20)));
  }
  if (cancelled_()) return;
  const auto now = Clock::now();
  const RobotSnapshot s = link_.snapshot();
  if (stale(s, now)) {
    // The robot safe: what runs is cancelled, and decided again once every signal is fresh.
    if (!paused_) {
      paused_ = true;
      ++pauses_;
      cancelled_by_pause_ = running_.has_value();
      cancel_goal();
    }
    last_clock_.reset();
    last_tick_ = now;
    return;
  }
  if (paused_) {
    paused_ = false;
    if (cancelled_by_pause_) halted_ = true;
    cancelled_by_pause_ = false;
  }
  const auto t = clock_of(s);
  if (settings_.clock.empty()) {
    time_ += settings_.tick;
  } else if (t && last_clock_) {
    // A clock that jumps (a simulator restarted, a bag replayed) counts as one tick, not as the
    // jump; one that goes back counts nothing.
    const double dt = *t - *last_clock_;
    time_ += dt > 10 * settings_.tick ? settings_.tick : std::max(0.0, dt);
  }
  time_ = std::min(time_, settings_.horizon);
  last_clock_ = t;
  last_tick_ = now;
  sense(s);
  if (running_ && topic_goal_) {  // a topic module ends when its completion holds, or fails at its timeout
    const auto& m = settings_.modules[*running_];
    const auto link = link_.status();
    // Lost with the link, however briefly, as an action's goal is: its stop goes out once it is back.
    if (link.state != LinkState::connected || link.connects != topic_connects_)
      finish_topic(GoalStatus::unknown, GoalState::lost);
    else if (m.until_term && holds(*m.until_term)) finish_topic(GoalStatus::succeeded);
    else if (m.timeout > 0 && time_ - started_at_ >= m.timeout - 1e-9) finish_topic(GoalStatus::aborted);
    else if (m.repeat) link_.publish(m.topic.topic, m.goal);
  }
  if (running_) {
    const auto g = goal();
    if (!g || !g->active()) {  // finished (whatever its status), failed or lost: a halt
      running_.reset();
      halted_ = true;
      if (!settings_.cmd_vel.empty()) link_.command({});  // the zero Twist, as at every stop
    }
  }
  score();
  if (over_) cancel_goal();  // the end of the episode stops what runs
}

bool BoundRobotWorld::holds(std::size_t g) const { return holds(settings_.terms[g]); }

bool BoundRobotWorld::holds(const GoalTerm& t) const {
  bool v = false;
  if (t.condition) v = truths_[*t.condition];
  else if (t.sensor) v = t.activator.truth(readings_[*t.sensor]) >= 0.5;
  return t.negated ? !v : v;
}

void BoundRobotWorld::score() {
  bool all = true;
  for (std::size_t g = 0; g < settings_.terms.size(); ++g) {
    const bool h = holds(g);
    if (h && !held_[g]) {
      ++achievements_[g];
      if (!first_achieved_[g]) first_achieved_[g] = time_;
    }
    held_[g] = h;
    all = all && complete(g);
  }
  over_ = time_ >= settings_.horizon - 1e-9 || (settings_.until == sim::Until::achieved && all);
}

bool BoundRobotWorld::complete(std::size_t g) const {
  const auto& r = settings_.rewards[g];
  return r.kind == sim::RewardKind::count ? static_cast<double>(achievements_[g]) >= r.target
                                          : first_achieved_[g].has_value();
}

double BoundRobotWorld::reward_component(std::size_t g) const {
  const auto& r = settings_.rewards.at(g);
  if (r.kind == sim::RewardKind::count)
    return std::clamp(static_cast<double>(achievements_[g]) / r.target - 1.0, -1.0, 0.0);
  if (!first_achieved_[g]) return -1.0;
  return std::max(-1.0, -*first_achieved_[g] / settings_.horizon);
}

double BoundRobotWorld::reward_accrued(std::size_t g) const {
  const auto& r = settings_.rewards.at(g);
  if (r.kind == sim::RewardKind::count || first_achieved_[g]) return reward_component(g);
  return std::max(-1.0, -time_ / settings_.horizon);
}

std::string BoundRobotWorld::outcome_name() const {
  if (!over_) return "running";
  for (std::size_t g = 0; g < settings_.terms.size(); ++g)
    if (!complete(g)) return "horizon";
  return "achieved";
}

}  // namespace sanrl::robot_bridge
