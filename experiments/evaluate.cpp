#include "experiments/evaluate.hpp"

#include <algorithm>
#include <array>
#include <optional>
#include <cmath>
#include <memory>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "agent/episode.hpp"
#include "agent/network.hpp"
#include "agent/random.hpp"
#include "agent/spreading.hpp"
#include "experiments/parallel.hpp"
#include "sim/policy_lanes.hpp"

namespace sanrl::experiments {

using sim::FixedPolicy;
using sim::NavigationWorld;

namespace {

std::shared_ptr<const agent::SpreadingNetwork> navigation_network() {
  auto network = agent::parse_network(sim::builtin_network_json("navigation"));
  if (!network) throw std::logic_error("built-in network navigation is invalid: " + network.error().what());
  return std::make_shared<const agent::SpreadingNetwork>(std::move(network).value());
}

// One priority per goal of the navigation network, each finite and >= 0.
void check_priorities(const agent::Network& network, const std::vector<double>& priorities) {
  const auto& goals = network.goals;
  if (priorities.size() != goals.size())
    throw std::invalid_argument("expected " + std::to_string(goals.size()) + " priorities, one per goal");
  for (std::size_t g = 0; g < goals.size(); ++g)
    if (auto why = agent::priority_error(priorities[g])) throw std::invalid_argument(goals[g].name + ": " + *why);
}

// Runs fixed-policy test episodes on one world, through the episode loop over the concrete
// (final) policy and world types: no virtual call per tick.
struct PolicyRunner {
  FixedPolicy learner;
  NavigationWorld world;
  agent::WorldBinding binding;

  PolicyRunner(const Map& map, FixedPolicyKind policy)
      : learner(navigation_network(), policy), world(map), binding(bind(learner, world)) {}

  static agent::WorldBinding bind(const FixedPolicy& learner, const NavigationWorld& world) {
    auto b = agent::WorldBinding::bind(learner.network(), world);
    if (!b) throw std::logic_error("the navigation network does not bind: " + b.error().what());
    return std::move(b).value();
  }

  PolicyEpisode run(std::uint64_t episode_seed) {
    auto r = agent::run_episode_on(learner, world, binding, episode_seed, agent::EpisodeMode::test);
    return {std::move(r.components), world.outcome(), world.time(), r.decisions, world.hits()};
  }

  // Episodes first..end-1 of the evaluation seeded `seed`, into out[first..end-1]: in lanes
  // (sim::PolicyLanes) when the map allows, the same episodes one at a time otherwise.
  void run_block(std::uint64_t seed, std::size_t first, std::size_t end, std::span<PolicyEpisode> out) {
    const auto when = lane_behaviours();
    if (!when) {
      for (std::size_t i = first; i < end; ++i) out[i] = run(agent::mix_seed(seed, i));
      return;
    }
    // run_episode_on resets the world with the episode seed's stream 0.
    std::vector<std::uint64_t> seeds;
    for (std::size_t i = first; i < end; ++i) seeds.push_back(agent::mix_seed(agent::mix_seed(seed, i), 0));
    std::vector<sim::LaneEpisode> episodes(seeds.size());
    sim::PolicyLanes(world, *when).run(seeds, episodes);
    for (std::size_t k = 0; k < episodes.size(); ++k) out[first + k] = episode_of(episodes[k]);
  }

  // The world behaviour the policy starts without and with Enemy; nullopt when the lanes
  // cannot run this map or the binding does not sense exactly AtTarget and Enemy.
  std::optional<std::array<std::size_t, 2>> lane_behaviours() const {
    if (!sim::PolicyLanes::supports(world)) return std::nullopt;
    auto conditions = binding.condition;
    std::sort(conditions.begin(), conditions.end());
    if (conditions != std::vector<std::size_t>{sim::k_at_target, sim::k_enemy}) return std::nullopt;
    std::array<std::size_t, 2> when{};
    for (const bool enemy : {false, true}) {
      agent::State s(binding.condition.size());
      for (std::size_t c = 0; c < binding.condition.size(); ++c) s.set(c, enemy && binding.condition[c] == sim::k_enemy);
      const auto module = learner.greedy_choice(s);
      if (!module) return std::nullopt;
      when[enemy ? 1 : 0] = binding.behaviour[*module];
    }
    return when;
  }

