#pragma once
// `sanrl reproduce --domain navigation-continuous` (issue 18): does a network that senses how
// near the enemy is and how hurt the robot is, and learns values over that, do better than the
// paper's? On each map, trained at the network's priorities and tested greedily on the same
// seeded episodes: boolean san-rl on the paper's network, san-rl on navigation-continuous with
// table values over the discretised state, the same with linear values over the truths, and
// the better of the paper's two fixed policies (always-go, hide-when-enemy). Every learner has
// the sound estimates of the study (γ = 1, first-visit, reward-to-go, ...), so that the network
// and the values are all that differ. A scripted "hide-when-hurt" (Hide when Enemy and
// HealthLow hold, else GoToTarget) says whether the map rewards knowing health at all.
#include <cstddef>
#include <string>
#include <vector>

#include "agent/learner.hpp"
#include "experiments/estimate.hpp"
#include "experiments/options.hpp"
#include "sim/map.hpp"

namespace sanrl::experiments {

struct ContinuousLearner {
  std::string name, network, color;
  Estimate reward;             // greedy test reward, a mean per run, over runs
  Estimate minus_best_fixed;   // paired by run: the same test episodes
  Estimate decisions;          // per training episode, over runs
  bool beats = false;          // its interval lies wholly above the best fixed policy's (2 runs or more)
};

struct ContinuousMapResult {
  std::string map;
  std::vector<std::string> fixed_names;  // always-go, hide-when-enemy
  std::vector<Estimate> fixed;           // by fixed policy, over runs, on the learners' test episodes
  std::size_t best_fixed = 0;
  // Scripted on navigation-continuous (hide-when-near: Hide when Enemy and EnemyNear hold;
  // hide-when-hurt: when Enemy and HealthLow), each against the best fixed policy, paired.
  struct Scripted {
    std::string name;
    Estimate reward, minus_best_fixed;
  };
  std::vector<Scripted> scripted;
  std::vector<ContinuousLearner> learners;
};

struct ContinuousResult {
  ReproduceOptions options;
  double omega = 0;               // the learners' ω: --omega, else navigation-continuous's
  agent::LearnerParams learner;   // every learner's settings but the values (sound_san_rl_params)
  std::vector<ContinuousMapResult> maps;
  std::vector<std::string> beaten_on;  // "map: learner" for each learner that beats the best fixed policy
};

// On each of maps (reproduce_continuous gives the default three). Uses runs, seed,
// continuous_train_episodes, study_episodes (test episodes per run), omega and threads.
ContinuousResult run_continuous(const std::vector<sim::Map>& maps, const ReproduceOptions& options);

}  // namespace sanrl::experiments
