#include "agent/network.hpp"

#include "agent/json_checker.hpp"
#include "agent/json_document.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <initializer_list>
#include <unordered_map>
#include <unordered_set>

#include <nlohmann/json.hpp>

namespace sanrl::agent {
namespace {

using nlohmann::json;

// A name as a JSON string in a message. Names from a command line (--state, --priorities)
// need not be UTF-8, and dump() would throw on them: invalid bytes are shown as U+FFFD
// (found by fuzz/spread_fuzz.cpp).
std::string quote(std::string_view s) {
  return json(std::string(s)).dump(-1, ' ', false, json::error_handler_t::replace);
}

// The shared checker, plus what only networks have: user-facing names.
class Checker : public JsonChecker {
 public:
  bool name(const json& j, const std::string& path, std::string_view what) {
    if (!string(j, path)) return false;
    if (!is_valid_name(j.get_ref<const std::string&>()))
      return fail(path, "invalid " + std::string(what) + " name " + quote(j.get_ref<const std::string&>()) +
                            " (use letters, digits, '_', '-' or '.', not only dots)");
    return true;
  }
};

// Reads a literal list, de-duplicated, rejecting a literal beside its negation.
// Condition names to indices while loading: a network of 10,000 modules loads in linear time.
using ConditionIndex = std::unordered_map<std::string_view, std::size_t>;

std::optional<LiteralIndex> resolve_literal(const ConditionIndex& conditions, std::string_view text) {
  const bool negated = !text.empty() && text.front() == '!';
  if (negated) text.remove_prefix(1);
  auto it = conditions.find(text);
  if (it == conditions.end()) return std::nullopt;
  return literal_of(it->second, negated);
}

bool read_literals(Checker& check, const Network& net, const ConditionIndex& conditions, const json& j,
                   const std::string& path, std::vector<LiteralIndex>& out) {
  if (!check.array(j, path)) return false;
  std::unordered_set<LiteralIndex> seen;  // a list of thousands of literals loads in linear time too
  for (std::size_t i = 0; i < j.size(); ++i) {
    const auto item_path = Checker::index(path, i);
    if (!check.string(j[i], item_path)) return false;
    const auto& text = j[i].get_ref<const std::string&>();
    auto literal = resolve_literal(conditions, text);
    if (!literal) {
      const std::string_view cond = !text.empty() && text[0] == '!' ? std::string_view(text).substr(1) : text;
      return check.fail(item_path, "unknown condition " + quote(cond));
    }
    if (seen.contains(negation_of(*literal)))
      return check.fail(item_path, quote(text) + " contradicts " + quote(net.literal_name(negation_of(*literal))) +
                                       " in the same list");
    if (seen.insert(*literal).second) out.push_back(*literal);
  }
  return true;
}

void add_unique(std::vector<LiteralIndex>& list, std::unordered_set<LiteralIndex>& in_list, LiteralIndex l) {
  if (in_list.insert(l).second) list.push_back(l);
}

bool read_params(Checker& check, const json& j, SpreadingParams& p) {
  const std::string path = "params";
  if (!check.object(j, path,
                    {"pi", "theta", "phi", "zeta", "delta", "omega", "theta_decay", "executability", "truth_step",
                     "decision_period"},
                    {}))
    return false;
  struct Field {
    const char* key;
    double* value;
    bool positive;  // > 0 rather than >= 0
  };
  const Field fields[] = {{"pi", &p.pi, true},       {"theta", &p.theta, true}, {"phi", &p.phi, false},
                          {"zeta", &p.zeta, true},   {"delta", &p.delta, false}, {"omega", &p.omega, false},
                          {"theta_decay", &p.theta_decay, true}};
  for (const auto& f : fields) {
    if (!j.contains(f.key)) continue;
    const auto field_path = Checker::child(path, f.key);
    double v = 0;
    if (!check.number(j[f.key], field_path, v)) return false;
    if (f.positive ? v <= 0 : v < 0)
      return check.fail(field_path, std::string("must be ") + (f.positive ? "> 0" : ">= 0"));
    // Far beyond any useful weight, and a bound that keeps the activations finite.
    if (v > k_max_weight) return check.fail(field_path, "must be at most 1000000");
    *f.value = v;
  }
  if (p.theta_decay >= 1) return check.fail("params.theta_decay", "must be < 1 (the threshold must fall)");
  if (j.contains("executability")) {
    double v = 0;
    if (!check.number(j["executability"], "params.executability", v)) return false;
    if (v <= 0 || v > 1) return check.fail("params.executability", "must be in (0, 1]: a product of truths");
    p.executability = v;
  }
  if (j.contains("truth_step")) {
    double v = 0;
    if (!check.number(j["truth_step"], "params.truth_step", v)) return false;
    if (v <= 0 || v > 1) return check.fail("params.truth_step", "must be in (0, 1]: a change of a truth");
    p.truth_step = v;
  }
  if (j.contains("decision_period")) {
    double v = 0;
    if (!check.number(j["decision_period"], "params.decision_period", v)) return false;
    if (v < 0) return check.fail("params.decision_period", "must be >= 0 (0: no periodic decision)");
    if (v > k_max_weight) return check.fail("params.decision_period", "must be at most 1000000");
    p.decision_period = v;
  }
  return true;
}

// A condition that names a sensor: {"name", "sensor", "activator": {"kind", ...}}.
bool read_sensing(Checker& check, const json& j, const std::string& path, Sensing& out) {
  if (!check.name(j["sensor"], path + ".sensor", "sensor")) return false;
  out.sensor = j["sensor"].get<std::string>();
  if (!j.contains("activator")) return true;  // boolean: the reading is 0 or not
  const auto apath = path + ".activator";
  const auto& a = j["activator"];
  if (!check.object(a, apath, {"kind", "at", "from", "to", "inverse"}, {"kind"})) return false;
  if (!check.string(a["kind"], apath + ".kind")) return false;
  const auto& kind = a["kind"].get_ref<const std::string&>();
  auto& act = out.activator;
  auto only = [&](std::initializer_list<std::string_view> keys) {
    for (const auto& [key, value] : a.items())
      if (key != "kind" && key != "inverse" && std::find(keys.begin(), keys.end(), key) == keys.end())
        return check.fail(Checker::child(apath, key), "not a field of a " + kind + " activator");
    for (auto key : keys)
      if (!a.contains(key)) return check.fail(Checker::child(apath, key), "missing required key");
    return true;
  };
  if (kind == "boolean") {
    act.kind = Activator::Kind::boolean;
    if (!only({})) return false;
  } else if (kind == "threshold") {
    act.kind = Activator::Kind::threshold;
    if (!only({"at"}) || !check.number(a["at"], apath + ".at", act.from)) return false;
    act.to = act.from;
  } else if (kind == "ramp") {
    act.kind = Activator::Kind::ramp;
    if (!only({"from", "to"}) || !check.number(a["from"], apath + ".from", act.from) ||
        !check.number(a["to"], apath + ".to", act.to))
      return false;
    if (!(act.to > act.from))
      return check.fail(apath + ".to", "must be above from (a ramp rises from `from` to `to`; set inverse for one "
                                       "that falls)");
    if (!std::isfinite(act.to - act.from)) return check.fail(apath + ".to", "too far from from");
  } else {
    return check.fail(apath + ".kind", "unknown activator " + quote(kind) + " (expected boolean, threshold or ramp)");
  }
  if (a.contains("inverse") && !check.boolean(a["inverse"], apath + ".inverse", act.inverse)) return false;
  return true;
}

}  // namespace

bool is_valid_name(std::string_view name) {
  if (name.empty() || name.size() > 128) return false;
  // "." and ".." would be dot segments in a URL (/v1/networks/..), which clients remove.
  if (name.find_first_not_of('.') == std::string_view::npos) return false;
  return std::all_of(name.begin(), name.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' || c == '-' ||
           c == '.';
  });
}

