#include "sim/symbolic_world.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "agent/json_document.hpp"
#include "sim/document_checker.hpp"

namespace sanrl::sim {
namespace {

using agent::Error;
using agent::LiteralIndex;
using nlohmann::json;

std::string quote(std::string_view s) { return json(std::string(s)).dump(); }

// The shared checker, plus what only symbolic worlds have: literals and names of the network.
class Checker : public DocumentChecker {
 public:
  explicit Checker(const agent::Network& net) : net_(net) {}

  // A literal the world may set: not one of a sensed condition, whose truth is its sensor's.
  bool literal(const json& j, const std::string& path, LiteralIndex& out) {
    if (!string(j, path)) return false;
    const auto& text = j.get_ref<const std::string&>();
    auto l = net_.parse_literal(text);
    if (!l) return fail(path, "unknown condition " + quote(text.starts_with('!') ? text.substr(1) : text));
    if (const auto* sensed = net_.sensed(agent::condition_of(*l)))
      return fail(path, quote(net_.conditions[agent::condition_of(*l)]) + " is read from the sensor " +
                            quote(sensed->sensor) + ": the world cannot set it");
    out = *l;
    return true;
  }

  // A literal list; a literal beside its negation is a contradiction.
  bool literals(const json& j, const std::string& path, std::vector<LiteralIndex>& out) {
    if (!array(j, path)) return false;
    out.clear();
    for (std::size_t i = 0; i < j.size(); ++i) {
      LiteralIndex l = 0;
      if (!literal(j[i], index(path, i), l)) return false;
      if (std::find(out.begin(), out.end(), agent::negation_of(l)) != out.end())
        return fail(index(path, i), quote(net_.literal_name(l)) + " contradicts " +
                                        quote(net_.literal_name(agent::negation_of(l))) + " in the same list");
      if (std::find(out.begin(), out.end(), l) == out.end()) out.push_back(l);
    }
    return true;
  }

  // The index of the network's module (or goal) a string names.
  enum class Part { module, goal };
  bool named(const json& j, const std::string& path, Part part, std::size_t& out) {
    if (!string(j, path)) return false;
    const auto& name = j.get_ref<const std::string&>();
    auto i = part == Part::module ? net_.find_module(name) : net_.find_goal(name);
    const char* what = part == Part::module ? "module " : "goal ";
    if (!i) return fail(path, "the network \"" + net_.name + "\" has no " + what + j.dump());
    out = *i;
    return true;
  }

  // One of the strings in `choices`, by position.
  bool choice(const json& j, const std::string& path, std::initializer_list<std::string_view> choices,
              std::size_t& out) {
    std::string expected;
    for (auto c : choices) expected += (expected.empty() ? "" : " or ") + quote(c);
    if (!j.is_string()) return fail(path, "expected " + expected + ", got " + describe(j));
    auto it = std::find(choices.begin(), choices.end(), j.get_ref<const std::string&>());
    if (it == choices.end()) return fail(path, "expected " + expected + ", got " + j.dump());
    out = static_cast<std::size_t>(it - choices.begin());
    return true;
  }

