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
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "agent/world.hpp"
#include "sim/map.hpp"
#include "sim/reproduce.hpp"

namespace sanrl::sim {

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

struct Study {
  std::string name;     // the domain or map, for titles and the report
  std::string prefix;   // of the files it writes: <prefix>_learning.csv, ...
  agent::Network network;
  agent::World* world = nullptr;  // the caller's; reset by every episode
  std::vector<ReferencePolicy> references;
  std::vector<StudyPoint> points;
};

// The sweep of each goal's priority over `values`, the others at their default.
std::vector<StudyPoint> one_at_a_time(const agent::Network& network, const std::vector<std::string>& goals,
                                      const std::vector<double>& values);

// Uses runs, seed, train_episodes, block and study_episodes; report goes under "study" and
// the Markdown is returned as the file "<prefix>_study.md" beside its CSVs and SVGs.
ReproduceOutput run_study(const Study& study, const ReproduceOptions& options);

// The studies `sanrl reproduce` runs: the navigation network on a map (references always-go
// and hide-when-enemy, each goal's priority over 0.5 .. 2.0 in steps of 0.1); the office
// domain (its two errand orders, 0.5 .. 2.0 in steps of 0.25); and jobs (A first, B first;
// goal_b over 0.5 .. 12 with goal_a at 1, goal_a over 1.5, 2, 4 with goal_b at 1).
ReproduceOutput study_navigation(const Map& map, const ReproduceOptions& options);
ReproduceOutput study_office(const ReproduceOptions& options);
ReproduceOutput study_jobs(const ReproduceOptions& options);
// The office's scripted errand orders (reproduce_office.cpp), for its study.
std::unique_ptr<agent::Policy> office_errand_order(std::shared_ptr<const agent::SpreadingNetwork> net, bool mail_first);

}  // namespace sanrl::sim
