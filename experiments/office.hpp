#pragma once
// The office domain (the built-in symbolic world `office`), where the paper expects SAN-RL's
// advantage (it never tries a behaviour that cannot run) to show: SAN-RL, Q-learning and
// san-rl-vector learning at equal priorities (curves, episodes to 95 % of the best observed
// return, decisions wasted on modules that cannot run), then reconfigured without retraining:
// the urgent package (deliver_mail raised) and a sweep of each goal's priority, with regret
// against the better of two scripted errand orders. Uses runs, seed, train_episodes,
// tests_per_episode, block, sweep_episodes and learner.
#include <array>
#include <cstddef>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "agent/policy.hpp"
#include "experiments/estimate.hpp"
#include "experiments/options.hpp"
#include "sim/symbolic_world.hpp"

namespace sanrl::experiments {

inline constexpr std::size_t k_office_learners = 3;  // san-rl, q-learning, san-rl-vector
inline constexpr const char* k_order_names[] = {"trash-on-the-way", "mail-first"};
inline constexpr double k_urgent = 2.0;  // deliver_mail for the urgent package

// The two orders a person would script for the office robot: each goal's errand done start
// to finish, the trash first (on the way: the robot starts beside it) or the mail first.
std::unique_ptr<agent::Policy> office_errand_order(std::shared_ptr<const agent::SpreadingNetwork> net, bool mail_first);

// What test episodes show besides their reward: when each errand was done.
struct Errands {
  RunningStats reward, mail_time, trash_time, wasted;
  std::size_t mail_first = 0, n = 0;
  [[nodiscard]] double mail_first_fraction() const {
    return n ? static_cast<double>(mail_first) / static_cast<double>(n) : 0.0;
  }
};

struct OfficeLearner {
  std::string name, key, color;
  std::vector<Estimate> curve;               // per block, over runs
  std::optional<std::size_t> episodes_to_95;  // of the mean curve
  std::size_t runs_reaching_95 = 0;
  std::optional<Estimate> episodes_to_95_per_run;
  Estimate wasted, decisions;  // per training episode, over runs
};

struct OfficePoint {
  std::size_t sweeper = 0;  // 0 san-rl, 1 san-rl-vector
  std::string goal;         // deliver_mail | collect_trash
  double priority = 0, p_mail = 1, p_trash = 1;
  double mean_reward = 0;
  std::size_t mail_first = 0, episodes = 0;
  std::size_t best_order = 0;
  std::array<double, 2> order_reward{};
  Estimate regret;
  [[nodiscard]] double mail_first_fraction() const {
    return static_cast<double>(mail_first) / static_cast<double>(episodes);
  }
};

struct Urgency {  // a trained learner at one priority setting, pooled over runs
  std::string key;  // equal | mail_urgent
  double p_mail = 1, p_trash = 1;
  std::array<Errands, 2> by_sweeper;
};

struct OfficeResult {
  ReproduceOptions options;
  sim::SymbolicDomain domain;
  double omega = 0;
  double best = -1, threshold = 0;  // best observed return; 95 % of it from the floor of -1
  std::array<OfficeLearner, k_office_learners> learners;
  std::vector<OfficePoint> sweep;  // by point, sweeper
  std::array<Estimate, 2> total_regret;
  Estimate vector_minus_san_rl;
  std::array<Urgency, 2> urgency;  // equal, mail_urgent
};

// The learners that are reconfigured: san-rl and san-rl-vector.
inline constexpr std::size_t k_office_sweepers[] = {0, 2};

OfficeResult run_office(const ReproduceOptions& options);

}  // namespace sanrl::experiments
