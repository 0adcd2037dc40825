#include "api/values.hpp"

#include <algorithm>
#include <memory>
#include <optional>
#include <string>
#include <unordered_map>

#include "agent/world.hpp"
#include "api/frames.hpp"

namespace sanrl::api {
namespace {

using nlohmann::json;

constexpr std::string_view k_visits_row = "@visits", k_moment_row = "@moment:";

agent::State parse_state_json(const agent::Network& net, const std::string& text) {
  agent::State s(net.conditions.size());
  for (const auto& name : json::parse(text)) {
    if (auto c = net.find_condition(name.get<std::string>())) s.set(*c, true);
  }
  return s;
}

// The value table a stored row belongs to: Q itself (goal ""), or Q_g for a learner with
// per-goal values; nullopt for a row this learner has no table for.
// A network without goals gives a per-goal learner a single table, kept as goal "".
std::optional<std::size_t> table_of(const agent::Learner& learner, const std::string& goal) {
  if (!learner.per_goal_values() || learner.network().goals.empty())
    return goal.empty() ? std::optional<std::size_t>(0) : std::nullopt;
  return learner.network().find_goal(goal);
}

std::string goal_of(const agent::Learner& learner, std::size_t table) {
  const auto& goals = learner.network().goals;
  return learner.per_goal_values() && table < goals.size() ? goals[table].name : std::string();
}

std::string moment_row(const agent::Network& net, std::size_t g, std::size_t h) {
  return std::string(k_moment_row) + net.goals[g].name + ":" + net.goals[h].name;
}

// Calls f(i, g, h) for each goal pair g <= h, i counting the moment tables in their order.
template <class F>
void for_each_goal_pair(const agent::Network& net, F&& f) {
  std::size_t i = 0;
  for (std::size_t g = 0; g < net.goals.size(); ++g)
    for (std::size_t h = g; h < net.goals.size(); ++h, ++i) f(i, g, h);
}

// A learner of l's kind with the stored rows' values, under l's priorities.
std::unique_ptr<agent::Learner> stored_learner(const agent::Learner& l, const std::vector<storage::QValueRecord>& rows) {
  auto probe = agent::make_learner(l.kind(), l.spreading_network(), l.params(), 0);
  load_values(*probe, rows);
  (void)probe->set_priorities(l.priorities());
  return probe;
}

// A linear learner's weights: the features' names, and per module its weight vector (per goal,
// by goal name, for a learner with per-goal values).
json weights_json(const agent::Learner& l) {
  const auto& net = l.network();
  json modules = json::object();
  for (std::size_t x = 0; x < net.modules.size(); ++x) {
    json by_table = json::object();
    for (std::size_t t = 0; t < l.linear_values().size(); ++t) {
      const auto& w = l.linear_values()[t].weights();
      json row = json::array();
      for (Eigen::Index f = 0; f < w.cols(); ++f) row.push_back(w(static_cast<Eigen::Index>(x), f));
      if (goal_of(l, t).empty()) {
        modules[net.modules[x].name] = std::move(row);
      } else {
        by_table[goal_of(l, t)] = std::move(row);
      }
    }
    if (!by_table.empty()) modules[net.modules[x].name] = std::move(by_table);
  }
  return json{{"features", agent::LinearValues::feature_names(net)}, {"modules", std::move(modules)}};
}

}  // namespace

void load_values(agent::Learner& learner, const std::vector<storage::QValueRecord>& rows) {
  const auto& net = learner.network();
  auto* consistent = dynamic_cast<agent::SanRlConsistentLearner*>(&learner);
  std::unordered_map<std::string, std::size_t> moments;  // row name -> moment table, named once
  if (consistent)
    for_each_goal_pair(net, [&](std::size_t i, std::size_t g, std::size_t h) { moments.emplace(moment_row(net, g, h), i); });
  std::unordered_map<std::string, Eigen::Index> features;  // a linear value's feature -> its column
  if (learner.linear()) {
    const auto names = agent::LinearValues::feature_names(net);
    for (std::size_t f = 0; f < names.size(); ++f) features.emplace(names[f], static_cast<Eigen::Index>(f));
  }
  for (const auto& r : rows) {
    auto x = net.find_module(r.module);
    if (!x) continue;
    if (!r.feature.empty()) {  // a weight (of a condition the network may no longer have)
      const auto f = features.find(r.feature);
      const auto t = table_of(learner, r.goal);
      if (f != features.end() && t && *t < learner.linear_values().size())
        learner.linear_values()[*t].weights()(static_cast<Eigen::Index>(*x), f->second) = r.value;
      continue;
    }
    const auto s = parse_state_json(net, r.state);
    if (r.goal == k_visits_row) {
      learner.visits().at(s, *x) = r.value;
    } else if (r.goal.starts_with(k_moment_row)) {
      const auto m = moments.find(r.goal);
      if (m != moments.end() && m->second < consistent->moments().size()) consistent->moments()[m->second].at(s, *x) = r.value;
    } else if (auto t = table_of(learner, r.goal)) {
      learner.q_tables()[*t].at(s, *x) = r.value;
    }
  }
}

std::vector<storage::QValueRecord> touched_rows(const agent::Learner& learner) {
  const auto& net = learner.network();
  const auto* consistent = dynamic_cast<const agent::SanRlConsistentLearner*>(&learner);
  std::vector<storage::QValueRecord> rows;
  std::vector<bool> module_touched(net.modules.size(), false);
  for (const auto& [s, x] : learner.touched()) {
    const auto state = state_json(net, s).dump();
    const auto& module = net.modules[x].name;
    module_touched[x] = true;
    if (!learner.linear())
      for (std::size_t t = 0; t < learner.q_tables().size(); ++t)
        rows.push_back({state, module, learner.q_tables()[t].value(s, x), goal_of(learner, t), {}});
    rows.push_back({state, module, learner.visits().value(s, x), std::string(k_visits_row), {}});
    if (consistent) {
      for_each_goal_pair(net, [&](std::size_t i, std::size_t g, std::size_t h) {
        if (i < consistent->moments().size())
          rows.push_back({state, module, consistent->moments()[i].value(s, x), moment_row(net, g, h), {}});
      });
    }
  }
  // A linear value's update moves its module's whole weight vector.
  if (learner.linear()) {
    const auto names = agent::LinearValues::feature_names(net);
    for (std::size_t x = 0; x < net.modules.size(); ++x) {
      if (!module_touched[x]) continue;
      for (std::size_t t = 0; t < learner.linear_values().size(); ++t) {
        const auto& w = learner.linear_values()[t].weights();
        for (std::size_t f = 0; f < names.size(); ++f)
          rows.push_back({"", net.modules[x].name, w(static_cast<Eigen::Index>(x), static_cast<Eigen::Index>(f)),
                          goal_of(learner, t), names[f]});
      }
    }
  }
  return rows;
}

namespace {

// values: linear: the weights, and at each (state, module) pair the agent has tried the value
// its weights give there (at the truths of that state, 0 and 1), as a table's entries are.
json linear_q_table_json(std::string_view learner_name, const agent::Learner& learner,
                         const std::vector<storage::QValueRecord>& rows) {
  const auto probe = stored_learner(learner, rows);
  const auto& network = learner.network();
  const bool per_goal = learner.per_goal_values() && !network.goals.empty();
  json modules = json::array();
  for (const auto& m : network.modules) modules.push_back(m.name);
  json entries = json::array();
  Eigen::VectorXd phi;
  for (const auto& r : rows) {
    if (r.goal != k_visits_row || !r.feature.empty()) continue;
    const auto x = network.find_module(r.module);
    if (!x) continue;
    const auto truths = agent::truths_of(parse_state_json(network, r.state));
    json entry{{"state", json::parse(r.state)},
               {"module", r.module},
               {"value", probe->values_at(truths)[*x]},
               {"visits", r.value}};
    if (per_goal) {
      json by_goal = json::object();
      for (std::size_t g = 0; g < network.goals.size(); ++g) {
        probe->linear_values()[g].features_of(truths, phi);
        by_goal[network.goals[g].name] = probe->linear_values()[g].value(phi, *x);
      }
      entry["values"] = std::move(by_goal);
    }
    entries.push_back(std::move(entry));
  }
  json out{{"learner", learner_name}, {"values", "linear"}, {"modules", modules}};
  if (per_goal) {
    json goals = json::array();
    for (const auto& g : network.goals) goals.push_back(g.name);
    out["goals"] = goals;
    out["priorities"] = priorities_json(network, learner.priorities());
  }
  out["weights"] = weights_json(*probe);
  out["entries"] = std::move(entries);
  return out;
}

// The readings /policy samples a condition at: a ramp's at `levels` evenly from its from to
// its to; nullopt for a condition whose truth is 0 or 1 (boolean, threshold), sampled at both.
std::optional<std::vector<double>> sampled_readings(const agent::Network& net, std::size_t c, std::size_t levels) {
  const auto* sensed = net.sensed(c);
  if (!sensed || sensed->activator.kind != agent::Activator::Kind::ramp) return std::nullopt;
  std::vector<double> r(levels);
  const auto& a = sensed->activator;
  for (std::size_t k = 0; k < levels; ++k)
    r[k] = a.from + (a.to - a.from) * static_cast<double>(k) / static_cast<double>(levels - 1);
  return r;
}

}  // namespace

json q_table_json(std::string_view learner_name, const agent::Learner& learner,
                  const std::vector<storage::QValueRecord>& rows) {
  if (learner.linear()) return linear_q_table_json(learner_name, learner, rows);
  const auto& network = learner.network();
  json modules = json::array();
  for (const auto& m : network.modules) modules.push_back(m.name);
  json entries = json::array();
  // Rows come ordered by (state, module): each pair's values, its count, its moments.
  const bool per_goal = learner.per_goal_values() && !network.goals.empty();
  const auto w = learner.priorities();
  for (std::size_t i = 0; i < rows.size();) {
    std::vector<double> values(std::max<std::size_t>(network.goals.size(), 1), 0.0);
    json by_goal = json::object();
    for (const auto& g : network.goals) by_goal[g.name] = 0.0;
    double value = 0, visits = 0;
    bool has_value = false;
    std::size_t k = i;
    for (; k < rows.size() && rows[k].state == rows[i].state && rows[k].module == rows[i].module; ++k) {
      const auto& r = rows[k];
      if (!r.feature.empty()) {  // a weight another learner left: no value of this one's
        continue;
      } else if (r.goal == k_visits_row) {
        visits = r.value;
      } else if (!per_goal && r.goal.empty()) {
        value = r.value;
        has_value = true;
      } else if (auto g = per_goal ? network.find_goal(r.goal) : std::nullopt) {
        values[*g] = r.value;
        by_goal[r.goal] = r.value;
        has_value = true;
      }
    }
    if (has_value) {
      json entry{{"state", json::parse(rows[i].state)},
                 {"module", rows[i].module},
                 {"value", per_goal ? agent::combine_reward(values, w) : value},
                 {"visits", visits}};
      if (per_goal) entry["values"] = by_goal;
      entries.push_back(std::move(entry));
    }
    i = k;
  }
  if (!per_goal) return json{{"learner", learner_name}, {"modules", modules}, {"entries", entries}};
  // Per-goal values: each goal's Q_g, and as `value` the Σ_g (p_g / Σp) Q_g under the
  // current priorities (what enters the activation, and what san-rl-consistent compares).
  json goals = json::array();
  for (const auto& g : network.goals) goals.push_back(g.name);
  return json{{"learner", learner_name}, {"modules", modules},           {"goals", goals},
              {"priorities", priorities_json(network, w)}, {"entries", entries}};
}

std::optional<json> policy_json(const agent::Learner& learner, const std::function<bool()>& stop) {
  const auto& network = learner.network();
  std::vector<agent::State> states;
  const auto n = network.conditions.size();
  if (n <= 10) {
    for (std::uint32_t bits = 0; bits < (1U << n); ++bits) {
      agent::State s(n);
      for (std::size_t c = 0; c < n; ++c) s.set(c, ((bits >> c) & 1U) != 0);
      states.push_back(s);
    }
  } else if (learner.linear()) {  // too many to list: the ones it has tried (its tables stay empty)
    for (const auto& [state, row] : learner.visits().rows()) states.push_back(state);
  } else {  // too many states to list: the ones the agent has learned about
    for (const auto& table : learner.q_tables())
      for (const auto& [state, row] : table.rows())
        if (std::find(states.begin(), states.end(), state) == states.end()) states.push_back(state);
  }
  json items = json::array();
  for (const auto& s : states) {
    if (stop && stop()) return std::nullopt;
    const auto choice = learner.greedy_choice(s);
    items.push_back({{"state", state_json(network, s)}, {"module", choice ? json(network.modules[*choice].name) : json(nullptr)}});
  }
  json out{{"priorities", priorities_json(network, learner.priorities())}, {"policy", items}};
  if (!network.continuous() && !learner.linear()) return out;
  // The values and the choice over a grid of readings: each ramp at 5 readings (3 when that
  // makes more than 1,024 points), every other condition false and true; the first 1,024.
  const auto ramp_count = [&](std::size_t levels) {
    double points = 1;
    for (std::size_t c = 0; c < n; ++c) points *= sampled_readings(network, c, levels) ? static_cast<double>(levels) : 2.0;
    return points;
  };
  const std::size_t levels = ramp_count(5) <= 1024 ? 5 : 3;
  std::vector<std::vector<double>> readings(n), truths_at(n);
  std::unordered_map<std::string, int> ramps_of;  // sensor -> the ramps reading it
  for (std::size_t c = 0; c < n; ++c) {
    if (auto r = sampled_readings(network, c, levels)) {
      readings[c] = *r;
      ++ramps_of[network.sensed(c)->sensor];
      for (const double v : *r) truths_at[c].push_back(network.sensed(c)->activator.truth(v));
    } else {
      truths_at[c] = {0.0, 1.0};
    }
  }
  // The grid varies each ramp on its own: a sensor two ramps read has no one reading at a point.
  for (std::size_t c = 0; c < n; ++c)
    if (!readings[c].empty() && ramps_of[network.sensed(c)->sensor] > 1) readings[c].clear();
  const auto* san = dynamic_cast<const agent::SanRlLearner*>(&learner);
  json samples = json::array();
  std::vector<std::size_t> at(n, 0);  // an odometer over the conditions' levels
  std::vector<double> truths(n);
  for (std::size_t k = 0; k < 1024; ++k) {
    if (stop && stop()) return std::nullopt;
    json sample_truths = json::object(), sample_readings = json::object();
    for (std::size_t c = 0; c < n; ++c) {
      truths[c] = truths_at[c][at[c]];
      sample_truths[network.conditions[c]] = truths[c];
      if (!readings[c].empty()) sample_readings[network.sensed(c)->sensor] = readings[c][at[c]];
    }
    const auto values = learner.values_at(truths);
    json by_module = json::object();
    for (std::size_t x = 0; x < values.size(); ++x) by_module[network.modules[x].name] = values[x];
    std::optional<std::size_t> choice;
    if (san) {
      choice = san->greedy_choice_at(truths);
    } else {
      agent::State s(n);
      agent::discretise(truths, s);
      choice = learner.greedy_choice(s);
    }
    samples.push_back({{"readings", std::move(sample_readings)},
                       {"truths", std::move(sample_truths)},
                       {"values", std::move(by_module)},
                       {"module", choice ? json(network.modules[*choice].name) : json(nullptr)}});
    std::size_t c = 0;
    for (; c < n && ++at[c] == truths_at[c].size(); ++c) at[c] = 0;
    if (c == n) break;  // every point
  }
  out["samples"] = std::move(samples);
  return out;
}

}  // namespace sanrl::api