std::optional<std::string> priority_error(double value) {
  if (!std::isfinite(value)) return "must be a finite number";
  if (value < 0) return "must be >= 0";
  if (value > k_max_weight) return "must be at most 1000000";  // Σp and w ζ stay finite
  return std::nullopt;
}

std::optional<std::size_t> Network::find_condition(std::string_view n) const {
  for (std::size_t i = 0; i < conditions.size(); ++i)
    if (conditions[i] == n) return i;
  return std::nullopt;
}

std::optional<std::size_t> Network::find_module(std::string_view n) const {
  for (std::size_t i = 0; i < modules.size(); ++i)
    if (modules[i].name == n) return i;
  return std::nullopt;
}

std::optional<std::size_t> Network::find_goal(std::string_view n) const {
  for (std::size_t i = 0; i < goals.size(); ++i)
    if (goals[i].name == n) return i;
  return std::nullopt;
}

std::string Network::literal_name(LiteralIndex l) const {
  return (is_negated(l) ? "!" : "") + conditions.at(condition_of(l));
}

std::optional<LiteralIndex> Network::parse_literal(std::string_view text) const {
  const bool negated = !text.empty() && text.front() == '!';
  if (negated) text.remove_prefix(1);
  auto c = find_condition(text);
  if (!c) return std::nullopt;
  return literal_of(*c, negated);
}

