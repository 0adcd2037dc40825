#pragma once
// The paper's experiments (§4) on the built-in navigation network and the maps paper and
// fig6: the fixed policies' levels (Figure 5), learning at equal priorities (Figure 4),
// before learning, transfer to a new map (Figure 6), and reconfiguration without retraining
// (§4.4) with a sweep of each goal's priority. A typed result; render/ draws it.
#include <array>
#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "experiments/estimate.hpp"
#include "experiments/evaluate.hpp"
#include "experiments/options.hpp"
#include "sim/map.hpp"

namespace sanrl::experiments {

// The paper's two learners, then SAN-RL with per-goal values (trained alike, on the same seeds).
inline constexpr std::size_t k_nav_learners = 3;
// The sweep's learners: san-rl and san-rl-vector trained once at 1:1, a Q-learner and san-rl
// retrained at each point.
inline constexpr std::size_t k_sweep_learners = 4;
// Within this of the better fixed policy's level, a block counts as settled.
inline constexpr double k_settle = 0.01;

// A fixed policy of Figure 5 over many test episodes on the paper map.
struct PolicyLevel {
  std::string name;                     // "always-go" | "hide-when-enemy"
  std::vector<PolicyEpisode> episodes;  // the components by goal: reach_target, stay_safe
  RunningStats enemy_target;            // SAN-RL's target γ^i r of each decision in {Enemy}, equal weights

  // The mean reward at weights (p_target, p_safe): a linear combination of the components,
  // so one set of episodes serves every priority.
  [[nodiscard]] Estimate reward(double p_target, double p_safe) const;
  [[nodiscard]] double mean_component(std::size_t goal) const;
  [[nodiscard]] std::size_t count(sim::Outcome outcome) const;
  [[nodiscard]] double mean_time() const;
  [[nodiscard]] double mean_decisions() const;
};

// With negative rewards γ^i r favours decisions far from the end: the value SAN-RL learns for
// ({Enemy}, module) is E[γ^i r], not E[r]. How much that tilts the choice toward Hide.
struct DiscountBias {
  double reward_gap = 0;  // hide-when-enemy minus always-go
  double target_gap = 0;  // of the learned targets
  double tilt = 0;        // target_gap − reward_gap
};

// One learner of Figure 4.
struct LearnerCurve {
  std::string name;  // "san-rl", "q-learning", "san-rl-vector"
  std::string key;   // its key in the report: "san_rl", ...
  std::vector<Estimate> curve;        // per block, over runs
  std::vector<double> hide_fraction;  // per block: runs whose greedy {Enemy} choice is Hide
  std::optional<std::size_t> settled_by_episode;
  Estimate wasted_per_run;            // over all training episodes of a run
  double idle_in_no_enemy_fraction = 0;  // greedy choice in {} a module that cannot run there
  [[nodiscard]] Estimate final_block() const { return curve.empty() ? Estimate{} : curve.back(); }
};

// An empty Q-table's test episodes.
struct BeforeLearning {
  std::string key;
  RunningStats reward, wasted, decisions;
  Estimate reach;  // Wilson
  std::size_t episodes = 0;
  [[nodiscard]] double wasted_fraction() const {
    return decisions.mean() > 0 ? wasted.mean() / decisions.mean() : 0.0;
  }
};

struct Path {
  std::string outcome;
  double time = 0;  // s
  std::vector<sim::Vec2> points, hits;
};

// The trained SAN-RL agents on fig6, beside always-go on as many episodes.
struct Transfer {
  std::size_t reached = 0, dead = 0, episodes = 0;
  std::size_t go_reached = 0, go_dead = 0;
  Path san;                    // a reaching episode of run 0 (the first of up to 20)
  std::size_t san_tried = 0;   // episodes tried for it
  Path go;
};

// Trained agents at other priorities: the greedy {Enemy} action, the reward, the regret
// against the better fixed policy on the same episodes.
struct Reconfigured {
  Estimate go_rate, reward, regret;
  std::size_t best = 0;                 // the better fixed policy there (0 always-go, 1 hide-when-enemy)
  std::vector<double> regret_per_run;
};

struct Setting {  // san-rl at one priority setting (1:1, 1.1:1, 1:1.1)
  std::string key;
  double p_target = 1, p_safe = 1;
  Reconfigured at;
  double always_go_reward = 0, hide_when_enemy_reward = 0;
};

struct SweepPoint {
  std::size_t learner = 0;  // index into sweep_learners()
  std::size_t goal = 0;     // 0 reach_target, 1 stay_safe
  double priority = 0, p_target = 1, p_safe = 1;
  Reconfigured at;
  double best_fixed_reward = 0, always_go_reward = 0, hide_when_enemy_reward = 0;
};

struct SweepLearner {
  const char* name;
  const char* label;
  const char* color;
  bool retrained;
};
const std::array<SweepLearner, k_sweep_learners>& sweep_learners();
inline constexpr const char* k_swept_goals[] = {"reach_target", "stay_safe"};
inline constexpr const char* k_policy_names[] = {"always-go", "hide-when-enemy"};

struct SweepSummary {
  Estimate total_regret;
  std::array<Estimate, 2> regret_by_sweep;
  std::array<double, 2> eum{};  // by sweep: the mean over its points of the reward achieved
  std::vector<double> total_regret_per_run;
};

struct NavigationResult {
  ReproduceOptions options;
  double omega = 0, min_time = 0;
  sim::Map paper_map, fig6_map;
  std::array<PolicyLevel, 2> levels;  // always-go, hide-when-enemy
  DiscountBias bias;
  std::array<LearnerCurve, k_nav_learners> learning;
  std::array<BeforeLearning, 2> before;  // san-rl, q-learning
  std::array<Path, 2> figure5;           // one episode of each fixed policy
  Transfer transfer;
  std::vector<Setting> settings;         // equal, target_1_1, safe_1_1
  std::vector<SweepPoint> sweep;         // by goal, point, learner
  std::array<SweepSummary, k_sweep_learners> summary;
  std::array<std::array<double, 2>, 3> fixed_eum{};  // best-fixed, always-go, hide-when-enemy; by sweep
  Estimate vector_minus_san_rl, trained_once_minus_retrained;  // total regret, paired by run
  std::array<std::array<std::optional<double>, 2>, k_sweep_learners> flips;  // majority behaviour, by goal
  double reward_flip = 0;  // where the fixed policies' rewards cross, reach_target (stay_safe 1)
  [[nodiscard]] const std::optional<double>& behaviour_flip() const { return flips[0][0]; }
};

NavigationResult run_navigation(const ReproduceOptions& options);

}  // namespace sanrl::experiments