 private:
  const agent::Network& net_;
};

// Each listed entry of `key` (an array of objects) in turn; read(entry, path) says if it was good.
template <class Read>
bool each(Checker& check, const json& doc, std::string_view key, Read read) {
  const std::string k(key);
  if (!doc.contains(k)) return true;
  if (!check.array(doc[k], k)) return false;
  for (std::size_t i = 0; i < doc[k].size(); ++i)
    if (!read(doc[k][i], Checker::index(k, i))) return false;
  return true;
}

bool read_quantity(Checker& check, const json& j, const std::string& path, SymbolicDomain& d) {
  Quantity q;
  if (!check.object(j, path, {"name", "initial", "min", "max", "rate"}, {"name"}) ||
      !check.string(j["name"], Checker::child(path, "name")))
    return false;
  q.name = j["name"].get<std::string>();
  if (!agent::is_valid_name(q.name))
    return check.fail(Checker::child(path, "name"), "invalid quantity name " + quote(q.name));
  for (const auto& other : d.quantities)
    if (other.name == q.name) return check.fail(Checker::child(path, "name"), "quantity " + quote(q.name) + " is listed twice");
  double bound = 0;
  if (j.contains("min")) {
    if (!check.number(j["min"], Checker::child(path, "min"), bound)) return false;
    q.min = bound;
  }
  if (j.contains("max")) {
    if (!check.number(j["max"], Checker::child(path, "max"), bound)) return false;
    if (q.min && bound < *q.min) return check.fail(Checker::child(path, "max"), "must not be below min");
    q.max = bound;
  }
  // Left out, initial is 0 brought within the bounds.
  if (q.min) q.initial = std::max(q.initial, *q.min);
  if (q.max) q.initial = std::min(q.initial, *q.max);
  if (!check.number(j, path, "initial", q.initial, Range::any) || !check.number(j, path, "rate", q.rate, Range::any))
    return false;
  if ((q.min && q.initial < *q.min) || (q.max && q.initial > *q.max))
    return check.fail(Checker::child(path, "initial"), "must be within min and max");
  d.quantities.push_back(std::move(q));
  return true;
}

// {"quantity": amount, ...}: what a module adds to each on success.
bool read_changes(Checker& check, const json& j, const std::string& path, const SymbolicDomain& d,
                  std::vector<std::pair<std::size_t, double>>& out) {
  if (!j.is_object()) return check.fail(path, "expected an object, got " + Checker::describe(j));
  out.clear();
  for (const auto& [name, amount] : j.items()) {
    const auto q = std::find_if(d.quantities.begin(), d.quantities.end(), [&](const Quantity& x) { return x.name == name; });
    if (q == d.quantities.end()) {
      std::string known;
      for (const auto& x : d.quantities) known += (known.empty() ? "" : ", ") + x.name;
      return check.fail(Checker::child(path, name),
                        "no quantity " + quote(name) + (known.empty() ? " (the world has none)" : " (it has " + known + ")"));
    }
    double v = 0;
    if (!check.number(amount, Checker::child(path, name), v)) return false;
    out.emplace_back(static_cast<std::size_t>(q - d.quantities.begin()), v);
  }
  return true;
}

bool read_module(Checker& check, const json& j, const std::string& path, SymbolicDomain& d,
                 std::vector<bool>& listed) {
  std::size_t x = 0;
  if (!check.object(j, path, {"name", "duration", "success", "effects", "changes"}, {"name"}) ||
      !check.named(j["name"], Checker::child(path, "name"), Checker::Part::module, x))
    return false;
  if (listed[x]) return check.fail(Checker::child(path, "name"), "module " + j["name"].dump() + " is listed twice");
  listed[x] = true;
  auto& m = d.modules[x];
  if (!check.number(j, path, "duration", m.duration, Range::positive) ||
      !check.number(j, path, "success", m.success, Range::probability))
    return false;
  if (j.contains("changes") && !read_changes(check, j["changes"], Checker::child(path, "changes"), d, m.changes))
    return false;
  return !j.contains("effects") || check.literals(j["effects"], Checker::child(path, "effects"), m.effects);
}

bool read_event(Checker& check, const json& j, const std::string& path, SymbolicDomain& d) {
  ExogenousEvent e;
  if (!check.object(j, path, {"name", "literal", "rate"}, {"name", "literal", "rate"}) ||
      !check.string(j["name"], Checker::child(path, "name")) ||
      !check.literal(j["literal"], Checker::child(path, "literal"), e.literal) ||
      !check.number(j, path, "rate", e.rate, Range::non_negative))
    return false;
  e.name = j["name"].get<std::string>();
  if (!agent::is_valid_name(e.name))
    return check.fail(Checker::child(path, "name"), "invalid event name " + quote(e.name));
  d.events.push_back(std::move(e));
  return true;
}

bool read_reward(Checker& check, const json& j, const std::string& path, SymbolicDomain& d,
                 std::vector<bool>& listed) {
  std::size_t g = 0, kind = 0;
  if (!check.object(j, path, {"goal", "kind", "target"}, {"goal", "kind"}) ||
      !check.named(j["goal"], Checker::child(path, "goal"), Checker::Part::goal, g) ||
      !check.choice(j["kind"], Checker::child(path, "kind"), {"time", "count"}, kind))
    return false;
  if (listed[g]) return check.fail(Checker::child(path, "goal"), "goal " + j["goal"].dump() + " is listed twice");
  listed[g] = true;
  auto& r = d.rewards[g];
  r.kind = kind == 0 ? RewardKind::time : RewardKind::count;
  if (j.contains("target") && r.kind == RewardKind::time)
    return check.fail(Checker::child(path, "target"), "only a reward of kind \"count\" has a target");
  return check.number(j, path, "target", r.target, Range::positive);
}

}  // namespace

agent::Result<SymbolicDomain> parse_symbolic_domain(std::string_view json_text, const agent::Network& network) {
  auto document = agent::parse_json_document(json_text);
  if (!document) return document.error();
  return symbolic_domain_from_json(document.value(), network);
}

agent::Result<SymbolicDomain> symbolic_domain_from_json(const json& doc, const agent::Network& network) {
  Checker check(network);
  auto failed = [&]() -> agent::Result<SymbolicDomain> { return *check.error; };
  SymbolicDomain d;
  d.network = network;
  d.initial = agent::State(network.conditions.size());
  d.modules.resize(network.modules.size());
  // The default effects are the completed add list, but for a sensed condition's literals.
  for (std::size_t x = 0; x < network.modules.size(); ++x)
    for (const auto l : network.modules[x].add)
      if (!network.sensed(agent::condition_of(l))) d.modules[x].effects.push_back(l);
  d.rewards.resize(network.goals.size());

  if (!check.object(doc, "",
                    {"kind", "name", "tick", "horizon", "idle_time", "initial", "quantities", "modules", "events",
                     "rewards", "until"},
                    {"name", "horizon"}))
    return failed();
  std::size_t ignored = 0, until = 0;
  if (doc.contains("kind") && !check.choice(doc["kind"], "kind", {"symbolic"}, ignored)) return failed();
  if (!check.string(doc["name"], "name")) return failed();
  d.name = doc["name"].get<std::string>();
  if (!agent::is_valid_name(d.name))
    return Error{"name", "invalid world name " + quote(d.name) + " (use letters, digits, '_', '-' or '.', not only dots)"};
  if (!check.number(doc, "", "tick", d.tick, Range::positive) ||
      !check.number(doc, "", "horizon", d.horizon, Range::positive) ||
      !check.number(doc, "", "idle_time", d.idle_time, Range::non_negative))
    return failed();
  if (d.tick > d.horizon) return Error{"tick", "must not exceed horizon"};
  if (d.horizon / d.tick > 1e7) return Error{"horizon", "more than 10,000,000 ticks: raise tick or lower horizon"};

  if (doc.contains("initial")) {
    std::vector<LiteralIndex> initial;
    if (!check.literals(doc["initial"], "initial", initial)) return failed();
    for (auto l : initial) d.initial.set(agent::condition_of(l), !agent::is_negated(l));
  }
  std::vector<bool> module_listed(network.modules.size(), false), goal_listed(network.goals.size(), false);
  if (!each(check, doc, "quantities", [&](const json& j, const std::string& p) { return read_quantity(check, j, p, d); }) ||
      !each(check, doc, "modules", [&](const json& j, const std::string& p) {
        return read_module(check, j, p, d, module_listed);
      }) ||
      !each(check, doc, "events", [&](const json& j, const std::string& p) { return read_event(check, j, p, d); }) ||
      !each(check, doc, "rewards", [&](const json& j, const std::string& p) {
        return read_reward(check, j, p, d, goal_listed);
      }))
    return failed();
  if (doc.contains("until") && !check.choice(doc["until"], "until", {"achieved", "horizon"}, until)) return failed();
  d.until = until == 0 ? Until::achieved : Until::horizon;
  return d;
}

json to_json(const SymbolicDomain& d) {
  const auto& net = d.network;
  auto literals = [&](const std::vector<LiteralIndex>& ls) {
    json out = json::array();
    for (auto l : ls) out.push_back(net.literal_name(l));
    return out;
  };
  json modules = json::array(), events = json::array(), rewards = json::array(), quantities = json::array();
  for (const auto& q : d.quantities) {
    json j = {{"name", q.name}, {"initial", q.initial}};
    if (q.min) j["min"] = *q.min;
    if (q.max) j["max"] = *q.max;
    j["rate"] = q.rate;
    quantities.push_back(std::move(j));
  }
  for (std::size_t x = 0; x < d.modules.size(); ++x) {
    json m = {{"name", net.modules[x].name},
              {"duration", d.modules[x].duration},
              {"success", d.modules[x].success},
              {"effects", literals(d.modules[x].effects)}};
    if (!d.modules[x].changes.empty()) {
      json changes = json::object();
      for (const auto& [q, amount] : d.modules[x].changes) changes[d.quantities[q].name] = amount;
      m["changes"] = std::move(changes);
    }
    modules.push_back(std::move(m));
  }
  for (const auto& e : d.events)
    events.push_back({{"name", e.name}, {"literal", net.literal_name(e.literal)}, {"rate", e.rate}});
  for (std::size_t g = 0; g < d.rewards.size(); ++g) {
    json r = {{"goal", net.goals[g].name}, {"kind", d.rewards[g].kind == RewardKind::time ? "time" : "count"}};
    if (d.rewards[g].kind == RewardKind::count) r["target"] = d.rewards[g].target;
    rewards.push_back(std::move(r));
  }
  json out = {{"kind", "symbolic"},
              {"name", d.name},
              {"tick", d.tick},
              {"horizon", d.horizon},
              {"idle_time", d.idle_time},
              {"initial", net.true_conditions(d.initial)}};
  if (!d.quantities.empty()) out["quantities"] = std::move(quantities);
  out["modules"] = std::move(modules);
  out["events"] = std::move(events);
  out["rewards"] = std::move(rewards);
  out["until"] = d.until == Until::achieved ? "achieved" : "horizon";
  return out;
}

std::optional<SymbolicDomain> builtin_symbolic_domain(std::string_view name) {
  const auto text = builtin_symbolic_json(name);
  if (text.empty()) return std::nullopt;
  auto net = agent::parse_network(builtin_symbolic_network(name));
  if (!net) throw std::logic_error("built-in network of " + std::string(name) + ": " + net.error().what());
  auto d = parse_symbolic_domain(text, net.value());
  if (!d) throw std::logic_error("built-in symbolic world " + std::string(name) + ": " + d.error().what());
  return std::move(d).value();
}

// ---- the world ----

const char* to_string(ModuleEnd e) {
  switch (e) {
    case ModuleEnd::none: return "none";
    case ModuleEnd::succeeded: return "succeeded";
    case ModuleEnd::failed: return "failed";
    case ModuleEnd::interrupted: return "interrupted";
    case ModuleEnd::idled: return "idled";
  }
  return "none";
}

double SymbolicWorld::running_for() const {
  return running_ ? static_cast<double>(ticks_ - started_) * domain_.tick : 0.0;
}

SymbolicWorld::SymbolicWorld(SymbolicDomain domain) : domain_(std::move(domain)) {
  for (const auto& e : domain_.events) event_p_.push_back(-std::expm1(-e.rate * domain_.tick));
  // A sensed condition whose sensor is a quantity of this world follows it.
  for (std::size_t c = 0; c < domain_.network.conditions.size(); ++c)
    if (const auto* sensed = domain_.network.sensed(c))
      for (std::size_t q = 0; q < domain_.quantities.size(); ++q)
        if (domain_.quantities[q].name == sensed->sensor) sensed_.emplace_back(c, q);
  horizon_ticks_ = ticks_for(domain_.horizon);
  reset(0);
}

std::vector<std::string> SymbolicWorld::behaviour_names() const {
  std::vector<std::string> names;
  for (const auto& m : domain_.network.modules) names.push_back(m.name);
  return names;
}

std::vector<std::string> SymbolicWorld::reward_literals() const {
  std::vector<std::string> literals;
  for (const auto& g : domain_.network.goals) literals.push_back(domain_.network.literal_name(g.literal));
  return literals;
}

std::vector<std::string> SymbolicWorld::sensor_names() const {
  std::vector<std::string> names;
  for (const auto& q : domain_.quantities) names.push_back(q.name);
  return names;
}

void SymbolicWorld::change(std::size_t q, double amount) {
  const auto& quantity = domain_.quantities[q];
  // Unbounded, it stays finite: a reading is a number in every frame.
  double v = std::clamp(values_[q] + amount, -std::numeric_limits<double>::max(), std::numeric_limits<double>::max());
  if (quantity.min) v = std::max(v, *quantity.min);
  if (quantity.max) v = std::min(v, *quantity.max);
  values_[q] = v;
}

void SymbolicWorld::sense_quantities() {
  for (const auto& [c, q] : sensed_) state_.set(c, domain_.network.sensed(c)->activator.truth(values_[q]) >= 0.5);
}

std::size_t SymbolicWorld::ticks_for(double seconds) const {
  // A duration is whole ticks, at least one; the 1e-9 keeps 2.0 / 0.5 at 4, not 5. One longer
  // than any horizon (at most 10,000,000 ticks) is held at 1e15 ticks, a module that never
  // completes: past 2^64 the conversion would be undefined (x86 gives 0, one tick).
  const double ticks = std::ceil(seconds / domain_.tick - 1e-9);
  if (!(ticks < 1e15)) return static_cast<std::size_t>(1e15);
  return std::max<std::size_t>(1, static_cast<std::size_t>(std::max(ticks, 0.0)));
}

double SymbolicWorld::time() const { return static_cast<double>(ticks_) * domain_.tick; }

void SymbolicWorld::reset(std::uint64_t episode_seed) {
  rng_.reseed(episode_seed);
  state_ = domain_.initial;
  values_.clear();
  for (const auto& q : domain_.quantities) values_.push_back(q.initial);
  sense_quantities();
  ticks_ = 0;
  running_.reset();
  halted_ = over_ = false;
  failures_ = 0;
  last_end_ = ModuleEnd::none;
  const auto goals = domain_.network.goals.size();
  held_.assign(goals, false);
  first_achieved_.assign(goals, std::nullopt);
  achievements_.assign(goals, 0);
  event_counts_.assign(domain_.events.size(), 0);
  score();
}

void SymbolicWorld::start(std::size_t behaviour) {
  if (behaviour >= domain_.modules.size()) throw std::out_of_range("no behaviour " + std::to_string(behaviour));
  halted_ = false;
  if (running_ == behaviour) return;  // it keeps running
  running_ = behaviour;
  running_executable_ = domain_.network.executable(behaviour, state_);
  started_ = ticks_;
}

void SymbolicWorld::stop() {
  running_.reset();
  halted_ = false;
}

void SymbolicWorld::tick() {
  if (over_) return;
  ++ticks_;
  last_end_ = ModuleEnd::none;
  if (running_) {
    const auto x = *running_;
    const auto ran = ticks_ - started_;
    bool done = false;
    if (!running_executable_) {
      done = static_cast<double>(ran) * domain_.tick >= domain_.idle_time - 1e-9;
      if (done) last_end_ = ModuleEnd::idled;
    } else if (!domain_.network.executable(x, state_)) {
      done = true;  // an event took a precondition away: it cannot finish
      last_end_ = ModuleEnd::interrupted;
    } else if (ran >= ticks_for(domain_.modules[x].duration)) {
      done = true;
      if (rng_.bernoulli(domain_.modules[x].success)) {
        for (auto l : domain_.modules[x].effects) state_.set(agent::condition_of(l), !agent::is_negated(l));
        for (const auto& [q, amount] : domain_.modules[x].changes) change(q, amount);
        last_end_ = ModuleEnd::succeeded;
      } else {
        ++failures_;
        last_end_ = ModuleEnd::failed;
      }
    }
    if (done) {
      running_.reset();
      halted_ = true;
    }
  }
  for (std::size_t q = 0; q < domain_.quantities.size(); ++q)
    if (domain_.quantities[q].rate != 0) change(q, domain_.quantities[q].rate * domain_.tick);
  sense_quantities();
  for (std::size_t e = 0; e < domain_.events.size(); ++e) {
    const auto l = domain_.events[e].literal;
    if (!state_.holds(l) && rng_.bernoulli(event_p_[e])) {
      state_.set(agent::condition_of(l), !agent::is_negated(l));
      ++event_counts_[e];
    }
  }
  score();
}

void SymbolicWorld::score() {
  bool all = true;
  for (std::size_t g = 0; g < held_.size(); ++g) {
    const bool holds = state_.holds(domain_.network.goals[g].literal);
    if (holds && !held_[g]) {
      ++achievements_[g];
      if (!first_achieved_[g]) first_achieved_[g] = time();
    }
    held_[g] = holds;
    all = all && complete(g);
  }
  over_ = ticks_ >= horizon_ticks_ || (domain_.until == Until::achieved && all);
}

bool SymbolicWorld::complete(std::size_t g) const {
  const auto& r = domain_.rewards[g];
  return r.kind == RewardKind::count ? static_cast<double>(achievements_[g]) >= r.target : first_achieved_[g].has_value();
}

double SymbolicWorld::reward_component(std::size_t g) const {
  const auto& r = domain_.rewards.at(g);
  if (r.kind == RewardKind::count)
    return std::clamp(static_cast<double>(achievements_[g]) / r.target - 1.0, -1.0, 0.0);
  if (!first_achieved_[g]) return -1.0;
  return std::max(-1.0, -*first_achieved_[g] / domain_.horizon);
}

double SymbolicWorld::reward_accrued(std::size_t g) const {
  const auto& r = domain_.rewards.at(g);
  // A count holds what it has; a time goal not yet met would be met now at best.
  if (r.kind == RewardKind::count || first_achieved_[g]) return reward_component(g);
  return std::max(-1.0, -time() / domain_.horizon);
}

std::string_view SymbolicWorld::outcome() const {
  if (!over_) return "running";
  for (std::size_t g = 0; g < held_.size(); ++g)
    if (!complete(g)) return "horizon";
  return "achieved";
}

}  // namespace sanrl::sim