bool Network::executable(std::size_t module, const State& s) const {
  const auto& pre = modules[module].pre;
  return std::all_of(pre.begin(), pre.end(), [&](LiteralIndex l) { return s.holds(l); });
}

std::vector<std::string> Network::true_conditions(const State& s) const {
  std::vector<std::string> out;
  for (std::size_t c = 0; c < conditions.size(); ++c)
    if (s.condition(c)) out.push_back(conditions[c]);
  return out;
}

double Activator::truth(double reading) const {
  double t = 0;  // a reading that is not a number is false
  switch (kind) {
    case Kind::boolean: t = reading != 0 && !std::isnan(reading) ? 1 : 0; break;
    case Kind::threshold: t = reading >= from ? 1 : 0; break;
    case Kind::ramp:
      t = reading >= to ? 1 : reading > from ? (reading - from) / (to - from) : 0;
      break;
  }
  return inverse && !std::isnan(reading) ? 1 - t : t;
}

bool Network::continuous() const {
  return std::any_of(sensing.begin(), sensing.end(), [](const auto& s) { return s.has_value(); });
}

std::vector<double> Network::default_priorities() const {
  std::vector<double> w;
  w.reserve(goals.size());
  for (const auto& g : goals) w.push_back(g.priority);
  return w;
}

Result<Network> parse_network(std::string_view json_text) {
  auto document = parse_json_document(json_text);
  if (!document) return document.error();
  return network_from_json(document.value());
}

