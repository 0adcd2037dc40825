#pragma once
// Measuring the two fixed policies of Figure 5 on a map (docs/navigation-world.md,
// "Calibration"): seeded test episodes through agent::run_episode, means with 95 % confidence
// intervals, and the paired difference R(B) − R(A) over the same episode seeds (common random
// numbers). The navigation world's runner for `sanrl evaluate`; the paper's experiments keep
// its episodes.
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "experiments/estimate.hpp"
#include "sim/map.hpp"
#include "sim/navigation_world.hpp"
#include "sim/policies.hpp"

namespace sanrl::experiments {

using sim::FixedPolicyKind;
using sim::Map;
using sim::Outcome;

// One test episode of a fixed policy. A fixed policy ignores the priorities, so its
// reward components (and everything else here) do not depend on them: one run of
// episodes serves every priority setting.
struct PolicyEpisode {
  std::vector<double> components;  // by goal of the navigation network
  Outcome outcome = Outcome::running;
  double time = 0;  // s of simulated time
  std::size_t decisions = 0;
  std::size_t hits = 0;
};

// The reward of each episode under the priorities (one per goal): the components combined.
std::vector<double> rewards(std::span<const PolicyEpisode> episodes, std::span<const double> priorities);

// Episode i is run with agent::run_episode in EpisodeMode::test, seeded mix_seed(seed, i),
// with the built-in network "navigation". In blocks of k_policy_block episodes over up to
// `threads` threads, each block on its own world: the episodes are the same for any count.
inline constexpr std::size_t k_policy_block = 1024;
std::vector<PolicyEpisode> run_policy(const Map& map, FixedPolicyKind policy, std::size_t episodes,
                                      std::uint64_t seed, std::size_t threads = 1);

struct EvaluationResult {
  std::string map;
  std::string policy;  // "always-go" | "hide-when-enemy"
  std::size_t episodes = 0;
  std::uint64_t seed = 0;
  std::vector<std::string> goals;  // the navigation network's: reach_target, stay_safe
  std::vector<double> priorities;  // by goal
  Estimate reward;                      // mean ± 1.96 sd / √n (two_pass_estimate)
  std::vector<double> mean_components;  // by goal
  double death_rate = 0, reach_rate = 0, timeout_rate = 0;
  double mean_time = 0;          // s, over all episodes
  double mean_time_reached = 0;  // s, over the episodes that reached the target (0 if none)
  double mean_decisions = 0;
  double mean_hits = 0;
};

// The summary of episodes under the given priorities (one per goal, each finite and >= 0;
// std::invalid_argument otherwise).
EvaluationResult summarize(const Map& map, FixedPolicyKind policy, std::span<const PolicyEpisode> episodes,
                           std::vector<double> priorities, std::uint64_t seed);

// policy: "always-go" | "hide-when-enemy" (std::invalid_argument otherwise: check user input
// with fixed_policy_from_string first); priorities by goal: reach_target, stay_safe. The
// episodes split over up to `threads` threads (run_policy), the result the same for any count.
EvaluationResult evaluate_policy(const Map& map, std::string_view policy, std::vector<double> priorities,
                                 std::size_t episodes, std::uint64_t seed, std::size_t threads = 1);
EvaluationResult evaluate_policy(const Map& map, FixedPolicyKind policy, std::vector<double> priorities,
                                 std::size_t episodes, std::uint64_t seed, std::size_t threads = 1);

// A = always-go (Figure 5a) and B = hide-when-enemy (Figure 5b) on the same episode seeds.
struct PolicyComparison {
  EvaluationResult a, b;
  Estimate difference;  // of R_B(i) − R_A(i) over the episodes
};

PolicyComparison compare_policies(const Map& map, std::vector<double> priorities, std::size_t episodes,
                                  std::uint64_t seed, std::size_t threads = 1);
// The same episodes summarized under several priority settings (one comparison each).
std::vector<PolicyComparison> compare_policies(const Map& map, const std::vector<std::vector<double>>& priorities,
                                               std::size_t episodes, std::uint64_t seed, std::size_t threads = 1);

// The exact expectation of a fixed policy on a map. The world is deterministic but for its
// hits, so every sequence of hits and misses is run once (agent::run_episode, test mode) and
// weighted by its probability: E[R] with no sampling noise, in a few dozen episodes.
struct ExpectedOutcome {
  std::string map;
  std::string policy;
  std::vector<std::string> goals;
  std::vector<double> priorities;  // by goal
  std::size_t branches = 0;        // hit/miss sequences with a probability > 0 (episodes run)
  double reward = 0;               // E[R]
  double reward_sd = 0;            // of R over the branches (what one episode spreads by)
  std::vector<double> components;  // E[component], by goal
  double death_rate = 0, reach_rate = 0, timeout_rate = 0;
  double mean_time = 0, mean_time_reached = 0, mean_hits = 0;
};

// std::length_error past max_branches (a map where the robot can be shot without end);
// std::invalid_argument for bad priorities.
ExpectedOutcome expected_outcome(const Map& map, FixedPolicyKind policy, std::vector<double> priorities,
                                 std::size_t max_branches = 1U << 16);

nlohmann::json to_json(const EvaluationResult& result);
nlohmann::json to_json(const PolicyComparison& comparison);
nlohmann::json to_json(const ExpectedOutcome& outcome);

}  // namespace sanrl::experiments