  PolicyEpisode episode_of(const sim::LaneEpisode& e) const {
    PolicyEpisode p{{}, e.outcome, e.time, e.decisions, e.hits};
    for (const auto c : binding.component)
      p.components.push_back(NavigationWorld::final_reward_component(c, e.outcome, e.time, e.health, world.min_time()));
    return p;
  }
};

struct Branch {
  double probability;
  PolicyEpisode episode;
};

// Shot tree below `script` (the outcomes of the first shots): the run with every later shot
// missing is one leaf, and each later shot hitting opens a subtree.
void expand(PolicyRunner& runner, std::vector<bool> script, double probability, std::size_t max_branches,
            std::vector<Branch>& out) {
  runner.world.force_hit_outcomes(script);
  PolicyEpisode episode = runner.run(0);
  std::vector<double> p_hit;
  for (const auto& shot : runner.world.shots()) p_hit.push_back(shot.p_hit);
  double all_miss = probability;
  for (std::size_t k = script.size(); k < p_hit.size(); ++k) {
    if (p_hit[k] > 0) {
      auto hit = script;
      hit.resize(k, false);
      hit.push_back(true);
      expand(runner, std::move(hit), all_miss * p_hit[k], max_branches, out);
    }
    all_miss *= 1 - p_hit[k];
  }
  if (all_miss > 0) out.push_back({all_miss, std::move(episode)});
  if (out.size() > max_branches)
    throw std::length_error("more than " + std::to_string(max_branches) + " hit/miss sequences");
}

FixedPolicyKind policy_kind(std::string_view name) {
  auto kind = sim::fixed_policy_from_string(name);
  if (!kind) throw std::invalid_argument("unknown policy \"" + std::string(name) + "\" (always-go, hide-when-enemy)");
  return *kind;
}

PolicyComparison compare(const Map& map, std::span<const PolicyEpisode> a, std::span<const PolicyEpisode> b,
                         std::vector<double> priorities, std::uint64_t seed) {
  PolicyComparison c;
  c.a = summarize(map, FixedPolicyKind::always_go, a, priorities, seed);
  c.b = summarize(map, FixedPolicyKind::hide_when_enemy, b, priorities, seed);
  const auto ra = rewards(a, priorities), rb = rewards(b, priorities);
  std::vector<double> d(ra.size());
  for (std::size_t i = 0; i < d.size(); ++i) d[i] = rb[i] - ra[i];
  c.difference = two_pass_estimate(d);
  return c;
}

}  // namespace

std::vector<double> rewards(std::span<const PolicyEpisode> episodes, std::span<const double> priorities) {
  std::vector<double> r;
  r.reserve(episodes.size());
  for (const auto& e : episodes) r.push_back(agent::combine_reward(e.components, priorities));
  return r;
}

std::vector<PolicyEpisode> run_policy(const Map& map, FixedPolicyKind policy, std::size_t episodes,
                                      std::uint64_t seed, std::size_t threads) {
  // Episode i lands in slot i whichever thread ran it: the order, and every sum over it, is
  // that of one thread.
  std::vector<PolicyEpisode> out(episodes);
  const std::size_t blocks = (episodes + k_policy_block - 1) / k_policy_block;
  parallel_for(blocks, threads, [&](std::size_t b) {
    PolicyRunner runner(map, policy);
    runner.run_block(seed, b * k_policy_block, std::min(episodes, (b + 1) * k_policy_block), out);
  });
  return out;
}

EvaluationResult summarize(const Map& map, FixedPolicyKind policy, std::span<const PolicyEpisode> episodes,
                           std::vector<double> priorities, std::uint64_t seed) {
  const auto network = navigation_network();
  const auto& goals = network->network().goals;
  check_priorities(network->network(), priorities);

  EvaluationResult r;
  r.map = map.name;
  r.policy = std::string(sim::to_string(policy));
  r.episodes = episodes.size();
  r.seed = seed;
  for (const auto& g : goals) r.goals.push_back(g.name);
  r.mean_components.assign(goals.size(), 0.0);

  r.reward = two_pass_estimate(rewards(episodes, priorities));
  r.priorities = std::move(priorities);
  if (episodes.empty()) return r;

  std::size_t dead = 0, reached = 0, timeout = 0;
  double time = 0, time_reached = 0, decisions = 0, hits = 0;
  for (const auto& e : episodes) {
    for (std::size_t g = 0; g < goals.size(); ++g) r.mean_components[g] += e.components[g];
    dead += e.outcome == Outcome::dead ? 1 : 0;
    timeout += e.outcome == Outcome::timeout ? 1 : 0;
    if (e.outcome == Outcome::reached) {
      ++reached;
      time_reached += e.time;
    }
    time += e.time;
    decisions += static_cast<double>(e.decisions);
    hits += static_cast<double>(e.hits);
  }
  const auto n = static_cast<double>(episodes.size());
  for (auto& c : r.mean_components) c /= n;
  r.death_rate = static_cast<double>(dead) / n;
  r.reach_rate = static_cast<double>(reached) / n;
  r.timeout_rate = static_cast<double>(timeout) / n;
  r.mean_time = time / n;
  r.mean_time_reached = reached > 0 ? time_reached / static_cast<double>(reached) : 0.0;
  r.mean_decisions = decisions / n;
  r.mean_hits = hits / n;
  return r;
}

EvaluationResult evaluate_policy(const Map& map, FixedPolicyKind policy, std::vector<double> priorities,
                                 std::size_t episodes, std::uint64_t seed, std::size_t threads) {
  const auto runs = run_policy(map, policy, episodes, seed, threads);
  return summarize(map, policy, runs, std::move(priorities), seed);
}

EvaluationResult evaluate_policy(const Map& map, std::string_view policy, std::vector<double> priorities,
                                 std::size_t episodes, std::uint64_t seed, std::size_t threads) {
  return evaluate_policy(map, policy_kind(policy), std::move(priorities), episodes, seed, threads);
}

PolicyComparison compare_policies(const Map& map, std::vector<double> priorities, std::size_t episodes,
                                  std::uint64_t seed, std::size_t threads) {
  return std::move(
      compare_policies(map, std::vector<std::vector<double>>{std::move(priorities)}, episodes, seed, threads).front());
}

std::vector<PolicyComparison> compare_policies(const Map& map, const std::vector<std::vector<double>>& priorities,
                                               std::size_t episodes, std::uint64_t seed, std::size_t threads) {
  const auto a = run_policy(map, FixedPolicyKind::always_go, episodes, seed, threads);
  const auto b = run_policy(map, FixedPolicyKind::hide_when_enemy, episodes, seed, threads);
  std::vector<PolicyComparison> out;
  for (const auto& p : priorities) out.push_back(compare(map, a, b, p, seed));
  return out;
}

ExpectedOutcome expected_outcome(const Map& map, FixedPolicyKind policy, std::vector<double> priorities,
                                 std::size_t max_branches) {
  PolicyRunner runner(map, policy);
  const auto& goals = runner.learner.network().goals;
  check_priorities(runner.learner.network(), priorities);
  std::vector<Branch> branches;
  expand(runner, {}, 1.0, max_branches, branches);

  ExpectedOutcome e;
  e.map = map.name;
  e.policy = std::string(sim::to_string(policy));
  for (const auto& g : goals) e.goals.push_back(g.name);
  e.branches = branches.size();
  e.components.assign(goals.size(), 0.0);
  double reached = 0, time_reached = 0, squares = 0;
  for (const auto& [p, episode] : branches) {
    const double r = agent::combine_reward(episode.components, priorities);
    e.reward += p * r;
    squares += p * r * r;
    for (std::size_t g = 0; g < goals.size(); ++g) e.components[g] += p * episode.components[g];
    e.death_rate += episode.outcome == Outcome::dead ? p : 0.0;
    e.timeout_rate += episode.outcome == Outcome::timeout ? p : 0.0;
    if (episode.outcome == Outcome::reached) {
      reached += p;
      time_reached += p * episode.time;
    }
    e.mean_time += p * episode.time;
    e.mean_hits += p * static_cast<double>(episode.hits);
  }
  e.reach_rate = reached;
  e.mean_time_reached = reached > 0 ? time_reached / reached : 0.0;
  e.reward_sd = std::sqrt(std::max(0.0, squares - e.reward * e.reward));
  e.priorities = std::move(priorities);
  return e;
}

namespace {
nlohmann::json interval(const Estimate& e) { return nlohmann::json::array({e.low, e.high}); }
}  // namespace

nlohmann::json to_json(const EvaluationResult& r) {
  nlohmann::json priorities = nlohmann::json::object(), components = nlohmann::json::object();
  for (std::size_t g = 0; g < r.goals.size(); ++g) {
    priorities[r.goals[g]] = r.priorities[g];
    components[r.goals[g]] = r.mean_components[g];
  }
  return {{"map", r.map},
          {"policy", r.policy},
          {"episodes", r.episodes},
          {"seed", r.seed},
          {"priorities", priorities},
          {"mean_reward", r.reward.mean},
          {"reward_sd", r.reward.sd},
          {"ci95", interval(r.reward)},
          {"components", components},
          {"death_rate", r.death_rate},
          {"reach_rate", r.reach_rate},
          {"timeout_rate", r.timeout_rate},
          {"mean_time", r.mean_time},
          {"mean_time_reached", r.mean_time_reached},
          {"mean_decisions", r.mean_decisions},
          {"mean_hits", r.mean_hits}};
}

nlohmann::json to_json(const PolicyComparison& c) {
  return {{"a", to_json(c.a)},
          {"b", to_json(c.b)},
          {"difference", {{"of", "R(b) - R(a), paired by episode seed"}, {"mean", c.difference.mean},
                          {"sd", c.difference.sd}, {"ci95", interval(c.difference)}}}};
}

nlohmann::json to_json(const ExpectedOutcome& e) {
  nlohmann::json priorities = nlohmann::json::object(), components = nlohmann::json::object();
  for (std::size_t g = 0; g < e.goals.size(); ++g) {
    priorities[e.goals[g]] = e.priorities[g];
    components[e.goals[g]] = e.components[g];
  }
  return {{"map", e.map},
          {"policy", e.policy},
          {"priorities", priorities},
          {"branches", e.branches},
          {"reward", e.reward},
          {"reward_sd", e.reward_sd},
          {"components", components},
          {"death_rate", e.death_rate},
          {"reach_rate", e.reach_rate},
          {"timeout_rate", e.timeout_rate},
          {"mean_time", e.mean_time},
          {"mean_time_reached", e.mean_time_reached},
          {"mean_hits", e.mean_hits}};
}

}  // namespace sanrl::experiments