Result<Network> network_from_json(const json& doc) {
  Checker check;
  Network net;
  auto failed = [&]() -> Result<Network> { return *check.error; };

  if (!check.object(doc, "", {"name", "conditions", "modules", "goals", "params"},
                    {"name", "conditions", "modules", "goals"}))
    return failed();
  if (!check.name(doc["name"], "name", "network")) return failed();
  net.name = doc["name"].get<std::string>();

  const auto& conds = doc["conditions"];
  if (!check.array(conds, "conditions")) return failed();
  if (conds.empty()) return Error{"conditions", "a network needs at least one condition"};
  for (std::size_t i = 0; i < conds.size(); ++i) {
    const auto path = Checker::index("conditions", i);
    if (conds[i].is_object()) {  // a continuous condition
      if (!check.object(conds[i], path, {"name", "sensor", "activator"}, {"name", "sensor"})) return failed();
      if (!check.name(conds[i]["name"], path + ".name", "condition")) return failed();
      Sensing sensing;
      if (!read_sensing(check, conds[i], path, sensing)) return failed();
      net.sensing.resize(i + 1);
      net.sensing[i] = std::move(sensing);
      net.conditions.push_back(conds[i]["name"].get<std::string>());
      continue;
    }
    if (!conds[i].is_string())
      return Error{path, "expected a condition name or an object with a sensor, got " + Checker::describe(conds[i])};
    if (!check.name(conds[i], path, "condition")) return failed();
    net.conditions.push_back(conds[i].get<std::string>());
  }
  if (!net.sensing.empty()) net.sensing.resize(net.conditions.size());
  // Indexed after the vector is complete, so the views stay valid.
  ConditionIndex condition_index;
  for (std::size_t i = 0; i < net.conditions.size(); ++i) {
    if (!condition_index.emplace(net.conditions[i], i).second)
      return Error{Checker::index("conditions", i) + (net.sensed(i) ? ".name" : ""),
                   "duplicate condition " + quote(net.conditions[i])};
  }
  std::unordered_set<std::string> module_names;

  const auto& mods = doc["modules"];
  if (!check.array(mods, "modules")) return failed();
  if (mods.empty()) return Error{"modules", "a network needs at least one competence module"};
  for (std::size_t i = 0; i < mods.size(); ++i) {
    const auto path = Checker::index("modules", i);
    const auto& m = mods[i];
    if (!check.object(m, path, {"name", "pre", "add", "del"}, {"name", "pre", "add"})) return failed();
    CompetenceModule module;
    if (!check.name(m["name"], path + ".name", "module")) return failed();
    module.name = m["name"].get<std::string>();
    if (!module_names.insert(module.name).second)
      return Error{path + ".name", "duplicate module name " + quote(module.name)};
    if (!read_literals(check, net, condition_index, m["pre"], path + ".pre", module.pre)) return failed();
    if (!read_literals(check, net, condition_index, m["add"], path + ".add", module.add)) return failed();
    if (m.contains("del") && !read_literals(check, net, condition_index, m["del"], path + ".del", module.del))
      return failed();
    // Completion: a_x implies deleting the negations, d_x implies adding them.
    std::unordered_set<LiteralIndex> in_add(module.add.begin(), module.add.end());
    std::unordered_set<LiteralIndex> in_del(module.del.begin(), module.del.end());
    for (std::size_t k = 0; k < module.del.size(); ++k) {
      if (in_add.contains(module.del[k]))
        return Error{Checker::index(path + ".del", k),
                     quote(net.literal_name(module.del[k])) + " is also in add: a module cannot both make a "
                                                               "literal true and false"};
    }
    const auto add = module.add;
    const auto del = module.del;
    for (auto l : add) add_unique(module.del, in_del, negation_of(l));
    for (auto l : del) add_unique(module.add, in_add, negation_of(l));
    net.modules.push_back(std::move(module));
  }

  const auto& goals = doc["goals"];
  if (!check.array(goals, "goals")) return failed();
  std::unordered_set<std::string> goal_names;
  std::unordered_map<LiteralIndex, std::size_t> goal_of_literal;  // 20,000 goals load in linear time
  for (std::size_t i = 0; i < goals.size(); ++i) {
    const auto path = Checker::index("goals", i);
    const auto& g = goals[i];
    if (!check.object(g, path, {"name", "literal", "priority"}, {"name", "literal"})) return failed();
    Goal goal;
    if (!check.name(g["name"], path + ".name", "goal")) return failed();
    goal.name = g["name"].get<std::string>();
    if (!goal_names.insert(goal.name).second) return Error{path + ".name", "duplicate goal name " + quote(goal.name)};
    if (!check.string(g["literal"], path + ".literal")) return failed();
    const auto& text = g["literal"].get_ref<const std::string&>();
    auto literal = resolve_literal(condition_index, text);
    if (!literal) {
      const std::string_view cond = !text.empty() && text[0] == '!' ? std::string_view(text).substr(1) : text;
      return Error{path + ".literal", "unknown condition " + quote(cond)};
    }
    if (auto other = goal_of_literal.find(*literal); other != goal_of_literal.end())
      return Error{path + ".literal",
                   "the goal " + quote(net.goals[other->second].name) + " already has the literal " + quote(text)};
    goal_of_literal.emplace(*literal, net.goals.size());
    goal.literal = *literal;
    if (g.contains("priority")) {
      if (!check.number(g["priority"], path + ".priority", goal.priority)) {
        // JSON cannot write NaN or infinity, but 1e999 parses to infinity.
        return failed();
      }
      if (auto why = priority_error(goal.priority)) return Error{path + ".priority", *why};
    }
    net.goals.push_back(std::move(goal));
  }

  if (doc.contains("params") && !read_params(check, doc["params"], net.params)) return failed();
  return net;
}

