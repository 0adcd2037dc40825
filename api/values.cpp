#include "api/values.hpp"

#include <algorithm>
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

}  // namespace

void load_values(agent::Learner& learner, const std::vector<storage::QValueRecord>& rows) {
  const auto& net = learner.network();
  auto* consistent = dynamic_cast<agent::SanRlConsistentLearner*>(&learner);
  std::unordered_map<std::string, std::size_t> moments;  // row name -> moment table, named once
  if (consistent)
    for_each_goal_pair(net, [&](std::size_t i, std::size_t g, std::size_t h) { moments.emplace(moment_row(net, g, h), i); });
  for (const auto& r : rows) {
    auto x = net.find_module(r.module);
    if (!x) continue;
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
  for (const auto& [s, x] : learner.touched()) {
    const auto state = state_json(net, s).dump();
    const auto& module = net.modules[x].name;
    for (std::size_t t = 0; t < learner.q_tables().size(); ++t)
      rows.push_back({state, module, learner.q_tables()[t].value(s, x), goal_of(learner, t)});
    rows.push_back({state, module, learner.visits().value(s, x), std::string(k_visits_row)});
    if (consistent) {
      for_each_goal_pair(net, [&](std::size_t i, std::size_t g, std::size_t h) {
        if (i < consistent->moments().size())
          rows.push_back({state, module, consistent->moments()[i].value(s, x), moment_row(net, g, h)});
      });
    }
  }
  return rows;
}

json q_table_json(std::string_view learner_name, const agent::Learner& learner,
                  const std::vector<storage::QValueRecord>& rows) {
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
      if (r.goal == k_visits_row) {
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
  return json{{"priorities", priorities_json(network, learner.priorities())}, {"policy", items}};
}

}  // namespace sanrl::api
