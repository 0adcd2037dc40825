#pragma once
// The two fixed policies the learners choose between on the paper's map (Figure 5):
// (a) "always-go", GoToTarget in every state, and (b) "hide-when-enemy", Hide whenever
// Enemy holds and GoToTarget otherwise. They are Learners only so that agent::run_episode
// runs them exactly like SAN-RL and Q-learning (decisions at the same points); they never
// learn and their Q-table stays empty.
#include <memory>
#include <optional>
#include <span>
#include <string_view>
#include <vector>

#include "agent/learner.hpp"

namespace sanrl::sim {

enum class FixedPolicyKind { always_go, hide_when_enemy };
std::string_view to_string(FixedPolicyKind kind);                              // "always-go", ...
std::optional<FixedPolicyKind> fixed_policy_from_string(std::string_view name);  // nullopt if unknown
std::vector<std::string_view> fixed_policy_names();

class FixedPolicy final : public agent::Learner {
 public:
  // The network must have the modules GoToTarget and Hide and the condition Enemy (the
  // navigation network does); std::invalid_argument otherwise.
  FixedPolicy(std::shared_ptr<const agent::SpreadingNetwork> network, FixedPolicyKind policy);

  // A fixed policy is no learner, but Learner::kind() must name one: san_rl is the kind whose
  // decisions it shares (it never chooses a module that is not executable). Use policy().
  [[nodiscard]] agent::LearnerKind kind() const override { return agent::LearnerKind::san_rl; }
  [[nodiscard]] FixedPolicyKind policy() const { return policy_; }
  [[nodiscard]] std::string_view name() const { return to_string(policy_); }

  std::optional<agent::Decision> decide(const agent::State& s) override;
  void end_episode(double /*reward*/, std::span<const double> /*components*/) override {}
  [[nodiscard]] std::optional<std::size_t> greedy_choice(const agent::State& s) const override;
  // No spreading: every activation is 0.
  [[nodiscard]] std::span<const double> activation() const override { return zeros_; }

 private:
  FixedPolicyKind policy_;
  std::size_t go_to_target_, hide_, enemy_;  // module, module, condition indices in the network
  std::vector<double> zeros_;
};

}  // namespace sanrl::sim