json to_json(const Network& net) {
  auto literals = [&](const std::vector<LiteralIndex>& ls) {
    json out = json::array();
    for (auto l : ls) out.push_back(net.literal_name(l));
    return out;
  };
  json modules = json::array();
  for (const auto& m : net.modules)
    modules.push_back({{"name", m.name}, {"pre", literals(m.pre)}, {"add", literals(m.add)}, {"del", literals(m.del)}});
  json goals = json::array();
  for (const auto& g : net.goals)
    goals.push_back({{"name", g.name}, {"literal", net.literal_name(g.literal)}, {"priority", g.priority}});
  json conditions = json::array();
  for (std::size_t c = 0; c < net.conditions.size(); ++c) {
    const auto* sensed = net.sensed(c);
    if (!sensed) {
      conditions.push_back(net.conditions[c]);
      continue;
    }
    const auto& a = sensed->activator;
    json activator;
    switch (a.kind) {
      case Activator::Kind::boolean: activator = {{"kind", "boolean"}}; break;
      case Activator::Kind::threshold: activator = {{"kind", "threshold"}, {"at", a.from}}; break;
      case Activator::Kind::ramp: activator = {{"kind", "ramp"}, {"from", a.from}, {"to", a.to}}; break;
    }
    activator["inverse"] = a.inverse;
    conditions.push_back({{"name", net.conditions[c]}, {"sensor", sensed->sensor}, {"activator", activator}});
  }
  const auto& p = net.params;
  return {{"name", net.name},
          {"conditions", conditions},
          {"modules", modules},
          {"goals", goals},
          {"params",
           {{"pi", p.pi}, {"theta", p.theta}, {"phi", p.phi}, {"zeta", p.zeta}, {"delta", p.delta},
            {"omega", p.omega}, {"theta_decay", p.theta_decay}, {"executability", p.executability},
            {"truth_step", p.truth_step}, {"decision_period", p.decision_period}}}};
}

namespace {
std::vector<std::string_view> split(std::string_view text, char sep) {
  std::vector<std::string_view> out;
  std::size_t start = 0;
  while (start <= text.size()) {
    auto end = text.find(sep, start);
    if (end == std::string_view::npos) end = text.size();
    out.push_back(text.substr(start, end - start));
    start = end + 1;
  }
  return out;
}
std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}
}  // namespace

Result<State> parse_state(const Network& net, std::string_view literals) {
  State s(net.conditions.size());
  std::vector<int> seen(net.conditions.size(), -1);  // -1 unseen, 0 false, 1 true
  if (trim(literals).empty()) return s;
  const auto items = split(literals, ',');
  for (std::size_t i = 0; i < items.size(); ++i) {
    const auto item = trim(items[i]);
    const std::string path;  // the message quotes the item itself
    if (item.empty()) return Error{path, "empty literal at position " + std::to_string(i + 1)};
    auto l = net.parse_literal(item);
    if (!l) {
      const auto cond = item.front() == '!' ? item.substr(1) : item;
      return Error{path, "unknown condition " + quote(cond)};
    }
    const auto c = condition_of(*l);
    const int value = is_negated(*l) ? 0 : 1;
    if (seen[c] != -1 && seen[c] != value)
      return Error{path, quote(item) + " contradicts " + quote(net.literal_name(negation_of(*l)))};
    seen[c] = value;
    s.set(c, value == 1);
  }
  return s;
}

