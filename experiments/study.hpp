#pragma once
// The learners side by side on one world (issue 13's measurement): the paper's two, their
// sound variants, san-rl-vector, san-rl-consistent and san-rl without learned values (ω = 0),
// each trained at the network's priorities, then reconfigured without retraining over a
// sweep of priority vectors and scored against the better of scripted reference policies
// on the very same episodes. Reports the learning curve, the episodes to 95 % of the best
// reference's return, the wasted and undecided decisions, and per learner the total regret
// over the sweep (95 % interval over runs, and paired by run against san-rl) and the EUM
// (the mean reward over the sweep's points).
#include <cstddef>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "agent/learner.hpp"
#include "agent/world.hpp"
#include "experiments/estimate.hpp"
#include "experiments/options.hpp"

namespace sanrl::experiments {

// A scripted reference: in each state the first executable module of its list ("hide-when-
// enemy" is Hide, GoToTarget: Hide runs exactly when Enemy holds; "A first" is DoA, DoB).
struct ReferencePolicy {
  std::string name;
  std::vector<std::string> modules;
  // Or a scripted policy of its own (the office's errand orders).
  std::function<std::unique_ptr<agent::Policy>(std::shared_ptr<const agent::SpreadingNetwork>)> make;
};

struct StudyPoint {
  std::string goal;               // the goal whose priority is swept
  std::vector<double> priorities;  // by goal index
};

// What a domain brings to the study: its network and world, its references and its sweep.
struct Study {
  std::string name;     // the domain or map, for titles and the report
  std::string prefix;   // of the files it writes: <prefix>_learning.csv, ...
  agent::Network network;
  // A fresh world of the domain: the study's threads each run in their own (every episode resets it).
  std::function<std::unique_ptr<agent::World>()> make_world;
  std::vector<ReferencePolicy> references;
  std::vector<StudyPoint> points;
};

// The sweep of each goal's priority over `values`, the others at their default.
std::vector<StudyPoint> one_at_a_time(const agent::Network& network, const std::vector<std::string>& goals,
                                      const std::vector<double>& values);

// Every learner of the comparison: its name in the report, its kind, its settings, ω.
struct Entrant {
  std::string name;
  agent::LearnerKind kind;
  agent::LearnerParams params;
  bool no_values = false;  // ω = 0: the network alone
  std::string color;
};
std::vector<Entrant> entrants();
// The sound estimates of issue 13 for SAN-RL: γ = 1, first-visit, visit-aware steps
// (alpha_min 0.05), the centred value term, the fallback and reward-to-go.
agent::LearnerParams sound_san_rl_params();

inline constexpr std::size_t k_tests_per_block = 10, k_reference_episodes = 200;

struct StudyLearner {
  std::string name, color;
  std::vector<Estimate> curve;  // per block, over runs
  Estimate final_block, final_block_minus_best_reference;  // the latter paired by run
  std::optional<std::size_t> episodes_to_95;
  std::size_t runs_reaching_95 = 0;
  std::optional<Estimate> episodes_to_95_per_run;
  Estimate wasted, undecided;  // per training episode, over runs
  Estimate total_regret, minus_san_rl_total_regret;
  double eum = 0;
};

struct StudyPointResult {
  std::string goal;
  std::vector<double> priorities;  // by goal
  double swept = 0;                // the swept goal's priority
  std::size_t best = 0;            // the better reference here
  double best_reward = 0;
  std::vector<Estimate> reward, regret;  // by learner
};

struct StudyResult {
  std::string name, prefix;
  ReproduceOptions options;
  std::vector<std::string> goal_names;   // the network's, by index
  std::vector<std::string> swept_goals;  // in the order first swept
  std::vector<std::string> references;
  std::vector<double> reference_at_training;  // by reference
  std::string best_reference;
  double threshold = 0;
  std::vector<StudyLearner> learners;
  std::vector<StudyPointResult> points;
  double eum_best = 0;
};

// Uses runs, seed, train_episodes, block, study_episodes and threads.
StudyResult run_study(const Study& study, const ReproduceOptions& options);

}  // namespace sanrl::experiments