Result<std::vector<double>> parse_truths(const Network& net, std::string_view literals, std::vector<bool>* given) {
  std::vector<double> truth(net.conditions.size(), 0.0);
  std::vector<bool> seen(net.conditions.size(), false);
  if (given) *given = seen;
  if (trim(literals).empty()) return truth;
  const auto items = split(literals, ',');
  for (std::size_t i = 0; i < items.size(); ++i) {
    const auto item = trim(items[i]);
    if (item.empty()) return Error{"", "empty literal at position " + std::to_string(i + 1)};
    const auto eq = item.find('=');
    const auto name = trim(item.substr(0, eq));
    auto l = net.parse_literal(name);
    if (!l) {
      const auto cond = !name.empty() && name.front() == '!' ? name.substr(1) : name;
      return Error{"", "unknown condition " + quote(cond)};
    }
    double value = is_negated(*l) ? 0.0 : 1.0;
    if (eq != std::string_view::npos) {
      if (is_negated(*l)) return Error{"", quote(item) + ": a truth is given to a condition, not to its negation"};
      const auto text = trim(item.substr(eq + 1));
      auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
      if (text.empty() || ec != std::errc() || ptr != text.data() + text.size())
        return Error{"", quote(item) + ": not a number: " + quote(text)};
      if (!(value >= 0 && value <= 1)) return Error{"", quote(item) + ": a truth must be in [0, 1]"};
      value += 0.0;  // -0 is 0
    }
    const auto c = condition_of(*l);
    if (seen[c] && truth[c] != value)
      return Error{"", quote(item) + " contradicts what is given before for " + quote(net.conditions[c])};
    seen[c] = true;
    truth[c] = value;
  }
  if (given) *given = std::move(seen);
  return truth;
}

std::optional<Error> apply_readings(const Network& net, std::string_view readings, std::vector<double>& truths,
                                    const std::vector<bool>* given) {
  if (truths.size() != net.conditions.size()) return Error{"", "one truth per condition is needed"};
  if (trim(readings).empty()) return std::nullopt;
  for (auto raw : split(readings, ',')) {
    const auto item = trim(raw);
    const auto eq = item.find('=');
    if (eq == std::string_view::npos) return Error{"", "expected SENSOR=READING, got " + quote(item)};
    const auto sensor = trim(item.substr(0, eq));
    const auto text = trim(item.substr(eq + 1));
    if (sensor.empty()) return Error{"", "a reading without a sensor name: " + quote(item)};
    double reading = 0;
    auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), reading);
    if (text.empty() || ec != std::errc() || ptr != text.data() + text.size() || !std::isfinite(reading))
      return Error{std::string(sensor), "not a finite number: " + quote(text)};
    bool read = false;
    for (std::size_t c = 0; c < net.conditions.size(); ++c) {
      if (const auto* sensed = net.sensed(c); sensed && sensed->sensor == sensor) {
        if (given && c < given->size() && (*given)[c])  // which of the two truths was meant?
          return Error{"", "the condition " + quote(net.conditions[c]) + " reads " + quote(sensor) +
                               " and is given a truth too"};
        truths[c] = sensed->activator.truth(reading);
        read = true;
      }
    }
    if (!read) return Error{"", "no condition of the network reads the sensor " + quote(sensor)};
  }
  return std::nullopt;
}

Result<std::vector<double>> parse_priorities(const Network& net, std::string_view text) {
  auto w = net.default_priorities();
  if (trim(text).empty()) return w;
  std::vector<bool> given(w.size(), false);
  for (auto raw : split(text, ',')) {
    const auto item = trim(raw);
    const auto eq = item.find('=');
    if (eq == std::string_view::npos) return Error{"", "expected NAME=VALUE, got " + quote(item)};
    const auto name = trim(item.substr(0, eq));
    const auto value_text = trim(item.substr(eq + 1));
    auto g = net.find_goal(name);
    if (!g) return Error{"", "unknown goal " + quote(name)};
    if (given[*g]) return Error{std::string(name), "given twice"};  // which one was meant?
    given[*g] = true;
    double value = 0;
    const auto* first = value_text.data();
    const auto* last = first + value_text.size();
    auto [ptr, ec] = std::from_chars(first, last, value);
    if (value_text.empty() || ec != std::errc() || ptr != last)
      return Error{std::string(name), "not a number: " + quote(value_text)};
    if (auto why = priority_error(value)) return Error{std::string(name), *why};
    w[*g] = value;
  }
  return w;
}

}  // namespace sanrl::agent
